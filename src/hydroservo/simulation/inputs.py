"""What the compiled loop reads besides its parameters: the reference rows (x_d, ẋ_d, ẍ_d, x⃛_d)
at the samples and the shared input tables (external force, force rate, flow error) on the RK4
half-step grid, evaluated once, checked, remembered for the package's pure analytic inputs, and
sliced (slice by slice, or one segment of a streamed run at a time) so that no run holds more of
them than it needs. :mod:`hydroservo.simulation.execute` lays them out for the kernel.
"""

from __future__ import annotations

import weakref

import numpy as np

from ..errors import ParameterError
from ..signals.disturbances import evaluate_signal
from ..signals.references import MultiSine, PointToPoint, Sine
from .settings import position_span

__all__ = ["EVAL_CHUNK", "STREAM_SAMPLES", "PURE_REFERENCES", "sample_times", "evaluate_reference", "reference_span", "tables",
           "reference_rows", "table_rows", "stacked", "readonly"]


_reference_cache: dict = {}
_table_cache: dict = {}
#: Arrays larger than this are not remembered (a 20 s run at 1 µs would keep ~1 GB alive).
_CACHE_MAX_BYTES = 64 * 2**20
#: What each cache may hold in all [bytes]; the least recently used entries go first. A budget,
#: not a count: the fairness study's envelope samples 38 distinct sampling periods, each its own
#: reference and disturbance table, visited once per controller; a cache of 8 entries evicted
#: each before its next use, and the inputs were evaluated 4 times over (0.8 s of the study).
#: Its 39 references take 61 MB (a warm report's peak: 528-544 MB before, 610 MB with this budget).
_CACHE_BUDGET_BYTES = 64 * 2**20
#: Samples per slice when an analytic input is evaluated slice by slice (element-wise
#: functions: the values are those of one call on the whole grid, without its full-size
#: time grid and temporaries).
EVAL_CHUNK = 2**18


def _cached(cache: dict, key, make):
    """``make()``, remembered under ``key`` (the most recently used entries, up to
    :data:`_CACHE_BUDGET_BYTES` in all; unhashable keys and arrays over :data:`_CACHE_MAX_BYTES`
    are not kept). The arrays are read-only: callers share them."""
    try:
        hit = cache.pop(key, None)
    except TypeError:
        return make()
    if hit is None:
        hit = make()
        if hit.nbytes > _CACHE_MAX_BYTES:
            return hit
        hit.setflags(write=False)
        held = sum(a.nbytes for a in cache.values())
        while cache and held + hit.nbytes > _CACHE_BUDGET_BYTES:
            held -= cache.pop(next(iter(cache))).nbytes
    cache[key] = hit  # (re)inserted last: the dict's order is the order of use
    return hit


#: The package's analytic references: pure functions of their (frozen) fields, so their samples
#: can be remembered across calls. A user's callable or samples are evaluated every time.
PURE_REFERENCES = (Sine, MultiSine, PointToPoint)
#: Samples per segment of a streamed run (a multiple of :data:`EVAL_CHUNK`): a metrics-only call
#: of more samples, whose inputs are all element-wise analytic functions of time, is computed
#: segment by segment, with one segment's reference and input tables in memory at a time
#: (:mod:`hydroservo.simulation.streaming`); a run may then be as long as its user likes.
#: Two slices, not four: a segment's reference rows (16 MiB) then stay under glibc's largest
#: dynamic mmap threshold (32 MiB), so the memory of one segment is reused for the next instead
#: of being mapped afresh and faulted in page by page (the printed PID's 20 M-sample run at
#: Ts = 1 µs, with the shared table slice that :func:`table_rows` keeps: 300,241 page faults →
#: 8,693, 3.9-4.4 → 3.0-3.6 s; docs/performance.md, "Long runs").
STREAM_SAMPLES = 2 * EVAL_CHUNK


def sample_times(n: int, dt: float, start: int = 0, stop: int | None = None) -> np.ndarray:
    """``t_k = k·dt`` for ``k`` in ``start … stop−1`` (default ``n``): each value that of
    ``np.arange(n) * dt``."""
    return np.arange(start, n if stop is None else stop) * dt


