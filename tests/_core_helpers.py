"""Independent reference implementations shared by the core tests.

Everything here is written from the paper's equations, not from hydroservo's kernels, so
that tests can compare the package against it.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp

import hydroservo as hs


def physical_rhs(plant: hs.PlantParams, u: float, force=None, flow_error=None):
    """Right-hand side of eqs. (1), (2), (5) in (y, ẏ, P_L), written from the paper.

    ``force`` is L(t) [N] and ``flow_error`` Q_E(t) [m³/s], both callables of t (or None).
    """

    def rhs(t, x):
        y, v, p_load = x
        arg = plant.Ps - np.sign(u) * p_load
        q_load = plant.kt * u * math.sqrt(arg)  # eq. (5)
        f = 0.0 if force is None else force(t)
        q = 0.0 if flow_error is None else flow_error(t)
        acc = (plant.A * p_load - plant.B * v + f) / plant.m  # eq. (1)
        dp = 4.0 * plant.beta_e / plant.Vt * (-plant.A * v - plant.Ct * p_load + q + q_load)  # eq. (2)
        return [v, acc, dp]

    return rhs


def solve_zoh(plant, u_samples, dt, x0=(0.0, 0.0, 0.0), force=None, flow_error=None, rtol=1e-11, atol=None):
    """Integrate eqs. (1), (2), (5) with scipy, one held voltage per sample (ZOH).

    Each run of equal held voltages is a separate solve_ivp call, so a jump of u never lies
    inside an integration step. Returns the state at every sample time, shape (N+1, 3).
    """
    if atol is None:
        atol = [1e-14, 1e-12, 1e-5]
    u_samples = np.asarray(u_samples, dtype=float)
    n = u_samples.size
    out = np.empty((n + 1, 3))
    out[0] = x0
    x = np.array(x0, dtype=float)
    k = 0
    while k < n:
        j = k
        while j + 1 < n and u_samples[j + 1] == u_samples[k]:
            j += 1
        t_eval = np.arange(k + 1, j + 2) * dt
        sol = solve_ivp(
            physical_rhs(plant, float(u_samples[k]), force, flow_error), (k * dt, (j + 1) * dt), x,
            method="DOP853", rtol=rtol, atol=atol, t_eval=t_eval,
        )
        assert sol.success, sol.message
        out[k + 1:j + 2] = sol.y.T
        x = sol.y[:, -1]
        k = j + 1
    return out


def zero_crossings(t: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Times where ``s`` changes sign, by linear interpolation between samples."""
    i = np.nonzero(np.sign(s[1:]) * np.sign(s[:-1]) < 0)[0]
    return t[i] - s[i] * (t[i + 1] - t[i]) / (s[i + 1] - s[i])


def all_finite(*arrays) -> bool:
    return all(a is None or bool(np.all(np.isfinite(a))) for a in arrays)


def result_arrays(r):
    """Every time-series array of a SimulationResult (None for the absent ones)."""
    return (r.t, r.x_ref, r.x, r.x_ob, r.y_meas, r.u, r.x_hat, r.theta_hat, r.aux)


def paper_form_rhs(plant: hs.PlantParams, u: float, d, force=None):
    """eq. (9) in the states x = (y, ẏ, ÿ): ẋ3 = θ1·R·u − θ2·x2 − θ3·x3 + d(t).

    θ is eq. (10) computed here from the fields, R = √(Ps − sign(u)·P_L) with P_L recovered
    from eq. (1), P_L = (m·ÿ + B·ẏ − L)/A. ``d`` is the lumped disturbance of eq. (7).
    """
    c = 4.0 * plant.beta_e / (plant.m * plant.Vt)
    th1 = c * plant.A * plant.kt
    th2 = c * (plant.A**2 + plant.B * plant.Ct)
    th3 = 4.0 * plant.beta_e * plant.Ct / plant.Vt + plant.B / plant.m

    def rhs(t, x):
        x1, x2, x3 = x
        f = 0.0 if force is None else force(t)
        p_load = (plant.m * x3 + plant.B * x2 - f) / plant.A
        r = math.sqrt(plant.Ps - np.sign(u) * p_load)
        return [x2, x3, th1 * r * u - th2 * x2 - th3 * x3 + d(t)]

    return rhs
