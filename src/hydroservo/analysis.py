"""Linear analysis of the plant and of the sampled PID loop (small-signal, around rest)."""

from __future__ import annotations

import numpy as np
from scipy.linalg import expm

from . import _validate as v
from .controllers import PID
from .errors import ParameterError, ParameterTypeError
from .plant import PlantParams

__all__ = ["linearize", "discretize_zoh", "pid_loop_matrix", "pid_spectral_radius", "regressor_excitation",
           "effective_disturbance"]


def linearize(plant: PlantParams, u0: float = 0.0, p_load0: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Jacobians (A, B) of eqs. (1), (2), (5) in the state (y, ẏ, P_L) at (u0, P_L0).

    At u0 = 0 the valve term ∂Q_L/∂P_L vanishes and the pressure gain is k_t·√(Ps − sign·P_L0).
    """
    if not isinstance(plant, PlantParams):
        raise ParameterTypeError("plant", plant, "a hydroservo.PlantParams")
    u0, p0 = v.real("u0", u0), v.real("p_load0", p_load0)
    s = np.sign(u0) if u0 != 0 else 1.0
    arg = plant.Ps - s * p0
    if arg <= 0:
        raise ParameterError("p_load0", p0, f"|P_L0| < Ps = {plant.Ps}")
    root = np.sqrt(arg)
    c = 4.0 * plant.beta_e / plant.Vt
    dq_dp = -plant.kt * u0 * s / (2.0 * root)
    a = np.array([
        [0.0, 1.0, 0.0],
        [0.0, -plant.B / plant.m, plant.A / plant.m],
        [0.0, -c * plant.A, c * (-plant.Ct + dq_dp)],
    ])
    b = np.array([0.0, 0.0, c * plant.kt * root])
    return a, b


def discretize_zoh(a: np.ndarray, b: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order-hold discretisation of ẋ = Ax + Bu over one period dt."""
    n = a.shape[0]
    m = np.zeros((n + 1, n + 1))
    m[:n, :n] = a * dt
    m[:n, n] = b * dt
    e = expm(m)
    return e[:n, :n], e[:n, n]


def pid_loop_matrix(plant: PlantParams, pid: PID, dt: float) -> np.ndarray:
    """State matrix of the linearised sampled loop PID + ZOH + plant (regulation, e = −y).

    The loop state is (y, ẏ, P_L, ∫e, e_prev, D) with the PID exactly as implemented in
    :func:`hydroservo.controllers.pid.pid_step` (backward-difference derivative, filter τ_d).
    """
    if not isinstance(pid, PID):
        raise ParameterTypeError("pid", pid, "a hydroservo.PID")
    dt = v.positive("dt", dt)
    ad, bd = discretize_zoh(*linearize(plant), dt)
    tau = pid.tau_d
    c = np.array([-1.0, 0.0, 0.0])
    d_row = np.zeros(6)
    d_row[:3] = c / (tau + dt)
    d_row[4] = -1.0 / (tau + dt)
    d_row[5] = tau / (tau + dt)
    u_row = np.zeros(6)
    u_row[:3] = pid.kp * c
    u_row[3] = pid.ki
    u_row += pid.kd * d_row
    z = np.zeros((6, 6))
    z[:3, :] = np.outer(bd, u_row)
    z[:3, :3] += ad
    z[3, :3] = dt * c
    z[3, 3] = 1.0
    z[4, :3] = c
    z[5, :] = d_row
    return z


def pid_spectral_radius(plant: PlantParams, pid: PID, dt: float) -> float:
    """Largest |eigenvalue| of :func:`pid_loop_matrix`: the sampled loop is stable iff < 1."""
    return float(np.max(np.abs(np.linalg.eigvals(pid_loop_matrix(plant, pid, dt)))))


def regressor_excitation(result, window: float = 10.0) -> dict:
    """How well a closed-loop run excites the parameters θ of eq. (9): persistency of excitation.

    Along any run the plant enforces θᵀΦ = ẋ3 − d (eq. 9), so the three terms θ_i·Φ_i nearly
    cancel whenever jerk and disturbance are small: the regressor is close to collinear along θ
    itself, and the common *scale* of θ is hardly identifiable, whatever the adaptation law.

    Parameters
    ----------
    result : SimulationResult
        A FOFA or LOFC run (it logs Φ, see :attr:`SimulationResult.regressor`).
    window : float
        Final time window [s] over which Φ is taken.

    Returns
    -------
    dict
        ``condition_number`` of the Gram matrix of Ψ = (θ1Φ1, θ2Φ2, θ3Φ3) (true θ), its
        ``weakest_direction`` (unit eigenvector of the smallest eigenvalue, in these scaled
        coordinates) and that direction's ``cos_to_theta_scale`` (|cosine| to (1, 1, 1)/√3, the
        direction that scales all of θ together), and ``r2_phi1_on_phi23``: the R² of Φ1
        regressed on Φ2, Φ3, with the fitted ``coefficients`` beside ``(θ2/θ1, θ3/θ1)``.
    """
    phi = result.regressor
    if phi is None:
        raise ParameterError("result", result.controller, "a FOFA or LOFC run (PID has no regressor)")
    window = v.positive("window", window)
    m = result.t >= result.t[-1] - window
    if m.sum() < 10:
        raise ParameterError("window", window, "a window holding at least 10 samples of the run")
    theta = np.asarray(result.plant.theta)
    psi = phi[m] * theta
    gram = psi.T @ psi / psi.shape[0]
    eigval, eigvec = np.linalg.eigh(gram)
    weakest = eigvec[:, 0] * np.sign(eigvec[:, 0].sum() or 1.0)
    a, b = phi[m][:, 1:], phi[m][:, 0]
    coef, *_ = np.linalg.lstsq(a, b, rcond=None)
    resid = b - a @ coef
    return {
        "condition_number": float(eigval[-1] / eigval[0]),
        "weakest_direction": [float(x) for x in weakest],
        "cos_to_theta_scale": float(abs(weakest.sum()) / np.sqrt(3.0)),
        "r2_phi1_on_phi23": float(1.0 - resid.var() / b.var()),
        "coefficients": [float(c) for c in coef],
        "theta_ratios": [float(-theta[1] / theta[0]), float(-theta[2] / theta[0])],
        "window": window,
    }


def effective_disturbance(result) -> np.ndarray | None:
    """d + (θ − θ̂)ᵀΦ, with Φ = (R·u, −ẏ, −ÿ) on the true states: the lumped unknown input that the
    observer's x̂4 converges to while θ̂ ≠ θ (eq. (9) minus the observer's model θ̂ᵀΦ). None for PID."""
    if result.theta_hat is None or result.t.size == 0:
        return None
    p = result.plant
    u, p_load = result.u, result.x[:, 2]
    root = np.sqrt(np.maximum(p.Ps - np.sign(u) * p_load, 0.0))
    phi = np.column_stack([root * u, -result.x_ob[:, 1], -result.x_ob[:, 2]])
    return result.x_ob[:, 3] + np.sum((np.asarray(p.theta) - result.theta_hat) * phi, axis=1)
