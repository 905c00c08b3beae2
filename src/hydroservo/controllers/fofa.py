"""FOFA: finite-time output feedback with parameter adaptation (Section 3, eqs. 16-21, A14).

Two adaptation laws (field ``adaptation``):

* ``"paper"``: law (A14) exactly as printed, τ = Φ[χ1(λ + 4ε²) − 4χ2ε], θ̂̇ = Proj(Γτ).
* ``"composite"``: the project's robust law (docs/interpretation.md, "Robust adaptation"): the
  (A14) term with a dead zone on s, plus a normalised gradient on the observer's prediction
  error. Along a run the observer's x̂4 converges to d + (θ − θ̂)ᵀΦ (eq. 16 minus the model
  θ̂ᵀΦ), so x̂4 is a measured prediction error of the model; both it and Φ are low-pass
  filtered (ω_f) and

      θ̂̇_i = Proj( Γ_i Φ_i χ(s) + θs_i Γpe_i ψ_i D(z_f) / (μ + |ψ|²) − σ (θ̂_i − θ0_i) ),
      ψ_i = θs_i Φf_i,

  with θs the scale of θ (|θ0|), D a dead zone of half-width ``pe_dead_zone`` and μ
  (``pe_norm``) the normalisation. Γpe is a rate in 1/s in the scaled coordinates θ̂_i/θs_i.

The reaching fix (field ``reach_time``, every controller's pre-filter,
:mod:`hydroservo.controllers.prefilter`): an initial offset is removed along a smooth path in
time T instead of by the super-twisting term alone (reaching time ≈ 2√|s0|/β1;
docs/interpretation.md, "Reaching from an initial error").
"""

from __future__ import annotations

import math
from typing import NamedTuple

from numba import njit

from .. import status
from ..fields import param, paramset
from ..registry import register_controller
from .observers import LEVANT_GAINS, levant_lower, levant_powers, levant_upper, observer_update, spow_half
from ..plants.cylinder import PlantParams, regressor, saturate, sign
from .prefilter import BLEND_STATE, offset_blend
from .projection import projected_euler_kernel
from .interface import (PAPER_THETA0, PAPER_THETA_MAX, PAPER_THETA_MIN, S_TH, S_UN, S_WORK, S_XH, ModelBasedParams,
                        backstepping_errors, controller_root, init_estimates, model_based_design, model_based_state,
                        plant_time_scales, scaled_bound, scaled_rate)

PAPER_GAMMA = (8.0, 1e8, 1e7)
PAPER_K1, PAPER_K2 = 120.0, 700.0
#: θ of the nominal plant (PlantParams(), eq. 10): what a designer with the data sheet knows.
NOMINAL_THETA = PlantParams().theta
#: Default θ̂(0): the nominal θ with θ̂1 doubled. A θ̂1 above θ1 lowers the loop gain (slow but
#: stable); one below it raises the gain of the x̂4 cancellation and destabilises within tens of
#: milliseconds, before any adaptation can act (robustness study, "Initial estimate").
DEFAULT_THETA0 = (2.0 * NOMINAL_THETA[0], NOMINAL_THETA[1], NOMINAL_THETA[2])
#: Default Ω_θ: the range of θ over the robustness envelope (θ1 0.023-1.48, θ2 100-2300,
#: θ3 0-53; :func:`hydroservo.experiments.studies.robustness.theta_range`) widened by about 1.5×.
DEFAULT_THETA_MIN = (0.015, 65.0, -5.0)
DEFAULT_THETA_MAX = (2.2, 3500.0, 80.0)
#: Printed gains the defaults depart from; :meth:`FOFA.paper_literal` pins them.
PAPER_BETA1 = 10.0
#: Adaptation laws: the printed (A14) and the project's robust composite law.
ADAPTATIONS = ("paper", "composite")
ADAPT_PAPER, ADAPT_COMPOSITE = 0, 1
#: Discretisations of the super-twisting term of eq. (21): explicit (as printed, sampled) and
#: implicit (Brogliato, Polyakov & Efimov 2020; docs/interpretation.md, "Super-twisting
#: discretisation").
ST_DISCRETISATIONS = ("explicit", "implicit")
ST_EXPLICIT, ST_IMPLICIT = 0, 1


