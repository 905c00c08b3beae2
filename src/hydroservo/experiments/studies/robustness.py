"""The FOFA robustness study (issue 6, items 1-3): the defaults, the paper's law and the
candidates on the robustness envelope, the reaching from an initial offset, and whether θ̂
converges on a reference with enough excitation.

:func:`run_study` returns a :class:`RobustnessStudy` of typed records; the report judges and
words them (:mod:`hydroservo.report.findings.robustness`, :mod:`hydroservo.report.sections.robustness`)
and draws them (:func:`hydroservo.report.figures.write_robustness_figures`). The full study runs in
well under a minute on two cores.

A point whose reference its plant cannot follow (:func:`hydroservo.feasibility`, the rule every
study shares) is run but kept apart: :class:`EnvelopeRecord` counts it in no completion, bar or
worst case, so no design is blamed for it; the report says how many there are, from the records.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field

import numpy as np

from ...analysis.regressor import regressor_excitation
from ...analysis.theorem1 import check_gains
from ...controllers import FOFA
from ...controllers.fofa import NOMINAL_THETA, PAPER_K1, PAPER_K2
from ...plants.cylinder import PlantParams
from ...simulation.single import simulate
from .. import envelope as env

__all__ = ["STEADY_BAR", "NOMINAL_BAR", "REACH_BAR", "REACH_BY", "ThetaRange", "EnvelopeRecord", "ReachRecord",
           "ConvergenceRecord", "RobustnessStudy", "theta_range", "candidates", "study_points", "run_study",
           "point_feasibility",
           "CONVERGENCE_TOL", "DESIGN_DEFAULT", "DESIGN_A14", "DESIGN_G0_PAPER_K", "DESIGN_G0_ROBUST_K",
           "DESIGN_THETA0_NOMINAL"]

#: The issue's bar for the defaults.
STEADY_BAR = 5e-5  # final-5 s max |e| [m], every plant and noise level of the envelope
NOMINAL_BAR = 1e-6  # the same, nominal plant, noise-free [m]
REACH_BAR = 1e-4  # |e| after a 5 cm initial offset [m] ...
REACH_BY = 1.0  # ... from this time on [s]
#: θ̂ counts as converged within this relative error (item 3).
CONVERGENCE_TOL = 0.10

#: The plant corners along the scale of θ1 = 4βe·A·kt/(m·Vt) (×8, ×1/8) and two others the
#: one-at-a-time corners miss; each is run noise-free, with 10 µm noise, with 10 µm noise at
#: Ts = 1 ms and one sample of delay, and from a 5 cm offset.
HARD_PLANTS = (
    {"plant.m": 0.5, "plant.kt": 2.0, "plant.beta_e": 2.0},
    {"plant.m": 2.0, "plant.kt": 0.5, "plant.beta_e": 0.5},
    {"plant.m": 0.5, "plant.kt": 0.5, "plant.beta_e": 0.5, "plant.B": 0.0, "plant.Ct": 0.0},
    {"plant.m": 2.0, "plant.kt": 2.0, "plant.beta_e": 2.0},
)
HARD_CONDITIONS = (
    {},
    {"simulation.noise_std": 1e-5},
    {"simulation.noise_std": 1e-5, "simulation.dt": 1e-3, "simulation.delay_samples": 1},
    {"simulation.x0_offset": 0.05},
)


@dataclass(frozen=True)
class ThetaRange:
    """θ = (θ1, θ2, θ3) of eq. (10) over the envelope's plants (its extremes are at corners:
    each θ_i is monotone in each plant factor)."""

    low: tuple
    high: tuple
    nominal: tuple


@dataclass(frozen=True)
class EnvelopeRecord:
    """One controller on the study's envelope points.

    ``infeasible`` holds, per point, the limits its reference breaks on the point's plant
    (:meth:`hydroservo.experiments.envelope.EnvelopePoint.feasibility`, comma-separated; ``""``
    for a feasible point; empty tuple: every point feasible). An infeasible point is run and
    listed, but kept apart: it is in :attr:`n` and :attr:`infeasible_points` and in no count
    that judges the controller (:attr:`n_judged`, :attr:`n_ok`, :attr:`over_bar`,
    :attr:`stopped`, :attr:`n_meeting_bar`, :meth:`worst`, :meth:`worst_completed`).
    """

    name: str
    controller: FOFA
    labels: tuple
    cases: tuple
    status: tuple
    steady: tuple  # final-5 s max |e| [m]; NaN where the run stopped
    t_stop: tuple
    one_at_a_time: dict = field(default_factory=dict)  # factor label -> indices of its points
    infeasible: tuple = ()  # per point: the limits its reference breaks ("" if feasible)

    @property
    def n(self) -> int:
        """Every point of the study, infeasible ones included."""
        return len(self.labels)

    @property
    def infeasible_points(self) -> list[int]:
        """Indices of the points whose reference the point's plant cannot follow."""
        return [i for i, lim in enumerate(self.infeasible) if lim]

    @property
    def n_infeasible(self) -> int:
        return len(self.infeasible_points)

    def _judged(self) -> list[int]:
        apart = set(self.infeasible_points)
        return [i for i in range(self.n) if i not in apart]

    @property
    def n_judged(self) -> int:
        """The points the controller is judged on: every feasible one."""
        return self.n - self.n_infeasible

    @property
    def n_ok(self) -> int:
        return sum(self.status[i] == "ok" for i in self._judged())

    @property
    def over_bar(self) -> list[int]:
        """Indices of completed runs above :data:`STEADY_BAR` (feasible points only)."""
        return [i for i in self._judged() if self.status[i] == "ok" and self.steady[i] > STEADY_BAR]

    @property
    def stopped(self) -> list[int]:
        """Indices of the runs that stopped (feasible points only)."""
        return [i for i in self._judged() if self.status[i] != "ok"]

    @property
    def n_meeting_bar(self) -> int:
        return self.n_judged - len(self.over_bar) - len(self.stopped)

    def worst(self) -> tuple[float, str]:
        """(value, label) of the worst feasible point, stopped runs counting as inf (the first
        stop); (NaN, "") when no point is feasible."""
        judged = self._judged()
        if not judged:
            return math.nan, ""
        vals = [math.inf if self.status[i] != "ok" or not math.isfinite(self.steady[i]) else self.steady[i]
                for i in judged]
        k = int(np.argmax(vals))
        return vals[k], self.labels[judged[k]]

    def worst_completed(self) -> tuple[float, str]:
        """(value, label) of the worst completed feasible point (-1 where none completed)."""
        judged = self._judged()
        if not judged:
            return math.nan, ""
        vals = [self.steady[i] if self.status[i] == "ok" else -1.0 for i in judged]
        k = int(np.argmax(vals))
        return vals[k], self.labels[judged[k]]


