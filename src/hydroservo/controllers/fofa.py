"""FOFA: finite-time output feedback with parameter adaptation (Section 3, eqs. 16-21, A14)."""

from __future__ import annotations

from typing import NamedTuple

from numba import njit

from .. import status
from ..fields import param, paramset
from ..observers import LEVANT_GAINS, levant_lower, levant_powers, levant_upper, observer_update, spow_half
from ..plant import saturate, sign
from ..projection import projected_euler_kernel
from ._common import (
    ESTIMATE_NAMES,
    N_STATE,
    PAPER_THETA0,
    PAPER_THETA_MAX,
    PAPER_THETA_MIN,
    S_TH,
    S_UN,
    S_WORK,
    S_XH,
    ModelBasedParams,
    backstepping_errors,
    controller_root,
    init_estimates,
    regressor,
)

PAPER_GAMMA = (8.0, 1e8, 1e7)


@paramset
class FOFA(ModelBasedParams):
    """Gains of the finite-time output-feedback controller with parameter adaptation.

    The defaults are the project's working configuration; :meth:`paper_literal` gives exactly
    the values printed in Section 4. Every default that differs from the print is listed,
    with its reason, in docs/interpretation.md ("Project defaults").
    """

    gamma: tuple = param((8e-4, 1e4, 1e3), "nonnegative", size=3,
                         doc="Diagonal of the adaptation rate Γ of eq. (14); 0 switches adaptation of that "
                             "component off. Paper: (8, 1e8, 1e7).")
    k1: float = param(120.0, "positive", unit="1/s", doc="Backstepping gain of eq. (17). Paper: 120.")
    k2: float = param(700.0, "positive", unit="1/s", doc="Backstepping gain of eq. (17). Paper: 700.")
    c1: float = param(0.0, "nonnegative", doc="Sliding-surface coefficient of eq. (20), s = c1·e1 + c2·e2 + e3. "
                      "Not printed.")
    c2: float = param(0.0, "nonnegative", doc="Sliding-surface coefficient of eq. (20). Not printed.")
    L: float = param(5000.0, "positive", unit="m/s⁴", doc="Lipschitz constant of the observer, eq. (16). "
                     "Paper: 5000.")
    beta1: float = param(10.0, "positive", doc="Super-twisting gain of eq. (21). Paper: \"β = 10\", read as β1.")
    beta2: float | None = param(None, "positive", optional=True, pack="beta2_effective",
                                doc="Integral super-twisting gain; None means Theorem 1's β2 = 2εβ1.")
    eps: float = param(1e-4, "positive", doc="ε of Theorem 1 and eq. (A5). Paper: 1e-4.")
    lam: float = param(1e-3, "positive", doc="λ of Theorem 1 and eq. (A5). Paper: 1e-3.")
    v: tuple = param(LEVANT_GAINS, "positive", size=4,
                     doc="Observer gains v1..v4 of eq. (16). Not printed; Levant's (3, 2, 1.5, 1.1).")

    #: Constants packed after the fields: L^(1/4), L^(1/3), L^(1/2) of eq. (16).
    DERIVED = ("L_quarter", "L_third", "L_half")

    @property
    def L_quarter(self) -> float:
        return levant_powers(self.L)[0]

    @property
    def L_third(self) -> float:
        return levant_powers(self.L)[1]

    @property
    def L_half(self) -> float:
        return levant_powers(self.L)[2]

    @property
    def beta2_effective(self) -> float:
        """β2 used by the run: the given value or Theorem 1's ``2εβ1`` (condition 2)."""
        return 2.0 * self.eps * self.beta1 if self.beta2 is None else float(self.beta2)

    @classmethod
    def paper_literal(cls) -> "FOFA":
        """Exactly the values printed in Section 4 (unprinted ones at the paper's readings)."""
        return cls(gamma=PAPER_GAMMA, theta0=PAPER_THETA0, theta_min=PAPER_THETA_MIN, theta_max=PAPER_THETA_MAX,
                   allow_nonpositive_theta1=True, discretisation="euler")


S = FOFA.SLOTS


class FOFATag(NamedTuple):
    """Dispatch tag of FOFA in the compiled loop (:mod:`hydroservo.dispatch`)."""


@njit(cache=True)
def fofa_init(st, cp, y0):
    """Observer at the first measurement with zero rates; θ̂ = θ0; u_n = 0."""
    init_estimates(st, S.theta0, cp, y0)


@njit(cache=True)
def fofa_step(st, cp, y, p_meas, xd, xd1, xd2, xd3, dt):
    """One sample of FOFA: control output from the current estimates, then the updates.

    Returns (u, s, R, status), R the valve root the law used. ``st`` is updated in place to the
    next sample's estimates.
    """
    x1h, x2h, x3h, x4h = st[S_XH], st[S_XH + 1], st[S_XH + 2], st[S_XH + 3]
    th1, th2, th3 = st[S_TH], st[S_TH + 1], st[S_TH + 2]
    un = st[S_UN]
    lip = cp[S.L]
    c1, c2 = cp[S.c1], cp[S.c2]

    r1, r2 = levant_upper(x1h, x2h, x3h, y, cp[S.L_quarter], cp[S.L_third], cp[S.v], cp[S.v + 1])
    e1, e2, e3, de1, de2, dx5eq = backstepping_errors(
        x1h, x2h, x3h, r1, r2, xd, xd1, xd2, xd3, cp[S.k1], cp[S.k2]
    )
    s = c1 * e1 + c2 * e2 + e3  # eq. (20)
    root_s = spow_half(s)

    # eq. (21), first line: numerator of u
    num = th2 * x2h + th3 * x3h - x4h - c1 * de1 - c2 * de2 + dx5eq + un - cp[S.beta1] * root_s
    if th1 <= 0.0:
        return 0.0, s, 0.0, status.THETA1_NONPOSITIVE
    root = controller_root(num, p_meas, cp[S.Ps])
    u = saturate(num / (th1 * root), cp[S.u_max])

    phi1, phi2, phi3 = regressor(root, u, x2h, x3h)
    model = th1 * phi1 + th2 * phi2 + th3 * phi3
    r3, r4 = levant_lower(x3h, x4h, r2, model, cp[S.L_half], lip, cp[S.v + 2], cp[S.v + 3])
    observer_update(st, S_XH, r1, r2, r3, r4, model, dt, int(cp[S.discretisation]))

    # Theorem 1, condition (3) / eq. (A14): τ = Φ[χ1(λ + 4ε²) − 4χ2ε]
    eps = cp[S.eps]
    w = root_s * (cp[S.lam] + 4.0 * eps * eps) - 4.0 * un * eps
    rate = st[S_WORK:S_WORK + 3]
    rate[0] = cp[S.gamma] * phi1 * w
    rate[1] = cp[S.gamma + 1] * phi2 * w
    rate[2] = cp[S.gamma + 2] * phi3 * w
    projected_euler_kernel(  # eqs. (13)-(14)
        st[S_TH:S_TH + 3], rate, cp[S.theta_min:S.theta_min + 3], cp[S.theta_max:S.theta_max + 3], dt
    )
    st[S_UN] = un - dt * cp[S.beta2] * sign(s) / 2.0  # eq. (21), second line
    return u, s, root, status.OK


#: Size of FOFA's state array and the names of its logged entries.
STATE_SIZE = N_STATE
LOGGED = ESTIMATE_NAMES
