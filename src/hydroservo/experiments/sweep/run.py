"""Running a sweep: one chunk of run ids → metrics rows (:func:`run_chunk`, what a backend
executes), and the driver that feeds a backend and stores each finished chunk
(:func:`run_sweep`).

A chunk's runs are grouped by what :func:`hydroservo.simulate_batch` shares per call
(dt, duration, substeps) and each group is one batch. A run whose inputs the library rejects,
or whose batch raises, is stored with ``status = "error"`` and the message; a run that
diverges is stored with its :class:`~hydroservo.Status`, the time it stopped and why. The
sweep goes on either way.

Every row also records whether the run's reference is feasible for its true plant
(:meth:`hydroservo.Scenario.feasibility`, checked once per point and case) and, if not, which
limits it breaks (columns ``feasible`` and ``infeasible_limits``). An infeasible run is still
run and stored, but the summaries keep it apart: it is no controller's failure.
"""

from __future__ import annotations

import math
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ...simulation.batch import SCALAR_METRICS
from ..scenario import ERROR, run_scenarios
from ..store import FEASIBILITY_COLUMNS

__all__ = ["run_chunk", "run_sweep", "SweepOutcome", "ERROR", "UNCHECKED", "feasibility_columns",
           "point_feasibility"]

# One compiled batch at a time per process: a dask worker with several threads would otherwise
# oversubscribe the cores that each batch already uses in parallel.
_BATCH_LOCK = threading.Lock()


def _base_row(spec) -> dict:
    row = {"id": spec.id, "point": spec.point, "case": spec.case, "controller": spec.controller,
           "seed_index": spec.seed_index, "noise_seed": spec.noise_seed}
    row.update(spec.factors)
    return row


#: (feasible, infeasible_limits) of a run whose feasibility could not be checked.
UNCHECKED = (None, None)


def feasibility_columns(scenario) -> tuple:
    """``(feasible, infeasible_limits)`` as a row stores them: (1, None) for a feasible
    reference, (0, "velocity,...") for an infeasible one (:meth:`hydroservo.Scenario.feasibility`),
    :data:`UNCHECKED` where the check itself raises (the run's own outcome will say why)."""
    try:
        f = scenario.feasibility()
    except Exception:  # noqa: BLE001 - a reference the check cannot sample: recorded as not checked
        return UNCHECKED
    return (1, None) if f.feasible else (0, f.reason)


def _error_row(spec, err: BaseException) -> dict:
    row = _base_row(spec)
    row.update(status=ERROR, t_stop=None, message=f"{type(err).__name__}: {err}")
    row.update(zip(FEASIBILITY_COLUMNS, UNCHECKED))
    row.update(dict.fromkeys(SCALAR_METRICS))
    return row


def _row(spec, outcome, feasible: tuple) -> dict:
    row = _base_row(spec)
    row.update(zip(FEASIBILITY_COLUMNS, feasible))
    if outcome.status == ERROR:
        row.update(status=ERROR, t_stop=None, message=outcome.message)
        row.update(dict.fromkeys(SCALAR_METRICS))
        return row
    row.update(status=outcome.status, t_stop=outcome.t_stop, message=outcome.message)
    row.update({m: math.nan if outcome.metrics.get(m) is None else float(outcome.metrics[m]) for m in SCALAR_METRICS})
    return row


def point_feasibility(sweep, point: int, case: str) -> tuple:
    """``(feasible, infeasible_limits)`` of every run of ``point`` on ``case`` (the plant, the
    reference and the run settings do not depend on the controller or the noise seed): from
    the first of the point's runs that builds, :data:`UNCHECKED` if none does. What
    :meth:`SweepStore.add_feasibility <hydroservo.experiments.store.SweepStore.add_feasibility>`
    fills an older store with."""
    c = sweep.cases.index(case)
    first = (int(point) * len(sweep.cases) + c) * len(sweep.controllers) * sweep.seeds
    for spec in sweep.runs(first + k * sweep.seeds for k in range(len(sweep.controllers))):
        sc = _scenario_or_none(sweep, spec)
        if sc is not None:
            return feasibility_columns(sc)
    return UNCHECKED


def _scenario_or_none(sweep, spec):
    """The run's scenario, or None where the library refuses its values (an ``error`` row)."""
    try:
        return sweep.scenario(spec)
    except Exception:  # noqa: BLE001 - this run's factors are refused; its row says why
        return None


def run_chunk(sweep, ids, threads: int | None = None) -> list[dict]:
    """Run the sweep's runs ``ids`` (as scenarios, :func:`~hydroservo.run_scenarios`); returns
    one metrics row per id, in the order of ``ids``.

    Never raises for a run: a run that cannot be built or whose batch raises becomes an
    ``error`` row with the message.
    """
    rows: dict[int, dict] = {}
    built = []
    for spec in sweep.runs(ids):
        try:
            built.append((spec, sweep.scenario(spec)))
        except Exception as err:  # noqa: BLE001 - stored as the run's outcome
            rows[spec.id] = _error_row(spec, err)
    with _BATCH_LOCK:
        outcomes = run_scenarios([sc for _, sc in built], threads=threads, on_error="record") if built else []
    feasible: dict[tuple, tuple] = {}  # (point, case) -> columns: checked once per point and case
    for (spec, sc), outcome in zip(built, outcomes):
        key = (spec.point, spec.case)
        if key not in feasible:
            feasible[key] = feasibility_columns(sc)
        rows[spec.id] = _row(spec, outcome, feasible[key])
    return [rows[int(i)] for i in ids]


