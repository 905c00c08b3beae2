"""Compile the closed loop ahead of its use, so that another process can do it.

numba compiles :func:`~hydroservo.simulation.kernel.run_many` once per (controller, plant
model) and keeps it in its on-disk cache; a process that later needs the same loop loads
it from there (milliseconds) instead of compiling it (seconds). A cold ``hydroservo reproduce``
uses that: a second process compiles the loops the report needs later (:func:`warm_loops`)
while the first compiles and runs the first ones (:func:`hydroservo.experiments.studies.reproduction.run_studies`).
"""

from __future__ import annotations

__all__ = ["warm_loops", "cached_loops"]


def warm_loops(variants) -> int:
    """Compile (or load from numba's cache) the loop of each ``(controller, plant)``: one
    two-sample metrics-only :func:`~hydroservo.simulate_batch` call of sine2 on one thread each,
    whose array types are those of any run of that controller and plant model (series or
    metrics only: one compiled loop serves both). Returns how many."""
    from .batch import simulate_batch
    from .settings import PAPER_DT

    n = 0
    for controller, plant in variants:
        simulate_batch(plant, controller, "sine2", duration=2 * PAPER_DT, keep="metrics", threads=1)
        n += 1
    return n


def cached_loops() -> int:
    """How many compiled versions of the loop numba's on-disk cache holds (0 where it cannot be
    read): a cold cache holds none."""
    from .kernel import run_many

    try:
        return len(run_many._cache._cache_file._load_index())
    except Exception:  # numba's cache internals: any failure reads as "nothing cached"
        return 0
