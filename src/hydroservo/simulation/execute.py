"""The execution core shared by :func:`hydroservo.simulate` and :func:`hydroservo.simulate_batch`:
validated runs in, one call of the compiled loop per (controller, plant model) group, raw
arrays out. Nothing here is public; the two front ends validate and shape.
"""

from __future__ import annotations

import contextlib
import functools
from dataclasses import dataclass, field

import numba
import numpy as np

from .. import _validate as v
from ..signals.disturbances import Disturbance
from ..errors import ParameterError, ParameterTypeError
from .kernel import loop_for, run_threaded
from ..signals.references import CallableReference, reference as named_reference
from ..registry import ControllerEntry, PlantEntry, entry_for_controller, entry_for_plant
from .inputs import (EVAL_CHUNK, PURE_REFERENCES, STREAM_SAMPLES, stacked, evaluate_reference, reference_rows,
                     reference_span,
                     table_rows, tables)
from .memory import check_memory, estimate_bytes
from .stack import params_size
from .settings import tracking_bound_cap, tracking_bound_of_span
from ..outcomes.summary import ACC_NAMES, N_ACC, saturation_level, steady_start
from ..status import Status

#: The named references as objects, made once per name (frozen: every call with the name shares one).
_NAMED_REFERENCES: dict = {}


def as_reference(ref):
    """A name, a reference object (with ``evaluate``) or a callable, as a reference object."""
    if isinstance(ref, str):
        hit = _NAMED_REFERENCES.get(ref)
        if hit is None:
            hit = _NAMED_REFERENCES[ref] = named_reference(ref)  # an unknown name raises: nothing kept
        return hit
    if hasattr(ref, "evaluate"):
        return ref
    if callable(ref):
        return CallableReference(ref)
    raise ParameterTypeError("reference", ref, "a name ('sine1', 'sine2', 'p2p'), a reference object or a callable")


def kernel_seed(seed: int | None) -> int:
    """The 32-bit seed of the loop's generator, from the user's seed via numpy's SeedSequence
    (so that any non-negative integer works and nearby seeds give unrelated streams); remembered
    per seed (a SeedSequence costs more than a short run's other preparations)."""
    if seed is None:  # a fresh entropy draw: nothing to remember
        return _kernel_seed(None)
    return _kernel_seed_of(int(seed))


def _kernel_seed(seed: int | None) -> int:
    return int(np.random.SeedSequence(seed).generate_state(1, dtype=np.uint32)[0])


_kernel_seed_of = functools.lru_cache(maxsize=4096)(_kernel_seed)


def check_seed(field_name: str, seed) -> int:
    """A validated seed; ``None`` draws a fresh one from the OS's entropy, recorded with the run
    so that the run can be repeated."""
    if seed is None:
        return int(np.random.SeedSequence().entropy % (2**63))
    return v.integer(field_name, seed, 0)


def initial_state(plant, x0, field_name: str = "x0") -> np.ndarray:
    """The plant's initial state: rest, or ``x0`` (the first three entries y, ẏ, P_L; a
    servo-valve spool may be given as a fourth)."""
    nx = len(plant.STATE_NAMES)
    x = np.zeros(nx)
    if x0 is None:
        return x
    if not v.real_entries(x0):
        raise ParameterTypeError(field_name, x0, f"a sequence of 3 or {nx} real numbers")
    try:
        arr = np.asarray(x0, dtype=float)
    except (TypeError, ValueError):
        raise ParameterTypeError(field_name, x0, f"a sequence of 3 or {nx} real numbers") from None
    if arr.ndim != 1 or arr.size not in (3, nx):
        more = f" or {nx} ({', '.join(plant.STATE_NAMES)})" if nx > 3 else ""
        raise ParameterError(field_name, x0, f"a sequence of exactly 3 real numbers (y, ẏ, P_L){more}")
    if not np.all(np.isfinite(arr)):
        raise ParameterError(field_name, x0, "finite numbers only")
    x[:arr.size] = arr
    if abs(x[2]) >= plant.Ps:
        raise ParameterError(f"{field_name}[2] (P_L)", float(x[2]), f"|P_L| < Ps = {plant.Ps} Pa (Assumption 4)")
    return x


