"""The PID's design for a plant (:meth:`hydroservo.PID.for_plant`, and PIDFF's feedback): the
class default's loop shape moved in frequency and gain until its sampled loop meets the margin
rule on the plant's linearisation (docs/interpretation.md, "Designing for a plant: for_plant")."""

from __future__ import annotations

import dataclasses
import functools
import math
import warnings
from dataclasses import dataclass

import numpy as np

from ..linear.loop import linearize
from ..linear.margins import loop_margins, margin_violation
from ..errors import HydroservoWarning
from ..plants.cylinder import PlantParams
from ..registry import PAPER_PLANT, entry_for_plant
from ..simulation.settings import PAPER_DT

__all__ = ["DesignWarning", "LoopDesign", "loop_design", "frequency_factors", "gain_factors", "feedback_design",
           "shape_scaled", "flow_gain_ratio",
           "design_plant", "design_violation", "undamped", "damping_ratio", "pressure_feedback"]


#: Design search (docs/interpretation.md, "Designing for a plant: for_plant"): the frequency
#: factors tried are b = r_ω·DESIGN_B_STEP^k, k = 0, 1, ..., down to min(1, r_ω).
DESIGN_B_STEP = 0.5
#: The loop-gain factors scanned at each b: g = DESIGN_G_STEP^j, j = 0, 1, ..., down to DESIGN_G_MIN.
DESIGN_G_STEP = 2.0 ** -0.5
#: Smallest loop-gain factor scanned: below it the low gain crossover falls onto the PID's own
#: integral corner and the phase margin there is lost (measured: g ≤ 0.2 already breaks 30°).
DESIGN_G_MIN = 1.0 / 16.0
#: Relative width to which the largest admissible g is bracketed (the design takes the lower, admissible end).
DESIGN_G_RTOL = 1e-2


class DesignWarning(HydroservoWarning):
    """A design for a plant fell short: ``for_plant`` found no loop of its family that meets the
    margin rule on the plant, or a configuration's design met a controller without ``for_plant``
    (it keeps its base)."""


@dataclass(frozen=True)
class LoopDesign:
    """Result of the PID design search :func:`loop_design`: C'(s) = a·C(s/b), a = g·b/r_q.

    Attributes
    ----------
    a : float
        Gain factor of the controller (kp' = a·kp).
    b : float
        Frequency factor (the controller's corner frequencies × b).
    g : float
        Loop-gain factor: the designed loop is g × the base loop, in units of b.
    violation : float
        :func:`~hydroservo.experiments.tuning.constraints.margin_violation` of the design, the worst
        of delay 0 and 1 at the paper's Ts (0: the margin rule is met).
    reason : str
        Empty when the rule is met; else why not, as the :class:`DesignWarning` says.
    derivative : bool
        Whether the design keeps the base's derivative term (False: the base's PI part, kd = 0,
        moved by the same a and b; :func:`loop_design`, step 2).
    """

    a: float
    b: float
    g: float
    violation: float
    reason: str = ""
    derivative: bool = True

    def shape(self, base):
        """``base``'s loop shape that (a, b) move: ``base`` itself, or its PI part (kd = 0)."""
        return base if self.derivative else base.replace(kd=0.0)

    @property
    def meets_margins(self) -> bool:
        return self.violation == 0.0


def shape_scaled(base, a: float, b: float) -> dict:
    """kp, ki, kd, τ_d of C'(s) = a·C(s/b) for the PID C(s) = kp + ki/s + kd·s/(τ_d·s + 1) of
    ``base``: kp' = a·kp, ki' = a·b·ki, kd' = a·kd/b, τ_d' = τ_d/b (the loop's shape moved by b in
    frequency and a in gain; a = b = 1 returns ``base``'s gains unchanged)."""
    return dict(kp=base.kp * a, ki=base.ki * (a * b), kd=base.kd * (a / b), tau_d=base.tau_d / b)


def flow_gain_ratio(plant: PlantParams) -> float:
    """r_q: the valve's flow gain per volt over the cylinder area, kt·√Ps/A [m/(s·V)] (eq. 5 at
    P_L = 0: the velocity gain of the linearised plant), over the paper plant's (1 there)."""
    paper = PlantParams()
    return (plant.kt * math.sqrt(plant.Ps) / plant.A) / (paper.kt * math.sqrt(paper.Ps) / paper.A)


def design_plant(plant: PlantParams) -> PlantParams:
    """The paper-model plant the PID is designed on: ``plant`` itself, or for another plant model
    (a :class:`PlantParams` subclass: servo valve, two chambers) its paper-model core, the same
    fields without the model's own (the linearisation of :func:`hydroservo.loop_margins` is the
    paper model's; the spool lag or the chamber split is left out of the design)."""
    if entry_for_plant(plant).name == PAPER_PLANT:
        return plant
    return PlantParams(**{f.name: getattr(plant, f.name) for f in dataclasses.fields(PlantParams)})