@dataclass(frozen=True)
class ReachRecord:
    """max |e| over [REACH_BY, duration] after an initial offset, per case and offset."""

    name: str
    offsets: tuple
    cases: tuple
    max_after: tuple  # one per (case, offset), NaN where stopped
    reaching_estimate: float  # 2√|s0|/β1 for the largest offset, without the blend [s]
    blend: bool = True  # the controller's reach_time > 0

    @property
    def worst(self) -> float:
        """The largest max |e| after REACH_BY over the cases and offsets (inf if one stopped)."""
        return max((x if math.isfinite(x) else math.inf) for x in self.max_after)


@dataclass(frozen=True)
class ConvergenceRecord:
    """Final θ̂ against θ after a noise-free run, with the excitation of the run's regressor."""

    plant_label: str
    reference: str
    theta: tuple
    theta_hat: tuple
    status: str
    condition_number: float
    cos_to_theta_scale: float

    @property
    def relative_error(self) -> tuple:
        return tuple((h - t) / t if t != 0 else math.nan for h, t in zip(self.theta_hat, self.theta))

    @property
    def converged(self) -> bool:
        return self.status == "ok" and all(abs(r) <= CONVERGENCE_TOL for r in self.relative_error)


@dataclass(frozen=True)
class RobustnessStudy:
    theta_range: ThetaRange
    envelope: tuple  # EnvelopeRecord per candidate, FOFA() first
    reach: tuple  # ReachRecord: default, then without the blend
    nominal: dict  # case -> final-5 s max |e| of the default, nominal plant, noise-free
    convergence: tuple
    gain_report: str
    gain_ok: bool
    gain_failed: tuple
    quick: bool
    duration: float | None

    def design(self, name: str) -> EnvelopeRecord | None:
        """The envelope record of a design of :func:`candidates` (None if not run, as in quick mode)."""
        return next((r for r in self.envelope if r.name == name), None)