@paramset
class FOFA(ModelBasedParams):
    """Gains of the finite-time output-feedback controller with parameter adaptation.

    The defaults: the composite law with the (A14) term off (Γ = 0), θ0 = nominal θ with θ̂1
    doubled and Ω_θ from the robustness envelope (issue 6; :mod:`hydroservo.experiments.studies.robustness`,
    docs/interpretation.md, "Robust adaptation"), the reaching gate of the prediction-error gradient
    (docs/interpretation.md, "Sines from rest"), the shared 0.3 s pre-filter, and k1, k2, β1, Γpe,
    ω_f and s_g the result of the selection study (:mod:`hydroservo.experiments.studies.selection`: one CMA-ES run per controller, the same budget, seed and objective on the same design set of plants, references and noise; judged on a held-out set), at full precision so that
    they are exactly its stored point. :meth:`paper_literal` gives
    exactly the values printed in Section 4, and :meth:`scaled_paper_law` the project's v0.1
    default (law A14 with Γ = printed × 1e-4). Every default that differs from the print is
    listed, with its reason, in docs/interpretation.md ("Project defaults") and in the report.
    """

    gamma: tuple = param((0.0, 0.0, 0.0), "nonnegative", size=3,
                         doc="Diagonal of the adaptation rate Γ of eq. (14) (the (A14) term); 0 switches it "
                             "off for that component. Paper: (8, 1e8, 1e7). Default: 0 (the composite law adapts on "
                             "the prediction error instead).")
    theta0: tuple = param(DEFAULT_THETA0, "real", size=3,
                          doc="Initial estimate θ̂(0) (eq. 12). Paper: (0.1, 200, 1). Default: the nominal "
                              "plant's θ with θ̂1 doubled.")
    theta_min: tuple = param(DEFAULT_THETA_MIN, "real", size=3,
                             doc="Lower bounds of Ω_θ (eq. 12). Paper: (-1, 100, -10). Default: the envelope's "
                                 "range of θ, widened.")
    theta_max: tuple = param(DEFAULT_THETA_MAX, "real", size=3,
                             doc="Upper bounds of Ω_θ (eq. 12). Paper: (10, 1e4, 100). Default: the envelope's "
                                 "range of θ, widened.")
    k1: float = param(86.08584380111813, "positive", unit="1/s", doc="Backstepping gain of eq. (17). Paper: 120.")
    k2: float = param(10.858841016202307, "positive", unit="1/s", doc="Backstepping gain of eq. (17). Paper: 700.")
    c1: float = param(0.0, "nonnegative", doc="Sliding-surface coefficient of eq. (20), s = c1·e1 + c2·e2 + e3. "
                      "Not printed.")
    c2: float = param(0.0, "nonnegative", doc="Sliding-surface coefficient of eq. (20). Not printed.")
    L: float = param(5000.0, "positive", unit="m/s⁴", doc="Lipschitz constant of the observer, eq. (16). "
                     "Paper: 5000.")
    beta1: float = param(915.5535467540554, "positive", doc="Super-twisting gain of eq. (21). Paper: \"β = 10\", read as β1.")
    beta2: float | None = param(None, "positive", optional=True, pack="beta2_effective",
                                doc="Integral super-twisting gain; None means Theorem 1's β2 = 2εβ1.")
    st_discretisation: str = param("explicit", "choice", choices=ST_DISCRETISATIONS,
                                   doc="How the super-twisting term of eq. (21) is sampled: \"explicit\" "
                                       "evaluates −β1|s|^½ sign(s) + u_n at the sample's s (as printed); "
                                       "\"implicit\" at the s it predicts for the next sample, which removes "
                                       "the discretisation chattering (:func:`implicit_super_twisting`; "
                                       "docs/interpretation.md, \"Super-twisting discretisation\").")
    eps: float = param(1e-4, "positive", doc="ε of Theorem 1 and eq. (A5). Paper: 1e-4.")
    lam: float = param(1e-3, "positive", doc="λ of Theorem 1 and eq. (A5). Paper: 1e-3.")
    v: tuple = param(LEVANT_GAINS, "positive", size=4,
                     doc="Observer gains v1..v4 of eq. (16). Not printed; Levant's (3, 2, 1.5, 1.1).")
    adaptation: str = param("composite", "choice", choices=ADAPTATIONS,
                            doc="Adaptation law: \"paper\" is (A14) exactly as printed; \"composite\" adds the "
                                "dead zone on s, the normalised prediction-error gradient and the leakage below "
                                "(module docstring).")
    gamma_pe: tuple = param((5.706119230404832, 5.706119230404832, 5.706119230404832), "nonnegative", size=3, unit="1/s",
                            doc="Rates Γpe of the normalised prediction-error gradient, in the scaled "
                                "coordinates θ̂_i/θs_i (composite law only; 0 switches it off).")
    pe_filter: float = param(79.99568167250212, "positive", unit="rad/s",
                             doc="Bandwidth ω_f of the first-order filter on x̂4 and Φ (composite law).")
    pe_norm: float = param(1e4, "positive", unit="(m/s⁴)²",
                           doc="Normalisation μ of the prediction-error gradient, μ + |ψ|² (composite law).")
    pe_dead_zone: float = param(0.0, "nonnegative", unit="m/s⁴",
                                doc="Dead zone on the filtered prediction error: |z_f| below it adapts nothing, "
                                    "above it by |z_f| minus it (composite law).")
    s_dead_zone: float = param(0.0, "nonnegative", unit="m/s³",
                               doc="Dead zone on s for the (A14) term: |s| below it adapts nothing (composite law).")
    pe_reach_gate: float = param(0.725315455202548, "nonnegative", unit="m/s³",
                                 doc="Reaching gate s_g of the prediction-error gradient: it is scaled by "
                                     "max(0, 1 − |s|/s_g), so it pauses while the super-twisting term is still "
                                     "reaching s = 0 (|s| ≥ s_g), when x̂4 is observer-limited rather than a "
                                     "prediction error (docs/interpretation.md, \"Sines from rest\"); 0 switches "
                                     "the gate off (composite law).")
    sigma: float = param(0.0, "nonnegative", unit="1/s",
                         doc="σ-modification: leakage −σ(θ̂ − θ0) of the estimates toward θ0 (composite law).")

    #: Constants packed after the fields: L^(1/4), L^(1/3), L^(1/2) of eq. (16).
    DERIVED = ("L_quarter", "L_third", "L_half", "theta_scale_1", "theta_scale_2", "theta_scale_3")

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
    def theta_scale(self) -> tuple:
        """θs: the scale of each θ_i in the prediction-error gradient, |θ0_i| (or 1e-3 of the
        largest bound where θ0_i = 0)."""
        return tuple(abs(t) if t != 0.0 else 1e-3 * max(abs(lo), abs(hi))
                     for t, lo, hi in zip(self.theta0, self.theta_min, self.theta_max))

    @property
    def theta_scale_1(self) -> float:
        return self.theta_scale[0]

    @property
    def theta_scale_2(self) -> float:
        return self.theta_scale[1]

    @property
    def theta_scale_3(self) -> float:
        return self.theta_scale[2]

    @property
    def beta2_effective(self) -> float:
        """β2 used by the run: the given value or Theorem 1's ``2εβ1`` (condition 2)."""
        return 2.0 * self.eps * self.beta1 if self.beta2 is None else float(self.beta2)

    @classmethod
    def robust(cls, **changes) -> "FOFA":
        """Alias of the class defaults, kept for code written against the robustness study:
        ``FOFA.robust(**changes) == FOFA(**changes)``."""
        return cls(**changes)

    @classmethod
    def for_plant(cls, plant: PlantParams, tolerance: float | None = None, **changes) -> "FOFA":
        """FOFA designed for the nominal ``plant`` (docs/interpretation.md, "Designing for a plant:
        for_plant"): θ0 = ``plant.theta``; Ω_θ = the extremes of θ over ±``tolerance`` (relative,
        in (0, 1); None: :data:`~hydroservo.controllers.interface.DEFAULT_DESIGN_TOLERANCE`) on m,
        kt, βe, B, Ct, Ps; the plant's Ps and u_max; k1, k2 = the class defaults × r_ω (the plant's
        ω_h over the paper plant's) up to 1000 1/s; the observer bound L = the class default ×
        r_ω² (:func:`~hydroservo.controllers.interface.scaled_bound`). The other gains act on the
        error variables, whose size the reference and d(t) set, and stay at the class defaults.
        ``changes`` override fields."""
        design = model_based_design(cls, plant, tolerance)
        ratio = plant_time_scales(plant)[0]
        base = cls()
        design.update(k1=scaled_rate(base.k1, ratio), k2=scaled_rate(base.k2, ratio), L=scaled_bound(base.L, ratio))
        return cls(**{**design, **changes})

    @classmethod
    def scaled_paper_law(cls, **changes) -> "FOFA":
        """The project's v0.1 default: law (A14) as printed with Γ = printed × 1e-4, θ1_min =
        0.01, the printed θ0, θ_max, k1, k2, β1 and no blend (the Taylor observer step of the
        defaults). The subject of the report's Γ-scaling and observer studies, and the law the
        user-style re-implementation in ``benchmarks/reference_loops.py`` follows. ``changes``
        override fields."""
        return cls(**{**SCALED_PAPER_LAW, **changes})

    @classmethod
    def paper_literal(cls) -> "FOFA":
        """Exactly the values printed in Section 4 (unprinted ones at the paper's readings)."""
        return cls(gamma=PAPER_GAMMA, theta0=PAPER_THETA0, theta_min=PAPER_THETA_MIN, theta_max=PAPER_THETA_MAX,
                   allow_nonpositive_theta1=True, discretisation="euler", beta1=PAPER_BETA1, adaptation="paper",
                   k1=PAPER_K1, k2=PAPER_K2,
                   gamma_pe=(0.0, 0.0, 0.0), s_dead_zone=0.0, pe_dead_zone=0.0, sigma=0.0, reach_time=0.0,
                   st_discretisation="explicit")


