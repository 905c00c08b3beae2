"""Pareto fronts of a controller's gains (issue 14, item 5): the trade-off between three objectives,
all minimised, on one design set (:mod:`.pareto_design`):

1. **nominal accuracy** [m]: the largest final-window max |e| (``steady_max_abs_error``) over the
   design set's nominal runs;
2. **envelope p90** [m]: the 90th percentile (nearest rank: the value of an actual run) of the
   final-window max |e| over the envelope runs;
3. **control activity** [V/s]: the largest total variation of u per second over the final window
   (``steady_u_total_variation_per_s``) over the nominal runs; the chattering amplitude (half the
   peak-to-peak of e over the final window, the largest over the nominal runs) is kept beside it.

A run that does not complete (any status other than ``ok``: ``lost_tracking``, ``pressure_limit``,
``diverged``, ...) is a **failure**: its error counts :data:`FAILURE_PENALTY` × (2 − t_stop/T), 1-2 m,
larger than any completed run's (a run more than 20 % of the reference's range off stops with
``lost_tracking``), worse the earlier it stops; a candidate with a failed nominal run has
activity :data:`ACTIVITY_PENALTY`. So a candidate that fails on more than 10 % of the envelope
runs has an envelope p90 of at least 1 m.

**Constraints.** PID and PIDFF candidates must meet the tuner's margin rule
(:func:`hydroservo.linear.margins.margin_violation`: GM ≥ 6 dB up and down, PM ≥ 30°, stable) on the design
plant at each nominal Ts, with and without one sample of delay. An infeasible candidate is not
simulated and is not on the front; the search sees it as a score worse than any feasible one.

**Search: a scalarised CMA-ES sweep** (the ``cma`` package the tuner already uses; no new
dependency). The objectives are compared in decades (log10). For each weight vector w of
:data:`DEFAULT_WEIGHTS` (the centre, the three corners and the three edge mid-points of the
simplex) one CMA-ES run minimises the augmented Chebyshev scalarisation

    s_w(f) = max_i w_i (log10 f_i − log10 z_i) + ρ Σ_i w_i (log10 f_i − log10 z_i),

ρ = :data:`CHEBYSHEV_RHO`, z = :data:`IDEAL_POINT` (fixed, the same for every controller), which
can reach non-convex parts of a front that a weighted sum cannot. Each run gets the same share
of the budget and starts from the archive's best point for its weights (the first from the base
controller), with seed ``seed + 1 + k``. Every feasible candidate evaluated goes into an
archive; the front is the archive's non-dominated set (:func:`non_dominated`), and its **knee**
(:func:`knee_index`) the front point nearest the ideal corner after normalising each log
objective by its range over the front (at least one decade), among the points that fail on at most
10 % of the envelope.

Why not NSGA-II (pymoo, optuna)? At a budget of a few hundred evaluations per controller in
4-5 dimensions, an evolutionary front of population ≥ 40 gets fewer than ten generations; the
CMA-ES sweep spends the same budget along chosen directions of the trade-off, re-uses the
optimiser and seed policy of :func:`~.search.tune` (so the front and the tuned defaults are
comparable), and adds nothing to install. What it gives up: the spread of the front is set by the
weights, not adapted, and no run sees the others' points but through its start.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field

import numpy as np

from ... import _validate as v
from ...errors import ParameterError, ParameterTypeError
from ...registry import controller_entry, controllers
from ...linear.margins import MIN_GAIN_MARGIN_DB, MIN_PHASE_MARGIN_DEG
from .pareto_design import DesignSet, default_design_set
from .pareto_objectives import (ACTIVITY_PENALTY, FAILURE_PENALTY, OBJECTIVE_LABELS, OBJECTIVES, PERCENTILE,
                                Evaluation, evaluate_design, knee_index, loop_violation, non_dominated)
from .space import Dimension, SearchSpace, search_space

__all__ = ["OBJECTIVES", "OBJECTIVE_LABELS", "FAILURE_PENALTY", "ACTIVITY_PENALTY", "PERCENTILE", "IDEAL_POINT",
           "CHEBYSHEV_RHO", "DEFAULT_WEIGHTS", "DEFAULT_POPSIZE", "PARETO_BOUNDS", "PARETO_STARTS",
           "PARETO_EXTRA_DIMENSIONS", "pareto_space",
           "Evaluation", "evaluate_design", "loop_violation", "non_dominated", "knee_index", "ParetoResult",
           "pareto_search"]

#: The ideal point of the scalarisation [m, m, V/s]: the same for every controller.
IDEAL_POINT = (1e-9, 1e-9, 1e-3)
#: Augmentation ρ of the Chebyshev scalarisation.
CHEBYSHEV_RHO = 0.05
#: Weights of the sweep (nominal, envelope, activity): the centre, the corners (each with 5 % on
#: the others, so that no weight is zero) and the edge mid-points.
DEFAULT_WEIGHTS = ((1 / 3, 1 / 3, 1 / 3), (0.9, 0.05, 0.05), (0.05, 0.9, 0.05), (0.05, 0.05, 0.9),
                   (0.475, 0.475, 0.05), (0.475, 0.05, 0.475), (0.05, 0.475, 0.475))
#: CMA-ES population of every run of the sweep (the same for every controller).
DEFAULT_POPSIZE = 8
#: Search-space bounds of the Pareto search that differ from :data:`~.space.DEFAULT_SPACES`: the PID
#: and PIDFF gains reach down to where the margin rule holds (on the paper's plant, whose
#: hydraulic resonance is about 20 rad/s, a loop with GM ≥ 6 dB and PM ≥ 30° and no pressure
#: feedback has kp of a few V/m, at the default space's lower bounds).
PARETO_BOUNDS = {"pid": {"kp": (1e-2, 1e3), "ki": (1e-3, 1e5), "kd": (1e-4, 1e2), "tau_d": (1e-6, 1e-2)},
                 "pidff": {"kp": (1e-2, 1e3), "ki": (1e-3, 1e5), "kd": (1e-4, 1e2), "tau_d": (1e-6, 1e-2)}}
#: Base-controller fields the Pareto search starts from, where they differ from the class defaults
#: (none: every controller starts from its default, a PIDFF from no pressure feedback).
PARETO_STARTS: dict = {}


#: Dimensions the Pareto search adds to a default space: the PIDFF's load-pressure feedback kp_L
#: [V/Pa] (the damping of the industrial loop; with it the margin rule admits a proportional gain
#: an order of magnitude larger on the paper's plant). Its start, kp_L = 0, sits at the bottom of the range.
PARETO_EXTRA_DIMENSIONS = {"pidff": ((Dimension("kp_L", 1e-9, 1e-4),),
                                     "kp, ki, kd, τ_d (as PID's) and the load-pressure feedback kp_L, log-scaled; "
                                     "the feed-forward kv and ka those of the base controller")}


def pareto_space(controller: str) -> SearchSpace:
    """The search space of :func:`pareto_search` for ``controller``: FOFA's composite-law space
    (:func:`~.space.fofa_composite_space`, its default law), the others' default spaces
    (:func:`~.space.search_space`) with :data:`PARETO_BOUNDS` and :data:`PARETO_EXTRA_DIMENSIONS`."""
    from .space import fofa_composite_space

    name = controller_entry(controller).name
    if name == "fofa":
        return fofa_composite_space()
    space = search_space(name, PARETO_BOUNDS.get(name), base_overrides=PARETO_STARTS.get(name))
    if name in PARETO_EXTRA_DIMENSIONS:
        dims, doc = PARETO_EXTRA_DIMENSIONS[name]
        space = dataclasses.replace(space, dimensions=space.dimensions + tuple(dims), doc=doc)
    return space


#: Value of an infeasible candidate in the scalarised search (above any feasible one).
_INFEASIBLE = 1e3


def _scalarise(obj: np.ndarray, w: np.ndarray) -> np.ndarray:
    d = np.log10(np.maximum(obj, 1e-300)) - np.log10(np.asarray(IDEAL_POINT))
    wd = d * w
    return wd.max(axis=1) + CHEBYSHEV_RHO * wd.sum(axis=1)


@dataclass(frozen=True)
class ParetoResult:
    """The outcome of :func:`pareto_search` for one controller.

    ``archive`` holds every feasible candidate evaluated (unit coordinates ``u``, objectives,
    chattering, failures); ``front`` the indices of its non-dominated rows, ordered by nominal
    error; ``knee`` the index (into ``front``) of its knee point.
    """

    controller: str
    space: SearchSpace
    design: DesignSet
    u: np.ndarray = field(repr=False)
    objectives: np.ndarray = field(repr=False)
    chattering: np.ndarray = field(repr=False)
    envelope_failures: np.ndarray = field(repr=False)
    envelope_activity_median: np.ndarray = field(repr=False)
    front: np.ndarray
    knee: int
    budget: int
    seed: int
    popsize: int
    weights: tuple
    evaluations: int
    infeasible: int
    elapsed_s: float
    optimiser: str = "scalarised CMA-ES sweep (cma, augmented Chebyshev)"

    def params(self, i: int) -> dict:
        """The tuned values of archive row ``i`` (by dimension)."""
        return self.space.values(self.u[i])

    def fields(self, i: int) -> dict:
        """The controller fields of archive row ``i`` that the search set: each dimension's field
        (a scaled vector as the vector) and the space's base overrides."""
        vals = self.space.values(self.u[i])
        out = {k: (list(x) if isinstance(x, tuple) else x) for k, x in self.space.base_overrides.items()}
        for d in self.space.dimensions:
            fv = d.field_value(vals[d.field])
            out[d.field] = list(fv) if isinstance(fv, tuple) else fv
        return out

    def controller_at(self, i: int):
        """The controller of archive row ``i``."""
        return self.space.build(self.u[i])

    def front_rows(self) -> list[dict]:
        """One dict per front point: objectives, chattering, failures, gains; the knee flagged."""
        out = []
        for k, i in enumerate(self.front):
            o = self.objectives[i]
            out.append({"nominal_error": float(o[0]), "envelope_p90": float(o[1]), "activity": float(o[2]),
                        "chattering": float(self.chattering[i]), "envelope_failures": int(self.envelope_failures[i]),
                        "envelope_activity_median": float(self.envelope_activity_median[i]),
                        "params": self.params(int(i)), "fields": self.fields(int(i)), "knee": k == self.knee})
        return out

    def record(self) -> dict:
        """A JSON-ready record of the front and its provenance."""
        from ...outcomes.results import json_safe

        return json_safe({
            "controller": self.controller, "optimiser": self.optimiser, "budget": self.budget, "seed": self.seed,
            "popsize": self.popsize, "weights": [list(w) for w in self.weights], "evaluations": self.evaluations,
            "feasible": int(self.u.shape[0]), "infeasible": self.infeasible, "elapsed_s": self.elapsed_s,
            "space": [{"field": d.field, "low": d.low, "high": d.high, "log": d.log,
                       "scale": list(d.scale) if d.scale is not None else None} for d in self.space.dimensions],
            "base_overrides": {k: list(x) if isinstance(x, tuple) else x for k, x in self.space.base_overrides.items()},
            "front": self.front_rows(), "knee": self.knee,
        })


