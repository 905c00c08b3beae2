"""FOFA: finite-time output feedback with parameter adaptation (Section 3, eqs. 16-21, A14)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from .. import _validate as v
from ..observers import DISCRETISATIONS, LEVANT_GAINS, levant_lower, levant_upper, observer_update, spow
from ..plant import sign
from ..projection import projected_euler_kernel
from ._common import (
    CTRL_OK,
    CTRL_THETA1_NONPOSITIVE,
    KIND_FOFA,
    S_TH,
    S_UN,
    S_WORK,
    S_XH,
    backstepping_errors,
    controller_root,
    init_estimates,
    pack,
    saturate,
    validate_adaptive,
)

# Layout of FOFA's packed parameter array.
(F_K1, F_K2, F_C1, F_C2, F_G1, F_G2, F_G3, F_L, F_BETA1, F_BETA2, F_EPS, F_LAM,
 F_V1, F_V2, F_V3, F_V4, F_TH0, _, _, F_THMIN, _, _, F_THMAX, _, _, F_DISC) = range(26)
N_FOFA_PARAMS = 26

PAPER_GAMMA = (8.0, 1e8, 1e7)
PAPER_THETA0 = (0.1, 200.0, 1.0)
PAPER_THETA_MIN = (-1.0, 100.0, -10.0)
PAPER_THETA_MAX = (10.0, 1e4, 100.0)


@dataclass(frozen=True)
class FOFA:
    """Gains of the finite-time output-feedback controller with parameter adaptation.

    The defaults are the project's working configuration; :meth:`paper_literal` gives exactly
    the values printed in Section 4. Every default that differs from the print is listed,
    with its reason, in docs/interpretation.md ("Project defaults").

    Parameters
    ----------
    k1, k2 : float
        Backstepping gains of eq. (17). Paper: 120, 700.
    c1, c2 : float
        Sliding-surface coefficients of eq. (20), ``s = c1·e1 + c2·e2 + e3``. Not printed.
    gamma : 3 floats
        Diagonal of the adaptation rate Γ of eq. (14); 0 switches adaptation of that
        component off. Paper: (8, 1e8, 1e7).
    L : float
        Lipschitz constant of the observer, eq. (16). Paper: 5000.
    beta1 : float
        Super-twisting gain of eq. (21). Paper: "β = 10", read as β1.
    beta2 : float or None
        Integral super-twisting gain; ``None`` means Theorem 1's ``β2 = 2εβ1``.
    eps, lam : float
        ε and λ of Theorem 1 and eq. (A5). Paper: 1e-4, 1e-3.
    v : 4 floats
        Observer gains v1..v4 of eq. (16). Not printed; Levant's (3, 2, 1.5, 1.1).
    theta0, theta_min, theta_max : 3 floats
        Initial estimate and bounds of Ω_θ (eq. 12).
    allow_nonpositive_theta1 : bool
        Accept ``theta_min[0] <= 0`` (as printed). The run then stops with status
        ``"theta1_nonpositive"`` when θ̂1 reaches 0 instead of dividing by it.
    discretisation : {"taylor", "euler"}
        How the observer is advanced between samples (not printed):
        see :func:`hydroservo.observers.observer_update`.
    """

    k1: float = 120.0
    k2: float = 700.0
    c1: float = 0.0
    c2: float = 0.0
    gamma: tuple = (8e-4, 1e4, 1e3)
    L: float = 5000.0
    beta1: float = 10.0
    beta2: float | None = None
    eps: float = 1e-4
    lam: float = 1e-3
    v: tuple = LEVANT_GAINS
    theta0: tuple = PAPER_THETA0
    theta_min: tuple = (0.01, 100.0, -10.0)
    theta_max: tuple = PAPER_THETA_MAX
    allow_nonpositive_theta1: bool = False
    discretisation: str = "taylor"

    name = "FOFA"
    kind = KIND_FOFA

    def __post_init__(self) -> None:
        for name in ("k1", "k2", "L", "beta1", "eps", "lam"):
            object.__setattr__(self, name, v.positive(f"FOFA.{name}", getattr(self, name)))
        for name in ("c1", "c2"):
            object.__setattr__(self, name, v.nonnegative(f"FOFA.{name}", getattr(self, name)))
        if self.beta2 is not None:
            object.__setattr__(self, "beta2", v.positive("FOFA.beta2", self.beta2))
        object.__setattr__(self, "v", v.positive_vector("FOFA.v", self.v, 4))
        validate_adaptive(self, "FOFA")

    @property
    def beta2_effective(self) -> float:
        """β2 used by the run: the given value or Theorem 1's ``2εβ1`` (condition 2)."""
        return 2.0 * self.eps * self.beta1 if self.beta2 is None else float(self.beta2)

    @classmethod
    def paper_literal(cls) -> "FOFA":
        """Exactly the values printed in Section 4 (unprinted ones at the paper's readings)."""
        return cls(
            gamma=PAPER_GAMMA,
            theta0=PAPER_THETA0,
            theta_min=PAPER_THETA_MIN,
            theta_max=PAPER_THETA_MAX,
            allow_nonpositive_theta1=True,
            discretisation="euler",
        )

    def replace(self, **changes) -> "FOFA":
        """Return a copy with some fields changed (validated again)."""
        return v.replace(self, **changes)

    def to_array(self) -> np.ndarray:
        """Pack into the float array read by :func:`fofa_step` (layout ``F_*``)."""
        return pack(
            self.k1, self.k2, self.c1, self.c2, self.gamma, self.L, self.beta1, self.beta2_effective,
            self.eps, self.lam, self.v, self.theta0, self.theta_min, self.theta_max,
            DISCRETISATIONS[self.discretisation],
        )


