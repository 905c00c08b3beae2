"""Does a batch get faster when its runs advance in lock-step? An experiment, not a code path.

Run: ``PYTHONPATH=src python3 benchmarks/lockstep.py [--controller FOFA] [--repeats 15]``

Issue 15 asks to try a lock-step over runs, where the compiler could vectorise it. The package's
batch loop (:func:`hydroservo.simulation.kernel.run_many`) runs one run after another, each a
chain of dependent operations (docs/performance.md, "How the loop is compiled"). This script
times, on the inputs of one ``simulate_batch`` call (sine2, 20 s, noise-free, metrics only,
1 thread), the package's loop against two loops that advance several runs per sample with the
*same* kernels (the dispatch's inlined clones: no equation is written again here):

* ``interleaved``: two runs per sample, each with its state on the loop's stack as in
  :func:`~hydroservo.simulation.kernel.run_one`, run A's sample and then run B's. Out-of-order
  execution could overlap the two independent chains.
* ``lock-step``: four runs per sample, their states rows of heap arrays, each step of the sample
  (measure, control, summarise, integrate) a loop over the four runs, which LLVM's loop
  vectoriser could turn into vector instructions.

It prints ns per run-sample for each, whether the accumulated metrics are those of the package's
loop bit for bit, and how many 4-wide double-precision vector operations LLVM emitted in the
lock-step loop. The loops keep what the experiment needs (metrics, the status checks that end a
run) and leave out what it does not (logs, noise, streamed segments).
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np
from numba import njit

import hydroservo as hs
from hydroservo import status as st
from hydroservo.outcomes.summary import N_ACC, accumulate, reset
from hydroservo.simulation import groups, kernel
from hydroservo.simulation.dispatch import (controller_init, controller_step, controller_theta_slots, plant_check,
                                            plant_outputs, plant_sample)
from hydroservo.simulation.stack import borrowed, local_params, local_state, local_zeros

LANES = 4


@njit
def interleaved(ctag, cp_a, cp_b, ptag, pp_a, pp_b, x0_a, x0_b, ref, ft, fs, wt, ws, dt, nsub, position_limit,
                bound, steady_from, sat, floor, acc_a, acc_b, n_total):
    """Two runs, one sample of A then one of B; state on the stack. Returns the samples done."""
    n = ref.shape[0]
    cp_a, cp_b = local_params(ctag, cp_a), local_params(ctag, cp_b)
    pp_a, pp_b = local_params(ptag, pp_a), local_params(ptag, pp_b)
    ft, wt = borrowed(ft), borrowed(wt)
    c_a, c_b = local_state(ctag), local_state(ctag)
    x_a, x_b = local_state(ptag), local_state(ptag)
    for i in range(x_a.shape[0]):
        x_a[i] = x0_a[i]
        x_b[i] = x0_b[i]
    a_a, a_b = local_zeros(N_ACC), local_zeros(N_ACC)
    reset(a_a)
    reset(a_b)
    t1, t2, t3 = controller_theta_slots(ctag)
    has_theta = t1 >= 0
    up_a = up_b = 0.0
    done = n
    for k in range(n):
        y_a, p_a = plant_outputs(ptag, x_a)
        y_b, p_b = plant_outputs(ptag, x_b)
        if k == 0:
            controller_init(ctag, c_a, cp_a, y_a)
            controller_init(ctag, c_b, cp_b, y_b)
        th_a = (c_a[t1], c_a[t2], c_a[t3]) if has_theta else (0.0, 0.0, 0.0)
        th_b = (c_b[t1], c_b[t2], c_b[t3]) if has_theta else (0.0, 0.0, 0.0)
        u_a, aux_a, _, s_a = controller_step(ctag, c_a, cp_a, y_a, p_a, ref[k, 0], ref[k, 1], ref[k, 2], ref[k, 3], dt)
        u_b, aux_b, _, s_b = controller_step(ctag, c_b, cp_b, y_b, p_b, ref[k, 0], ref[k, 1], ref[k, 2], ref[k, 3], dt)
        if s_a != st.OK or s_b != st.OK or not (math.isfinite(u_a) and math.isfinite(aux_a)
                                                and math.isfinite(u_b) and math.isfinite(aux_b)):
            done = k
            break
        e_a, e_b = x_a[0] - ref[k, 0], x_b[0] - ref[k, 0]
        accumulate(a_a, k, e_a, u_a, up_a, k >= steady_from, sat, has_theta, th_a[0], th_a[1], th_a[2], floor)
        accumulate(a_b, k, e_b, u_b, up_b, k >= steady_from, sat, has_theta, th_b[0], th_b[1], th_b[2], floor)
        if abs(e_a) > bound or abs(e_b) > bound or k == n_total - 1:
            done = k + 1
            break
        up_a, up_b = u_a, u_b
        if (plant_sample(ptag, x_a, u_a, k, nsub, dt, ft, fs, wt, ws, pp_a) != st.OK
                or plant_sample(ptag, x_b, u_b, k, nsub, dt, ft, fs, wt, ws, pp_b) != st.OK
                or plant_check(ptag, x_a, position_limit) != st.OK or plant_check(ptag, x_b, position_limit) != st.OK):
            done = k + 1
            break
    for i in range(N_ACC):
        acc_a[i] = a_a[i]
        acc_b[i] = a_b[i]
    return done


@njit
def lockstep(ctag, cps, ptag, pps, x0s, ref, ft, fs, wt, ws, dt, nsub, position_limit, bound, steady_from, sat,
             floor, accs, n_total, state_size):
    """:data:`LANES` runs, each step of a sample a loop over them; state in heap rows."""
    n = ref.shape[0]
    ctrl = np.zeros((LANES, state_size))
    x = np.empty((LANES, x0s.shape[1]))
    for g in range(LANES):
        for i in range(x0s.shape[1]):
            x[g, i] = x0s[g, i]
        reset(accs[g])
    u = np.zeros(LANES)
    u_prev = np.zeros(LANES)
    y = np.zeros(LANES)
    p = np.zeros(LANES)
    t1, t2, t3 = controller_theta_slots(ctag)
    has_theta = t1 >= 0
    done = n
    for k in range(n):
        for g in range(LANES):
            y[g], p[g] = plant_outputs(ptag, x[g])
        if k == 0:
            for g in range(LANES):
                controller_init(ctag, ctrl[g], cps[g], y[g])
        stop = False
        for g in range(LANES):
            th1, th2, th3 = (ctrl[g, t1], ctrl[g, t2], ctrl[g, t3]) if has_theta else (0.0, 0.0, 0.0)
            ug, aux, _, code = controller_step(ctag, ctrl[g], cps[g], y[g], p[g], ref[k, 0], ref[k, 1], ref[k, 2],
                                               ref[k, 3], dt)
            stop = stop or code != st.OK or not (math.isfinite(ug) and math.isfinite(aux))
            u[g] = ug
            e = x[g, 0] - ref[k, 0]
            accumulate(accs[g], k, e, ug, u_prev[g], k >= steady_from, sat, has_theta, th1, th2, th3, floor)
            stop = stop or abs(e) > bound
        if stop or k == n_total - 1:
            done = k + 1
            break
        for g in range(LANES):
            u_prev[g] = u[g]
            code = plant_sample(ptag, x[g], u[g], k, nsub, dt, ft, fs, wt, ws, pps[g])
            stop = stop or code != st.OK or plant_check(ptag, x[g], position_limit) != st.OK
        if stop:
            done = k + 1
            break
    return done


def _captured_call(controller, runs: int):
    """The arguments of the package's loop for ``runs`` runs of ``controller`` (sine2, 20 s,
    noise-free, metrics only), copied before the loop changes them."""
    seen = {}
    original = groups.run_threaded

    def spy(loop, args, threads):
        seen["args"] = tuple(a.copy() if isinstance(a, np.ndarray) else a for a in args)
        seen["loop"] = loop
        return original(loop, args, threads)

    groups.run_threaded = spy
    try:
        hs.simulate_batch(hs.PlantParams(), controller, "sine2", keep="metrics", seeds=range(runs), threads=1)
    finally:
        groups.run_threaded = original
    return seen["loop"], seen["args"]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--controller", default="FOFA", help="FOFA, LOFC or PID (default FOFA)")
    ap.add_argument("--repeats", type=int, default=15)
    args = ap.parse_args(argv)
    controller = getattr(hs, args.controller)()
    loop, call = _captured_call(controller, LANES)
    a = dict(zip(kernel._PARAMS, call))
    if a["refs"].shape[0] != 1 or np.any(a["noise_y"]) or np.any(a["noise_p"]) or a["k0"] != 0:
        raise SystemExit("expected one reference, no noise and one segment")
    ref = a["refs"][0]
    ft, wt = a["force_tabs"][a["force_index"][0]], a["flow_tabs"][a["flow_index"][0]]
    fs, ws = a["force_scale"][0], a["flow_scale"][0]
    shared = (a["dt"], a["nsub"], a["position_limit"], a["tracking_bounds"][0], a["steady_from"], a["sat_levels"][0],
              a["th1_floors"][0])
    state_size = a["carries"].shape[1] - 1
    n_total = a["n_total"]

    def package():
        fresh = tuple(x.copy() if isinstance(x, np.ndarray) else x for x in call)
        loop(*fresh)
        return fresh[kernel._PARAMS.index("accs")]

    acc_pair = np.zeros((LANES, N_ACC))

    def pairs():
        for j in range(0, LANES, 2):
            interleaved(a["ctag"], a["cps"][j], a["cps"][j + 1], a["ptag"], a["pps"][j], a["pps"][j + 1],
                        a["x0s"][j].copy(), a["x0s"][j + 1].copy(), ref, ft, fs, wt, ws, *shared,
                        acc_pair[j], acc_pair[j + 1], n_total)
        return acc_pair

    acc_lock = np.zeros((LANES, N_ACC))

    def lanes():
        lockstep(a["ctag"], a["cps"], a["ptag"], a["pps"], a["x0s"].copy(), ref, ft, fs, wt, ws, *shared, acc_lock,
                 n_total, state_size)
        return acc_lock

    variants = {"package loop (one run after another)": package, "interleaved (2 runs per sample)": pairs,
                f"lock-step ({LANES} runs, heap state)": lanes}
    reference_acc = package()
    same = {name: bool(np.array_equal(f(), reference_acc, equal_nan=True)) for name, f in variants.items()}
    times = {name: [] for name in variants}
    for _ in range(args.repeats):  # alternating, so that a change of the machine's speed hits every variant
        for name, f in variants.items():
            t0 = time.perf_counter()
            f()
            times[name].append(time.perf_counter() - t0)
    samples = LANES * n_total
    base = float(np.median(times["package loop (one run after another)"]))
    ir = lockstep.inspect_llvm(lockstep.signatures[0])
    print(f"{args.controller}, sine2 20 s, {LANES} runs, metrics only, 1 thread; median of {args.repeats}")
    for name in variants:
        med = float(np.median(times[name]))
        print(f"  {name:40s} {med / samples * 1e9:7.1f} ns/run-sample  {med / base:5.2f}x  "
              f"metrics bit for bit: {same[name]}")
    print(f"  4-wide double vector operations in the lock-step loop's LLVM IR: {ir.count('<4 x double>')} "
          f"(8-wide: {ir.count('<8 x double>')})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
