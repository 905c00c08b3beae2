"""Time one 20 s closed-loop run (40 000 samples at Ts = 0.5 ms) per controller.

Run: python3 benchmarks/closed_loop.py [--repeats N]

Prints the median wall time of ``hydroservo.simulate`` (validation, input grids, kernel and
result shaping) and of the compiled kernel alone, after a warm-up call that compiles.
Benchmarks, not tests: the machine is shared and noisy, so compare medians of one run only.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

import hydroservo as hs
from hydroservo.simulator import closed_loop_kernel


def median_time(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=21)
    args = ap.parse_args()
    plant = hs.PlantParams()
    ref = hs.reference("sine1")
    n = 40_000
    dt = 5e-4
    t = np.arange(n + 1) * dt
    x_ref = ref.evaluate(t)
    grid = np.zeros(2 * n + 1)
    flow = plant.flow_per_lumped_disturbance * 2.0 * np.sin(np.arange(2 * n + 1) * dt / 2)
    zeros = np.zeros(n + 1)
    print(f"20 s closed loop, {n} samples, median of {args.repeats}")
    print(f"{'controller':<10} {'simulate() [ms]':>16} {'kernel [ms]':>12} {'µs/sample':>10}")
    for ctrl in (hs.FOFA(), hs.LOFC(), hs.PID()):
        hs.simulate(plant, ctrl, ref, 20.0)  # compile
        cp, p = ctrl.to_array(), plant.to_array()

        def kernel():
            closed_loop_kernel(ctrl.kind, cp, p, np.zeros(3), x_ref, grid, flow, zeros, zeros, dt, 1, 10.0)

        full = median_time(lambda: hs.simulate(plant, ctrl, ref, 20.0), args.repeats)
        kern = median_time(kernel, args.repeats)
        print(f"{ctrl.name:<10} {1e3 * full:>16.2f} {1e3 * kern:>12.2f} {1e6 * kern / n:>10.3f}")


if __name__ == "__main__":
    main()
