"""PID baseline of Section 4, item 3: ``u = kp·e + ki·∫e dt + kd·de/dt`` with e = x1d − y."""

from __future__ import annotations

import dataclasses
import functools
import math
import warnings
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from numba import njit

from .. import status
from ..errors import HydroservoWarning
from ..fields import param, paramset
from ..plants.cylinder import PlantParams, saturate
from ..registry import ControllerState, register_controller
from .prefilter import BLEND_STATE, OffsetBlendParams, offset_blend

#: PID's state: the error integral, the previous error, the filtered derivative, a flag set at
#: the first sample and the pre-filter's counter and δ0. Nothing is logged; no estimates.
STATE = ControllerState(internal=("integral", "e_prev", "d_filt", "initialised") + BLEND_STATE)
X = STATE.slots


@paramset
class PID(OffsetBlendParams):
    """Gains of the PID baseline.

    The derivative is the backward difference of the sampled error, ``(e_k − e_{k−1})/Ts``,
    passed through a first-order filter ``1/(tau_d·s + 1)`` discretised by backward Euler;
    ``tau_d = 0`` is the unfiltered difference. The integral is the rectangular sum of past
    errors. No anti-windup: the paper prints none. The printed gains 4000, 2000, 4500 are
    unstable when sampled at 0.5 ms (docs/interpretation.md, "PID").

    The defaults are the result of the selection study (:mod:`hydroservo.experiments.studies.selection`: one CMA-ES run per controller, the same budget, seed and objective on the same design set of plants, references and noise; judged on a held-out set), held to a gain margin of
    6 dB both ways, a phase margin of 30° and stability with one sample of delay on the nominal
    plant at 0.5 ms; at full precision so that they are exactly its stored point
    (``experiments/studies/selection.json``). Loops that meet those margins are slow: the
    tuned PID loses tracking on the faster references (REPORT.md, "Equal design effort").
    """

    kp: float = param(3.0210479993108956, "nonnegative", unit="V/m", doc="Proportional gain. Paper: 4000.")
    ki: float = param(7.873097923837506, "nonnegative", unit="V/(m·s)", doc="Integral gain. Paper: 2000.")
    kd: float = param(0.22771737927348112, "nonnegative", unit="V·s/m", doc="Derivative gain. Paper: 4500.")
    tau_d: float = param(2.879210127815745e-05, "nonnegative", unit="s",
                         doc="Derivative filter time constant; 0 = none. Not printed.")
    u_max: float = param(10.0, "positive", unit="V", doc="Saturation of the commanded voltage.")

    @classmethod
    def for_plant(cls, plant: PlantParams, tolerance: float | None = None, **changes) -> "PID":
        """The PID designed for the nominal ``plant`` (docs/interpretation.md, "Designing for a
        plant: for_plant"): the class default's loop shape moved in frequency by b and in gain,
        kp' = a·kp, ki' = a·b·ki, kd' = a·kd/b, tau_d' = tau_d/b, with b ≤ r_ω (the plant's ω_h
        over the paper plant's) and a = g·b/r_q, g ≤ 1, the fastest and then largest that meet
        the margin rule (6 dB / 30°, delay 0 and 1, Ts = 0.5 ms) on the plant's linearisation
        (:func:`loop_design`); and the plant's u_max. For the paper's plant a = b = 1: the class
        default. A plant no loop of the family holds (an undamped one) gets the family's
        smallest loop and a :class:`DesignWarning`. ``tolerance`` is checked as for FOFA and
        otherwise unused (a PID has no Ω_θ). ``changes`` override fields.

        Parameters
        ----------
        plant : PlantParams
            The nominal plant (another registered plant model is designed on its paper-model core,
            :func:`design_plant`).
        tolerance : float or None
            Checked, unused.
        **changes
            Fields that override the design.

        Returns
        -------
        PID
        """
        from .interface import check_design_plant, check_tolerance

        check_tolerance(cls.__name__, tolerance)
        check_design_plant(cls.__name__, plant)
        return cls(**{**feedback_design(cls(), plant), **changes})

    @classmethod
    def paper_literal(cls) -> "PID":
        """The printed gains, unfiltered backward-difference derivative, no pre-filter."""
        return cls(kp=4000.0, ki=2000.0, kd=4500.0, tau_d=0.0, reach_time=0.0)


