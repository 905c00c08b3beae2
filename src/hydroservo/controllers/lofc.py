"""LOFC: ESO-based linear output feedback with parameter adaptation (Section 4, ref. [39]).

The printed control law is garbled; it is read as the backstepping design of ref. [39]
with the error variables of eq. (17) and linear feedback on e3:

    u = (θ̂2 x̂2 + θ̂3 x̂3 − x̂4 + ẋ5eq − kL·e3) / (θ̂1 R),    τ = Φ·e3,

with a linear ESO (all poles at −ω0) for x̂ and the same projection as FOFA.
"""

from __future__ import annotations

from typing import NamedTuple

from numba import njit

from .. import status
from ..fields import param, paramset
from ..registry import register_controller
from .observers import eso_lower, eso_upper, observer_update
from ..plants.cylinder import regressor, saturate
from .projection import projected_euler_kernel
from .interface import (ESO_BANDWIDTH_EXPONENT, PAPER_THETA0, PAPER_THETA_MIN, S_TH, S_WORK, S_XH, ModelBasedParams,
                        backstepping_errors, controller_root, init_estimates, model_based_design, model_based_state,
                        plant_time_scales, scaled_rate)
from .prefilter import BLEND_STATE, offset_blend

PAPER_LOFC_GAMMA = (2.0, 3920.0, 200.0)


#: The nominal plant's θ (``PlantParams().theta``): the LOFC default starts from it, as FOFA's
#: tuning does (the same knowledge for both model-based controllers).
NOMINAL_THETA0 = (0.185, 407.0, 5.3)


@paramset
class LOFC(ModelBasedParams):
    """Gains of the ESO-based linear output-feedback controller with adaptation.

    The defaults k1, k2, kL, ω0 and Γ are the result of the selection study (:mod:`hydroservo.experiments.studies.selection`: one CMA-ES run per controller, the same budget, seed and objective on the same design set of plants, references and noise; judged on a held-out set), from
    θ̂(0) = the nominal θ, at full precision so that they are exactly its stored point
    (``experiments/studies/selection.json``). The tuner kept Γ at ~1e-7 × the printed rates:
    adaptation off in effect.
    """

    gamma: tuple = param((1.964101905616398e-07, 0.000384963973500814, 1.964101905616398e-05), "nonnegative",
                         size=3, doc="Adaptation rate Γ; 0 disables a component. Paper: (2, 3920, 200).")
    theta0: tuple = param((0.185, 407.0, 5.3), "real", size=3,
                          doc="Initial estimate θ̂(0): the nominal plant's θ. Paper: (0.1, 200, 1).")
    k1: float = param(593.6145355852852, "positive", unit="1/s", doc="Backstepping gain of eq. (17). Paper: 8.")
    k2: float = param(189.6018245647298, "positive", unit="1/s", doc="Backstepping gain of eq. (17). Paper: 5.")
    kL: float = param(27.100832781483632, "positive", unit="1/s", doc="Linear gain on e3. Paper: 5.")
    omega0: float = param(103.7957874840089, "positive", unit="rad/s",
                          doc="ESO bandwidth: observer poles all at −ω0. Not printed (300 before the tuning).")

    @classmethod
    def for_plant(cls, plant, tolerance: float | None = None, **changes) -> "LOFC":
        """LOFC designed for the nominal ``plant`` (docs/interpretation.md, "Designing for a plant:
        for_plant"): θ0, Ω_θ, Ps and u_max as :meth:`hydroservo.FOFA.for_plant`; k1, k2 and kL =
        the class defaults × r_ω, and the ESO bandwidth ω0 × r_ω^½
        (:data:`~hydroservo.controllers.interface.ESO_BANDWIDTH_EXPONENT`), each up to 1000 1/s
        (Γ, adaptation off in effect, stays at the class default). ``changes`` override fields."""
        design = model_based_design(cls, plant, tolerance)
        ratio = plant_time_scales(plant)[0]
        base = cls()
        design.update({k: scaled_rate(getattr(base, k), ratio) for k in ("k1", "k2", "kL")})
        design.update(omega0=scaled_rate(base.omega0, ratio ** ESO_BANDWIDTH_EXPONENT))
        return cls(**{**design, **changes})

    @classmethod
    def paper_literal(cls) -> "LOFC":
        """The printed gains and bounds; ω0 (not printed) at 300 rad/s, explicit Euler, no pre-filter."""
        return cls(gamma=PAPER_LOFC_GAMMA, theta0=PAPER_THETA0, theta_min=PAPER_THETA_MIN,
                   allow_nonpositive_theta1=True, discretisation="euler", k1=8.0, k2=5.0, kL=5.0, omega0=300.0,
                   reach_time=0.0)


