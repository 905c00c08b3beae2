"""Drawing the report's figures in several processes, and while the studies still run.

A figure is a job ``(name, plotting function name, args, kwargs)`` (:mod:`.figures` makes them);
the plotting function is looked up on :mod:`hydroservo.plotting` when it is drawn. A
:class:`Drawing` draws jobs with ``workers`` processes: this one and ``workers − 1`` forked
ones. :meth:`Drawing.start` hands the forked processes the jobs that can be drawn already (the
report's figures of the runs, while its robustness and fairness studies run here) and returns
at once; :meth:`Drawing.finish` draws here the jobs that came later and those the processes
have not begun, and waits for the rest. :func:`render` is both at once.

The forked processes inherit their jobs (:data:`_JOBS`, set before they fork) instead of
receiving them pickled: the runs' time series are large. They and this process take the jobs
from one shared counter. They run no numba code, so they may
be forked after this process has used numba's thread pool.
"""

from __future__ import annotations

import contextlib
import functools
import gc
import inspect
import multiprocessing
import os
import sys
import threading
from pathlib import Path

from .. import plotting

__all__ = ["Drawing", "render", "draw_order", "DRAW_COST", "default_workers", "shared_mathtext_cache"]


#: The :class:`Drawing` whose jobs the forked processes draw (set by :meth:`Drawing.start`
#: before the pool forks, so the children inherit the jobs instead of receiving them pickled).
_JOBS: list = []


def _plot_functions_replaced() -> bool:
    """Whether any ``plotting.plot_*`` is not the package's own function (wrapped or patched)."""
    for name in plotting.__all__:
        if name.startswith("plot_"):
            f = getattr(plotting, name)
            if hasattr(f, "__wrapped__") or not getattr(f, "__module__", "").startswith("hydroservo.plotting"):
                return True
    return False


def default_workers() -> int:
    """Processes a :class:`Drawing` uses when not told: 2 (at most the CPUs), or 1 where a
    plotting function is replaced or ``fork`` is not available."""
    if _plot_functions_replaced() or "fork" not in multiprocessing.get_all_start_methods():
        return 1
    return max(1, min(2, os.cpu_count() or 1))


@contextlib.contextmanager
def _young_garbage_collected():
    """Within the block, no cyclic garbage collection; after it, one of the youngest generation.

    A figure is some 10⁵ Python objects held in reference cycles (artists and their figure), so
    drawing one triggered collections of every generation, and each full one walked the whole
    heap of the process (the studies' records, numba's objects): about a second in each drawing
    process for the report. With the collector off, everything the figure made stays in the
    youngest generation, which one collection then frees (the figure's cycles) without visiting
    the older objects."""
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if enabled:
            gc.enable()
        gc.collect(0)


def _draw_job(job, figdir) -> str:
    name, func_name, args, kwargs = job
    with _young_garbage_collected():
        getattr(plotting, func_name)(*args, path=Path(figdir) / name, **kwargs)
    return name


#: Relative drawing time of each plotting function (measured on the report's figures; the
#: observer figure, six panels over a whole run, is the slowest): a scheduling hint only, so that
#: the processes take the longest figures first and none is left alone at the end.
DRAW_COST = {"plot_observer": 3.0, "plot_valve_study": 1.8, "plot_error_comparison": 1.4, "plot_control": 1.3,
             "plot_gamma_scan": 1.3, "plot_discretisation": 1.2, "plot_robustness_factors": 1.2,
             "plot_parameters": 1.0, "plot_pareto_fronts": 1.0, "plot_pid_stability": 1.0, "plot_noise_study": 0.9,
             "plot_tracking": 0.7}


def draw_order(jobs: list) -> list[int]:
    """Indices of ``jobs``, the costliest first (:data:`DRAW_COST`; unknown functions cost 0.5;
    ties keep the order of ``jobs``)."""
    return sorted(range(len(jobs)), key=lambda i: -DRAW_COST.get(jobs[i][1], 0.5))


# --------------------------------------------------------------------------- mathtext

#: Parsed mathtext strings the shared cache of :func:`shared_mathtext_cache` keeps.
MATHTEXT_CACHE = 1024
_MATHTEXT_ARGS = ("self", "s", "dpi", "prop", "antialiased", "load_glyph_flags")


@contextlib.contextmanager
def shared_mathtext_cache(size: int = MATHTEXT_CACHE):
    """Within the block, matplotlib's parsed mathtext strings are cached once for every figure.

    Matplotlib remembers the last 50 strings *per parser*, and each figure's renderer has its
    own parser, so every figure parsed its tick labels (``$\\mathdefault{10^{-5}}$``) and
    mathtext labels again: the report's 39 figures parsed 101 distinct strings 403 times, a
    sixth of their drawing time. A parse depends on its parser only through the parser's
    output type (raster or vector), on which the shared cache is keyed, so what is drawn is the
    same, pixel for pixel. This is the package's one use of a private matplotlib name
    (``MathTextParser._parse_cached``); where it is not the function this expects (another
    matplotlib), nothing changes. The method is restored when the block ends (forked processes
    keep the shared cache they inherited)."""
    from matplotlib.mathtext import MathTextParser

    name = "_parse_cached"
    original = MathTextParser.__dict__.get(name)
    inner = getattr(original, "__wrapped__", None)
    try:
        ok = inner is not None and tuple(inspect.signature(inner).parameters) == _MATHTEXT_ARGS
    except (TypeError, ValueError):
        ok = False
    if not ok or getattr(original, "shared", False):
        yield
        return
    parsers: dict = {}

    @functools.lru_cache(size)
    def parse(output_type, s, dpi, prop, antialiased, load_glyph_flags):
        return inner(parsers[output_type], s, dpi, prop, antialiased, load_glyph_flags)

    def shared(self, s, dpi, prop, antialiased, load_glyph_flags):
        kind = self._output_type
        parsers.setdefault(kind, self)
        return parse(kind, s, dpi, prop, antialiased, load_glyph_flags)

    shared.shared, shared.cache_info = True, parse.cache_info
    setattr(MathTextParser, name, shared)
    try:
        yield
    finally:
        setattr(MathTextParser, name, original)


