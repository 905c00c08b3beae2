"""Pieces shared by the model-based controllers (FOFA and LOFC): the error variables of
eq. (17), the valve root R seen by the controller, and the shared parameter checks."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .. import _validate as v
from ..errors import ParameterError, ParameterTypeError
from ..plant import sign

# Controller kinds understood by the closed-loop kernel.
KIND_FOFA, KIND_LOFC, KIND_PID = 0, 1, 2

# Controller state layout shared by FOFA and LOFC (PID uses its own, see pid.py).
S_XH = 0  # x̂1..x̂4 at 0..3
S_TH = 4  # θ̂1..θ̂3 at 4..6
S_UN = 7  # FOFA's super-twisting integral u_n
S_WORK = 8  # scratch for the adaptation rate, 8..10
S_INIT = 11  # 1.0 once initialised
N_STATE = 12

# Controller status codes (0 means fine); shared numbering with the simulator.
CTRL_OK = 0
CTRL_THETA1_NONPOSITIVE = 2

#: Smallest value of Ps − sign(u)·P_L that the controller's R may use, as a fraction of Ps:
#: keeps 1/R finite when the *measured* pressure is at the supply pressure.
R_FLOOR_FRACTION = 1e-6


@njit(cache=True)
def backstepping_errors(x1h, x2h, x3h, r1, r2, xd, xd1, xd2, xd3, k1, k2):
    """Error variables of eq. (17) and their derivatives, from observer estimates.

    ``r1``, ``r2`` are the observer's rates dx̂1/dt, dx̂2/dt; the second derivative of x̂1
    in ẋ5eq is replaced by ``r2`` (docs/interpretation.md, "ẍ̂1 in eq. (17)").
    Returns (e1, e2, e3, ė1, ė2, ẋ5eq).
    """
    e1 = x1h - xd  # eq. (17), e1
    x4eq = xd1 - k1 * e1  # eq. (17), x4eq
    e2 = x2h - x4eq  # eq. (17), e2
    de1 = r1 - xd1
    dx4eq = xd2 - k1 * de1
    x5eq = dx4eq - k2 * e2  # eq. (17), x5eq
    e3 = x3h - x5eq  # eq. (17), e3
    de2 = r2 - dx4eq
    dx5eq = xd3 - k1 * (r2 - xd2) - k2 * de2  # eq. (17), last line (first term read as x1d''')
    return e1, e2, e3, de1, de2, dx5eq


@njit(cache=True)
def controller_root(numerator, p_meas, p_supply):
    """R = √(Ps − sign(u)·P_L) as the controller evaluates it, with the measured P_L.

    sign(u) = sign(numerator) because θ̂1·R > 0 (docs/interpretation.md, "sign(u) in R").
    """
    arg = p_supply - sign(numerator) * p_meas
    floor = R_FLOOR_FRACTION * p_supply
    if arg < floor:
        arg = floor
    return math.sqrt(arg)


@njit(cache=True)
def saturate(u, u_max):
    if u > u_max:
        return u_max
    if u < -u_max:
        return -u_max
    return u


def check_theta_bounds(owner: str, theta0, theta_min, theta_max, allow_nonpositive_theta1: bool):
    """Validate the adaptation bounds; returns the three vectors as tuples."""
    th0 = v.vector(f"{owner}.theta0", theta0, 3)
    lo = v.vector(f"{owner}.theta_min", theta_min, 3)
    hi = v.vector(f"{owner}.theta_max", theta_max, 3)
    for i in range(3):
        if lo[i] >= hi[i]:
            raise ParameterError(
                f"{owner}.theta_min[{i}]", lo[i], f"less than theta_max[{i}] = {hi[i]}"
            )
        if not lo[i] <= th0[i] <= hi[i]:
            raise ParameterError(
                f"{owner}.theta0[{i}]", th0[i], f"inside [theta_min, theta_max] = [{lo[i]}, {hi[i]}]"
            )
    if lo[0] <= 0.0 and not allow_nonpositive_theta1:
        raise ParameterError(
            f"{owner}.theta_min[0]",
            lo[0],
            "a value > 0: the control law divides by θ̂1 (pass allow_nonpositive_theta1=True "
            "to run such bounds anyway; the run then stops when θ̂1 reaches 0)",
        )
    if th0[0] <= 0.0:
        raise ParameterError(f"{owner}.theta0[0]", th0[0], "a value > 0: the control law divides by θ̂1")
    return th0, lo, hi


@njit(cache=True)
def init_estimates(st, cp, i_theta0, y0):
    """Observer at the first measurement with zero rates, x̂ = (y0, 0, 0, 0); θ̂ = θ0."""
    st[S_XH] = y0
    for i in range(1, 4):
        st[S_XH + i] = 0.0
    for i in range(3):
        st[S_TH + i] = cp[i_theta0 + i]
    st[S_UN] = 0.0
    st[S_INIT] = 1.0


def validate_adaptive(ctrl, owner: str) -> None:
    """Validate and normalise the fields FOFA and LOFC share: gamma, the θ bounds, the
    θ1-sign flag and the observer discretisation (in place on the frozen dataclass)."""
    gamma = v.vector(f"{owner}.gamma", ctrl.gamma, 3)
    if any(g < 0.0 for g in gamma):
        raise ParameterError(f"{owner}.gamma", ctrl.gamma, "3 numbers, each >= 0 (0 disables adaptation)")
    allow = v.boolean(f"{owner}.allow_nonpositive_theta1", ctrl.allow_nonpositive_theta1)
    check_discretisation(owner, ctrl.discretisation)
    th0, lo, hi = check_theta_bounds(owner, ctrl.theta0, ctrl.theta_min, ctrl.theta_max, allow)
    for name, value in (("gamma", gamma), ("allow_nonpositive_theta1", allow), ("theta0", th0),
                        ("theta_min", lo), ("theta_max", hi)):
        object.__setattr__(ctrl, name, value)


def check_discretisation(owner: str, value) -> None:
    from ..observers import DISCRETISATIONS

    if not isinstance(value, str):
        raise ParameterTypeError(f"{owner}.discretisation", value, f"one of {sorted(DISCRETISATIONS)}")
    if value not in DISCRETISATIONS:
        raise ParameterError(f"{owner}.discretisation", value, f"one of {sorted(DISCRETISATIONS)}")


def pack(*parts) -> np.ndarray:
    """Concatenate scalars and sequences into one float64 array."""
    out: list[float] = []
    for p in parts:
        if isinstance(p, (tuple, list, np.ndarray)):
            out.extend(float(x) for x in p)
        else:
            out.append(float(p))
    return np.array(out, dtype=np.float64)