S = FOFA.SLOTS

#: Γ of :meth:`FOFA.scaled_paper_law`: the printed Γ × this factor.
SCALED_GAMMA_FACTOR = 1e-4
#: The fields of :meth:`FOFA.scaled_paper_law` (the project's v0.1 default; the rest at the class
#: defaults, which the paper law does not read: gamma_pe, pe_*, s_dead_zone, sigma).
SCALED_PAPER_LAW = dict(adaptation="paper", gamma=tuple(g * SCALED_GAMMA_FACTOR for g in PAPER_GAMMA),
                        theta0=PAPER_THETA0, theta_min=(0.01, 100.0, -10.0), theta_max=PAPER_THETA_MAX,
                        k1=PAPER_K1, k2=PAPER_K2, beta1=PAPER_BETA1, gamma_pe=(0.0, 0.0, 0.0), reach_time=0.0,
                        st_discretisation="explicit")


class FOFATag(NamedTuple):
    """Dispatch tag of FOFA in the compiled loop (:mod:`hydroservo.simulation.dispatch`)."""


#: FOFA's state: the model-based layout (x̂, θ̂ logged; u_n, the rate scratch), then the
#: pre-filter's counter and δ0, the filtered prediction error z_f and filtered regressor Φf.
STATE = model_based_state(*BLEND_STATE, "z_f", "phi_f1", "phi_f2", "phi_f3")
X = STATE.slots
S_BLEND = X.blend_k  # the pre-filter's counter and δ0
S_ZF = X.z_f
S_PF = X.phi_f1  # Φf at S_PF..S_PF+2


