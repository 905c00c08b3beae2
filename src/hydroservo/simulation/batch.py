"""Many closed-loop runs in one call: :func:`simulate_batch`, parallel over runs on all cores,
through the same compiled loop as :func:`hydroservo.simulate` (run i is bit-identical to
``simulate`` with the same inputs).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from .. import _validate as v
from ..signals.disturbances import as_disturbance
from .execute import Run, as_reference, check_seed, execute, initial_state
from ..errors import ParameterError, ParameterTypeError
from ..registry import entry_for_controller
from ..outcomes.results import SimulationResult, run_info
from .settings import RunSettings, check_run_value
from .single import build_result, check_delay, check_plant, run_options
from ..status import Status
from ..outcomes.summary import SCALAR_METRICS, metric_columns, to_dict  # SCALAR_METRICS: a batch's metrics

__all__ = ["simulate_batch", "BatchResult"]

def _per_run(name: str, value) -> list | None:
    """``value`` as a list if it is given per run (a list, tuple, range or array), else None.
    An initial state ``x0`` is per run only as a sequence of sequences (or a 2-D array)."""
    if isinstance(value, range):
        return list(value)
    if isinstance(value, np.ndarray):
        if value.ndim == 0 or (name == "x0" and value.ndim == 1):
            return None
        return list(value)
    if isinstance(value, (list, tuple)):
        if name == "x0" and all(np.isscalar(a) for a in value):
            return None
        return list(value)
    return None


def _broadcast(per_run: dict) -> tuple[int, dict]:
    """(number of runs, {name: one value per run}); lengths that disagree are an error."""
    lists = {name: _per_run(name, value) for name, value in per_run.items()}
    lengths = {name: len(items) for name, items in lists.items() if items is not None}
    if len(set(lengths.values())) > 1:
        desc = ", ".join(f"{k} has {n}" for k, n in lengths.items())
        raise ParameterError("simulate_batch", desc, "arguments given per run must all have the same length")
    n_runs = next(iter(lengths.values()), 1)
    if n_runs == 0:
        raise ParameterError(next(iter(lengths)), "an empty sequence", "at least one run")
    return n_runs, {name: items if items is not None else [per_run[name]] * n_runs for name, items in lists.items()}


@dataclass(frozen=True, eq=False)
class BatchResult:
    """The runs of one :func:`simulate_batch` call.

    Attributes
    ----------
    metrics : dict of str -> ndarray
        One entry per run for each metric of :data:`SCALAR_METRICS` (NaN where undefined, e.g.
        the steady figures of a run that stopped before its final window).
    status : ndarray of str
        ``"ok"`` or why run i stopped (:class:`~hydroservo.Status` values).
    t_stop : ndarray
        Time each run ended [s].
    n : int
        Number of runs.
    """

    runs: tuple
    metrics: dict
    status: np.ndarray
    t_stop: np.ndarray
    summaries: np.ndarray
    dt: float
    duration: float
    substeps: int
    steady_window: float
    _raw: object
    _keep: str
    arithmetic: str = "exact"

    def __len__(self) -> int:
        return len(self.runs)

    @property
    def n(self) -> int:
        return len(self.runs)

    @property
    def ok(self) -> np.ndarray:
        """True for each run that reached its full duration."""
        return self.status == Status.OK.value

    @property
    def messages(self) -> list[str]:
        """How each run ended, as a sentence."""
        return [Status(s).describe(t) for s, t in zip(self.status, self.t_stop)]

    @property
    def seeds(self) -> list:
        return [r.seed for r in self.runs]

    def __getitem__(self, i: int) -> SimulationResult:
        """Run ``i`` as a :class:`~hydroservo.SimulationResult` (needs ``keep="series"``)."""
        if self._keep != "series":
            raise ParameterError("keep", self._keep, '"series" to get runs as SimulationResult (batch[i])')
        i = v.integer("index", i if not isinstance(i, (int, np.integer)) or i >= 0 else i + len(self), 0)
        if i >= len(self):
            raise IndexError(f"run {i} of a batch of {len(self)}")
        n = int(round(self.duration / self.dt)) + 1
        return build_result(self.runs[i], self._raw, i, n, self.dt, self.substeps, self.steady_window,
                            self.arithmetic)

    def metrics_of(self, i: int) -> dict:
        """All metrics of run ``i`` (the dict :func:`hydroservo.metrics` gives), from its summary."""
        run = self.runs[i]
        out = to_dict(self.summaries[i], self.dt, self.steady_window, run.controller_entry.has_estimates)
        out.update(status=str(self.status[i]), t_stop=float(self.t_stop[i]), completed=bool(self.ok[i]))
        return out

    def info_of(self, i: int) -> dict:
        """The provenance of run ``i`` (:meth:`hydroservo.SimulationResult.info`'s dict; ``log_every``
        None where the batch kept metrics only)."""
        run = self.runs[i]
        return run_info(run.controller, run.plant, run.reference, dt=self.dt, duration=self.duration,
                        substeps=self.substeps, seed=run.seed, noise_std=run.noise_std,
                        pressure_noise_std=run.pressure_noise_std, delay_samples=run.delay_samples,
                        status=self.status[i], t_stop=float(self.t_stop[i]), message=self.messages[i],
                        log_every=self._raw.log_every if self._keep == "series" else None,
                        arithmetic=self.arithmetic)

    def to_dataframe(self):
        """One row per run: what was run (controller, plant model, reference, seed, noise, delay,
        and every plant parameter as ``plant.<field>``), how it ended and its metrics. Needs pandas."""
        try:
            import pandas as pd
        except ImportError:  # pragma: no cover - depends on the environment
            raise ImportError("BatchResult.to_dataframe() needs pandas: pip install pandas; "
                              "batch.metrics holds the same numbers as NumPy arrays") from None
        return pd.DataFrame(self.to_records())

    def to_records(self) -> dict:
        """The columns of :meth:`to_dataframe` as NumPy arrays (no pandas needed)."""
        cols = {
            "run": np.arange(len(self)),
            "controller": np.array([r.controller_entry.name for r in self.runs]),
            "plant_model": np.array([r.plant_entry.name for r in self.runs]),
            "reference": np.array([getattr(r.reference, "name", repr(r.reference)) for r in self.runs]),
            "seed": np.array([r.seed for r in self.runs], dtype=object),
            "noise_std": np.array([r.noise_std for r in self.runs]),
            "delay_samples": np.array([r.delay_samples for r in self.runs]),
            "status": self.status,
            "t_stop": self.t_stop,
        }
        # every scalar plant parameter (NaN where a run's plant model lacks it): what a batch varied
        names: list[str] = []
        for r in self.runs:
            names += [f.name for f in dataclasses.fields(r.plant) if f.name not in names]
        for name in names:
            values = [getattr(r.plant, name, np.nan) for r in self.runs]
            if all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in values):
                cols[f"plant.{name}"] = np.array(values, dtype=float)
        cols.update(self.metrics)
        return cols


def simulate_batch(
    plants,
    controllers,
    references,
    duration: float | None = RunSettings.duration,
    dt: float = RunSettings.dt,
    *,
    seeds=0,
    noise_std=RunSettings.noise_std,
    pressure_noise_std=RunSettings.pressure_noise_std,
    delay_samples=RunSettings.delay_samples,
    x0=None,
    disturbance=RunSettings.disturbance,
    substeps: int = RunSettings.substeps,
    position_limit: float = RunSettings.position_limit,
    steady_window: float = RunSettings.steady_window,
    tracking_bound: float | None = RunSettings.tracking_bound,
    keep: str = "metrics",
    decimate: int = 1,
    threads: int | None = None,
    chunk: int | None = None,
    progress: bool = False,
    arithmetic: str = RunSettings.arithmetic,
) -> BatchResult:
    """Run many closed loops in one call, in parallel over runs.

    ``plants``, ``controllers``, ``references``, ``seeds``, ``noise_std``,
    ``pressure_noise_std``, ``delay_samples``, ``x0`` and ``disturbance`` are each one value
    (used by every run) or a sequence with one value per run; lengths that disagree are an
    error. Every input is validated before any run starts. Controllers may be of mixed kinds.

    Parameters
    ----------
    plants : PlantParams or sequence
    controllers : controller or sequence
    references : str, reference object, callable, or sequence of them
    duration, dt : float
        As for :func:`hydroservo.simulate`; one value for the whole batch. ``duration``
        defaults to the (common) default duration of the references.
    seeds : int, None or sequence
        Noise seed of each run.
    noise_std, pressure_noise_std, delay_samples, x0, disturbance :
        As for :func:`hydroservo.simulate`, one value or one per run.
    substeps, position_limit, steady_window, tracking_bound :
        As for :func:`hydroservo.simulate`, shared by all runs (a ``tracking_bound`` of None
        applies the default rule to each run's own reference and plant). ``substeps=None`` derives
        one count from the stiffest plant of the batch, so a run batched with a stiffer plant is
        integrated more finely than alone; :func:`hydroservo.run_scenarios` (and every study and
        sweep, which use it) batches runs by their own derived count instead.
    keep : {"metrics", "series"}
        ``"metrics"`` (default) keeps per-run metrics only, so memory grows with the number of
        runs, not runs × samples; ``"series"`` keeps the time series too (``batch[i]``).
    decimate : int
        With ``keep="series"``, keep every ``decimate``-th sample.
    threads : int, optional
        Threads the runs of this call are spread over (default: all cores, numba's thread count).
    chunk : int, optional
        Runs per compiled call (default: all of a group at once); smaller chunks give a
        finer progress bar.
    progress : bool
        Show a progress bar (tqdm) on a terminal.
    arithmetic : {"exact", "fast"}
        How the loop's floating-point arithmetic is compiled, as in :func:`hydroservo.simulate`:
        "fast" is faster and not bit-identical to "exact" (docs/performance.md, "Fast
        arithmetic").

    Returns
    -------
    BatchResult
    """
    if not isinstance(keep, str) or keep not in ("metrics", "series"):
        raise ParameterError("keep", keep, "'metrics' or 'series'")
    decimate = v.integer("decimate", decimate, 1)
    if threads is not None:
        import numba

        threads = v.integer("threads", threads, 1)
        if threads > numba.config.NUMBA_NUM_THREADS:
            raise ParameterError("threads", threads, f"at most {numba.config.NUMBA_NUM_THREADS} (numba's thread pool)")
    if chunk is not None:
        chunk = v.integer("chunk", chunk, 1)
    per_run = {"plants": plants, "controllers": controllers, "references": references, "seeds": seeds,
               "noise_std": noise_std, "pressure_noise_std": pressure_noise_std, "delay_samples": delay_samples,
               "x0": x0, "disturbance": disturbance}
    n_runs, lists = _broadcast(per_run)

    plants_l = [check_plant(p, f"plants[{i}]") for i, p in enumerate(lists["plants"])]
    ctrls = lists["controllers"]
    for i, c in enumerate(ctrls):
        if not hasattr(c, "to_array"):
            raise ParameterTypeError(f"controllers[{i}]", c, "a registered controller (e.g. hs.FOFA())")
        entry_for_controller(c)
    ref_cache: dict[int, object] = {}
    refs = []
    for r in lists["references"]:
        key = id(r)
        if key not in ref_cache:
            ref_cache[key] = as_reference(r)
        refs.append(ref_cache[key])
    if duration is None:
        durations = {r.default_duration for r in refs}
        if len(durations) != 1:
            raise ParameterError("duration", None, f"a value: the references' own durations differ ({sorted(durations)})")
        duration = durations.pop()
    n, nsub, position_limit, steady_window = run_options(duration=duration, dt=dt, substeps=substeps,
                                                         position_limit=position_limit, steady_window=steady_window,
                                                         plants=plants_l)
    tracking_bound = check_run_value("tracking_bound", tracking_bound)
    arithmetic = check_run_value("arithmetic", arithmetic)
    dist_cache: dict[int, object] = {}
    runs = []
    for i in range(n_runs):
        d = lists["disturbance"][i]
        key = id(d)
        if key not in dist_cache:
            dist_cache[key] = as_disturbance(d)
        seed = check_seed(f"seeds[{i}]", _as_int(lists["seeds"][i]))
        runs.append(Run(plants_l[i], ctrls[i], refs[i], seed,
                        check_run_value("noise_std", lists["noise_std"][i], f"noise_std[{i}]"),
                        check_run_value("pressure_noise_std", lists["pressure_noise_std"][i],
                                        f"pressure_noise_std[{i}]"),
                        check_delay(f"delay_samples[{i}]", _as_int(lists["delay_samples"][i])),
                        initial_state(plants_l[i], lists["x0"][i], f"x0[{i}]"), dist_cache[key], tracking_bound))

    bar = _progress_bar(n_runs) if progress else None
    try:
        raw = execute(runs, n + 1, dt, nsub, position_limit, steady_window, keep_series=keep == "series",
                      log_every=decimate, threads=threads, chunk=chunk or (max(64, n_runs // 50) if bar else None),
                      progress=None if bar is None else bar.update, arithmetic=arithmetic)
    finally:
        if bar is not None:
            bar.close()
    status = np.array([Status.from_code(c).value for c in raw.status])
    t_stop = np.array([raw.t_stop(i, n + 1, dt) for i in range(n_runs)])
    columns = metric_columns(raw.acc, dt, [r.controller_entry.has_estimates for r in runs])
    metrics = {name: columns[name] for name in SCALAR_METRICS}
    return BatchResult(tuple(runs), metrics, status, t_stop.astype(float), raw.acc, float(dt), float(n * dt), nsub,
                       steady_window, raw, keep, arithmetic)


def _as_int(value):
    return int(value) if isinstance(value, np.integer) else value


def _progress_bar(total: int):
    """A tqdm bar on a terminal (stderr), else None."""
    import sys

    if not sys.stderr.isatty():
        return None
    try:
        from tqdm import tqdm
    except ImportError:
        return None
    # the share done, not a count: a streamed call (a long metrics-only one) moves in fractions of
    # its runs, one per segment
    return tqdm(total=total, unit="run", desc="simulate_batch", leave=False,
                bar_format="{desc}: {percentage:3.0f}%|{bar}| of {total_fmt} runs [{elapsed}<{remaining}]")