def evaluate_reference(ref, t: np.ndarray | None = None, *, n: int | None = None, dt: float | None = None) -> np.ndarray:
    """The reference (x, ẋ, ẍ, x⃛) at ``t = k·dt``, checked; remembered for the package's
    analytic references (given ``n`` and ``dt`` instead of ``t``, those are evaluated slice by
    slice, without the full time grid)."""
    if t is not None:
        if type(ref) not in PURE_REFERENCES:
            return _evaluate_reference(ref, t)
        return _cached(_reference_cache, (ref, t.size, float(t[1] - t[0]) if t.size > 1 else 0.0),
                       lambda: _evaluate_reference(ref, t))
    if type(ref) not in PURE_REFERENCES:
        return _evaluate_reference(ref, sample_times(n, dt))
    return _cached(_reference_cache, (ref, n, float(dt)), lambda: _evaluate_pure(ref, n, dt))


_span_cache: dict = {}
#: Spans remembered (weak references: an entry costs a few bytes whatever its array's size).
_SPAN_CACHE_SIZE = 256


def reference_span(ref, x_ref: np.ndarray) -> float:
    """The peak-to-peak range of the positions ``x_ref[:, 0]`` of the evaluated reference ``ref``
    (:func:`~hydroservo.simulation.settings.position_span`), remembered for a remembered
    evaluation of the package's analytic references (a read-only array of :func:`evaluate_reference`'s
    cache, named by its id and held by a weak reference: an entry whose array is gone, or whose id
    another array has taken since, is computed again, and no array is kept alive here)."""
    if type(ref) not in PURE_REFERENCES or x_ref.flags.writeable:
        return position_span(x_ref[:, 0])
    hit = _span_cache.get(id(x_ref))
    if hit is None or hit[0]() is not x_ref:
        hit = (weakref.ref(x_ref), position_span(x_ref[:, 0]))
        if len(_span_cache) >= _SPAN_CACHE_SIZE:
            _span_cache.pop(next(iter(_span_cache)))
        _span_cache[id(x_ref)] = hit
    return hit[1]


def _evaluate_pure(ref, n: int, dt: float) -> np.ndarray:
    """An analytic reference (element-wise in t), slice by slice into one (n, 4) array."""
    if n <= EVAL_CHUNK:
        return _evaluate_reference(ref, sample_times(n, dt))
    out = np.empty((n, 4))
    for a in range(0, n, EVAL_CHUNK):
        b = min(n, a + EVAL_CHUNK)
        out[a:b] = _evaluate_reference(ref, sample_times(n, dt, a, b))
    return out


def _evaluate_reference(ref, t: np.ndarray) -> np.ndarray:
    x_ref = np.ascontiguousarray(ref.evaluate(t), dtype=float)
    n = t.size
    if x_ref.shape != (n, 4):
        raise ParameterError("reference", f"evaluate() returned shape {x_ref.shape}", f"shape ({n}, 4)")
    if not np.all(np.isfinite(x_ref)):
        bad = t[np.argmax(~np.all(np.isfinite(x_ref), axis=1))]
        raise ParameterError("reference", f"NaN/inf at t = {bad} s", "finite values (x, ẋ, ẍ, x⃛) at every sample")
    return x_ref


def readonly(a: np.ndarray) -> np.ndarray:
    """``a`` itself if it is read-only, else a read-only view of it. The compiled loop takes every
    reference and input table so: the cached evaluations that calls share are read-only, so the
    loop reads them in place instead of a writeable copy of each (a 20 s run's reference is
    1.3 MB), and one type for every table keeps to one compiled loop."""
    if not a.flags.writeable:
        return a
    view = a.view()
    view.flags.writeable = False
    return view


#: The table of an input that no run has (never read: its scale is 0), shared and read-only as the
#: loop takes every table.
NO_TABLE = np.zeros((1, 0))
NO_TABLE.flags.writeable = False


def _grouped(specs: list, evaluate):
    """One table per distinct key of ``specs`` (``evaluate(key, func, name)`` makes it), with each
    run's table index and scale (0: no input): (tables, index, scale). A single table is a view,
    not a copy (the loop reads it in place, read-only)."""
    index = np.zeros(len(specs), dtype=np.int64)
    scale = np.zeros(len(specs))
    if all(spec is None for spec in specs):  # no input at all (e.g. the paper's external force)
        return NO_TABLE, index, scale
    keys: dict = {}
    rows: list[np.ndarray] = []
    for i, spec in enumerate(specs):
        if spec is None:
            continue
        key, func, sc, name = spec
        if key not in keys:
            keys[key] = len(rows)
            rows.append(evaluate(key, func, name))
        index[i], scale[i] = keys[key], sc
    tabs = rows[0][np.newaxis] if len(rows) == 1 else stacked(rows)
    return tabs, index, scale