def design_violation(plant: PlantParams, base, a: float, b: float, dt: float | None = None) -> float:
    """The margin rule's violation (0: met) of ``base`` scaled by (a, b) on ``plant``: the worst of
    one sample of delay and none at the sampling period ``dt`` (default: the paper's Ts; the
    delayed loop first: it is the one that usually fails, and a failure needs no second loop)."""
    c = base.replace(**shape_scaled(base, a, b))
    worst = 0.0
    for delay in (1, 0):
        worst = max(worst, margin_violation(loop_margins(plant, c, PAPER_DT if dt is None else dt, delay)))
        if worst > 0.0:
            break
    return worst


def undamped(plant: PlantParams) -> bool:
    """Whether the linearised plant at rest has a resonance on the imaginary axis (B = Ct = 0: the
    critically-centred valve adds no damping at u = 0). No PID with kp, ki, kd ≥ 0 stabilises it:
    the root locus leaves the pole jω_h at the angle ∠C(jω_h) ∈ (−90°, 90°), into the right
    half-plane (and sampling only adds lag), so the design search is skipped. That is a damping
    ratio of the hydraulic mode (:func:`damping_ratio`) of 0, to 1e-12."""
    return damping_ratio(plant) <= 1e-12


def damping_ratio(plant: PlantParams) -> float:
    """ζ of the hydraulic mode of ``plant`` linearised at rest (the complex pair of eqs. 1, 2, 5:
    −Re λ / |λ|); 1 where the mode is not oscillatory."""
    lam = np.linalg.eigvals(linearize(plant)[0])
    pair = lam[np.abs(lam.imag) > 0.0]
    return float(-pair[0].real / abs(pair[0])) if pair.size else 1.0


def pressure_feedback(plant: PlantParams) -> float:
    """The load-pressure feedback kp_L [V/Pa] of :meth:`PIDFF.for_plant`: the gain that lifts the
    damping ratio of ``plant``'s hydraulic mode to the paper plant's (ζ = 0.13), 0 where it is
    that damped already (so 0 on the paper's plant).

    The feedback u = … − kp_L·P_L enters eq. (5) at P_L = 0 as the flow −K_q·kp_L·P_L
    (K_q = kt·√Ps): the leakage C_t of eq. (2) grows by K_q·kp_L. The added leakage is the root
    of ζ(C_t + ΔC_t) = ζ_paper on the plant's own linearisation (:func:`damping_ratio`)."""
    from scipy.optimize import brentq

    target = damping_ratio(PlantParams())
    if damping_ratio(plant) >= target:
        return 0.0
    f = lambda dc: damping_ratio(plant.replace(Ct=plant.Ct + dc)) - target  # noqa: E731
    hi = max(plant.Ct, 1e-15)
    while f(hi) < 0.0:  # ζ grows with the leakage: bracket the root
        hi *= 4.0
    dc = brentq(f, 0.0, hi, xtol=1e-6 * hi, rtol=1e-12)
    return float(dc / (plant.kt * math.sqrt(plant.Ps)))


@functools.lru_cache(maxsize=256)
def loop_design(plant: PlantParams, base, *, pi_shape: bool = True) -> LoopDesign:
    """The (a, b) of the PID design of :meth:`PID.for_plant` for ``base``'s loop on ``plant`` (a
    paper-model plant, :func:`design_plant`).

    The family is the base loop's shape moved in frequency and gain, C'(s) = a·C(s/b) with
    a = g·b/r_q: for the plant G(s) = (r_q·K_q/A)·P(s/r_ω) of a cylinder whose resonance is
    r_ω times the paper's (r_q: :func:`flow_gain_ratio`), L'(b·σ) = g·L(σ) below the resonance,
    i.e. g = 1 keeps the loop the base's in units of b (L invariant in units of ω_h at b = r_ω).
    The search, each candidate judged by :func:`design_violation`:

    1. b = r_ω·DESIGN_B_STEP^k, k = 0, 1, ..., down to min(1, r_ω): the fastest first (tracking
       error at a reference frequency ω falls as 1/(g·b²): the integral term, a·b·ki, dominates
       there);
    2. at each b, for the base's shape and for its PI part (kd = 0): g = 1 if it meets the rule,
       else the first g = DESIGN_G_STEP^j ≥ DESIGN_G_MIN that does, refined by bisection against
       the g above it (which did not) to DESIGN_G_RTOL; the design is the first b where either
       shape has an admissible g, with the shape of the larger g (the base's on a tie). The PI
       part is there for a lightly damped resonance: kd·s keeps the loop's gain up at ω_h, where
       the resonance peak 1/(2ζ) multiplies it, so with kd the rule can force g below the point
       where the low crossover's phase margin is lost (docs/interpretation.md, "Designing for a
       plant: for_plant");
    3. none (or an undamped plant, :func:`undamped`, under a base without load-pressure
       feedback kp_L): b = min(1, r_ω), g = DESIGN_G_MIN, the smallest loop of the family, with
       ``reason`` set (a :class:`DesignWarning`).

    For the paper's plant r_ω = r_q = 1 and the class-default loop meets the rule, so a = b = 1.
    ``pi_shape=False`` leaves the PI part out of step 2 (the rule before 2026-12-24, kept for the
    evidence that compares the two).
    """
    from .interface import plant_time_scales

    r_omega = plant_time_scales(plant)[0]
    r_q = flow_gain_ratio(plant)
    b_last = min(1.0, r_omega)
    if undamped(plant) and not getattr(base, "kp_L", 0.0):  # pressure feedback damps what the plant does not
        return _smallest_loop(plant, base, b_last, r_q, "its linearised resonance is undamped (B = Ct = 0): no PID "
                              "on the position error stabilises it (PIDFF.for_plant adds the load-pressure "
                              "feedback kp_L that damps it)")
    shapes = ((True, base), (False, base.replace(kd=0.0))) if pi_shape and base.kd > 0.0 else ((True, base),)
    for b in frequency_factors(r_omega):
        found = [(g, derivative) for derivative, shape in shapes
                 if (g := _largest_admissible_g(plant, shape, b, r_q)) is not None]
        if found:
            g, derivative = max(found)  # the larger g; on a tie the base's shape (derivative=True)
            return LoopDesign(g * b / r_q, b, g, 0.0, derivative=derivative)
    return _smallest_loop(plant, base, b_last, r_q, "no loop of the family meets the margin rule at Ts = 0.5 ms")