@njit(cache=True)
def fofa_init(st, cp, y0):
    """Observer at the first measurement with zero rates; θ̂ = θ0; u_n = 0."""
    init_estimates(st, cp, F_TH0, y0)


@njit(cache=True)
def fofa_step(st, cp, xd, xd1, xd2, xd3, y, p_meas, p_supply, u_max, dt):
    """One sample of FOFA: control output from the current estimates, then the updates.

    Returns (u, s, R, status), R the valve root the law used. ``st`` is updated in place to the
    next sample's estimates.
    """
    x1h, x2h, x3h, x4h = st[S_XH], st[S_XH + 1], st[S_XH + 2], st[S_XH + 3]
    th1, th2, th3 = st[S_TH], st[S_TH + 1], st[S_TH + 2]
    un = st[S_UN]
    lip = cp[F_L]

    r1, r2 = levant_upper(x1h, x2h, x3h, y, lip, cp[F_V1], cp[F_V2])
    e1, e2, e3, de1, de2, dx5eq = backstepping_errors(
        x1h, x2h, x3h, r1, r2, xd, xd1, xd2, xd3, cp[F_K1], cp[F_K2]
    )
    s = cp[F_C1] * e1 + cp[F_C2] * e2 + e3  # eq. (20)

    # eq. (21), first line: numerator of u
    num = (th2 * x2h + th3 * x3h - x4h - cp[F_C1] * de1 - cp[F_C2] * de2 + dx5eq + un
           - cp[F_BETA1] * spow(s, 0.5))
    if th1 <= 0.0:
        return 0.0, s, 0.0, CTRL_THETA1_NONPOSITIVE
    root = controller_root(num, p_meas, p_supply)
    u = saturate(num / (th1 * root), u_max)

    phi1, phi2, phi3 = root * u, -x2h, -x3h  # Φ of eq. (16) with the applied u
    model = th1 * phi1 + th2 * phi2 + th3 * phi3
    r3, r4 = levant_lower(x3h, x4h, r2, model, lip, cp[F_V3], cp[F_V4])
    observer_update(st, S_XH, r1, r2, r3, r4, model, dt, int(cp[F_DISC]))

    # Theorem 1, condition (3) / eq. (A14): τ = Φ[χ1(λ + 4ε²) − 4χ2ε]
    eps = cp[F_EPS]
    w = spow(s, 0.5) * (cp[F_LAM] + 4.0 * eps * eps) - 4.0 * un * eps
    rate = st[S_WORK:S_WORK + 3]
    rate[0] = cp[F_G1] * phi1 * w
    rate[1] = cp[F_G2] * phi2 * w
    rate[2] = cp[F_G3] * phi3 * w
    projected_euler_kernel(  # eqs. (13)-(14)
        st[S_TH:S_TH + 3], rate, cp[F_THMIN:F_THMIN + 3], cp[F_THMAX:F_THMAX + 3], dt
    )
    st[S_UN] = un - dt * cp[F_BETA2] * sign(s) / 2.0  # eq. (21), second line
    return u, s, root, CTRL_OK