@dataclass
class Run:
    """One validated closed-loop run (what :func:`execute` needs)."""

    plant: object
    controller: object
    reference: object
    seed: int
    noise_std: float
    pressure_noise_std: float
    delay_samples: int
    x0: np.ndarray
    disturbance: Disturbance
    tracking_bound: float | None = None  # [m]; None: default_tracking_bound of the run's reference
    plant_entry: PlantEntry = field(init=False)
    controller_entry: ControllerEntry = field(init=False)

    def __post_init__(self):
        self.plant_entry = entry_for_plant(self.plant)
        self.controller_entry = entry_for_controller(self.controller)
        stroke = getattr(self.plant, "stroke", None)
        if stroke is not None and self.noise_std > stroke:
            raise ParameterError("noise_std", self.noise_std,
                                 f"at most the plant's stroke ({stroke:g} m): position noise larger than the "
                                 "travel is not a sensor's (a unit error? noise_std is in m)")


@dataclass
class Raw:
    """Raw outputs of :func:`execute`, one leading row per run."""

    acc: np.ndarray
    n_valid: np.ndarray
    status: np.ndarray
    x_ref: list  # per run: the evaluated reference (shared arrays)
    series: list | None  # per run: {name: array (rows, ...)} when kept
    log_every: int
    inputs: tuple = ()  # (force tables, index, scale, flow tables, index, scale) as the loop read them
    nsub: int = 1
    dt_stage: float = 1.0  # spacing of the tables' grid, dt/(2·nsub)
    tracking_bounds: np.ndarray | None = None  # per run: the |e| bound the loop applied [m]

    def t_stop(self, i: int, n: int, dt: float) -> float:
        """When run ``i`` (of ``n`` samples) ended: the last sample for a completed run, the
        sample that lost tracking, else the sample after the last valid one."""
        code, m_valid = int(self.status[i]), int(self.n_valid[i])
        if code == Status.OK.code:
            return float((n - 1) * dt)
        if code == Status.LOST_TRACKING.code:
            return float((m_valid - 1) * dt)
        return float(min(m_valid, n - 1) * dt)

    def inputs_at_samples(self, i: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """L, L̇ and Q_E of run ``i`` at the sample times, from the tables the loop read (L̇ by
        central differences on the stage grid, for the true d of eq. 7)."""
        ftabs, fidx, fscale, qtabs, qidx, qscale = self.inputs
        stride = 2 * self.nsub
        zeros = np.zeros(self.x_ref[i].shape[0])
        force = rate = zeros
        if fscale[i] != 0.0:
            fine = fscale[i] * ftabs[fidx[i]]
            force = fine[::stride]
            rate = np.gradient(fine, self.dt_stage)[::stride] if fine.size > 1 else zeros
        flow = qscale[i] * qtabs[qidx[i]][::stride] if qscale[i] != 0.0 else zeros
        return force, rate, flow


@contextlib.contextmanager
def thread_count(threads: int | None):
    """Run the batches of this block on ``threads`` threads (None: numba's thread count, all the
    cores by default; :func:`~hydroservo.simulation.kernel.run_threaded` reads it)."""
    if threads is None:
        yield
        return
    old = numba.get_num_threads()
    numba.set_num_threads(threads)
    try:
        yield
    finally:
        numba.set_num_threads(old)


def execute(runs: list[Run], n: int, dt: float, nsub: int, position_limit: float, steady_window: float, *,
            keep_series: bool, log_every: int = 1, threads: int | None = None, chunk: int | None = None,
            progress=None) -> Raw:
    """Run every run (samples 0 … n−1, t_k = k·dt) through the compiled loop.

    Runs are grouped by (controller, plant model) and each group is one parallel call per
    ``chunk`` runs; ``progress(k)`` is called with the number of runs finished by each call.
    """
    m = len(runs)
    n_refs = len({id(r.reference) for r in runs})
    n_tables = len({id(r.disturbance) for r in runs})
    rows = (n - 1) // log_every + 1
    width = max((len(r.plant_entry.state_names) + len(r.controller_entry.logged) + 4 for r in runs), default=0)
    specs = [r.disturbance.kernel_tables(r.plant) for r in runs]
    if _streamable(runs, specs, n, keep_series):
        check_memory(estimate_bytes(STREAM_SAMPLES + EVAL_CHUNK, nsub, n_refs=n_refs, n_tables=2 * n_tables,
                                    runs_kept=0, rows=0, width=0), n=n, dt=dt, keep_series=False)
        return _execute_streamed(runs, specs, n, dt, nsub, position_limit, steady_window, threads, progress)
    check_memory(estimate_bytes(n, nsub, n_refs=n_refs, n_tables=2 * n_tables, runs_kept=m if keep_series else 0,
                                rows=rows, width=width), n=n, dt=dt, keep_series=keep_series)
    ref_objs, ref_index = _distinct_references(runs)
    refs = [evaluate_reference(ref, n=n, dt=dt) for ref in ref_objs]
    # one reference (a long run's case): a view, not a copy of its n × 4 floats
    refs_arr = refs[0][np.newaxis] if len(refs) == 1 and refs[0].flags.writeable else stacked(refs)
    # the default bound reads the span of x_d: once per distinct reference, where some run needs it
    spans = ([reference_span(obj, ref) for obj, ref in zip(ref_objs, refs)]
             if any(r.tracking_bound is None for r in runs) else None)
    bounds = np.array([r.tracking_bound if r.tracking_bound is not None
                       else tracking_bound_of_span(spans[j], r.plant, refs[j][0, 0] - r.x0[0])
                       for j, r in zip(ref_index.tolist(), runs)])
    # every input is evaluated (and so checked) before any run starts
    inputs = (*tables([f for f, _ in specs], n, dt, nsub), *tables([q for _, q in specs], n, dt, nsub))
    steady_from = steady_start(n, dt, steady_window)

    series: list | None = [None] * m if keep_series else None
    groups: dict[tuple, list[int]] = {}
    for i, r in enumerate(runs):
        groups.setdefault((r.controller_entry.name, r.plant_entry.name), []).append(i)
    if len(groups) > 1 or (chunk or m) < m:  # the outputs gathered from several calls
        acc = np.zeros((m, N_ACC))
        n_valid = np.zeros(m, dtype=np.int64)
        status = np.zeros(m, dtype=np.int64)
    with thread_count(threads):
        for idx in groups.values():
            size = chunk or len(idx)
            for start in range(0, len(idx), size):
                part = idx[start:start + size]
                sel = slice(None) if len(part) == m else part  # every run, in order: views, not copies
                g_acc, g_nv, g_st, logs = _run_group(runs if len(part) == m else [runs[i] for i in part], refs_arr,
                                                     ref_index[sel], [a[sel] if a.ndim == 1 else a for a in inputs],
                                                     dt, nsub, position_limit, bounds[sel], steady_from, keep_series,
                                                     log_every, rows)
                if len(part) == m:  # one call of every run: its outputs are the call's
                    acc, n_valid, status = g_acc, g_nv, g_st
                else:
                    acc[sel], n_valid[sel], status[sel] = g_acc, g_nv, g_st
                if logs is not None:
                    for j, i in enumerate(part):
                        series[i] = {name: arr[j] for name, arr in logs.items()}
                if progress is not None:
                    progress(len(part))
    return Raw(acc, n_valid, status, [refs_arr[j] for j in ref_index.tolist()], series, log_every, inputs, nsub,
               dt / (2 * nsub), bounds)


#: Names of the logged series, in the kernel's argument order.
SERIES = ("x", "y_meas", "logged", "u", "aux", "valve_root")


def _run_group(runs, refs, ref_index, inputs, dt, nsub, position_limit, bounds, steady_from, keep_series, log_every,
               rows):
    """One parallel call for runs of one (controller, plant model); returns its outputs."""
    group = _Group(runs, dt, nsub, position_limit, bounds, steady_from)
    logs = group.call(refs, ref_index, inputs, 0, refs.shape[1], keep_series, log_every, rows)
    return group.acc, group.n_valid, group.status, logs


class _Group:
    """The per-run arrays of one (controller, plant model) group as the compiled loop reads them,
    and its outputs: prepared once, then one :meth:`call` for the whole run, or one per segment
    of a streamed run (the plant state, the controller's carry and the accumulator stay here
    between segments)."""

    def __init__(self, runs, dt, nsub, position_limit, bounds, steady_from):
        ce, pe = runs[0].controller_entry, runs[0].plant_entry
        self.runs, self.ce, self.pe = runs, ce, pe
        g = len(runs)
        self.cps = stacked([r.controller.to_array() for r in runs])
        self.pps = stacked([r.plant.to_array() for r in runs])
        for arr, entry in ((self.cps, ce), (self.pps, pe)):  # the loop copies exactly the declared length
            size = params_size(entry)
            if size is not None and arr.shape[1] != size:
                raise ParameterTypeError(f"{entry.cls.__name__}.to_array()", f"{arr.shape[1]} values",
                                         f"the {size} values its class's layout packs (SLOTS, N_PACKED)")
        self.x = stacked([r.x0 for r in runs])  # the plant state: x(0), then where a segment left it
        self.noise_y = np.array([r.noise_std for r in runs])
        self.noise_p = np.array([r.pressure_noise_std for r in runs])
        self.seeds = np.array([kernel_seed(r.seed) for r in runs], dtype=np.int64)
        self.delays = np.array([r.delay_samples for r in runs], dtype=np.int64)
        self.sat = np.array([saturation_level(r.plant.u_max) for r in runs])
        self.floors = np.array([_theta1_floor(r.controller, r.controller_entry) for r in runs])
        self.carry = np.zeros((g, ce.state_size + 1))  # controller state and u_{k-1} between segments
        self.acc = np.zeros((g, N_ACC))
        self.n_valid = np.zeros(g, dtype=np.int64)
        self.status = np.zeros(g, dtype=np.int64)
        self.dt, self.nsub, self.position_limit = dt, nsub, position_limit
        self.bounds, self.steady_from = bounds, steady_from

    def call(self, refs, ref_index, inputs, k0, n_total, keep_series=False, log_every=1, rows=0, part=None):
        """Samples ``k0 …`` (as many as ``refs`` has rows) of the runs ``part`` (indices into the
        group; None: all), whose inputs these tables hold; the logs when ``keep_series``."""
        ce, pe = self.ce, self.pe
        per_run = (self.cps, self.pps, self.x, ref_index, *inputs[1:3], *inputs[4:6], self.noise_y, self.noise_p,
                   self.seeds, self.delays, self.bounds, self.sat, self.floors, self.acc, self.carry, self.n_valid,
                   self.status)
        if part is not None:  # copies of the rows of ``part``; the state and outputs are written back
            per_run = tuple(a[part] for a in per_run)
        (cps, pps, x, ref_index, force_index, force_scale, flow_index, flow_scale, noise_y, noise_p, seeds, delays,
         bounds, sat, floors, acc, carry, n_valid, status) = per_run
        # one row per run and per kept sample; empty (0, 0, ...) when only metrics are kept
        runs_kept, rows_kept = (cps.shape[0], rows) if keep_series else (0, 0)
        widths = {"x": len(pe.state_names), "logged": len(ce.logged)}  # the 2-D series; the others: a value a sample
        logs = _log_arrays(runs_kept, rows_kept, widths)
        run_threaded(loop_for(ce, pe), (
            ce.tag(), cps, pe.tag(), pps, x, refs, ref_index, inputs[0], force_index, force_scale, inputs[3],
            flow_index, flow_scale, noise_y, noise_p, seeds, self.dt, self.nsub, delays, self.position_limit, bounds,
            self.steady_from, sat, floors, acc, k0, n_total, carry, log_every if keep_series and runs_kept > 0 else 0,
            *logs, n_valid, status),
            numba.get_num_threads() if cps.shape[0] > 1 else 1)  # one run: the calling thread
        if part is not None:
            self.x[part], self.carry[part], self.acc[part] = x, carry, acc
            self.n_valid[part], self.status[part] = n_valid, status
        return dict(zip(SERIES, logs)) if keep_series else None


def _log_arrays(runs: int, rows: int, widths: dict) -> tuple:
    """The arrays of the logged series (:data:`SERIES`), each (runs, rows) or (runs, rows, width), as views of
    one buffer (freed when the last of them is). As six arrays, a 20 s full-log FOFA ``simulate`` repeated in one
    process took 823 page faults inside the compiled loop on every call (the logs freed by one call went back to
    the OS and the next call's first writes faulted them in again): a third of the call. One buffer of the whole
    log is one allocation, which the allocator keeps for the next call (and NumPy advises for huge pages from
    4 MiB); no faults were counted. The values written are the same."""
    cells = runs * rows
    shapes = [((runs, rows, widths[name]), cells * widths[name]) if name in widths else ((runs, rows), cells)
              for name in SERIES]
    buffer = np.empty(sum(size for _, size in shapes))
    out, start = [], 0
    for shape, size in shapes:  # plain ints: NumPy's prod and cumsum cost more than a short run's logs save
        out.append(buffer[start:start + size].reshape(shape))
        start += size
    return tuple(out)


def _theta1_floor(ctrl, entry=None) -> float:
    """θ̂1 at or below which the estimate counts as pinned at its lower bound: −inf for a
    controller that declares no θ̂ (its state declaration) or has no ``theta_min``
    (``entry``: its registry entry, if the caller has it)."""
    lo = getattr(ctrl, "theta_min", None)
    if lo is None or not (entry or entry_for_controller(ctrl)).state.theta_hat:
        return -np.inf
    return lo[0] + 1e-12 * max(1.0, abs(lo[0]))


# --------------------------------------------------------------------------- streamed runs


def _streamable(runs, specs, n: int, keep_series: bool) -> bool:
    """True when a call is computed segment by segment (:data:`STREAM_SAMPLES`): metrics only,
    longer than a segment, every reference one of the package's analytic ones and every input
    table a sine (element-wise functions of time: a segment's values are those of the whole
    evaluation), and noise-free (a run's noise generator, :mod:`.noise`, starts from the run's
    seed at every call of the loop, so a later segment would repeat the first one's draws)."""
    if keep_series or n <= STREAM_SAMPLES:
        return False
    if any(type(r.reference) not in PURE_REFERENCES or r.noise_std > 0.0 or r.pressure_noise_std > 0.0
           for r in runs):
        return False
    return all(s is None or s[0][0] == "sine" for pair in specs for s in pair)


def _execute_streamed(runs, specs, n: int, dt: float, nsub: int, position_limit: float, steady_window: float,
                      threads, progress) -> Raw:
    """:func:`execute` for a metrics-only call of analytic inputs (:func:`_streamable`), segment
    by segment: each segment's reference rows and input tables are evaluated, every run still
    going advances through them (the compiled loop resumes where the previous segment left,
    :func:`~hydroservo.simulation.kernel.run_one`), and they are freed. The metrics are those
    of the whole run computed at once, bit for bit.

    The reference is evaluated once. A run's default tracking bound needs the range of x_d over
    the whole run before its first sample, so such a run goes through the segments with the
    largest bound the default can be (:func:`~.settings.tracking_bound_cap`: half the stroke),
    while the range is gathered from the segments; then its bound is computed from the range.
    A run whose |e| never exceeded that bound (its accumulated max |e|) is the run with that
    bound, sample for sample (the bound only decides where a run stops); one that did exceed it
    is run again with its bound (:func:`_stream`)."""
    m = len(runs)
    ref_objs, ref_index = _distinct_references(runs)
    first = [reference_rows(ref, n, dt, 0, min(n, STREAM_SAMPLES)) for ref in ref_objs]
    start = np.array([first[ref_index[i]][0, 0] - r.x0[0] for i, r in enumerate(runs)])
    given = np.array([r.tracking_bound is not None for r in runs])
    provisional = np.array([r.tracking_bound if g else tracking_bound_cap(r.plant) + abs(float(e))
                            for r, g, e in zip(runs, given, start)])
    raw, spans = _stream(runs, specs, ref_objs, ref_index, first, provisional, n, dt, nsub, position_limit,
                         steady_window, threads, need_range=not given.all())
    bounds = np.array([provisional[i] if given[i] else
                       tracking_bound_of_span(spans[ref_index[i]][1] - spans[ref_index[i]][0], r.plant, start[i])
                       for i, r in enumerate(runs)])
    again = np.flatnonzero(~given & ~(raw.acc[:, _MAX_ABS_E] <= bounds))  # NaN: run again
    if again.size:
        redo, _ = _stream([runs[i] for i in again], [specs[i] for i in again], ref_objs, ref_index[again], first,
                          bounds[again], n, dt, nsub, position_limit, steady_window, threads, need_range=False)
        raw.acc[again], raw.n_valid[again], raw.status[again] = redo.acc, redo.n_valid, redo.status
    raw.tracking_bounds = bounds
    if progress is not None:
        progress(m)
    return raw


#: The slot of max |e| in the loop's metrics accumulator.
_MAX_ABS_E = ACC_NAMES.index("max_abs_e")


def _distinct_references(runs) -> tuple[list, np.ndarray]:
    """The distinct reference objects of ``runs`` and each run's index into them."""
    distinct: dict[int, int] = {}
    ref_objs = []
    ref_index = np.empty(len(runs), dtype=np.int64)
    for i, r in enumerate(runs):
        key = id(r.reference)
        if key not in distinct:
            distinct[key] = len(ref_objs)
            ref_objs.append(r.reference)
        ref_index[i] = distinct[key]
    return ref_objs, ref_index


def _stream(runs, specs, ref_objs, ref_index, first, bounds, n, dt, nsub, position_limit, steady_window, threads,
            need_range: bool):
    """The segments of :func:`_execute_streamed` for ``runs`` with the tracking ``bounds``
    (``first``: each reference's rows of the first segment); returns the raw outputs and
    (min x_d, max x_d) of each reference over the segments evaluated (``need_range``: over the
    whole run, for the runs' default bounds, so the segments that no run needs any more are still
    evaluated; else they are skipped, as in a re-run whose bounds are known)."""
    m = len(runs)
    steady_from = steady_start(n, dt, steady_window)
    groups: dict[tuple, list[int]] = {}
    for i, r in enumerate(runs):
        groups.setdefault((r.controller_entry.name, r.plant_entry.name), []).append(i)
    members = {key: _Group([runs[i] for i in idx], dt, nsub, position_limit, bounds[idx], steady_from)
               for key, idx in groups.items()}
    live = {key: np.arange(len(idx)) for key, idx in groups.items()}
    lo, hi = np.full(len(ref_objs), np.inf), np.full(len(ref_objs), -np.inf)
    with thread_count(threads):
        for a in range(0, n, STREAM_SAMPLES):
            b = min(n, a + STREAM_SAMPLES)
            going = any(part.size for part in live.values())
            if not (going or need_range):
                break
            rows = first if a == 0 else [reference_rows(ref, n, dt, a, b) for ref in ref_objs]
            for j, x in enumerate(rows):
                lo[j], hi[j] = min(lo[j], float(x[:, 0].min())), max(hi[j], float(x[:, 0].max()))
            if not going:
                continue
            refs = rows[0][np.newaxis] if len(rows) == 1 else np.stack(rows)
            inputs = (*table_rows([f for f, _ in specs], n, dt, nsub, a, b),
                      *table_rows([q for _, q in specs], n, dt, nsub, a, b))
            for key, idx in groups.items():
                part = live[key]
                if part.size == 0:
                    continue
                group = members[key]
                sel = np.asarray(idx)
                group.call(refs, ref_index[sel], [x[sel] if x.ndim == 1 else x for x in inputs], a, n,
                           part=None if part.size == len(idx) else part)
                live[key] = part[(group.status[part] == Status.OK.code) & (group.n_valid[part] == b)]
            del refs, inputs, rows
    acc = np.zeros((m, N_ACC))
    n_valid = np.zeros(m, dtype=np.int64)
    status = np.zeros(m, dtype=np.int64)
    for key, idx in groups.items():
        acc[idx], n_valid[idx], status[idx] = members[key].acc, members[key].n_valid, members[key].status
    return (Raw(acc, n_valid, status, [None] * m, None, 1, (), nsub, dt / (2 * nsub), bounds),
            list(zip(lo.tolist(), hi.tolist())))
