"""LOFC: ESO-based linear output feedback with parameter adaptation (Section 4, ref. [39]).

The printed control law is garbled; it is read as the backstepping design of ref. [39]
with the error variables of eq. (17) and linear feedback on e3:

    u = (θ̂2 x̂2 + θ̂3 x̂3 − x̂4 + ẋ5eq − kL·e3) / (θ̂1 R),    τ = Φ·e3,

with a linear ESO (all poles at −ω0) for x̂ and the same projection as FOFA.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from .. import _validate as v
from ..observers import DISCRETISATIONS, eso_lower, eso_upper, observer_update
from ..projection import projected_euler_kernel
from ._common import (
    CTRL_OK,
    CTRL_THETA1_NONPOSITIVE,
    KIND_LOFC,
    S_TH,
    S_WORK,
    S_XH,
    backstepping_errors,
    controller_root,
    init_estimates,
    pack,
    saturate,
    validate_adaptive,
)
from .fofa import PAPER_THETA0, PAPER_THETA_MAX, PAPER_THETA_MIN

(L_K1, L_K2, L_KL, L_G1, L_G2, L_G3, L_OMEGA0, L_TH0, _, _, L_THMIN, _, _, L_THMAX, _, _, L_DISC) = range(17)
N_LOFC_PARAMS = 17

PAPER_LOFC_GAMMA = (2.0, 3920.0, 200.0)


@dataclass(frozen=True)
class LOFC:
    """Gains of the ESO-based linear output-feedback controller with adaptation.

    Parameters
    ----------
    k1, k2, kL : float
        Backstepping gains of eq. (17) and the linear gain on e3. Paper: 8, 5, 5.
    gamma : 3 floats
        Adaptation rate Γ; 0 disables a component. Paper: (2, 3920, 200).
    omega0 : float
        ESO bandwidth [rad/s]: observer poles all at −ω0. Not printed.
    theta0, theta_min, theta_max : 3 floats
        As for :class:`~hydroservo.FOFA`.
    allow_nonpositive_theta1, discretisation :
        As for :class:`~hydroservo.FOFA`.
    """

    k1: float = 8.0
    k2: float = 5.0
    kL: float = 5.0
    gamma: tuple = (2e-4, 0.392, 0.02)
    omega0: float = 300.0
    theta0: tuple = PAPER_THETA0
    theta_min: tuple = (0.01, 100.0, -10.0)
    theta_max: tuple = PAPER_THETA_MAX
    allow_nonpositive_theta1: bool = False
    discretisation: str = "taylor"

    name = "LOFC"
    kind = KIND_LOFC

    def __post_init__(self) -> None:
        for name in ("k1", "k2", "kL", "omega0"):
            object.__setattr__(self, name, v.positive(f"LOFC.{name}", getattr(self, name)))
        validate_adaptive(self, "LOFC")

    @classmethod
    def paper_literal(cls) -> "LOFC":
        """The printed gains and bounds; ω0 (not printed) at the project's value, explicit Euler."""
        return cls(gamma=PAPER_LOFC_GAMMA, theta_min=PAPER_THETA_MIN, allow_nonpositive_theta1=True,
                   discretisation="euler")

    def replace(self, **changes) -> "LOFC":
        """Return a copy with some fields changed (validated again)."""
        return v.replace(self, **changes)

    def to_array(self) -> np.ndarray:
        """Pack into the float array read by :func:`lofc_step` (layout ``L_*``)."""
        return pack(self.k1, self.k2, self.kL, self.gamma, self.omega0,
                    self.theta0, self.theta_min, self.theta_max, DISCRETISATIONS[self.discretisation])


@njit(cache=True)
def lofc_init(st, cp, y0):
    """Observer at the first measurement with zero rates; θ̂ = θ0."""
    init_estimates(st, cp, L_TH0, y0)


@njit(cache=True)
def lofc_step(st, cp, xd, xd1, xd2, xd3, y, p_meas, p_supply, u_max, dt):
    """One sample of LOFC; returns (u, e3, R, status) and updates ``st`` in place."""
    x1h, x2h, x3h, x4h = st[S_XH], st[S_XH + 1], st[S_XH + 2], st[S_XH + 3]
    th1, th2, th3 = st[S_TH], st[S_TH + 1], st[S_TH + 2]
    omega0 = cp[L_OMEGA0]

    r1, r2 = eso_upper(x1h, x2h, x3h, y, omega0)
    e1, e2, e3, de1, de2, dx5eq = backstepping_errors(
        x1h, x2h, x3h, r1, r2, xd, xd1, xd2, xd3, cp[L_K1], cp[L_K2]
    )
    num = th2 * x2h + th3 * x3h - x4h + dx5eq - cp[L_KL] * e3  # LOFC law (Section 4, item 2)
    if th1 <= 0.0:
        return 0.0, e3, 0.0, CTRL_THETA1_NONPOSITIVE
    root = controller_root(num, p_meas, p_supply)
    u = saturate(num / (th1 * root), u_max)

    phi1, phi2, phi3 = root * u, -x2h, -x3h
    model = th1 * phi1 + th2 * phi2 + th3 * phi3
    r3, r4 = eso_lower(x4h, x1h, y, model, omega0)
    observer_update(st, S_XH, r1, r2, r3, r4, model, dt, int(cp[L_DISC]))

    rate = st[S_WORK:S_WORK + 3]  # τ = Φ·e3, projected as eqs. (13)-(14)
    rate[0] = cp[L_G1] * phi1 * e3
    rate[1] = cp[L_G2] * phi2 * e3
    rate[2] = cp[L_G3] * phi3 * e3
    projected_euler_kernel(st[S_TH:S_TH + 3], rate, cp[L_THMIN:L_THMIN + 3], cp[L_THMAX:L_THMAX + 3], dt)
    return u, e3, root, CTRL_OK
