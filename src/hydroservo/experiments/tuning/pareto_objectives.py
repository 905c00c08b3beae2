"""The objectives of a Pareto search (:mod:`.pareto`) on a design set (:mod:`.pareto_design`), the
margin constraint of its loop controllers, the non-dominated filter and the knee of a front.

The objectives, all minimised: (1) the largest final-window max |e| over the nominal runs [m];
(2) the 90th percentile (nearest rank) of that error over the envelope runs [m]; (3) the largest
total variation of u per second over the final window of the nominal runs [V/s]. A run that does
not complete (any status but ``ok``) counts :data:`FAILURE_PENALTY` × (2 − t_stop/T); a candidate
with a failed nominal run has activity :data:`ACTIVITY_PENALTY`.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from ...errors import ParameterError, ParameterTypeError
from ..scenario import metric_arrays, run_scenarios
from ...linear.margins import MIN_GAIN_MARGIN_DB, MIN_PHASE_MARGIN_DEG, margin_violation
from .constraints import _is_loop_controller
from .pareto_design import DesignSet

__all__ = ["OBJECTIVES", "OBJECTIVE_LABELS", "FAILURE_PENALTY", "ACTIVITY_PENALTY", "PERCENTILE", "Evaluation",
           "evaluate_design", "loop_violation", "non_dominated", "knee_index"]

#: The three objectives, in order (all minimised).
OBJECTIVES = ("nominal_error", "envelope_p90", "activity")
#: Axis labels with units.
OBJECTIVE_LABELS = {"nominal_error": "nominal max |e|, final window [m]",
                    "envelope_p90": "envelope p90 of max |e|, final window [m]",
                    "activity": "control activity TV(u)/s, final window [V/s]"}
#: Error [m] a failed run counts, × (2 − t_stop/T).
FAILURE_PENALTY = 1.0
#: Activity [V/s] of a candidate with a failed nominal run.
ACTIVITY_PENALTY = 1e6
#: Percentile of the envelope errors (nearest rank).
PERCENTILE = 90.0


@dataclass(frozen=True)
class Evaluation:
    """The objectives of candidates on a design set (one entry per candidate)."""

    nominal_error: np.ndarray
    envelope_p90: np.ndarray
    activity: np.ndarray
    chattering: np.ndarray
    envelope_failures: np.ndarray  # number of envelope runs that did not complete
    nominal_failures: np.ndarray
    envelope_activity_median: np.ndarray  # median TV(u)/s over the completed envelope runs (noise included)
    n_envelope: int

    def objectives(self) -> np.ndarray:
        """(n, 3) array of the objectives in :data:`OBJECTIVES` order."""
        return np.column_stack([self.nominal_error, self.envelope_p90, self.activity])


def _percentile(x: np.ndarray, q: float) -> np.ndarray:
    return np.percentile(x, q, axis=1, method="inverted_cdf")


def evaluate_design(candidates, design: DesignSet, *, threads: int | None = None) -> Evaluation:
    """Run every candidate on every run of ``design`` (one :func:`~hydroservo.run_scenarios` call)
    and compute the three objectives (module docstring)."""
    cands = list(candidates)
    if not isinstance(design, DesignSet):
        raise ParameterTypeError("design", design, "a hydroservo.experiments.tuning.DesignSet")
    n_c, n_n, n_e = len(cands), len(design.nominal), len(design.envelope)
    if n_c == 0:
        z = np.zeros(0)
        return Evaluation(z, z, z, z, z.astype(int), z.astype(int), z, n_e)
    scenarios = [sc for c in cands for sc in design.scenarios(c)]
    outcomes = run_scenarios(scenarios, threads=threads)
    m = metric_arrays(outcomes)
    err, tv, chat = m["steady_max_abs_error"], m["steady_u_total_variation_per_s"], m["chattering_amplitude"]
    ok = np.array([o.ok for o in outcomes]) & np.isfinite(err)
    frac = np.clip(np.array([o.t_stop for o in outcomes]) / np.array([sc.duration for sc in scenarios]), 0.0, 1.0)
    val = np.where(ok, np.abs(err), FAILURE_PENALTY * (2.0 - frac)).reshape(n_c, n_n + n_e)
    ok = ok.reshape(n_c, n_n + n_e)
    tv, chat = tv.reshape(n_c, n_n + n_e), chat.reshape(n_c, n_n + n_e)
    nom_ok = ok[:, :n_n].all(axis=1)
    activity = np.where(nom_ok, np.nanmax(np.where(ok[:, :n_n], tv[:, :n_n], -np.inf), axis=1), ACTIVITY_PENALTY)
    chattering = np.where(nom_ok, np.nanmax(np.where(ok[:, :n_n], chat[:, :n_n], -np.inf), axis=1), np.nan)
    env_tv = np.where(ok[:, n_n:], tv[:, n_n:], np.nan)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # a candidate with no completed envelope run
        env_med = np.nanmedian(env_tv, axis=1)
    return Evaluation(val[:, :n_n].max(axis=1), _percentile(val[:, n_n:], PERCENTILE), activity, chattering,
                      (~ok[:, n_n:]).sum(axis=1), (~ok[:, :n_n]).sum(axis=1), env_med, n_e)


def loop_violation(ctrl, design: DesignSet, *, min_gain_margin_db: float = MIN_GAIN_MARGIN_DB,
                   min_phase_margin_deg: float = MIN_PHASE_MARGIN_DEG) -> float:
    """0 if ``ctrl`` meets the margin rule on every (design plant, Ts) of ``design``'s nominal
    runs with delay 0 and 1 (a PID or PIDFF; other controllers: 0), else the largest violation
    (:func:`hydroservo.linear.margins.margin_violation`)."""
    if not _is_loop_controller(ctrl):
        return 0.0
    from ...linear.margins import loop_margins

    worst = 0.0
    for plant, dt in design.loops():
        for d in (0, 1):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", UserWarning)  # python-control: frequencies above Nyquist
                m = loop_margins(plant, ctrl, dt, d)
            worst = max(worst, margin_violation(m, min_gain_margin_db, min_phase_margin_deg))
            if worst >= 3.0:  # unstable: no need to look further
                return worst
    return worst


def non_dominated(points) -> np.ndarray:
    """Indices of the non-dominated rows of ``points`` ((n, k), all minimised): no other row is ≤
    in every column and < in one. Of identical rows the first is kept."""
    p = np.asarray(points, dtype=float)
    if p.ndim != 2:
        raise ParameterError("points", p.shape, "a 2-D array (n points × k objectives)")
    if np.isnan(p).any():
        raise ParameterError("points", "an array with NaN", "finite or infinite values, no NaN")
    keep = []
    for i in range(p.shape[0]):
        le = np.all(p <= p[i], axis=1)
        lt = np.any(p < p[i], axis=1)
        dominated = np.any(le & lt)
        duplicate = np.any(np.all(p[:i] == p[i], axis=1)) if i else False
        if not dominated and not duplicate:
            keep.append(i)
    return np.array(keep, dtype=int)


def knee_index(front, failure_level: float = FAILURE_PENALTY) -> int:
    """The knee of a front ((n, 3): nominal error, envelope p90, activity; all > 0): the point
    nearest the ideal corner once each log10 objective is scaled by its range over the front (by
    one decade where it spans less, so that a nearly flat objective does not pick the knee), among
    the points whose envelope p90 is below ``failure_level`` (fail on at most 10 % of the
    envelope; all points if none does). Returns its row index."""
    f = np.asarray(front, dtype=float)
    if f.ndim != 2 or f.shape[0] == 0 or f.shape[1] != 3:
        raise ParameterError("front", f.shape, "a non-empty (n, 3) array")
    if np.isnan(f).any() or np.any(f < 0):
        raise ParameterError("front", "values < 0 or NaN", "non-negative objectives (compared in decades)")
    f = np.maximum(f, 1e-300)
    rows = np.flatnonzero(f[:, 1] < failure_level)
    if rows.size == 0:
        rows = np.arange(f.shape[0])
    z = np.log10(f[rows])
    lo, hi = z.min(axis=0), z.max(axis=0)
    span = np.maximum(hi - lo, 1.0)  # an objective that spans less than a decade counts in decades
    d = np.sqrt((((z - lo) / span) ** 2).sum(axis=1))
    return int(rows[int(np.argmin(d))])