# --------------------------------------------------------------------------- drawing


class Drawing:
    """Jobs drawn into ``figdir`` by ``workers`` processes: this one and ``workers − 1`` forked
    ones (None: :func:`default_workers`; 1 where a plotting function has been replaced, e.g.
    wrapped by a test, so that the wrapper sees every figure). With ``progress``, a line per
    figure on stderr (``figure k/n: name``, in the order they are finished; ``n`` counts the
    jobs known so far). Use it as a context manager: the forked processes are stopped if the
    block raises, and the mathtext cache is shared meanwhile (:func:`shared_mathtext_cache`).

    The forked processes and this one take the started jobs from one shared counter (the next
    index into their costliest-first order), so no process waits for another to hand it work:
    this one may be busy in a compiled loop that holds the GIL for a while."""

    def __init__(self, figdir, *, workers: int | None = None, progress: bool = False):
        if workers is None:
            workers = default_workers()
        elif workers > 1 and _plot_functions_replaced():
            workers = 1
        self.figdir, self.workers, self.progress = Path(figdir), workers, progress
        self.figdir.mkdir(parents=True, exist_ok=True)
        self.started: list = []  # the jobs handed to the forked processes, costliest first
        self.pool = self._next = self._news = self._listener = None
        self._tasks: list = []
        self.total = self.done = 0
        self._lock = threading.Lock()
        self._context = contextlib.ExitStack()

    def __enter__(self) -> "Drawing":
        self._context.enter_context(shared_mathtext_cache())
        return self

    def __exit__(self, *exc) -> None:
        try:
            self.close()
        finally:
            self._context.close()

    def close(self) -> None:
        """Stop the forked processes (a figure one has begun is finished first)."""
        if self._next is not None:
            with self._next.get_lock():
                self._next.value = len(self.started)
        if self.pool is not None:
            self.pool.shutdown(wait=True, cancel_futures=True)
            self.pool = None
        if self._listener is not None:
            self._news.put(None)
            self._listener.join()
            self._listener = None

    def _drawn(self, name: str) -> None:
        with self._lock:
            self.done += 1
            if self.progress:
                print(f"figure {self.done}/{self.total}: {name}", file=sys.stderr, flush=True)

    def _listen(self) -> None:
        """Report the figures the forked processes finish, as they tell."""
        while (name := self._news.get()) is not None:
            self._drawn(name)

    def _take(self) -> int | None:
        """The index (into :attr:`started`) of the next started job no process has taken."""
        with self._next.get_lock():
            k = self._next.value
            if k >= len(self.started):
                return None
            self._next.value = k + 1
        return k

    def start(self, jobs: list) -> None:
        """Hand ``jobs`` to the forked processes, which draw them the costliest first
        (:func:`draw_order`) while this process goes on; nothing with one worker (then
        :meth:`finish` draws them). Once per Drawing."""
        global _JOBS
        if self.workers <= 1 or not jobs or self.pool is not None or self.started:
            return
        from concurrent.futures import ProcessPoolExecutor

        ctx = multiprocessing.get_context("fork")
        with self._lock:
            self.total = len(jobs)
        self.started = [jobs[i] for i in draw_order(jobs)]
        self._next, self._news = ctx.Value("i", 0), ctx.SimpleQueue()
        _JOBS = [self]  # inherited by the processes, which fork at the first submit (fork start method)
        n = min(self.workers - 1, len(jobs))
        try:
            self.pool = ProcessPoolExecutor(max_workers=n, mp_context=ctx)
            self._tasks = [self.pool.submit(_draw_share, self.figdir) for _ in range(n)]
        except OSError:  # no process could be started: finish draws them here
            self.close()
        finally:
            _JOBS = []
        self._listener = threading.Thread(target=self._listen, name="hydroservo-figures", daemon=True)
        self._listener.start()

    def finish(self, jobs: list) -> list[str]:
        """Draw ``jobs`` (every one, those handed to :meth:`start` included): here, those not
        handed over (the costliest first), then, with the forked processes, those handed over
        that none has taken yet; wait for the others. Returns the names in the order of
        ``jobs``."""
        with self._lock:
            self.total = max(self.total, len(jobs))
        handed = {j[0] for j in self.started}
        for i in draw_order(jobs):
            if jobs[i][0] not in handed:
                self._drawn(_draw_job(jobs[i], self.figdir))
        while self._next is not None and (k := self._take()) is not None:
            self._drawn(_draw_job(self.started[k], self.figdir))
        for task in self._tasks:
            task.result()
        self.close()
        return [j[0] for j in jobs]


def _draw_share(figdir) -> int:
    """What a forked process of a :class:`Drawing` does: take the next job from the shared
    counter and draw it, until none is left; tell each name as it is written. Returns how many
    it drew."""
    drawing = _JOBS[0]
    n = 0
    while (k := drawing._take()) is not None:
        drawing._news.put(_draw_job(drawing.started[k], figdir))
        n += 1
    return n


def render(jobs: list, figdir, *, workers: int | None = None, progress: bool = False) -> list[str]:
    """Draw ``jobs`` into ``figdir`` with a :class:`Drawing` of ``workers`` processes and
    ``progress``; returns the names in job order."""
    with Drawing(figdir, workers=workers, progress=progress) as drawing:
        drawing.start(jobs)
        return drawing.finish(jobs)