@njit(cache=True)
def fofa_init(st, cp, y0):
    """Observer at the first measurement with zero rates; θ̂ = θ0; u_n = 0; filters at 0."""
    init_estimates(st, S.theta0, cp, y0)
    for i in range(S_BLEND, X.phi_f3 + 1):
        st[i] = 0.0


@njit(cache=True)
def dead_zone(x, width):
    """``x`` shrunk toward 0 by ``width`` (0 inside the zone): continuous, so no chattering."""
    if x > width:
        return x - width
    if x < -width:
        return x + width
    return 0.0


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

    xd, xd1, xd2, xd3 = offset_blend(st, S_BLEND, x1h, xd, xd1, xd2, xd3, cp[S.reach_time], dt)  # pre-filter

    r1, r2 = levant_upper(x1h, x2h, x3h, y, cp[S.L_quarter], cp[S.L_third], cp[S.v], cp[S.v + 1])
    e1, e2, e3, de1, de2, dx5eq = backstepping_errors(
        x1h, x2h, x3h, r1, r2, xd, xd1, xd2, xd3, cp[S.k1], cp[S.k2]
    )
    s = c1 * e1 + c2 * e2 + e3  # eq. (20)
    root_s = spow_half(s)

    # eq. (21), first line: numerator of u, its super-twisting term sampled as chosen
    num = th2 * x2h + th3 * x3h - x4h - c1 * de1 - c2 * de2 + dx5eq
    if int(cp[S.st_discretisation]) == ST_IMPLICIT:
        u_st, un_next = implicit_super_twisting(s, un, cp[S.beta1], 0.5 * cp[S.beta2], dt)
        num = num + u_st
    else:
        num = num + un - cp[S.beta1] * root_s
        un_next = un - dt * cp[S.beta2] * sign(s) / 2.0  # eq. (21), second line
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
    if int(cp[S.adaptation]) == ADAPT_PAPER:
        rate[0] = cp[S.gamma] * phi1 * w
        rate[1] = cp[S.gamma + 1] * phi2 * w
        rate[2] = cp[S.gamma + 2] * phi3 * w
    else:
        composite_rate(st, cp, rate, s, w, phi1, phi2, phi3, x4h, th1, th2, th3, dt)
    projected_euler_kernel(  # eqs. (13)-(14)
        st[S_TH:S_TH + 3], rate, cp[S.theta_min:S.theta_min + 3], cp[S.theta_max:S.theta_max + 3], dt
    )
    st[S_UN] = un_next
    return u, s, root, status.OK