def theta_range(nominal: PlantParams | None = None) -> ThetaRange:
    """The range of θ over every corner of the envelope's plant factors."""
    names = [f for f in env.ENVELOPE if f.name.startswith("plant.")]
    thetas = []
    for combo in itertools.product(*(f.extremes for f in names)):
        pt = env.nominal_point(**{f.name: val for f, val in zip(names, combo)})
        thetas.append(pt.plant(nominal).theta)
    arr = np.array(thetas)
    nom = (PlantParams() if nominal is None else nominal).theta
    return ThetaRange(tuple(arr.min(0).tolist()), tuple(arr.max(0).tolist()), tuple(nom))


#: Names of the designs of :func:`candidates` (the report's evidence looks them up).
DESIGN_DEFAULT = "robust (composite law)"
DESIGN_A14 = "previous default (law A14, Γ = printed × 1e-4)"
DESIGN_G0_PAPER_K = "Γ = 0, θ0 nominal, paper k (calibration note)"
DESIGN_G0_ROBUST_K = "Γ = 0, θ0 nominal, robust k"
DESIGN_THETA0_NOMINAL = "composite, θ̂1(0) nominal"


def candidates() -> dict[str, FOFA]:
    """The designs compared: the default first, then the paper's law and the steps between."""
    default = FOFA()
    return {
        DESIGN_DEFAULT: default,
        DESIGN_A14: FOFA.scaled_paper_law(),
        DESIGN_G0_PAPER_K: FOFA(
            adaptation="paper", gamma=(0.0, 0.0, 0.0), theta0=NOMINAL_THETA, k1=PAPER_K1, k2=PAPER_K2,
            reach_time=default.reach_time),
        DESIGN_G0_ROBUST_K: default.replace(adaptation="paper", gamma=(0.0, 0.0, 0.0),
                                                       theta0=NOMINAL_THETA),
        DESIGN_THETA0_NOMINAL: default.replace(theta0=NOMINAL_THETA),
    }


def study_points(quick: bool = False) -> list:
    """The thinned envelope (:func:`hydroservo.experiments.envelope.thinned` with 4 random points per case)
    plus :data:`HARD_PLANTS` × :data:`HARD_CONDITIONS` for every case; ``quick``: sine2 only,
    one random point."""
    cases = ("sine2",) if quick else env.CASES
    base = [p for p in env.thinned(1 if quick else 4) if p.case in cases]
    hard = [env.nominal_point(case, **plant, **cond) for case in cases for plant in HARD_PLANTS
            for cond in HARD_CONDITIONS]
    return base + hard


def _one_at_a_time(points) -> dict:
    """factor label (e.g. 'm=0.5×') -> indices of the points that change only that factor."""
    nominal = env.nominal_values()
    out: dict[str, list[int]] = {}
    for i, p in enumerate(points):
        changed = [f for f in env.ENVELOPE if p.values[f.name] != nominal[f.name]]
        if len(changed) == 1:
            f = changed[0]
            val = p.values[f.name]
            key = f"{f.name.split('.', 1)[1]}={val:g}{'×' if f.kind == 'factor' else ''}"
            out.setdefault(key, []).append(i)
    return out


