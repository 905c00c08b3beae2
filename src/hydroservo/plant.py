"""The valve-controlled cylinder of Section 2: eqs. (1), (2) and (5).

The plant state is ``x = (y, ẏ, P_L)``: position [m], velocity [m/s] and load pressure [Pa].
The paper writes the model in the states ``(y, ẏ, ÿ)`` (eq. 6), which is what the controllers
see; the simulator integrates the physical form, which needs no derivative of the load force
and makes the pressure bound of Assumption 4 visible.

Everything numeric happens in the numba kernels below; :class:`PlantParams` validates,
names the parameters and packs them into the plain array the kernels read.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np
from numba import njit

from . import _validate as v

__all__ = ["PlantParams"]

# Layout of the packed parameter array read by the kernels.
P_M, P_A, P_VT, P_BETA, P_CT, P_KT, P_PS, P_B, P_UMAX = range(9)
N_PLANT_PARAMS = 9

# Plant status codes returned by the kernels (0 means fine).
PLANT_OK = 0
PLANT_PRESSURE_LIMIT = 1


@dataclass(frozen=True)
class PlantParams:
    """Physical parameters of the electro-hydraulic servo system (Section 4).

    Parameters
    ----------
    m : float
        Load mass [kg]. Paper: 40.
    A : float
        Effective ram area of each chamber [m²]. Paper: 2e-4.
    Vt : float
        Total control volume [m³]. Paper: 2e-3.
    beta_e : float
        Effective bulk modulus [Pa]. Paper: 200 MPa.
    Ct : float
        Internal leakage coefficient [m⁵/(N·s)]. Paper: 7e-12.
    kt : float
        Valve flow gain ``k_t = k_i k_q`` of eq. (5) [m⁴/(s·V·√N)]. Paper: 9.25e-8.
    Ps : float
        Supply pressure relative to the return pressure [Pa]. Paper: 7 MPa (Pr = 0).
    B : float
        Viscous friction coefficient [N·s/m]. **Not printed in the paper**; the default 100 is
        the project's choice (docs/interpretation.md, "B").
    u_max : float
        Valve input saturation [V]: the applied voltage is clipped to ``[-u_max, u_max]``.
        Not printed in the paper; ±10 V is the usual servo-valve range.
    """

    m: float = 40.0
    A: float = 2e-4
    Vt: float = 2e-3
    beta_e: float = 2e8
    Ct: float = 7e-12
    kt: float = 9.25e-8
    Ps: float = 7e6
    B: float = 100.0
    u_max: float = 10.0

    def __post_init__(self) -> None:
        for f in fields(self):
            name = f"PlantParams.{f.name}"
            value = getattr(self, f.name)
            if f.name in ("B", "Ct"):
                checked = v.nonnegative(name, value)
            else:
                checked = v.positive(name, value)
            object.__setattr__(self, f.name, checked)

    @property
    def theta(self) -> tuple[float, float, float]:
        """True parameter vector ``(θ1, θ2, θ3)`` of eq. (10) (``k_v`` read as ``k_t``)."""
        c = 4.0 * self.beta_e / (self.m * self.Vt)
        theta1 = c * self.A * self.kt  # eq. (10), line 1
        theta2 = c * (self.A**2 + self.B * self.Ct)  # eq. (10), line 2
        theta3 = 4.0 * self.beta_e * self.Ct / self.Vt + self.B / self.m  # eq. (10), line 3
        return (theta1, theta2, theta3)

    @property
    def hydraulic_natural_frequency(self) -> float:
        """Small-signal natural frequency ``√(4 β_e A² / (V_t m))`` [rad/s]."""
        return math.sqrt(4.0 * self.beta_e * self.A**2 / (self.Vt * self.m))

    @property
    def flow_per_lumped_disturbance(self) -> float:
        """``m V_t / (4 A β_e)``: the flow error Q_E that produces d = 1 m/s³ in eq. (7)."""
        return self.m * self.Vt / (4.0 * self.A * self.beta_e)

    def replace(self, **changes: float) -> "PlantParams":
        """Return a copy with some fields changed (validated again)."""
        return v.replace(self, **changes)

    def to_array(self) -> np.ndarray:
        """Pack into the float array read by the kernels (layout ``P_*``)."""
        p = np.empty(N_PLANT_PARAMS)
        p[P_M], p[P_A], p[P_VT], p[P_BETA] = self.m, self.A, self.Vt, self.beta_e
        p[P_CT], p[P_KT], p[P_PS], p[P_B], p[P_UMAX] = self.Ct, self.kt, self.Ps, self.B, self.u_max
        return p


@njit(cache=True)
def sign(x):
    """Signum of eq. (4): +1, 0 or -1."""
    if x > 0.0:
        return 1.0
    if x < 0.0:
        return -1.0
    return 0.0


@njit(cache=True)
def valve_root(u, p_load, p_supply):
    """``R = √(Ps − sign(u)·P_L)`` of eqs. (5) and (9); returns (R, ok).

    ``ok`` is False when the argument is negative, i.e. |P_L| has reached Ps on the side
    the valve opens to (Assumption 4 violated); R is then returned as 0.
    """
    arg = p_supply - sign(u) * p_load
    if arg < 0.0:
        return 0.0, False
    return math.sqrt(arg), True


@njit(cache=True)
def plant_rhs(y, v, p_load, u, force, flow_error, p):
    """Time derivative of the plant state ``(y, ẏ, P_L)``; returns (ẏ, ÿ, Ṗ_L, ok).

    ``force`` is L(t) [N], ``flow_error`` is Q_E(t) [m³/s] and ``u`` the applied voltage.
    """
    root, ok = valve_root(u, p_load, p[P_PS])
    q_load = p[P_KT] * u * root  # eq. (5)
    acc = (p[P_A] * p_load - p[P_B] * v + force) / p[P_M]  # eq. (1)
    dp = 4.0 * p[P_BETA] / p[P_VT] * (-p[P_A] * v - p[P_CT] * p_load + flow_error + q_load)  # eq. (2)
    return v, acc, dp, ok


@njit(cache=True)
def rk4_step(y, v, p_load, u, f0, fm, f1, q0, qm, q1, h, p):
    """One classical RK4 step of length ``h`` with the voltage ``u`` held (zero-order hold).

    ``f0, fm, f1`` and ``q0, qm, q1`` are L(t) and Q_E(t) at the start, middle and end of
    the step. Returns the new (y, ẏ, P_L) and ok (False if any stage met the pressure bound).
    """
    k1y, k1v, k1p, ok1 = plant_rhs(y, v, p_load, u, f0, q0, p)
    hh = 0.5 * h
    k2y, k2v, k2p, ok2 = plant_rhs(y + hh * k1y, v + hh * k1v, p_load + hh * k1p, u, fm, qm, p)
    k3y, k3v, k3p, ok3 = plant_rhs(y + hh * k2y, v + hh * k2v, p_load + hh * k2p, u, fm, qm, p)
    k4y, k4v, k4p, ok4 = plant_rhs(y + h * k3y, v + h * k3v, p_load + h * k3p, u, f1, q1, p)
    s = h / 6.0
    y_new = y + s * (k1y + 2.0 * k2y + 2.0 * k3y + k4y)
    v_new = v + s * (k1v + 2.0 * k2v + 2.0 * k3v + k4v)
    p_new = p_load + s * (k1p + 2.0 * k2p + 2.0 * k3p + k4p)
    ok = ok1 and ok2 and ok3 and ok4 and abs(p_new) < p[P_PS]
    return y_new, v_new, p_new, ok


@njit(cache=True)
def hold_sample(x, u, k, nsub, dt, force_grid, flow_grid, p):
    """Integrate the plant over one sample period [t_k, t_k + dt] with ``u`` held.

    ``x`` (y, ẏ, P_L) is updated in place. ``force_grid`` and ``flow_grid`` hold L and Q_E
    on the half-sub-step grid ``t = j·dt/(2·nsub)``. Returns a plant status code.
    """
    h = dt / nsub
    y, vel, pl = x[0], x[1], x[2]
    for j in range(nsub):
        g = 2 * (k * nsub + j)
        y, vel, pl, ok = rk4_step(
            y, vel, pl, u,
            force_grid[g], force_grid[g + 1], force_grid[g + 2],
            flow_grid[g], flow_grid[g + 1], flow_grid[g + 2],
            h, p,
        )
        if not ok:
            return PLANT_PRESSURE_LIMIT
    x[0], x[1], x[2] = y, vel, pl
    return PLANT_OK


@njit(cache=True)
def acceleration(v, p_load, force, p):
    """``ÿ`` from eq. (1): the state x3 of eq. (6) recovered from the physical state."""
    return (p[P_A] * p_load - p[P_B] * v + force) / p[P_M]


@njit(cache=True)
def lumped_disturbance(force, force_rate, flow_error, p):
    """The lumped disturbance d(t) of eq. (7), last line."""
    c = 4.0 * p[P_BETA] / (p[P_M] * p[P_VT])
    return c * p[P_A] * flow_error + force_rate / p[P_M] + c * p[P_CT] * force
