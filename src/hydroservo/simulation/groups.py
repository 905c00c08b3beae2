"""One call of the compiled loop for the runs of one (controller, plant model) group: the
per-run arrays as the loop reads them (:class:`Group`), their logs, and the raw outputs of a call
(:class:`Raw`). :mod:`.execute` calls a group once for a whole run, :mod:`.streaming` once per
segment of a streamed one.
"""

from __future__ import annotations

import contextlib
from dataclasses import dataclass

import numba
import numpy as np

from ..errors import ParameterTypeError
from ..outcomes.summary import N_ACC, saturation_level
from ..registry import entry_for_controller
from ..status import Status
from .inputs import PURE_REFERENCES, readonly, stacked
from .kernel import loop_for, run_threaded
from .noise import kernel_seed
from .stack import params_size

__all__ = ["Raw", "Group", "SERIES", "thread_count", "run_group", "distinct_references", "log_arrays",
           "theta1_floor"]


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
            tab, scale = ftabs[fidx[i]], fscale[i]
            force = scale * tab[::stride]
            rate = strided_gradient(tab, scale, stride, self.dt_stage) if tab.size > 1 else zeros
        flow = qscale[i] * qtabs[qidx[i]][::stride] if qscale[i] != 0.0 else zeros
        return force, rate, flow


def strided_gradient(tab: np.ndarray, scale: float, stride: int, h: float) -> np.ndarray:
    """``np.gradient(scale * tab, h)[::stride]`` computed at those points alone, with the same
    arithmetic (central differences inside, one-sided at the two ends), so the same values bit for
    bit, without the whole-grid products and gradient (two arrays of 2·nsub values per sample).
    ``tab``'s last point must be a strided one (the tables' grid ends on the last sample)."""
    j = np.arange(0, tab.size, stride)
    out = np.empty(j.size)
    out[0] = (scale * tab[1] - scale * tab[0]) / h
    out[1:-1] = (scale * tab[j[1:-1] + 1] - scale * tab[j[1:-1] - 1]) / (2.0 * h)
    out[-1] = (scale * tab[-1] - scale * tab[-2]) / h
    return out


def thread_count(threads: int | None):
    """Run the batches of this block on ``threads`` threads (None: numba's thread count, all the
    cores by default; :func:`~hydroservo.simulation.kernel.run_threaded` reads it)."""
    return contextlib.nullcontext() if threads is None else _threads(threads)


@contextlib.contextmanager
def _threads(threads: int):
    old = numba.get_num_threads()
    numba.set_num_threads(threads)
    try:
        yield
    finally:
        numba.set_num_threads(old)


def distinct_references(runs) -> tuple[list, np.ndarray]:
    """The distinct references of ``runs`` and each run's index into them: equal ones of the
    package's analytic references (:data:`~.inputs.PURE_REFERENCES`, frozen, compared by value)
    count once, any other by identity. By value because equal references are evaluated once
    (:func:`~.inputs.evaluate_reference` remembers them) and were then stacked once per object:
    the robustness study's batches hold up to 46 equal references, one per run, and stacking
    their 46 copies of the same rows was 9 % of the study's time."""
    distinct: dict = {}
    ref_objs = []
    ref_index = np.empty(len(runs), dtype=np.int64)
    for i, r in enumerate(runs):
        key = (type(r.reference), r.reference) if type(r.reference) in PURE_REFERENCES else id(r.reference)
        if key not in distinct:
            distinct[key] = len(ref_objs)
            ref_objs.append(r.reference)
        ref_index[i] = distinct[key]
    return ref_objs, ref_index


#: Names of the logged series, in the kernel's argument order.
SERIES = ("x", "y_meas", "logged", "u", "aux", "valve_root")


def run_group(runs, refs, ref_index, inputs, dt, nsub, position_limit, bounds, steady_from, keep_series, log_every,
               rows, arithmetic="exact"):
    """One parallel call for runs of one (controller, plant model); returns its outputs."""
    group = Group(runs, dt, nsub, position_limit, bounds, steady_from, arithmetic)
    logs = group.call(refs, ref_index, inputs, 0, refs.shape[1], keep_series, log_every, rows)
    return group.acc, group.n_valid, group.status, logs


class Group:
    """The per-run arrays of one (controller, plant model) group as the compiled loop reads them,
    and its outputs: prepared once, then one :meth:`call` for the whole run, or one per segment
    of a streamed run (the plant state, the controller's carry and the accumulator stay here
    between segments)."""

    def __init__(self, runs, dt, nsub, position_limit, bounds, steady_from, arithmetic="exact"):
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
        # a noise-free run draws nothing, so its seed is not derived (a SeedSequence is some 5 µs a seed)
        self.seeds = np.array([kernel_seed(r.seed) if r.noise_std > 0.0 or r.pressure_noise_std > 0.0 else 0
                               for r in runs], dtype=np.int64)
        self.delays = np.array([r.delay_samples for r in runs], dtype=np.int64)
        self.sat = np.array([saturation_level(r.plant.u_max) for r in runs])
        self.floors = np.array([theta1_floor(r.controller, r.controller_entry) for r in runs])
        self.carry = np.zeros((g, ce.state_size + 1))  # controller state and u_{k-1} between segments
        self.acc = np.zeros((g, N_ACC))
        self.n_valid = np.zeros(g, dtype=np.int64)
        self.status = np.zeros(g, dtype=np.int64)
        self.dt, self.nsub, self.position_limit = dt, nsub, position_limit
        self.bounds, self.steady_from = bounds, steady_from
        self.loop = loop_for(ce, pe, arithmetic)  # the compiled loop of this pair and arithmetic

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
        logs = log_arrays(runs_kept, rows_kept, widths)
        run_threaded(self.loop, (
            ce.tag(), cps, pe.tag(), pps, x, readonly(refs), ref_index, readonly(inputs[0]), force_index, force_scale,
            readonly(inputs[3]),
            flow_index, flow_scale, noise_y, noise_p, seeds, self.dt, self.nsub, delays, self.position_limit, bounds,
            self.steady_from, sat, floors, acc, k0, n_total, carry, log_every if keep_series and runs_kept > 0 else 0,
            *logs, n_valid, status),
            numba.get_num_threads() if cps.shape[0] > 1 else 1)  # one run: the calling thread
        if part is not None:
            self.x[part], self.carry[part], self.acc[part] = x, carry, acc
            self.n_valid[part], self.status[part] = n_valid, status
        return dict(zip(SERIES, logs)) if keep_series else None


def log_arrays(runs: int, rows: int, widths: dict) -> tuple:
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


def theta1_floor(ctrl, entry=None) -> float:
    """θ̂1 at or below which the estimate counts as pinned at its lower bound: −inf for a
    controller that declares no θ̂ (its state declaration) or has no ``theta_min``
    (``entry``: its registry entry, if the caller has it)."""
    lo = getattr(ctrl, "theta_min", None)
    if lo is None or not (entry or entry_for_controller(ctrl)).state.theta_hat:
        return -np.inf
    return lo[0] + 1e-12 * max(1.0, abs(lo[0]))
