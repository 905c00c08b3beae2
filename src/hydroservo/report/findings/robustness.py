"""What the robustness envelope study (:mod:`hydroservo.experiments.studies.robustness`) says
about the FOFA defaults: the evidence of the fields it chose, from its records."""

from __future__ import annotations

from dataclasses import dataclass

from ...experiments.studies import robustness as rb
from ...experiments.studies.records import Studies

__all__ = ["RobustDesign", "RobustFinding", "robust", "robust_finding"]


@dataclass(frozen=True)
class RobustDesign:
    name: str
    n: int  # the points judged: the feasible ones (infeasible points are kept apart)
    n_ok: int
    n_meeting_bar: int


@dataclass(frozen=True)
class RobustFinding:
    """What the robustness envelope study says about the FOFA defaults (the evidence of the
    fields it chose), from its records."""

    quick: bool
    n_points: int
    bar: float
    default: RobustDesign
    a14: RobustDesign | None  # law A14, Γ = printed × 1e-4 (the v0.1 default)
    gamma0_paper_k: RobustDesign | None  # Γ = 0, θ0 nominal, printed k1/k2
    gamma0_robust_k: RobustDesign | None  # Γ = 0, θ0 nominal, the default's k1/k2
    theta0_nominal: RobustDesign | None  # the default with θ̂1(0) = θ1 nominal
    best: str  # the design meeting the bar at most points
    theta_low: tuple
    theta_high: tuple
    bounds_hold_envelope: bool  # FOFA()'s Ω_θ strictly contains θ over the envelope
    reach_with: float  # worst max |e| after REACH_BY, with the blend [m]
    reach_without: float  # ... with reach_time = 0
    reach_bar: float
    reach_by: float
    reaching_estimate: float  # 2√|s0|/β1 without the blend [s]
    nominal_bar: float
    convergence_tol: float  # relative error of θ̂ counted as converged
    n_infeasible: int = 0  # points whose reference their plant cannot follow, kept apart


def robust(st: Studies) -> RobustFinding | None:
    return None if st.robustness is None else robust_finding(st.robustness)


def robust_finding(s: rb.RobustnessStudy) -> RobustFinding:
    """The finding of a :class:`hydroservo.experiments.studies.robustness.RobustnessStudy`."""

    def des(name):
        r = s.design(name)
        return None if r is None else RobustDesign(r.name, r.n_judged, r.n_ok, r.n_meeting_bar)

    d = s.design(rb.DESIGN_DEFAULT).controller  # the project default FOFA()
    tr = s.theta_range
    holds = all(lo < a and b < hi for lo, a, b, hi in zip(d.theta_min, tr.low, tr.high, d.theta_max))
    with_blend = next(r for r in s.reach if r.blend)
    without = next(r for r in s.reach if not r.blend)
    best = max(s.envelope, key=lambda r: (r.n_meeting_bar, r.n_ok)).name
    return RobustFinding(s.quick, s.envelope[0].n, rb.STEADY_BAR, des(rb.DESIGN_DEFAULT), des(rb.DESIGN_A14),
                         des(rb.DESIGN_G0_PAPER_K), des(rb.DESIGN_G0_ROBUST_K), des(rb.DESIGN_THETA0_NOMINAL), best,
                         tr.low, tr.high, holds, with_blend.worst, without.worst, rb.REACH_BAR, rb.REACH_BY,
                         without.reaching_estimate, rb.NOMINAL_BAR, rb.CONVERGENCE_TOL, s.envelope[0].n_infeasible)
