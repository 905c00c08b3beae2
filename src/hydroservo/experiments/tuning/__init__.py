"""Tuning of any registered controller's gains: :func:`tune` (``hydroservo tune``).

A tuning problem has three parts, each stated and recorded with the result:

* a **search space** (:class:`SearchSpace`): the tunable fields of the controller, each with
  bounds and a scale (log for gains), on a *base* controller that fixes everything else (e.g.
  θ̂(0) = the nominal plant's θ, the same knowledge for every model-based controller). Every
  built-in controller has a default space, declared once in :data:`DEFAULT_SPACES`;
  :func:`register_search_space` adds one for a new controller, ``bounds=`` overrides one.
* an **objective** (:class:`Objective`): a metric of every run (default the final-5 s
  max |e|, ``steady_max_abs_error``) over a list of envelope points (:mod:`hydroservo.experiments.envelope`:
  cases, plants, noise levels and seeds, Ts, delay, initial offset), aggregated (default: the
  worst). A run that stops early scores ``penalty`` (1 m) × (2 − t_stop/T): large, and worse the
  earlier it stops. A point whose reference its plant cannot follow (:func:`hydroservo.feasibility`)
  is skipped, named in the objective's text and charged to no candidate (:mod:`.objective`).
* **constraints**: for a PID, the linearised sampled loop (python-control, through
  :func:`hydroservo.linear.loop.analyze_pid_loop`) is stable with a stated margin, spectral radius
  ≤ 1 − ``stability_margin``, on every distinct (plant, Ts, delay) of the objective and on the
  nominal plant; a candidate that breaks it is not simulated and scores 10 × penalty × (1 + the
  excess). For FOFA, Theorem 1's conditions (:func:`hydroservo.analysis.theorem1.check_gains`) are checked
  on the result and reported; ``require_theorem1=True`` makes them a constraint.

The search is CMA-ES (``cma``) on the unit cube of the space, with a population size and a
seed, started from the base controller's own values; every generation is one call of
:func:`hydroservo.simulate_batch` per sampling period (all candidates × all points), and the
search stops when the budget (the number of candidate evaluations) is spent. The same seed
gives the same gains.

:func:`pareto_search` (:mod:`.pareto`) searches a controller's Pareto front between nominal
accuracy, an envelope percentile and control activity on a :class:`DesignSet` (:mod:`.pareto_design`).
"""

from .constraints import DEFAULT_STABILITY_LOOPS, MIN_GAIN_MARGIN_DB, MIN_PHASE_MARGIN_DEG, constraint_report
from .objective import AGGREGATES, Objective, SkippedPoint, evaluate_candidates
from .pareto import ParetoResult, evaluate_design, pareto_search
from .pareto_design import DesignRun, DesignSet, default_design_set
from .search import TuneResult, toml_text, tune, write_outputs
from .space import DEFAULT_SPACES, Dimension, SearchSpace, register_search_space, search_space

__all__ = ["Dimension", "SearchSpace", "DEFAULT_SPACES", "register_search_space", "search_space", "Objective",
           "SkippedPoint", "AGGREGATES", "TuneResult", "tune", "evaluate_candidates", "constraint_report", "write_outputs",
           "toml_text", "DEFAULT_STABILITY_LOOPS", "MIN_GAIN_MARGIN_DB", "MIN_PHASE_MARGIN_DEG", "pareto_search",
           "ParetoResult", "evaluate_design", "DesignRun", "DesignSet", "default_design_set"]