@njit(cache=True)
def implicit_super_twisting(s, un, b1, b2, h):
    """The super-twisting term of eq. (21), ``−b1·|s|^½·sign(s) + u_n`` with
    ``u̇_n = −b2·sign(s)``, discretised implicitly (Brogliato, Polyakov & Efimov 2020).

    On the nominal sliding dynamics ṡ = u_st (eq. 21 substituted in the observer's ė3), the
    term is evaluated at the *next* sample's s: s⁺ = s + h·u_st, u_st = −b1|s⁺|^½ ξ + u_n⁺,
    u_n⁺ = u_n − h·b2·ξ, ξ ∈ Sgn(s⁺) (the set-valued sign). With σ = s + h·u_n this has one
    solution: if |σ| ≤ h²·b2, s⁺ = 0 and u_st = −s/h (the term lands on the surface without
    overshoot: no discretisation chattering); otherwise ξ = sign(σ) and r = |s⁺|^½ is the
    positive root of r² + h·b1·r = |σ| − h²·b2. Returns (u_st, u_n⁺). The explicit sampling
    instead has an effective gain b1/|s|^½, above 2/h for |s| < (h·b1/2)², where the sampled
    loop oscillates (docs/interpretation.md, "Super-twisting discretisation").
    """
    sigma = s + h * un
    floor = h * h * b2
    if abs(sigma) <= floor:  # s⁺ = 0: ξ = σ / (h²·b2) inside [−1, 1]
        return -s / h, un - sigma / h
    xi = 1.0 if sigma > 0.0 else -1.0
    hb = h * b1
    c = abs(sigma) - floor
    r = 2.0 * c / (math.sqrt(hb * hb + 4.0 * c) + hb)  # the positive root, without cancellation
    un_next = un - h * b2 * xi  # eq. (21), second line, at s⁺
    return un_next - b1 * r * xi, un_next  # eq. (21), first line's term, at s⁺


@njit(cache=True)
def composite_rate(st, cp, rate, s, w, phi1, phi2, phi3, x4h, th1, th2, th3, dt):
    """The composite law's rate (module docstring): (A14) with a dead zone on s, plus the
    normalised gradient on the filtered prediction error x̂4, minus the σ leakage. Advances the
    filters z_f, Φf by one sample (exact first-order step)."""
    a = 1.0 - math.exp(-cp[S.pe_filter] * dt)
    zf = st[S_ZF] + a * (x4h - st[S_ZF])
    pf1 = st[S_PF] + a * (phi1 - st[S_PF])
    pf2 = st[S_PF + 1] + a * (phi2 - st[S_PF + 1])
    pf3 = st[S_PF + 2] + a * (phi3 - st[S_PF + 2])
    st[S_ZF], st[S_PF], st[S_PF + 1], st[S_PF + 2] = zf, pf1, pf2, pf3
    if abs(s) < cp[S.s_dead_zone]:
        w = 0.0
    q1, q2, q3 = cp[S.theta_scale_1], cp[S.theta_scale_2], cp[S.theta_scale_3]
    psi1, psi2, psi3 = q1 * pf1, q2 * pf2, q3 * pf3
    g = dead_zone(zf, cp[S.pe_dead_zone]) / (cp[S.pe_norm] + psi1 * psi1 + psi2 * psi2 + psi3 * psi3)
    s_gate = cp[S.pe_reach_gate]
    if s_gate > 0.0:  # reaching gate: no gradient on x̂4 while |s| is far from the sliding set
        g *= max(0.0, 1.0 - abs(s) / s_gate)
    sig = cp[S.sigma]
    rate[0] = cp[S.gamma] * phi1 * w + q1 * cp[S.gamma_pe] * psi1 * g - sig * (th1 - cp[S.theta0])
    rate[1] = cp[S.gamma + 1] * phi2 * w + q2 * cp[S.gamma_pe + 1] * psi2 * g - sig * (th2 - cp[S.theta0 + 1])
    rate[2] = cp[S.gamma + 2] * phi3 * w + q3 * cp[S.gamma_pe + 2] * psi3 * g - sig * (th3 - cp[S.theta0 + 2])



register_controller("fofa", FOFA, FOFATag, fofa_init, fofa_step, state=STATE, display="FOFA", color="tab:blue",
                    aux="s", description="finite-time output feedback with parameter adaptation (the paper's)",
                    _builtin=True)
