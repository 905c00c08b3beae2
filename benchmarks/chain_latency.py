"""Latency of the operations on a FOFA sample's dependent chain, on this machine.

``PYTHONPATH=src python3 benchmarks/chain_latency.py``

Each figure is one operation in a chain where every result feeds the next (so the time is its
latency, not its throughput), compiled by numba as the package's kernels are, the median of
several timed loops of 10^7 operations, minus the same loop's chain of adds alone (the
add's own latency is then the add chain's time per step). The operations are those the sample's
chain runs through (docs/performance.md, "How the loop is compiled, and where the time goes"):
the square roots of the valve flow and of the observer's |e|^(3/4) and |s|^(1/2), the |x|^(2/3)
of eq. (16), the control law's division, and the multiply-add steps between them; and the
|x|^(2/3) of ``arithmetic="fast"`` (:func:`hydroservo.fast_functions.two_thirds_power`), compiled
with the fast loop's flags.
"""

from __future__ import annotations

import math
import statistics
import time

from numba import njit

from hydroservo.fast_functions import two_thirds_power
from hydroservo.simulation.dispatch import arithmetic_options

N = 10_000_000


@njit(cache=False)
def _adds(x, n):
    for _ in range(n):
        x = x + 1e-9
    return x


@njit(cache=False)
def _muls(x, n):
    for _ in range(n):
        x = x * 1.0000000001
    return x


@njit(cache=False)
def _sqrts(x, n):
    for _ in range(n):
        x = math.sqrt(x + 1e-9)  # stays near 1: sqrt's full latency, no denormals
    return x


@njit(cache=False)
def _divs(x, n):
    for _ in range(n):
        x = 1.0 / (x + 1e-9)
    return x


@njit(cache=False)
def _pows(x, n):
    for _ in range(n):
        x = abs(x + 1e-9) ** (2.0 / 3.0)  # the form of eq. (16)'s |x|^(2/3)
    return x


_fast_power = njit(**arithmetic_options(True))(two_thirds_power.py_func)  # as the fast loop compiles it


@njit(cache=False, **arithmetic_options(True))
def _fast_pows(x, n):
    for _ in range(n):
        x = _fast_power(abs(x + 1e-9))
    return x


@njit(cache=False)
def _exps(x, n):
    for _ in range(n):
        x = math.exp(-(x + 1e-9))
    return x


def _ns_per_step(fn, repeats: int = 7) -> float:
    fn(1.0, 10)  # compile
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn(1.0, N)
        times.append(time.perf_counter() - t0)
    return 1e9 * statistics.median(times) / N


def measure() -> dict[str, float]:
    """ns per step of each chain; the others minus the add chain (each step has one add)."""
    add = _ns_per_step(_adds)
    out = {"add": add, "mul": _ns_per_step(_muls)}
    for name, fn in (("sqrt", _sqrts), ("div", _divs), ("pow(|x|, 2/3)", _pows), ("exp", _exps),
                     ("fast |x|^(2/3)", _fast_pows)):
        out[name] = _ns_per_step(fn) - add
    return out


def main() -> None:
    print(f"latency of one operation in a dependent chain (numba, median of 7 loops of {N:,}), ns:")
    for name, ns in measure().items():
        print(f"  {name:<14} {ns:6.2f}")


if __name__ == "__main__":
    main()