@dataclass
class SweepOutcome:
    """What :func:`run_sweep` did.

    ``counts`` holds the runs done by this call whose reference is feasible (or could not be
    checked), by status; ``infeasible`` the runs whose reference is not, counted apart: no
    controller is blamed for them, whatever their status.
    """

    store: Path
    n_runs: int  # runs of the sweep
    ran: int  # runs done by this call
    seconds: float
    counts: dict  # status -> runs done by this call, infeasible runs left out
    backend: str
    infeasible: int = 0  # runs done by this call whose reference is infeasible for their plant

    def __str__(self) -> str:
        counts = ", ".join(f"{n} {s}" for s, n in sorted(self.counts.items(), key=lambda kv: -kv[1]))
        if self.infeasible:
            counts = (counts + "; " if counts else "") + f"{self.infeasible} infeasible, not counted"
        rate = f", {self.ran / self.seconds:.0f} runs/s" if self.seconds > 0 and self.ran else ""
        return (f"stored {self.ran} run{'s' if self.ran != 1 else ''} in {self.store} ({counts or 'none to do'}) "
                f"in {self.seconds:.1f} s{rate} on {self.backend}; the store holds the sweep's {self.n_runs} runs")


def _chunks(ids: np.ndarray, size: int):
    for start in range(0, len(ids), size):
        part = ids[start:start + size]
        yield int(part[0]), [int(i) for i in part]


def run_sweep(sweep, store, *, dask=None, resume: bool = False, chunk: int | None = None, progress=None,
              on_chunk=None) -> SweepOutcome:
    """Run a sweep into a results store.

    Parameters
    ----------
    sweep : Sweep or path
        A :class:`~hydroservo.experiments.sweep.spec.Sweep` or the path of a sweep file.
    store : path
        The SQLite file. A new sweep needs a new path; ``resume=True`` runs exactly the ids the
        store lacks (the sweep's text must be the stored one).
    dask : str or distributed.Client, optional
        ``"local:N"``, ``"tcp://HOST:PORT"`` or a Client; None runs in this process.
    chunk : int, optional
        Runs per unit of work (default: the sweep's ``chunk``, else the backend's).
    progress : bool, optional
        A tqdm bar with ETA on stderr; None: only when stderr is a terminal.
    on_chunk : callable, optional
        Called as ``on_chunk(stored_so_far)`` after each chunk is committed (tests, monitors).

    Returns
    -------
    SweepOutcome
    """
    from ..._version import __version__
    from ..backends import DaskBackend, InProcess, make_backend
    from ..store import SweepStore
    from .parse import load_sweep_file
    from .spec import Sweep

    if not isinstance(sweep, Sweep):
        sweep = load_sweep_file(sweep)
    store_path = Path(store)
    if resume and store_path.exists():
        db = SweepStore.open(store_path)
        db.check_same_sweep(sweep)
        db.add_feasibility(lambda point, case: point_feasibility(sweep, point, case))  # a version-1 store
    else:
        db = SweepStore.create(store_path, sweep, __version__)
    try:
        todo = db.missing_ids()
        backend = make_backend(dask) if not isinstance(dask, (InProcess, DaskBackend)) else dask
        try:
            size = chunk or sweep.chunk or backend.default_chunk
            if isinstance(backend, DaskBackend):  # enough chunks to keep every worker busy
                workers = max(1, len(backend.client.scheduler_info().get("workers", {})))
                size = max(1, min(size, math.ceil(len(todo) / (4 * workers)) if len(todo) else size))
            bar = _bar(len(todo), sweep.name, progress)
            counts: dict[str, int] = {}
            done = infeasible = 0
            t0 = time.perf_counter()
            try:
                for _, rows in backend.map(run_chunk, ((k, (sweep, ids)) for k, ids in _chunks(todo, size))):
                    db.insert(rows)
                    done += len(rows)
                    for r in rows:
                        if r.get("feasible") == 0:
                            infeasible += 1
                        else:
                            counts[r["status"]] = counts.get(r["status"], 0) + 1
                    if bar is not None:
                        bar.update(len(rows))
                    if on_chunk is not None:
                        on_chunk(done)
            finally:
                if bar is not None:
                    bar.close()
            seconds = time.perf_counter() - t0
            desc = backend.describe()
        finally:
            if backend is not dask:
                backend.close()
    finally:
        db.close()
    return SweepOutcome(store_path, sweep.n_runs, done, seconds, counts, desc, infeasible)


def _bar(total: int, name: str, progress):
    """A tqdm bar with ETA on stderr when asked, or by default when stderr is a terminal."""
    if progress is None:
        progress = sys.stderr.isatty()
    if not progress or total == 0:
        return None
    try:
        from tqdm import tqdm
    except ImportError:  # pragma: no cover - tqdm is optional
        return None
    return tqdm(total=total, unit="run", desc=f"sweep {name}", smoothing=0.1, file=sys.stderr)