S = PID.SLOTS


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
    """``for_plant`` found no loop of its family that meets the margin rule on the plant."""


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
    """

    a: float
    b: float
    g: float
    violation: float
    reason: str = ""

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
    from ..registry import PAPER_PLANT, entry_for_plant

    if entry_for_plant(plant).name == PAPER_PLANT:
        return plant
    return PlantParams(**{f.name: getattr(plant, f.name) for f in dataclasses.fields(PlantParams)})


def design_violation(plant: PlantParams, base, a: float, b: float) -> float:
    """The margin rule's violation (0: met) of ``base`` scaled by (a, b) on ``plant``: the worst of
    one sample of delay and none at the paper's Ts (the delayed loop first: it is the one that
    usually fails, and a failure needs no second loop)."""
    from ..analysis.margins import loop_margins
    from ..experiments.tuning.constraints import margin_violation
    from ..simulation.settings import PAPER_DT

    c = base.replace(**shape_scaled(base, a, b))
    worst = 0.0
    for delay in (1, 0):
        worst = max(worst, margin_violation(loop_margins(plant, c, PAPER_DT, delay)))
        if worst > 0.0:
            break
    return worst


def undamped(plant: PlantParams) -> bool:
    """Whether the linearised plant at rest has a resonance on the imaginary axis (B = Ct = 0: the
    critically-centred valve adds no damping at u = 0). No PID with kp, ki, kd ≥ 0 stabilises it:
    the root locus leaves the pole jω_h at the angle ∠C(jω_h) ∈ (−90°, 90°), into the right
    half-plane (and sampling only adds lag), so the design search is skipped."""
    from ..analysis.linear import linearize

    lam = np.linalg.eigvals(linearize(plant)[0])
    return bool(any(abs(x) > 0.0 and abs(x.real) <= 1e-12 * abs(x) for x in lam))


@functools.lru_cache(maxsize=256)
def loop_design(plant: PlantParams, base) -> LoopDesign:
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
    2. at each b, g = 1 if it meets the rule, else the first g = DESIGN_G_STEP^j ≥ DESIGN_G_MIN
       that does, refined by bisection against the g above it (which did not) to DESIGN_G_RTOL;
       the design is the first b with an admissible g, at the largest admissible g found;
    3. none (or an undamped plant, :func:`undamped`): b = min(1, r_ω), g = DESIGN_G_MIN, the
       smallest loop of the family, with ``reason`` set (a :class:`DesignWarning`).

    For the paper's plant r_ω = r_q = 1 and the class-default loop meets the rule, so a = b = 1.
    """
    from .interface import plant_time_scales

    r_omega = plant_time_scales(plant)[0]
    r_q = flow_gain_ratio(plant)
    b_last = min(1.0, r_omega)
    if undamped(plant):
        reason = "its linearised resonance is undamped (B = Ct = 0): no PID on the position error stabilises it"
        a = DESIGN_G_MIN * b_last / r_q
        return LoopDesign(a, b_last, DESIGN_G_MIN, design_violation(plant, base, a, b_last), reason)
    b = r_omega
    while True:
        above = None  # the last g scanned that broke the rule
        g = 1.0
        while g >= DESIGN_G_MIN * (1.0 - 1e-12):
            if design_violation(plant, base, g * b / r_q, b) == 0.0:
                if above is not None:  # bisect [g, above] on a log scale to DESIGN_G_RTOL
                    lo, hi = g, above
                    while hi / lo > 1.0 + DESIGN_G_RTOL:
                        mid = math.sqrt(lo * hi)
                        if design_violation(plant, base, mid * b / r_q, b) == 0.0:
                            lo = mid
                        else:
                            hi = mid
                    g = lo
                return LoopDesign(g * b / r_q, b, g, 0.0)
            above, g = g, g * DESIGN_G_STEP
        if b <= b_last * (1.0 + 1e-12):
            break
        b = max(b * DESIGN_B_STEP, b_last)
    a = DESIGN_G_MIN * b_last / r_q
    return LoopDesign(a, b_last, DESIGN_G_MIN, design_violation(plant, base, a, b_last),
                      "no loop of the family meets the margin rule at Ts = 0.5 ms")


def feedback_design(base, plant) -> dict:
    """The PID rule of :meth:`PID.for_plant` on ``base``'s feedback gains (a PID or a PIDFF):
    kp, ki, kd, τ_d of :func:`shape_scaled` with the (a, b) of :func:`loop_design` on
    :func:`design_plant` of ``plant``, and the plant's u_max. Warns (:class:`DesignWarning`) when
    the design does not meet the margin rule."""
    design = loop_design(design_plant(plant), base)
    if design.reason:
        warnings.warn(f"{type(base).__name__}.for_plant: {design.reason}; the design (g = {design.g:g}, "
                      f"b = {design.b:.4g}) has margin violation {design.violation:.3g} (6 dB / 30° not met)",
                      DesignWarning, stacklevel=3)
    return dict(shape_scaled(base, design.a, design.b), u_max=plant.u_max)


class PIDTag(NamedTuple):
    """Dispatch tag of the PID in the compiled loop (:mod:`hydroservo.simulation.dispatch`)."""


@njit(cache=True)
def pid_init(st, cp, y0):
    st[X.integral] = 0.0
    st[X.e_prev] = 0.0
    st[X.d_filt] = 0.0
    st[X.initialised] = 0.0
    st[X.blend_k] = 0.0
    st[X.blend_delta0] = 0.0


@njit(cache=True)
def pid_feedback(st, cp, e, dt):
    """The PID's voltage for the error ``e`` before saturation, and its derivative term; advances
    the PID's state by one sample. Shared with :mod:`hydroservo.controllers.pidff`, which reads
    the same slots."""
    if st[X.initialised] == 0.0:  # first sample: no previous error, no derivative kick
        st[X.e_prev] = e
        st[X.initialised] = 1.0
    tau = cp[S.tau_d]
    deriv = (tau * st[X.d_filt] + (e - st[X.e_prev])) / (tau + dt)  # backward Euler of s/(τs+1)
    v = cp[S.kp] * e + cp[S.ki] * st[X.integral] + cp[S.kd] * deriv
    st[X.integral] += dt * e
    st[X.e_prev] = e
    st[X.d_filt] = deriv
    return v, deriv


@njit(cache=True)
def pid_step(st, cp, y, p_meas, xd, xd1, xd2, xd3, dt):
    """One sample of the PID; returns (u, derivative term, 0 (no valve model), status)."""
    xd = offset_blend(st, X.blend_k, y, xd, xd1, xd2, xd3, cp[S.reach_time], dt)[0]  # pre-filter
    v, deriv = pid_feedback(st, cp, xd - y, dt)
    return saturate(v, cp[S.u_max]), deriv, 0.0, status.OK



register_controller("pid", PID, PIDTag, pid_init, pid_step, state=STATE, display="PID", color="tab:green",
                    aux="derivative", description="PID on the position error (baseline)", _builtin=True)