def stacked(rows: list) -> np.ndarray:
    """``np.stack(rows)``: a new array with one leading row per entry; a single entry without
    ``np.stack``'s overhead (a short run's case)."""
    if len(rows) == 1:
        return np.array(rows[0], ndmin=np.ndim(rows[0]) + 1)
    return np.stack(rows)


def tables(specs: list, n: int, dt: float, nsub: int):
    """Shared input tables on the half-sub-step grid t = j·dt/(2·nsub) of samples 0 … n−1,
    one per distinct key, with each run's table index and scale (0: no input)."""
    size, h = 2 * (n - 1) * nsub + 1, dt / (2 * nsub)
    t_grid = None

    def evaluate(key, func, name):
        nonlocal t_grid
        if key[0] == "sine":  # a pure, element-wise function of the grid: remembered across calls
            return _cached(_table_cache, (key, n, dt, nsub), lambda: _evaluate_signal_sliced(name, func, size, h))
        if t_grid is None:
            t_grid = sample_times(size, h)
        return evaluate_signal(name, func, t_grid)

    return _grouped(specs, evaluate)


def _evaluate_signal_sliced(name: str, func, size: int, h: float) -> np.ndarray:
    """An element-wise signal on ``t_j = j·h``, ``j < size``, slice by slice into one array."""
    if size <= EVAL_CHUNK:
        return evaluate_signal(name, func, sample_times(size, h))
    out = np.empty(size)
    for a in range(0, size, EVAL_CHUNK):
        b = min(size, a + EVAL_CHUNK)
        out[a:b] = evaluate_signal(name, func, sample_times(size, h, a, b))
    return out


def _chunks(evaluate, total: int, a: int, b: int, memo: dict | None = None, key=None) -> np.ndarray:
    """Entries ``a … b−1`` of an element-wise evaluation of ``total`` entries that is done in
    :data:`EVAL_CHUNK` slices from 0 (``evaluate(c0, c1)``: entries c0 … c1−1): the same slices
    as the whole evaluation makes, so the same values bit for bit. ``memo``: where the last slice
    evaluated is kept under ``key`` (a streamed run's input table: the slice that holds the grid
    point after one segment's last sample is the first of the next segment's)."""
    parts = []
    for c0 in range(a - a % EVAL_CHUNK, b, EVAL_CHUNK):
        c1 = min(total, c0 + EVAL_CHUNK)
        last = None if memo is None else memo.get(key)
        if last is not None and last[0] == c0:
            part = last[1]
        else:
            part = evaluate(c0, c1)
        if memo is not None and c1 >= b:
            memo[key] = (c0, part)
        parts.append(part[max(a - c0, 0):b - c0])
    return parts[0] if len(parts) == 1 else np.concatenate(parts)


def reference_rows(ref, n: int, dt: float, a: int, b: int, memo: dict | None = None) -> np.ndarray:
    """Rows ``a … b−1`` of :func:`evaluate_reference` (``ref, n=n, dt=dt``), of an analytic reference;
    ``memo``: a dict that the calls for consecutive rows share (:func:`_chunks`: a slice that two
    calls need is evaluated once)."""
    return _chunks(lambda c0, c1: _evaluate_reference(ref, sample_times(n, dt, c0, c1)), n, a, b, memo)


def table_rows(specs: list, n: int, dt: float, nsub: int, a: int, b: int, memo: dict | None = None):
    """:func:`tables` restricted to the grid points of samples ``a … b−1`` and the step after
    the last of them (sine tables only): (tables, index, scale). ``memo``: a dict that the calls
    for one run's consecutive segments share (:func:`_chunks`), so that the slice two segments
    share is evaluated once."""
    size, h = 2 * (n - 1) * nsub + 1, dt / (2 * nsub)
    g0, g1 = 2 * a * nsub, min(size, 2 * b * nsub + 1)
    return _grouped(specs, lambda key, func, name: _chunks(
        lambda c0, c1: evaluate_signal(name, func, sample_times(size, h, c0, c1)), size, g0, g1, memo, key))
