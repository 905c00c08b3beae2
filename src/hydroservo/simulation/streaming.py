"""Long metrics-only runs computed segment by segment (docs/performance.md, "Long runs"): one
segment's reference rows and input tables in memory at a time, the compiled loop resuming each
run where the previous segment left it, the metrics those of the whole run bit for bit.
"""

from __future__ import annotations

import numpy as np

from ..outcomes.summary import ACC_NAMES, N_ACC, steady_start
from ..status import Status
from .groups import Group, Raw, distinct_references, thread_count
from .inputs import EVAL_CHUNK, PURE_REFERENCES, STREAM_SAMPLES, reference_rows, table_rows
from .memory import estimate_bytes
from .settings import tracking_bound_cap, tracking_bound_of_span

__all__ = ["streamable", "segment_bytes", "execute_streamed"]


def segment_bytes(nsub: int, n_refs: int, n_tables: int) -> int:
    """The memory a streamed call holds at a time (:func:`~.memory.estimate_bytes` of one segment's
    reference rows and input tables, and a slice of evaluation), what its memory check judges."""
    return estimate_bytes(STREAM_SAMPLES + EVAL_CHUNK, nsub, n_refs=n_refs, n_tables=n_tables, runs_kept=0, rows=0,
                          width=0)


def streamable(runs, specs, n: int, keep_series: bool) -> bool:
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


def execute_streamed(runs, specs, n: int, dt: float, nsub: int, position_limit: float, steady_window: float,
                      threads, progress, arithmetic: str = "exact") -> Raw:
    """:func:`~.execute.execute` for a metrics-only call of analytic inputs (:func:`streamable`), segment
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
    ref_objs, ref_index = distinct_references(runs)
    first = [reference_rows(ref, n, dt, 0, min(n, STREAM_SAMPLES)) for ref in ref_objs]
    start = np.array([first[ref_index[i]][0, 0] - r.x0[0] for i, r in enumerate(runs)])
    given = np.array([r.tracking_bound is not None for r in runs])
    provisional = np.array([r.tracking_bound if g else tracking_bound_cap(r.plant) + abs(float(e))
                            for r, g, e in zip(runs, given, start)])
    told = 0.0  # runs' worth of progress told so far

    def segment_done(samples: int) -> None:  # each segment of the first pass: its share of every run
        nonlocal told
        if progress is not None:
            told += m * samples / n
            progress(m * samples / n)

    raw, spans = _stream(runs, specs, ref_objs, ref_index, first, provisional, n, dt, nsub, position_limit,
                         steady_window, threads, need_range=not given.all(), on_segment=segment_done,
                         arithmetic=arithmetic)
    bounds = np.array([provisional[i] if given[i] else
                       tracking_bound_of_span(spans[ref_index[i]][1] - spans[ref_index[i]][0], r.plant, start[i])
                       for i, r in enumerate(runs)])
    again = np.flatnonzero(~given & ~(raw.acc[:, _MAX_ABS_E] <= bounds))  # NaN: run again
    if again.size:
        redo, _ = _stream([runs[i] for i in again], [specs[i] for i in again], ref_objs, ref_index[again], first,
                          bounds[again], n, dt, nsub, position_limit, steady_window, threads, need_range=False,
                          arithmetic=arithmetic)
        raw.acc[again], raw.n_valid[again], raw.status[again] = redo.acc, redo.n_valid, redo.status
    raw.tracking_bounds = bounds
    if progress is not None and m - told > 0.0:  # what the segments left (runs that ended early)
        progress(m - told)
    return raw


#: The slot of max |e| in the loop's metrics accumulator.
_MAX_ABS_E = ACC_NAMES.index("max_abs_e")


def _stream(runs, specs, ref_objs, ref_index, first, bounds, n, dt, nsub, position_limit, steady_window, threads,
            need_range: bool, on_segment=None, arithmetic: str = "exact"):
    """The segments of :func:`execute_streamed` for ``runs`` with the tracking ``bounds``
    (``first``: each reference's rows of the first segment); returns the raw outputs and
    (min x_d, max x_d) of each reference over the segments evaluated (``need_range``: over the
    whole run, for the runs' default bounds, so the segments that no run needs any more are still
    evaluated; else they are skipped, as in a re-run whose bounds are known). ``on_segment(k)``:
    called with the number of samples of each segment once it is computed."""
    m = len(runs)
    steady_from = steady_start(n, dt, steady_window)
    groups: dict[tuple, list[int]] = {}
    for i, r in enumerate(runs):
        groups.setdefault((r.controller_entry.name, r.plant_entry.name), []).append(i)
    members = {key: Group([runs[i] for i in idx], dt, nsub, position_limit, bounds[idx], steady_from, arithmetic)
               for key, idx in groups.items()}
    live = {key: np.arange(len(idx)) for key, idx in groups.items()}
    lo, hi = np.full(len(ref_objs), np.inf), np.full(len(ref_objs), -np.inf)
    force_memo, flow_memo = {}, {}  # the table slice each segment shares with the next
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
            inputs = (*table_rows([f for f, _ in specs], n, dt, nsub, a, b, force_memo),
                      *table_rows([q for _, q in specs], n, dt, nsub, a, b, flow_memo))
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
            if on_segment is not None:
                on_segment(b - a)
    acc = np.zeros((m, N_ACC))
    n_valid = np.zeros(m, dtype=np.int64)
    status = np.zeros(m, dtype=np.int64)
    for key, idx in groups.items():
        acc[idx], n_valid[idx], status[idx] = members[key].acc, members[key].n_valid, members[key].status
    return (Raw(acc, n_valid, status, [None] * m, None, 1, (), nsub, dt / (2 * nsub), bounds),
            list(zip(lo.tolist(), hi.tolist())))
