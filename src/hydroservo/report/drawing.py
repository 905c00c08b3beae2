"""Drawing the report's figures in several processes, and while the studies still run.

A figure is a job ``(name, plotting function name, args, kwargs)`` (:mod:`.figures` makes them);
the plotting function is looked up on :mod:`hydroservo.plotting` when it is drawn. A
:class:`Drawing` draws jobs with ``workers`` processes: this one and ``workers − 1`` forked
ones. :meth:`Drawing.start` hands the forked processes the jobs that can be drawn already (the
report's figures of the runs, while its robustness and fairness studies run here) and returns
at once; :meth:`Drawing.finish` draws here the jobs that came later and those the processes
have not begun, and waits for the rest. :func:`render` is both at once.

The forked processes inherit their jobs (:data:`_JOBS`, set before they fork) instead of
receiving them pickled: the runs' time series are large. They run no numba code, so they may
be forked after this process has used numba's thread pool.
"""

from __future__ import annotations

import contextlib
import functools
import inspect
import multiprocessing
import os
import sys
import threading
from pathlib import Path

from .. import plotting

__all__ = ["Drawing", "render", "draw_order", "DRAW_COST", "default_workers", "shared_mathtext_cache"]


#: Jobs of the forked processes (set by :meth:`Drawing.start` before the pool forks, so the
#: children inherit them instead of receiving them pickled).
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


def _draw_job(job, figdir) -> str:
    name, func_name, args, kwargs = job
    getattr(plotting, func_name)(*args, path=Path(figdir) / name, **kwargs)
    return name


def _draw(i: int, figdir) -> str:
    """Job ``i`` of :data:`_JOBS` (what a forked process is asked to draw)."""
    return _draw_job(_JOBS[i], figdir)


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
    block raises, and the mathtext cache is shared meanwhile (:func:`shared_mathtext_cache`)."""

    def __init__(self, figdir, *, workers: int | None = None, progress: bool = False):
        if workers is None:
            workers = default_workers()
        elif workers > 1 and _plot_functions_replaced():
            workers = 1
        self.figdir, self.workers, self.progress = Path(figdir), workers, progress
        self.figdir.mkdir(parents=True, exist_ok=True)
        self.futures: dict = {}  # name -> Future of a job handed to the forked processes
        self.pool = None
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
        if self.pool is not None:
            self.pool.shutdown(wait=True, cancel_futures=True)
            self.pool = None

    def _drawn(self, name: str) -> None:
        with self._lock:
            self.done += 1
            if self.progress:
                print(f"figure {self.done}/{self.total}: {name}", file=sys.stderr, flush=True)

    def start(self, jobs: list) -> None:
        """Hand ``jobs`` to the forked processes, which draw them the costliest first
        (:func:`draw_order`) while this process goes on; nothing with one worker (then
        :meth:`finish` draws them). Once per Drawing."""
        global _JOBS
        if self.workers <= 1 or not jobs or self.pool is not None or self.futures:
            return
        from concurrent.futures import ProcessPoolExecutor

        with self._lock:
            self.total = len(jobs)
        _JOBS = list(jobs)
        try:
            self.pool = ProcessPoolExecutor(max_workers=min(self.workers - 1, len(jobs)),
                                            mp_context=multiprocessing.get_context("fork"))
            for i in draw_order(jobs):  # the processes fork at the first submit (fork start method)
                name = jobs[i][0]
                self.futures[name] = f = self.pool.submit(_draw, i, self.figdir)
                f.add_done_callback(lambda f, name=name: None if f.cancelled() or f.exception() else self._drawn(name))
        except OSError:  # no process could be started: finish draws them here
            self.close()
            self.futures = {}
        finally:
            _JOBS = []

    def finish(self, jobs: list) -> list[str]:
        """Draw ``jobs`` (every one, those handed to :meth:`start` included): here, those not
        handed over (the costliest first), then those handed over that no process has begun
        (the cheapest first); wait for the others. Returns the names in the order of
        ``jobs``."""
        with self._lock:
            self.total = max(self.total, len(jobs))
        by_name = {j[0]: j for j in jobs}
        for i in draw_order(jobs):
            if jobs[i][0] not in self.futures:
                self._drawn(_draw_job(jobs[i], self.figdir))
        for name in reversed(list(self.futures)):
            if name in by_name and self.futures[name].cancel():
                self._drawn(_draw_job(by_name[name], self.figdir))
        for f in self.futures.values():
            if not f.cancelled():
                f.result()
        self.close()
        return [j[0] for j in jobs]


def render(jobs: list, figdir, *, workers: int | None = None, progress: bool = False) -> list[str]:
    """Draw ``jobs`` into ``figdir`` with a :class:`Drawing` of ``workers`` processes and
    ``progress``; returns the names in job order."""
    with Drawing(figdir, workers=workers, progress=progress) as drawing:
        drawing.start(jobs)
        return drawing.finish(jobs)
