"""Linear analysis of the plant and of the sampled PID loop (small-signal, around rest)."""

from __future__ import annotations

import numpy as np
from scipy.linalg import expm

from . import _validate as v
from .controllers import PID
from .errors import ParameterError, ParameterTypeError
from .plant import PlantParams

__all__ = ["linearize", "discretize_zoh", "pid_loop_matrix", "pid_spectral_radius"]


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
