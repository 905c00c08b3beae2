"""How much memory a call will take, checked before anything is allocated.

A run's cost grows with its number of samples n: the evaluated reference (n × 4 floats, one
per distinct reference), the disturbance tables on the half-sub-step grid (2·n·substeps floats
each; the package's analytic references and sine tables are evaluated slice by slice, so
neither the time grids nor the temporaries of their evaluation are ever full-size), and, when time series are kept, the logs (rows × (plant states + logged controller
states + 4) floats per run) and what the result derives from them. :func:`check_memory` compares
that estimate with the memory this machine has available and refuses, with the figures and the
ways out, a call that would take more than :data:`SAFE_SHARE` of it, so that a run never fills
the machine and gets killed without a word. A long metrics-only call of the package's analytic
references and sine inputs, noise-free, is computed segment by segment
(:data:`hydroservo.simulation.inputs.STREAM_SAMPLES`): its estimate is one segment's.
"""

from __future__ import annotations

import os

from ..errors import ParameterError

__all__ = ["MemoryBudgetError", "SAFE_SHARE", "available_bytes", "estimate_bytes", "check_memory", "gigabytes"]

#: Share of the available memory a single call may plan to use.
SAFE_SHARE = 0.5
#: A call estimated at no more than this [bytes] is not checked: reading what the machine has
#: available costs tens of microseconds, a short run's whole cost, and a machine on which such a
#: call is past the safe share could not run Python either.
SMALL_CALL = 16 * 2**20
_FLOAT = 8


class MemoryBudgetError(ParameterError):
    """A call would need more memory than it may take (a ValueError: the inputs ask too much).

    Besides the message, it carries the figures: ``estimate`` and ``available`` [bytes],
    ``samples`` (per run), ``dt`` [s] and ``keep_series`` (whether time series were to be
    kept), so that a caller with other ways out (a command's flags) can name them."""

    def __init__(self, allowed: str, *, estimate: int, available: int, samples: int, dt: float, keep_series: bool):
        self.estimate, self.available, self.samples, self.dt, self.keep_series = (estimate, available, samples, dt,
                                                                                  keep_series)
        super().__init__("duration", samples * dt, allowed)

    def __reduce__(self):
        return _memory_budget_error, (self.allowed, self.estimate, self.available, self.samples, self.dt,
                                      self.keep_series)


def _memory_budget_error(allowed, estimate, available, samples, dt, keep_series) -> MemoryBudgetError:
    """A :class:`MemoryBudgetError` from its pickled fields."""
    return MemoryBudgetError(allowed, estimate=estimate, available=available, samples=samples, dt=dt,
                             keep_series=keep_series)


def available_bytes() -> int | None:
    """Memory available to this process now [bytes] (Linux: MemAvailable), or None if unknown."""
    try:
        with open("/proc/meminfo", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return int(os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError, AttributeError):  # pragma: no cover - not POSIX
        return None


def estimate_bytes(n: int, nsub: int, *, n_refs: int, n_tables: int, runs_kept: int, rows: int, width: int) -> int:
    """Bytes a call of ``n`` samples allocates: references, input tables and kept logs
    (``width`` floats per logged row: states, logged controller states and the scalar series;
    the result built from them roughly doubles it). Several references are stacked into one
    array (a copy); one is used as it is. ``n_tables`` counts a force and a flow table per
    distinct disturbance, which also covers the time grid a user's callable is evaluated on."""
    grid = 2 * max(n - 1, 0) * nsub + 1  # the tables' time grid: one table per input
    refs = 4 * n * (n_refs if n_refs <= 1 else 2 * n_refs)
    return _FLOAT * (refs + n_tables * grid + 2 * runs_kept * rows * width)


def gigabytes(x: float) -> str:
    """``x`` bytes as ``"1.23 GB"``."""
    return f"{x / 1e9:.3g} GB"


def check_memory(estimate: int, *, n: int, dt: float, keep_series: bool, available: int | None = None) -> None:
    """Raise :class:`MemoryBudgetError` when ``estimate`` exceeds :data:`SAFE_SHARE` of the
    available memory, naming the estimate and the ways out (a call of at most
    :data:`SMALL_CALL` bytes passes without reading the available memory)."""
    if available is None and estimate <= SMALL_CALL:
        return
    avail = available_bytes() if available is None else available
    if avail is None or estimate <= SAFE_SHARE * avail:
        return
    ways = ("keep='metrics' (simulate_batch), decimate=N, or a shorter duration" if keep_series
            else "a shorter duration, or several shorter runs")
    raise MemoryBudgetError(
        f"what this machine can hold: {n - 1} samples at dt = {dt:g} s need about {gigabytes(estimate)}, more than "
        f"{SAFE_SHARE:.0%} of the {gigabytes(avail)} available; use {ways}",
        estimate=estimate, available=avail, samples=n - 1, dt=dt, keep_series=keep_series)
