"""The processes a report starts beside its studies (:func:`start_beside`): with a cold numba
cache one that compiles the report's later loops, and one that computes the analyses that run no
simulation and the printed PID's 1 µs run (:func:`~.analyses.beside_simulations`).
:func:`~.reproduction.run_studies` starts them, or takes them from its caller
(:func:`hydroservo.report.reproduce` starts them before it imports the plotting stack)."""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass

from ... import registry
from ...simulation.warm import cached_loops, warm_loops
from .analyses import beside_simulations
from .beside import Beside
from .loops import later_loops

__all__ = ["Started", "start_beside", "announce"]


def announce(text: str, quick: bool, progress: bool) -> float:
    """Print ``text`` as a progress line on stderr (with "(quick)" in a quick report) where
    ``progress``; returns the time it began (``time.perf_counter``)."""
    if progress:
        print(f"{text}{' (quick)' if quick else ''} ...", file=sys.stderr, flush=True)
    return time.perf_counter()


@dataclass(frozen=True)
class Started:
    """The processes :func:`start_beside` started: the compile-ahead one (``warm``, with a cold
    cache; else None) and the one computing :func:`beside_simulations` (``side``), whether the
    printed PID's 1 µs runs are left to this process (``pid_here``), and what ``side`` computes
    (``side_what``, for the progress lines)."""

    warm: Beside | None
    side: Beside
    pid_here: bool
    side_what: str


def start_beside(*, duration_scale: float = 1.0, progress: bool = False, concurrent: bool | None = None) -> Started:
    """Start what :func:`~.reproduction.run_studies` computes beside its simulations (``concurrent``, None: where
    there are 2 or more CPUs): with a cold numba cache a process compiling the report's later
    loops, and the process of :func:`beside_simulations`. Called by ``run_studies``, or by
    its caller first (``run_studies(started=...)``): :func:`hydroservo.report.reproduce` starts
    them before it imports the plotting stack, so that the second process computes while this
    one imports (about a second: neither process needs the other's imports)."""
    import functools
    import os

    from . import fairness

    quick = duration_scale < 1.0
    if concurrent is None:
        concurrent = (os.cpu_count() or 1) >= 2
    later = later_loops()
    warm = None
    if concurrent and cached_loops() < len(later):  # a cold cache: a second process compiles these
        announce(f"compiling {len(later)} of the report's loops in a second process", quick, progress)
        warm = Beside(functools.partial(warm_loops, [(registry.controller_entry(c).make(), p) for c, p in later]))
    # the printed PID's 1 µs run goes beside the other simulations, except with a cold cache: its
    # loop is one of the FIRST_LOOPS this process compiles, so it runs here first
    pid_here = not quick and warm is not None
    side_what = ("PID stability, loop margins, the printed PID's continuous-time analysis"
                 + ("" if quick or pid_here else f" and its run at Ts = 1 µs on {', '.join(fairness.PID_SIMULATED_CASES)}"))
    announce(side_what + (" (in a second process)" if concurrent else ""), quick, progress)
    side = Beside(functools.partial(beside_simulations, quick, pid_runs=not (quick or pid_here)), enabled=concurrent)
    return Started(warm, side, pid_here, side_what)
