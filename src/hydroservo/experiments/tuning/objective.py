"""The objective of a tuning problem: a metric of every run over envelope points, aggregated
(:class:`Objective`), and the evaluation of candidates as scenarios.

**Infeasible points are skipped.** A point whose reference asks more than the point's plant
has (:meth:`~hydroservo.experiments.envelope.EnvelopePoint.feasibility`, the rule every study
shares) is taken out of ``points`` when the objective is built and kept in ``skipped``
(:class:`SkippedPoint`: the point, the limits it breaks, the figures); no candidate is run on it
and no score is charged for it. An objective left with no point is refused (ParameterError
naming every case and limit). Skipped rather than refused because (1) random envelope samples
(``Objective.build(envelope_samples=n)``) can land beyond the plant through no fault of the
user's, and refusing would make an objective the library drew itself unusable; (2) charged, such
a point gives every candidate the same failure, which under ``max`` flattens the objective (every
candidate at the penalty or above: nothing to choose between) and under ``fails+p90`` only
adds a constant; (3) nothing is hidden: the skipped points are named in :meth:`Objective.text`,
:meth:`Objective.to_dict`, and so in the tuner's TUNING.md, tuning.json and tuned.toml.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ... import _validate as v
from ...errors import ParameterError, ParameterTypeError
from ...plants.cylinder import PlantParams
from ...signals.references import EXTRA_REFERENCE_NAMES, REFERENCE_NAMES, reference
from ...simulation.batch import SCALAR_METRICS
from ..envelope import ENVELOPE, ENVELOPE_RELATIVE, EnvelopePoint, nominal_point, sample
from ..scenario import metric_arrays, run_scenarios



#: The cases an objective may run: the paper's three and the project's extra references.
OBJECTIVE_CASES = REFERENCE_NAMES + EXTRA_REFERENCE_NAMES
#: How the runs' metric values are combined into one objective value. ``"fails+p90"`` is
#: completion first: the number of runs that did not complete (a value at or above the penalty),
#: plus the 90th percentile of all values (stopped runs at their penalty) as a share of the
#: penalty, capped below 1, so that one more completed run always wins over any accuracy.
AGGREGATES = ("max", "mean", "rms", "fails+p90")



@dataclass(frozen=True)
class SkippedPoint:
    """An envelope point an objective does not run: its reference is infeasible for its plant.

    Parameters
    ----------
    point : EnvelopePoint
        The point.
    limits : tuple of str
        The limits its reference breaks (:data:`hydroservo.analysis.feasibility.LIMITS` names).
    message : str
        :attr:`hydroservo.Feasibility.message`: the worst limit with its figures.
    """

    point: EnvelopePoint
    limits: tuple
    message: str

    @property
    def label(self) -> str:
        return self.point.label()

    def to_dict(self) -> dict:
        return {"label": self.label, "limits": list(self.limits), "message": self.message}


@dataclass(frozen=True)
class Objective:
    """What a tuning minimises: ``aggregate`` over ``points`` of each run's ``metric``.

    Build one with :meth:`build` (cases, noise levels, seeds, envelope samples) or give the
    envelope points directly. A point whose reference its plant cannot follow (relative to
    ``plant``, over ``duration``) is moved from ``points`` to ``skipped`` when the objective is
    built: no candidate is charged for it (why skipped and not refused: the module's docstring).

    Raises
    ------
    ParameterError
        Naming the field (``objective.metric``, ``objective.points``, ...); ``objective.points``
        also when every point is infeasible, with each case and the limit it breaks.
    """

    points: tuple
    metric: str = "steady_max_abs_error"
    aggregate: str = "max"
    duration: float | None = None
    steady_window: float = 5.0
    penalty: float = 1.0
    description: str = ""
    plant: object = None  # the base plant the points are relative to (None: PlantParams())
    #: Points taken out because their reference is infeasible (filled when the objective is built).
    skipped: tuple = ()

    def __post_init__(self) -> None:
        if self.metric not in SCALAR_METRICS:
            raise ParameterError("objective.metric", self.metric, f"one of {', '.join(SCALAR_METRICS)}")
        if self.aggregate not in AGGREGATES:
            raise ParameterError("objective.aggregate", self.aggregate, f"one of {', '.join(AGGREGATES)}")
        pts = tuple(self.points)
        if not pts or not all(isinstance(p, EnvelopePoint) for p in pts):
            raise ParameterError("objective.points", self.points, "a non-empty list of envelope points")
        object.__setattr__(self, "points", pts)
        object.__setattr__(self, "steady_window", v.positive("objective.steady_window", self.steady_window))
        if self.duration is not None:
            dur = v.positive("objective.duration", self.duration)
            if dur <= self.steady_window:
                raise ParameterError("objective.duration", dur,
                                     f"a duration longer than the steady window ({self.steady_window:g} s; "
                                     "a shorter steady_window allows shorter runs)")
            object.__setattr__(self, "duration", dur)
        object.__setattr__(self, "penalty", v.positive("objective.penalty", self.penalty))
        skipped = tuple(self.skipped)
        if not all(isinstance(sp, SkippedPoint) for sp in skipped):
            raise ParameterError("objective.skipped", self.skipped, "a tuple of SkippedPoint (filled by the objective)")
        kept = []
        for p in pts:
            f = p.feasibility(self.plant, self.duration)
            if f.feasible:
                kept.append(p)
            else:
                skipped += (SkippedPoint(p, f.limits, f.message),)
        if not kept:
            raise ParameterError("objective.points", [sp.label for sp in skipped],
                                 "at least one point whose reference its plant can follow; every one is infeasible "
                                 "(hs.feasibility): " + "; ".join(f"{sp.label}: {sp.message}" for sp in skipped)
                                 + ". Sized to the plant (Objective.build(size_to_plant=True), hydroservo tune "
                                 "--size-to-plant) the named cases fit its stroke, valve and force")
        object.__setattr__(self, "points", tuple(kept))
        object.__setattr__(self, "skipped", skipped)

    @classmethod
    def parse_name(cls, text: str) -> tuple[str, str]:
        """``"AGG:METRIC"`` or ``"METRIC"`` (aggregate max) → (aggregate, metric), checked."""
        if not isinstance(text, str) or not text:
            raise ParameterError("objective", text, f"AGGREGATE:METRIC, e.g. max:steady_max_abs_error; "
                                 f"aggregates {', '.join(AGGREGATES)}; metrics {', '.join(SCALAR_METRICS)}")
        agg, _, metric = text.rpartition(":")
        agg = agg or "max"
        if agg not in AGGREGATES or metric not in SCALAR_METRICS:
            raise ParameterError("objective", text, f"AGGREGATE:METRIC with AGGREGATE one of {', '.join(AGGREGATES)} "
                                 f"and METRIC one of {', '.join(SCALAR_METRICS)}")
        return agg, metric

    @classmethod
    def build(cls, cases=("sine2",), noise_std=(0.0,), seeds=(0,), envelope_samples: int = 0,
              envelope_seed: int = 0, points=(), objective: str = "max:steady_max_abs_error",
              duration: float | None = None, steady_window: float = 5.0, penalty: float = 1.0,
              plant=None, size_to_plant: bool = False) -> "Objective":
        """The objective over each case's base ``plant`` (None: ``PlantParams()``; envelope points
        are relative to it, :meth:`EnvelopePoint.plant`) at each noise level × seed, plus
        ``envelope_samples`` random envelope points per case (:func:`hydroservo.experiments.envelope.sample`,
        each with its own noise, seed, plant, Ts, delay and offset), plus any extra ``points``.

        ``size_to_plant``: each case sized for the base plant (``hs.reference(case, plant=...)``,
        as ``hydroservo run --size-to-plant``) instead of the paper's 0.5 m, which a cylinder with
        a shorter stroke or a smaller valve cannot follow (such points would be skipped, and an
        objective left with none refused)."""
        cases = tuple(cases)
        if not cases:
            raise ParameterError("objective.cases", cases, f"at least one of {', '.join(OBJECTIVE_CASES)}")
        for c in cases:
            if c not in OBJECTIVE_CASES:
                raise ParameterError("objective.cases", c, f"one of {', '.join(OBJECTIVE_CASES)}")
        noise = tuple(v.nonnegative("objective.noise_std", s) for s in noise_std)
        seeds = tuple(v.integer("objective.seeds", s, 0) for s in seeds)
        if not noise or not seeds:
            raise ParameterError("objective", (noise, seeds), "at least one noise level and one seed")
        n_env = v.integer("objective.envelope_samples", envelope_samples, 0)
        agg, metric = cls.parse_name(objective)
        if not isinstance(size_to_plant, bool):
            raise ParameterTypeError("objective.size_to_plant", size_to_plant, "True or False")
        names = cases
        if size_to_plant:
            cases = tuple(reference(c, plant=PlantParams() if plant is None else plant) for c in cases)
        pts = []
        env = ENVELOPE if plant is None else ENVELOPE_RELATIVE  # around another plant: every factor relative
        for case in cases:
            for s in noise:
                for seed in (seeds if s > 0 else seeds[:1]):  # noise-free runs do not depend on the seed
                    pts.append(nominal_point(case, seed=seed, envelope=env, **{"simulation.noise_std": s}))
        if n_env:
            pts += sample(n_env, envelope_seed, cases=cases, envelope=env)
        pts += list(points)
        built = cls(tuple(pts), metric, agg, duration, steady_window, penalty, "", plant)  # infeasible points out
        where = "nominal plant" if plant is None else "the configuration's plant"
        sized = " sized to the plant" if size_to_plant else ""
        desc = (f"{agg} over {len(built.points)} runs of {metric} (cases {', '.join(names)}{sized}; {where} at noise "
                f"σ_y ∈ {{{', '.join(f'{s:g}' for s in noise)}}} m, seeds {list(seeds)}"
                + (f"; {n_env} envelope samples per case, seed {envelope_seed}" if n_env else "")
                + (f"; {len(points)} extra points" if points else "")
                + (f"; duration {duration:g} s" if duration else "; each case's own duration") + ")")
        return dataclasses.replace(built, description=desc)

    def text(self) -> str:
        """One line: what is aggregated over which runs, and the points skipped as infeasible."""
        text = self.description or f"{self.aggregate} over {len(self.points)} runs of {self.metric}"
        if self.skipped:
            text += (f"; {len(self.skipped)} infeasible point{'s' if len(self.skipped) != 1 else ''} skipped, not "
                     "charged: " + ", ".join(f"{sp.label} ({', '.join(sp.limits)})" for sp in self.skipped))
        return text

    def to_dict(self) -> dict:
        """The objective as a record; ``skipped`` (the infeasible points) only where there are
        some, so that the record of an objective without any is what it always was (the stored
        studies' provenance compares equal)."""
        out = {"metric": self.metric, "aggregate": self.aggregate, "runs": len(self.points),
               "duration": self.duration, "steady_window": self.steady_window, "penalty": self.penalty,
               "description": self.text()}
        if self.skipped:
            out["skipped"] = [sp.to_dict() for sp in self.skipped]
        return out


def evaluate_candidates(candidates, objective: Objective, *, threads: int | None = None):
    """Run every candidate controller on every point of the objective, all as one list of
    scenarios (:func:`~hydroservo.run_scenarios`: one batch per Ts and duration).

    Returns
    -------
    (scores, values) : numpy.ndarray (n_candidates,), numpy.ndarray (n_candidates, n_points)
        The objective value of each candidate and the per-run metric (a stopped run or an
        undefined metric holds its penalty, ``penalty × (2 − t_stop/T)``).
    """
    cands = list(candidates)
    pts = objective.points
    n_c, n_p = len(cands), len(pts)
    if n_c == 0:
        return np.zeros(0), np.full((0, n_p), np.nan)
    scenarios = [p.scenario(c, nominal=objective.plant, duration=objective.duration,
                            steady_window=objective.steady_window)
                 for c in cands for p in pts]
    outcomes = run_scenarios(scenarios, threads=threads)
    vals = metric_arrays(outcomes)[objective.metric]
    ok = np.array([o.ok for o in outcomes])
    t_end = np.array([sc.duration for sc in scenarios])
    stopped = ~ok | ~np.isfinite(vals)
    frac = np.clip(np.array([o.t_stop for o in outcomes]) / t_end, 0.0, 1.0)
    values = np.where(stopped, objective.penalty * (2.0 - frac), np.abs(vals)).reshape(n_c, n_p)
    return _aggregate(values, objective.aggregate, objective.penalty), values


def _aggregate(values: np.ndarray, how: str, penalty: float = 1.0) -> np.ndarray:
    if how == "fails+p90":
        fails = np.sum(values >= penalty, axis=1)
        return fails + np.minimum(np.percentile(values, 90, axis=1) / penalty, 0.999)
    if how == "max":
        return values.max(axis=1)
    if how == "mean":
        return values.mean(axis=1)
    return np.sqrt((values ** 2).mean(axis=1))