def point_feasibility(points, duration=None) -> tuple:
    """Per point, the limits its reference breaks on the point's plant over ``duration``
    (:meth:`hydroservo.experiments.envelope.EnvelopePoint.feasibility`; ``""`` when feasible):
    what :class:`EnvelopeRecord` keeps apart."""
    return tuple(p.feasibility(None, duration).reason for p in points)


def _envelope_record(name, ctrl, points, duration, infeasible=None) -> EnvelopeRecord:
    r = env.evaluate(ctrl, points, duration=duration)
    return EnvelopeRecord(name, ctrl, tuple(p.label() for p in points), tuple(p.case for p in points),
                          tuple(str(s) for s in r.status), tuple(float(x) for x in r.metrics["steady_max_abs_error"]),
                          tuple(float(x) for x in r.t_stop), _one_at_a_time(points),
                          point_feasibility(points, duration) if infeasible is None else tuple(infeasible))


def _reach_record(name, ctrl, cases, offsets=(-0.05, 0.05), duration=3.0) -> ReachRecord:
    points = [env.nominal_point(c, **{"simulation.x0_offset": o}) for c in cases for o in offsets]
    r = env.evaluate(ctrl, points, duration=duration, steady_window=duration - REACH_BY)
    vals = np.where(r.ok, r.metrics["steady_max_abs_error"], np.nan)
    # s0 = e3(0) ≈ k1·k2·e1(0) for a plant at rest on an offset (eq. 17 with x̂2 = x̂3 = 0)
    s0 = ctrl.k1 * ctrl.k2 * max(abs(o) for o in offsets)
    return ReachRecord(name, tuple(offsets), tuple(cases), tuple(float(x) for x in vals),
                       2.0 * math.sqrt(s0) / ctrl.beta1, ctrl.reach_time > 0.0)


def _convergence(quick: bool) -> tuple:
    plants = [("nominal", PlantParams()), ("m ×0.5, kt ×1.5", PlantParams(m=20.0, kt=1.5 * PlantParams().kt))]
    refs = ("multisine",) if quick else ("multisine", "sine2")
    out = []
    ctrl = FOFA()
    for (label, plant), ref in itertools.product(plants[:1] if quick else plants, refs):
        res = simulate(plant, ctrl, ref, duration=20.0)
        ok = str(res.status) == "ok"
        ex = regressor_excitation(res) if ok else {"condition_number": math.nan, "cos_to_theta_scale": math.nan}
        out.append(ConvergenceRecord(label, ref, tuple(plant.theta), tuple(float(x) for x in res.theta_hat[-1]),
                                     str(res.status), ex["condition_number"], ex["cos_to_theta_scale"]))
    return tuple(out)


def run_study(quick: bool = False) -> RobustnessStudy:
    """Run the study. ``quick``: sine2 only, sines for 10 s, the default and the previous
    default only (for tests)."""
    points = study_points(quick)
    duration = 10.0 if quick else None
    cands = candidates()
    if quick:
        cands = dict(list(cands.items())[:2])
    infeasible = point_feasibility(points, duration)  # the same for every design: it is the plant's
    records = tuple(_envelope_record(name, c, points, duration, infeasible) for name, c in cands.items())
    default = FOFA()
    cases = ("sine2",) if quick else env.CASES
    reach = (_reach_record("robust", default, cases),
             _reach_record("robust without the blend (reach_time = 0)", default.replace(reach_time=0.0), cases))
    nominal = {}
    for case in cases:
        r = env.evaluate(default, [env.nominal_point(case)], duration=duration)
        nominal[case] = float(r.metrics["steady_max_abs_error"][0])
    gr = check_gains(default, rho=1.0)
    return RobustnessStudy(theta_range(), records, reach, nominal, _convergence(quick), str(gr), gr.ok,
                           tuple(c.name for c in gr.failed), quick, duration)