def frequency_factors(r_omega: float) -> list[float]:
    """Step 1 of :func:`loop_design`: the frequency factors b = r_ω·DESIGN_B_STEP^k, k = 0, 1, ...,
    down to min(1, r_ω) (the last one clipped to it), fastest first."""
    b_last, out = min(1.0, r_omega), [r_omega]
    while out[-1] > b_last * (1.0 + 1e-12):
        out.append(max(out[-1] * DESIGN_B_STEP, b_last))
    return out


def gain_factors() -> list[float]:
    """Step 2's scanned loop-gain factors g = DESIGN_G_STEP^j ≥ DESIGN_G_MIN, from 1 down."""
    out = [1.0]
    while out[-1] * DESIGN_G_STEP >= DESIGN_G_MIN * (1.0 - 1e-12):
        out.append(out[-1] * DESIGN_G_STEP)
    return out


def _largest_admissible_g(plant: PlantParams, base, b: float, r_q: float) -> float | None:
    """Step 2 of :func:`loop_design` at the frequency factor ``b``: g = 1 if it meets the rule, else
    the first g of :func:`gain_factors` that does, bisected on a log scale against the g above it
    (which did not) to DESIGN_G_RTOL; None when no scanned g meets it."""
    above = None  # the last g scanned that broke the rule
    for g in gain_factors():
        if design_violation(plant, base, g * b / r_q, b) == 0.0:
            if above is None:
                return g
            lo, hi = g, above
            while hi / lo > 1.0 + DESIGN_G_RTOL:
                mid = math.sqrt(lo * hi)
                if design_violation(plant, base, mid * b / r_q, b) == 0.0:
                    lo = mid
                else:
                    hi = mid
            return lo
        above = g
    return None


def _smallest_loop(plant: PlantParams, base, b_last: float, r_q: float, reason: str) -> LoopDesign:
    """Step 3 of :func:`loop_design`: the family's smallest loop (b = ``b_last``, g = DESIGN_G_MIN),
    its violation and ``reason``."""
    a = DESIGN_G_MIN * b_last / r_q
    return LoopDesign(a, b_last, DESIGN_G_MIN, design_violation(plant, base, a, b_last), reason)


def feedback_design(base, plant, *, pi_shape: bool = True) -> dict:
    """The PID rule of :meth:`PID.for_plant` on ``base``'s feedback gains (a PID or a PIDFF):
    kp, ki, kd, τ_d of :func:`shape_scaled` with the (a, b) of :func:`loop_design` on
    :func:`design_plant` of ``plant``, and the plant's u_max. Warns (:class:`DesignWarning`) when
    the design does not meet the margin rule. ``pi_shape``: as in :func:`loop_design`."""
    design = loop_design(design_plant(plant), base, pi_shape=pi_shape)
    if design.reason:
        warnings.warn(f"{type(base).__name__}.for_plant: {design.reason}; the design (g = {design.g:g}, "
                      f"b = {design.b:.4g}) has margin violation {design.violation:.3g} (6 dB / 30° not met)",
                      DesignWarning, stacklevel=3)
    return dict(shape_scaled(design.shape(base), design.a, design.b), u_max=plant.u_max)