S = LOFC.SLOTS


#: LOFC's state: the model-based layout (x̂, θ̂ logged; its u_n slot stays 0), then the
#: pre-filter's counter and δ0.
STATE = model_based_state(*BLEND_STATE)
S_BLEND = STATE.slots.blend_k


class LOFCTag(NamedTuple):
    """Dispatch tag of LOFC in the compiled loop (:mod:`hydroservo.simulation.dispatch`)."""


@njit(cache=True)
def lofc_init(st, cp, y0):
    """Observer at the first measurement with zero rates; θ̂ = θ0."""
    init_estimates(st, S.theta0, cp, y0)
    st[S_BLEND] = 0.0
    st[S_BLEND + 1] = 0.0


@njit(cache=True)
def lofc_step(st, cp, y, p_meas, xd, xd1, xd2, xd3, dt):
    """One sample of LOFC; returns (u, e3, R, status) and updates ``st`` in place."""
    x1h, x2h, x3h, x4h = st[S_XH], st[S_XH + 1], st[S_XH + 2], st[S_XH + 3]
    th1, th2, th3 = st[S_TH], st[S_TH + 1], st[S_TH + 2]
    omega0 = cp[S.omega0]
    xd, xd1, xd2, xd3 = offset_blend(st, S_BLEND, x1h, xd, xd1, xd2, xd3, cp[S.reach_time], dt)  # pre-filter

    r1, r2 = eso_upper(x1h, x2h, x3h, y, omega0)
    e1, e2, e3, de1, de2, dx5eq = backstepping_errors(
        x1h, x2h, x3h, r1, r2, xd, xd1, xd2, xd3, cp[S.k1], cp[S.k2]
    )
    num = th2 * x2h + th3 * x3h - x4h + dx5eq - cp[S.kL] * e3  # LOFC law (Section 4, item 2)
    if th1 <= 0.0:
        return 0.0, e3, 0.0, status.THETA1_NONPOSITIVE
    root = controller_root(num, p_meas, cp[S.Ps])
    u = saturate(num / (th1 * root), cp[S.u_max])

    phi1, phi2, phi3 = regressor(root, u, x2h, x3h)
    model = th1 * phi1 + th2 * phi2 + th3 * phi3
    r3, r4 = eso_lower(x4h, x1h, y, model, omega0)
    observer_update(st, S_XH, r1, r2, r3, r4, model, dt, int(cp[S.discretisation]))

    rate = st[S_WORK:S_WORK + 3]  # τ = Φ·e3, projected as eqs. (13)-(14)
    rate[0] = cp[S.gamma] * phi1 * e3
    rate[1] = cp[S.gamma + 1] * phi2 * e3
    rate[2] = cp[S.gamma + 2] * phi3 * e3
    projected_euler_kernel(st[S_TH:S_TH + 3], rate, cp[S.theta_min:S.theta_min + 3],
                           cp[S.theta_max:S.theta_max + 3], dt)
    return u, e3, root, status.OK



register_controller("lofc", LOFC, LOFCTag, lofc_init, lofc_step, state=STATE, display="LOFC", color="tab:orange",
                    aux="e3", description="ESO-based linear output feedback with adaptation (baseline)", _builtin=True)