def _check_weights(weights) -> tuple:
    try:
        w = np.asarray(weights, dtype=float)
    except (TypeError, ValueError):
        raise ParameterTypeError("weights", weights, "a sequence of (w_nominal, w_envelope, w_activity)") from None
    if w.ndim != 2 or w.shape[1] != 3 or w.shape[0] == 0:
        raise ParameterError("weights", weights, "a non-empty sequence of 3-tuples")
    if not np.all(np.isfinite(w)) or np.any(w < 0) or np.any(w.sum(axis=1) <= 0):
        raise ParameterError("weights", weights, "non-negative finite weights, each tuple summing to > 0")
    w = w / w.sum(axis=1, keepdims=True)
    return tuple(tuple(float(x) for x in row) for row in w)


def pareto_search(controller: str, design: DesignSet | None = None, *, budget: int = 897, seed: int = 0,
                  popsize: int = DEFAULT_POPSIZE, weights=DEFAULT_WEIGHTS, space: SearchSpace | None = None,
                  sigma0: float = 0.25, threads: int | None = None, progress: bool = False,
                  min_gain_margin_db: float = MIN_GAIN_MARGIN_DB,
                  min_phase_margin_deg: float = MIN_PHASE_MARGIN_DEG) -> ParetoResult:
    """The Pareto front of a controller's gains on a design set (module docstring).

    Parameters
    ----------
    controller : str
        A registered controller with a search space (``"fofa"``, ``"lofc"``, ``"pid"``, ``"pidff"``).
    design : DesignSet, optional
        The runs that score a candidate (default :func:`~.pareto_design.default_design_set`).
    budget : int
        Candidate evaluations in all, the base controller's included: 1 + ``len(weights)`` runs of
        ⌊(budget − 1) / len(weights) / popsize⌋ generations each (at least one each).
    seed : int
        Run k of the sweep seeds CMA-ES with ``seed + 1 + k``.
    popsize : int
        CMA-ES population (default :data:`DEFAULT_POPSIZE` for every controller).
    weights : sequence of 3-tuples
        The sweep's weight vectors (normalised to sum 1).
    space : SearchSpace, optional
        Default :func:`pareto_space` of the controller.
    sigma0 : float
        CMA-ES initial step, in unit-cube coordinates.
    threads : int, optional
        numba threads per batch.
    progress : bool
        A tqdm bar over the evaluations (on stderr).
    min_gain_margin_db, min_phase_margin_deg : float
        PID/PIDFF margin rule (:func:`loop_violation`).

    Returns
    -------
    ParetoResult
    """
    import cma

    if not isinstance(controller, str):
        raise ParameterTypeError("controller", controller, "a controller name")
    if controller not in controllers():
        controller_entry(controller)  # raises the named error
    entry = controller_entry(controller)
    design = default_design_set() if design is None else design
    if not isinstance(design, DesignSet):
        raise ParameterTypeError("design", design, "a hydroservo.experiments.tuning.DesignSet")
    space = pareto_space(entry.name) if space is None else space
    if not isinstance(space, SearchSpace):
        raise ParameterTypeError("space", space, "a hydroservo.experiments.tuning.SearchSpace")
    if space.controller != entry.name:
        raise ParameterError("space", space.controller, f"a search space of {entry.name}")
    seed = v.integer("seed", seed, 0)
    pop = v.integer("popsize", popsize, 2)
    ws = _check_weights(weights)
    if isinstance(budget, bool) or not isinstance(budget, (int, np.integer)):
        raise ParameterTypeError("budget", budget, "an integer number of evaluations")
    budget = int(budget)
    if budget < 1 + len(ws) * pop:
        raise ParameterError("budget", budget, f"an integer ≥ 1 + len(weights) × popsize = {1 + len(ws) * pop} "
                             "(one generation per weight)")
    sigma0 = v.positive("sigma0", sigma0)
    gens = (budget - 1) // len(ws) // pop
    cons = {"min_gain_margin_db": v.nonnegative("min_gain_margin_db", min_gain_margin_db),
            "min_phase_margin_deg": v.nonnegative("min_phase_margin_deg", min_phase_margin_deg)}

    t0 = time.perf_counter()
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=1 + len(ws) * gens * pop, desc=f"pareto {entry.name}", unit="cand", leave=True)
    us, objs, chat, fails, envmed = [], [], [], [], []
    infeasible, used = 0, 0

    def evaluate(xs) -> tuple[np.ndarray, np.ndarray]:
        nonlocal infeasible, used
        cands = [space.build(x) for x in xs]
        viol = np.array([loop_violation(c, design, **cons) for c in cands])
        feas = np.flatnonzero(viol == 0)
        out = np.full((len(xs), 3), np.nan)
        if feas.size:
            ev = evaluate_design([cands[i] for i in feas], design, threads=threads)
            o = ev.objectives()
            out[feas] = o
            for j, i in enumerate(feas):
                us.append(np.array(xs[i], dtype=float))
                objs.append(o[j])
                chat.append(ev.chattering[j])
                fails.append(ev.envelope_failures[j])
                envmed.append(ev.envelope_activity_median[j])
        infeasible += int(len(xs) - feas.size)
        used += len(xs)
        if bar is not None:
            bar.update(len(xs))
        return out, viol

    x0 = space.start()
    evaluate([x0])
    for k, w in enumerate(ws):
        wv = np.array(w)
        if objs:
            start = us[int(np.argmin(_scalarise(np.array(objs), wv)))]
        else:
            start = x0
        es = cma.CMAEvolutionStrategy(list(start), sigma0, {
            "bounds": [0.0, 1.0], "popsize": pop, "seed": seed + 1 + k, "verbose": -9, "verb_log": 0,
            "verb_disp": 0, "tolfun": 0, "tolx": 1e-12, "tolfunhist": 0, "tolstagnation": 10 ** 9})
        for _ in range(gens):
            xs = es.ask()
            o, viol = evaluate(xs)
            s = np.where(viol > 0, _INFEASIBLE * (1.0 + viol), 0.0)
            ok = viol == 0
            if ok.any():
                s[ok] = _scalarise(o[ok], wv)
            es.tell(xs, list(s))
        if bar is not None:
            bar.set_postfix_str(f"weights {k + 1}/{len(ws)}, {len(objs)} feasible")
    if bar is not None:
        bar.close()
    if not objs:
        raise ParameterError("controller", entry.name, "a controller with at least one feasible candidate in the "
                             f"search ({infeasible} evaluated, all break the margin rule)")
    U, O = np.array(us), np.array(objs)
    nd = non_dominated(O)
    nd = nd[np.lexsort((O[nd, 2], O[nd, 1], O[nd, 0]))]
    knee = knee_index(O[nd])
    return ParetoResult(entry.name, space, design, U, O, np.array(chat, dtype=float), np.array(fails, dtype=int),
                        np.array(envmed, dtype=float), nd, knee, budget, seed, pop, ws, used, infeasible,
                        time.perf_counter() - t0)
