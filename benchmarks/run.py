"""hydroservo's benchmark suite (issue 5, item 7): one command, a printed table and a JSON file.

Run::

    PYTHONPATH=src python3 benchmarks/run.py [--quick] [--out benchmarks/results.json] [--page docs/performance.md]

What is measured, all in this one process unless said otherwise (medians after compilation; the
machine this project runs on is shared and noisy, so medians and ratios are what to read):

1. **ns per closed-loop sample**, FOFA, LOFC and PID, single thread (``numba.set_num_threads(1)``),
   sine2 for its default 20 s at Ts = 0.5 ms, noise-free, d = 2 sin t:
   *metrics-only* = ``hs.simulate_batch(plant, ctrl, "sine2", keep="metrics", seeds=range(R),
   threads=1)`` over R runs, the whole call divided by R × duration/Ts; *full logs* = the whole
   ``hs.simulate(plant, ctrl, "sine2")`` call divided by duration/Ts.
   Then the same FOFA loop written in C (``c_loop.py``): its accumulator compared with the
   package's bit for bit, and the two timed in alternating rounds, paired.
2. **The same closed loops as a user writes them** (``reference_loops.py``): a plain NumPy
   per-sample loop and python-control (discrete ``nlsys`` + ``interconnect`` +
   ``input_output_response``), on the same inputs and durations as a ``hs.simulate`` call timed
   beside them; the ratio is their ns/sample over ours on that same call, and the agreement is
   max |Δy| [m] and max |Δu| [V] between the two trajectories.
3. **Batch throughput**: the whole ``simulate_batch`` call for 1, 10, 100, 1,000 and 10,000 runs
   (``--quick``: up to 1,000) of 2 s of sine2 with FOFA (noise-free, default plant), on 1 and 2
   threads, and the 1 → 2 thread scaling at the largest batch; the issue's example, 1,000 runs
   of a 20 s case (β_e swept over 1.4e8 … 2.6e8 Pa, seeds 0 … 999, 1 µm noise) on 2 threads; and
   cost against duration (5, 20, 80 s of sine2, FOFA, 4 runs, 1 thread) as ns/sample at each.
4. **Start-up**, in fresh subprocesses: compile time (first ``simulate`` call of each controller
   with an empty numba cache, minus a warm call in the same process; then the same with the cache
   that run filled: the cache-load time), and ``hydroservo reproduce --out TMP --quiet`` cold
   (``NUMBA_CACHE_DIR`` an empty temporary folder) and warm (a second run on that folder), with
   its peak resident memory (:data:`REPRODUCE_PROBE`): three such pairs (``--quick``: one), the
   median of each kind quoted, every run's time kept in the JSON (a single run of a report that
   keeps both cores busy moved by a second or more with the machine's load).
5. **Peak memory** of a 10,000-run metrics-only batch of the 2 s case (2 threads) in a fresh
   subprocess, after a warm-up call: the resident memory (RSS: everything, NumPy, Python objects,
   numba's own) just before the batch, and its high-water mark during it (``VmHWM`` of
   /proc/self/status, reset to the current RSS just before the batch by writing 5 to
   /proc/self/clear_refs); then, in a second identical batch, ``tracemalloc``'s peak (the Python
   heap, NumPy arrays included, which NumPy reports to tracemalloc). ``ru_maxrss`` is recorded too,
   but it is not the batch's figure: on Linux it keeps the high-water mark of the memory the
   process had before ``exec``, which for a child of this benchmark is the parent's (vfork), and it
   cannot be reset.

A "sample" is one period Ts of one run: a run of duration D has D/Ts of them.
The Markdown of the performance page (docs/performance.md) comes from the JSON (``readme_table.py``);
``--page docs/performance.md`` rewrites its marker-delimited block in place.
"""

from __future__ import annotations

import argparse
import gc
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import textwrap
import time
from datetime import datetime, timezone
from pathlib import Path

import numba
import numpy as np

import hydroservo as hs
from hydroservo import registry

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))
import readme_table  # noqa: E402
import reference_loops as rl  # noqa: E402

DT = 5e-4
REFERENCE = "sine2"
SHORT = 2.0  # [s] the batch-throughput case
CONTROLLERS = ("fofa", "lofc", "pid")


# --------------------------------------------------------------------------- helpers


_CPU: list[float] = []  # process CPU time of each call of the last ``timed``


def timed(fn, repeats: int) -> tuple[float, list[float], object]:
    """(median wall time [s], all times, last result) of ``repeats`` calls of ``fn``; the process
    CPU time of each call is left in ``_CPU`` (on a shared machine it shows how much of the wall
    time was spent waiting for a core).

    As :mod:`timeit` times: one garbage collection before the repeats and the cyclic collector
    off during them (a collection inside a call would add its pause to that call alone). Until
    2026-12-24 a full collection ran before *each* call instead; walking the whole heap left the
    caches cold for the call after it, which made a short call look up to twice as slow as it is
    in a loop (the 1 s FOFA ``simulate`` of the user-style comparison, the two ways alternating
    in one process: 523-663 against 289-350 ns/sample; 2 s calls within the noise)."""
    times, out = [], None
    _CPU.clear()
    gc.collect()
    enabled = gc.isenabled()
    gc.disable()
    try:
        for _ in range(repeats):
            c0, t0 = time.process_time(), time.perf_counter()
            out = fn()
            times.append(time.perf_counter() - t0)
            _CPU.append(time.process_time() - c0)
    finally:
        if enabled:
            gc.enable()
    return statistics.median(times), times, out


def samples(duration: float) -> int:
    return round(duration / DT)


def log(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def machine() -> dict:
    cpu = None
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    try:
        import control
        control_version = control.__version__
    except ImportError:
        control_version = None
    return {
        "cpu": cpu or platform.processor() or "unknown",
        "cores": os.cpu_count(),
        "numba_threads": numba.config.NUMBA_NUM_THREADS,
        "platform": platform.platform(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "numba": numba.__version__,
        "control": control_version,
        "hydroservo": hs.__version__,
    }


def load_average() -> list[float]:
    try:
        return [round(x, 2) for x in os.getloadavg()]
    except OSError:
        return []


def controller(name: str):
    return registry.controllers()[name].make()


# --------------------------------------------------------------------------- 1. ns per sample


def per_sample(repeats: int, runs: int) -> dict:
    plant = hs.PlantParams()
    duration = hs.reference(REFERENCE).default_duration
    n = samples(duration)
    out = {"reference": REFERENCE, "duration": duration, "dt": DT, "runs_metrics": runs, "repeats": repeats,
           "threads": 1, "controllers": {}}
    for name in CONTROLLERS:
        ctrl = controller(name)
        hs.simulate(plant, ctrl, REFERENCE, 0.01)  # compile, or load numba's cache
        hs.simulate_batch(plant, ctrl, REFERENCE, 0.01, threads=1)
        hs.simulate_batch(plant, ctrl, REFERENCE, 0.01, threads=1, arithmetic="fast")

        def metrics_only(arithmetic):
            return hs.simulate_batch(plant, ctrl, REFERENCE, keep="metrics", seeds=range(runs), threads=1,
                                     arithmetic=arithmetic)

        m, m_all, batch = timed(lambda: metrics_only("exact"), repeats)
        m_cpu = statistics.median(_CPU)
        f, f_all, fast = timed(lambda: metrics_only("fast"), repeats)
        f_cpu = statistics.median(_CPU)
        s, s_all, res = timed(lambda: hs.simulate(plant, ctrl, REFERENCE), repeats)
        s_cpu = statistics.median(_CPU)
        assert bool(np.all(batch.ok)) and bool(np.all(fast.ok)) and res.status == "ok", (name, batch.status, res.status)
        out["controllers"][name] = {
            "display": registry.controllers()[name].display,
            "metrics_ns": 1e9 * m / (runs * n), "metrics_ns_all": [1e9 * t / (runs * n) for t in m_all],
            "simulate_ns": 1e9 * s / n, "simulate_ns_all": [1e9 * t / n for t in s_all],
            "metrics_cpu_ns": 1e9 * m_cpu / (runs * n), "simulate_cpu_ns": 1e9 * s_cpu / n,
            "fast_metrics_ns": 1e9 * f / (runs * n), "fast_metrics_ns_all": [1e9 * t / (runs * n) for t in f_all],
            "fast_metrics_cpu_ns": 1e9 * f_cpu / (runs * n),
        }
        log(f"  {name}: metrics-only {out['controllers'][name]['metrics_ns']:.0f} ns/sample, "
            f"simulate {out['controllers'][name]['simulate_ns']:.0f} ns/sample, "
            f"metrics-only fast {out['controllers'][name]['fast_metrics_ns']:.0f} ns/sample")
    return out


# --------------------------------------------------------------------------- 1b. the same loop in C


def c_loop_part(rounds: int) -> dict:
    """FOFA's exact loop against the same loop in C (``c_loop.py``, ``c/fofa_loop.c``): the two
    accumulators compared bit for bit at -O3 and -O2, then ``rounds`` rounds of C -O3, C -O2 and
    the package, each round's ratios paired (the host's speed drifts between rounds)."""
    import c_loop

    cc = c_loop.compiler()
    if cc is None:
        return {"skipped": "no C compiler on the PATH"}
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        args, acc = c_loop.loop_arguments()
        c_loop.write_inputs(d, args)
        exes = {opt: c_loop.build(d, opt) for opt in ("O3", "O2")}
        same = {opt: not c_loop.differences(acc, c_loop.run_c(exe, d)["acc"]) for opt, exe in exes.items()}
        rows = c_loop.paired_rounds(exes, d, rounds, 11)
    paired = {opt: c_loop.paired_ratio(rows, opt) for opt in exes}
    version = subprocess.run([cc, "--version"], capture_output=True, text=True).stdout.splitlines()[0]
    out = {"compiler": version, "flags": "-march=native -ffp-contract=off", "rounds": rounds, "same_bits": same,
           "rows": rows, "package_ns": statistics.median(r["package"] for r in rows),
           "c_ns": {opt: statistics.median(r[opt] for r in rows) for opt in exes},
           "ratio": {opt: median for opt, (median, _) in paired.items()},
           "ratio_quartiles": {opt: list(quartiles) for opt, (_, quartiles) in paired.items()}}
    log(f"  C loop ({version}): bit for bit {same}; package / C: -O3 {out['ratio']['O3']:.2f}, "
        f"-O2 {out['ratio']['O2']:.2f}")
    return out


# --------------------------------------------------------------------------- 2. user-style loops


def reference_loops(numpy_duration: float, control_duration: float, repeats: int, ours_repeats: int) -> dict:
    plant = hs.PlantParams()
    try:
        import control  # noqa: F401
        have_control = True
    except ImportError:
        have_control = False
    out = {"reference": REFERENCE, "dt": DT, "numpy_duration": numpy_duration,
           "control_duration": control_duration if have_control else None, "repeats": repeats,
           "ours_repeats": ours_repeats, "threads": 1, "controllers": {}}
    for name in CONTROLLERS:
        # FOFA: the user-style loops re-implement law (A14), so both sides run the A14 preset
        ctrl = hs.FOFA.scaled_paper_law() if name == "fofa" else controller(name)
        rl.ours(ctrl, plant, REFERENCE, 0.01, DT)
        row = {}
        loops = [("numpy", rl.numpy_loop, numpy_duration)]
        if have_control:
            loops.append(("control", rl.control_loop, control_duration))
        for label, loop, duration in loops:
            n = samples(duration)
            t_ours, _, res_ours = timed(lambda: rl.ours(ctrl, plant, REFERENCE, duration, DT), ours_repeats)
            t_them, t_all, res_them = timed(lambda: loop(ctrl, plant, REFERENCE, duration, DT), repeats)
            agree = rl.agreement(res_ours, res_them)
            row[label] = {"duration": duration, "ns": 1e9 * t_them / n, "ns_all": [1e9 * t / n for t in t_all],
                          "ours_ns": 1e9 * t_ours / n, "ratio": t_them / t_ours,
                          "max_dy": agree["position"], "max_du": agree["u"]}
            log(f"  {name} {label}: {row[label]['ns']:.0f} ns/sample, ours {row[label]['ours_ns']:.0f}, "
                f"ratio {row[label]['ratio']:.0f}, |Δy| {agree['position']:.1e}, |Δu| {agree['u']:.1e}")
        out["controllers"][name] = row
    return out


# --------------------------------------------------------------------------- 3. batch throughput


def batch_throughput(run_counts: list[int]) -> dict:
    plant, ctrl = hs.PlantParams(), hs.FOFA()
    n = samples(SHORT)
    threads = [1, 2] if numba.config.NUMBA_NUM_THREADS >= 2 else [1]
    hs.simulate_batch(plant, ctrl, REFERENCE, 0.01, seeds=range(4))
    rows = []
    for runs in run_counts:
        repeats = 7 if runs <= 100 else (5 if runs <= 1000 else 3)
        for th in threads:
            t, t_all, b = timed(lambda: hs.simulate_batch(plant, ctrl, REFERENCE, SHORT, seeds=range(runs),
                                                          threads=th), repeats)
            assert bool(np.all(b.ok))
            rows.append({"runs": runs, "threads": th, "wall_s": t, "wall_all": t_all, "repeats": repeats,
                         "cpu_s": statistics.median(_CPU),
                         "runs_per_s": runs / t, "ns_per_sample": 1e9 * t / (runs * n)})
            log(f"  {runs} runs, {th} thread(s): {t:.3f} s, {1e9 * t / (runs * n):.0f} ns/sample")
    scaling = None
    if len(threads) == 2:
        top = max(run_counts)
        t1 = next(r["wall_s"] for r in rows if r["runs"] == top and r["threads"] == 1)
        t2 = next(r["wall_s"] for r in rows if r["runs"] == top and r["threads"] == 2)
        hs.simulate_batch(plant, ctrl, REFERENCE, 0.01, seeds=range(4), arithmetic="fast")
        tf, tf_all, bf = timed(lambda: hs.simulate_batch(plant, ctrl, REFERENCE, SHORT, seeds=range(top), threads=2,
                                                         arithmetic="fast"), 3)
        assert bool(np.all(bf.ok))
        log(f"  {top} runs, 2 threads, fast arithmetic: {tf:.3f} s, {1e9 * tf / (top * n):.0f} ns/sample")
        scaling = {"runs": top, "t1_s": t1, "t2_s": t2, "speedup": t1 / t2,
                   "ns_per_sample_per_thread": 1e9 * t2 * 2 / (top * n),
                   "fast_t2_s": tf, "fast_t2_all": tf_all, "fast_ns_per_sample_per_thread": 1e9 * tf * 2 / (top * n)}
    return {"case": {"controller": "fofa", "reference": REFERENCE, "duration": SHORT, "dt": DT, "noise_std": 0.0,
                     "samples_per_run": n},
            "threads": threads, "rows": rows, "scaling": scaling}


def big_case(repeats: int) -> dict:
    """The issue's example: 1,000 runs of a 20 s case, β_e swept, seeds 0 … 999, 1 µm noise."""
    runs, duration = 1000, 20.0
    th = min(2, numba.config.NUMBA_NUM_THREADS)
    plants = [hs.PlantParams(beta_e=b) for b in np.linspace(1.4e8, 2.6e8, runs)]

    def call(arithmetic):
        return hs.simulate_batch(plants, hs.FOFA(), hs.reference(REFERENCE), duration=duration, dt=DT,
                                 seeds=range(runs), noise_std=1e-6, threads=th, arithmetic=arithmetic)

    hs.simulate_batch(plants[:2], hs.FOFA(), REFERENCE, 0.01, arithmetic="fast")  # compile, or load the cache
    t, t_all, b = timed(lambda: call("exact"), repeats)
    cpu = statistics.median(_CPU)
    tf, tf_all, bf = timed(lambda: call("fast"), repeats)
    log(f"  1,000 runs of 20 s on {th} threads: {t:.2f} s ({int(np.sum(b.ok))} ok); fast arithmetic {tf:.2f} s "
        f"({int(np.sum(bf.ok))} ok)")
    return {"runs": runs, "duration": duration, "threads": th, "noise_std": 1e-6, "wall_s": t, "wall_all": t_all,
            "cpu_s": cpu, "repeats": repeats, "ok": int(np.sum(b.ok)), "ns_per_sample": 1e9 * t / (runs * samples(duration)),
            "fast_wall_s": tf, "fast_wall_all": tf_all, "fast_ok": int(np.sum(bf.ok))}


def duration_scaling(durations: list[float], runs: int, repeats: int) -> dict:
    plant, ctrl = hs.PlantParams(), hs.FOFA()
    rows = []
    for d in durations:
        t, t_all, b = timed(lambda: hs.simulate_batch(plant, ctrl, REFERENCE, d, seeds=range(runs), threads=1),
                            repeats)
        assert bool(np.all(b.ok))
        rows.append({"duration": d, "samples_per_run": samples(d), "wall_s": t, "wall_all": t_all,
                     "cpu_s": statistics.median(_CPU),
                     "ns_per_sample": 1e9 * t / (runs * samples(d))})
        log(f"  {d:g} s: {t:.3f} s, {rows[-1]['ns_per_sample']:.0f} ns/sample")
    ns = [r["ns_per_sample"] for r in rows]
    return {"controller": "fofa", "reference": REFERENCE, "runs": runs, "threads": 1, "repeats": repeats,
            "rows": rows, "spread": max(ns) / min(ns)}


# --------------------------------------------------------------------------- 4. start-up (subprocesses)

COMPILE_PROBE = textwrap.dedent("""
    import json, time
    t0 = time.perf_counter()
    import hydroservo as hs
    from hydroservo import registry
    out = {"import_s": time.perf_counter() - t0, "first_s": {}, "warm_s": {}}
    plant = hs.PlantParams()
    for name in %r:
        ctrl = registry.controllers()[name].make()
        t0 = time.perf_counter(); hs.simulate(plant, ctrl, "sine2", 0.01); t1 = time.perf_counter()
        hs.simulate(plant, ctrl, "sine2", 0.01); t2 = time.perf_counter()
        out["first_s"][name], out["warm_s"][name] = t1 - t0, t2 - t1
    print(json.dumps(out))
""") % (CONTROLLERS,)


def _env(cache_dir: str) -> dict:
    env = dict(os.environ)
    env["NUMBA_CACHE_DIR"] = cache_dir
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT / "src"), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    return env


def _probe(cache_dir: str) -> dict:
    proc = subprocess.run([sys.executable, "-c", COMPILE_PROBE], env=_env(cache_dir), capture_output=True,
                          text=True, check=True, cwd=ROOT)
    return json.loads(proc.stdout.strip().splitlines()[-1])


#: ``hydroservo reproduce --out OUT --quiet`` in this process, then its peak resident memory [bytes]:
#: the larger of this process's own high-water mark (``VmHWM``: of its own address space, unlike
#: ``ru_maxrss``, which keeps the parent's mark across the ``exec``) and the largest figure process
#: it forked and waited for (``RUSAGE_CHILDREN``).
REPRODUCE_PROBE = textwrap.dedent("""
    import json, re, resource, sys
    from hydroservo.cli import main
    code = main(["reproduce", "--out", sys.argv[1], "--quiet"])
    own = 1024 * int(re.search(r"VmHWM:\\s+(\\d+)", open("/proc/self/status").read()).group(1))
    kids = 1024 * resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    print(json.dumps({"code": code, "peak": max(own, kids), "own": own, "children": kids}))
    sys.exit(code)
""")


def startup(with_reproduce: bool, reproduce_repeats: int = 3) -> dict:
    out: dict = {}
    with tempfile.TemporaryDirectory(prefix="hs-bench-cache-") as cache:
        cold = _probe(cache)
        warm = _probe(cache)
    out["compile"] = {
        "controllers": list(CONTROLLERS), "call": "hs.simulate(plant, ctrl, 'sine2', 0.01)",
        "cold_import_s": cold["import_s"], "warm_import_s": warm["import_s"],
        "compile_s": {k: cold["first_s"][k] - cold["warm_s"][k] for k in CONTROLLERS},
        "cache_load_s": {k: warm["first_s"][k] - warm["warm_s"][k] for k in CONTROLLERS},
    }
    out["compile"]["compile_total_s"] = sum(out["compile"]["compile_s"].values())
    out["compile"]["cache_load_total_s"] = sum(out["compile"]["cache_load_s"].values())
    log(f"  compile {out['compile']['compile_total_s']:.1f} s (empty cache), "
        f"cache load {out['compile']['cache_load_total_s']:.2f} s")
    if with_reproduce:
        times: dict = {"cold": [], "warm": []}
        peaks: dict = {"cold": [], "warm": []}
        for _ in range(reproduce_repeats):  # each pair: a fresh cache (cold), then that cache (warm)
            with tempfile.TemporaryDirectory(prefix="hs-bench-cache-") as cache, \
                    tempfile.TemporaryDirectory(prefix="hs-bench-out-") as tmp:
                for label in ("cold", "warm"):
                    t0 = time.perf_counter()
                    proc = subprocess.run([sys.executable, "-c", REPRODUCE_PROBE, str(Path(tmp) / label)],
                                          env=_env(cache), check=True, cwd=ROOT, capture_output=True, text=True)
                    times[label].append(time.perf_counter() - t0)
                    peaks[label].append(json.loads(proc.stdout.strip().splitlines()[-1])["peak"] / 1e6)
                    log(f"  reproduce {label}: {times[label][-1]:.1f} s, peak {peaks[label][-1]:.0f} MB")
        out["reproduce"] = {"command": "python3 -m hydroservo reproduce --out TMP --quiet",
                            "repeats": reproduce_repeats,
                            "cold_s": float(np.median(times["cold"])), "warm_s": float(np.median(times["warm"])),
                            "cold_runs_s": times["cold"], "warm_runs_s": times["warm"],
                            "peak_mb": max(max(peaks["cold"]), max(peaks["warm"])),
                            "peak_cold_mb": max(peaks["cold"]), "peak_warm_mb": max(peaks["warm"])}
    return out


# --------------------------------------------------------------------------- 5. memory (subprocess)

MEMORY_PROBE = textwrap.dedent("""
    import gc, json, re, resource, time, tracemalloc
    import hydroservo as hs
    runs, duration, threads = %d, %r, %d
    plant, ctrl = hs.PlantParams(), hs.FOFA()
    def status():  # this process's resident memory now and its high-water mark, bytes
        text = open("/proc/self/status").read()
        return {k: 1024 * int(re.search(k + r":\\s+(\\d+)", text).group(1)) for k in ("VmRSS", "VmHWM")}
    def maxrss():
        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    def batch():
        return hs.simulate_batch(plant, ctrl, "sine2", duration, seeds=range(runs), threads=threads, keep="metrics")
    hs.simulate_batch(plant, ctrl, "sine2", 0.01, seeds=range(4), threads=threads)  # compile / load the cache
    gc.collect()
    out = {"maxrss_before": maxrss()}
    try:  # reset the high-water mark to the current RSS, so VmHWM afterwards is the batch's own peak
        open("/proc/self/clear_refs", "w").write("5")
        out["hwm_reset"] = True
    except OSError:
        out["hwm_reset"] = False
    out["start"] = status()
    t0 = time.perf_counter(); b = batch(); out["wall_s"] = time.perf_counter() - t0
    out["end"] = status()
    out["maxrss_after"] = maxrss()
    out["ok"] = int(b.ok.sum())
    del b; gc.collect()
    tracemalloc.start(); b = batch(); out["tracemalloc_peak"] = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    print(json.dumps(out))
""")


def memory(runs: int, duration: float) -> dict:
    th = min(2, numba.config.NUMBA_NUM_THREADS)
    env = dict(os.environ)  # the tree's numba cache, filled by this process already: no compile in the probe
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT / "src"), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    proc = subprocess.run([sys.executable, "-c", MEMORY_PROBE % (runs, duration, th)], env=env,
                          capture_output=True, text=True, check=True, cwd=ROOT)
    r = json.loads(proc.stdout.strip().splitlines()[-1])
    mb = 1024 * 1024
    out = {"runs": runs, "duration": duration, "threads": th, "controller": "fofa", "reference": REFERENCE,
           "keep": "metrics", "ok": r["ok"], "wall_s": r["wall_s"], "hwm_reset": r["hwm_reset"],
           "rss_start_mb": r["start"]["VmRSS"] / mb, "hwm_after_mb": r["end"]["VmHWM"] / mb,
           "rss_end_mb": r["end"]["VmRSS"] / mb,
           "maxrss_before_mb": r["maxrss_before"] / mb, "maxrss_after_mb": r["maxrss_after"] / mb,
           "tracemalloc_peak_mb": r["tracemalloc_peak"] / mb}
    # with the mark reset, VmHWM after − VmRSS before is the batch's own peak; without, an upper bound
    out["peak_above_start_mb"] = (r["end"]["VmHWM"] - r["start"]["VmRSS"]) / mb
    out["bytes_per_run"] = (r["end"]["VmHWM"] - r["start"]["VmRSS"]) / runs
    log(f"  peak RSS {out['hwm_after_mb']:.0f} MB ({out['peak_above_start_mb']:.0f} MB above the start), "
        f"tracemalloc peak {out['tracemalloc_peak_mb']:.0f} MB")
    return out


# --------------------------------------------------------------------------- main


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer repeats, batches up to 1,000 runs (about 2 min)")
    ap.add_argument("--out", default=str(HERE / "results.json"), help="JSON output (default benchmarks/results.json)")
    ap.add_argument("--page", "--readme", dest="page", default=None, metavar=readme_table.PAGE,
                    help="rewrite the <!-- benchmarks:start --> … <!-- benchmarks:end --> block of this file "
                         "(--readme: its former name)")
    ap.add_argument("--no-reproduce", action="store_true", help="skip the cold/warm `hydroservo reproduce` runs")
    args = ap.parse_args(argv)
    q = args.quick

    t_start = time.perf_counter()
    res: dict = {"schema": 1, "mode": "quick" if q else "full",
                 "date": datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
                 "machine": machine(), "load_before": load_average()}
    log(f"hydroservo benchmarks ({res['mode']}) on {res['machine']['cpu']}, {res['machine']['cores']} cores, "
        f"load {res['load_before']}")
    all_threads = numba.get_num_threads()
    numba.set_num_threads(1)
    res["load"] = {}
    log("1. ns per closed-loop sample (1 thread)")
    res["load"]["per_sample"] = load_average()
    res["per_sample"] = per_sample(repeats=5 if q else 9, runs=4)
    res["c_loop"] = c_loop_part(rounds=5 if q else 15)
    log("2. python-control and plain NumPy loops (1 thread)")
    res["load"]["reference_loops"] = load_average()
    res["reference_loops"] = reference_loops(numpy_duration=1.0 if q else 2.0, control_duration=0.25 if q else 1.0,
                                             repeats=3, ours_repeats=9 if q else 15)
    numba.set_num_threads(all_threads)
    log("3. batch throughput")
    res["load"]["batch"] = load_average()
    res["batch"] = batch_throughput([1, 10, 100, 1000] if q else [1, 10, 100, 1000, 10_000])
    res["big_case"] = big_case(repeats=1 if q else 3)
    res["duration_scaling"] = duration_scaling([5.0, 20.0, 80.0], runs=4, repeats=3 if q else 5)
    log("4. start-up (subprocesses)")
    res["load"]["startup"] = load_average()
    res["startup"] = startup(with_reproduce=not args.no_reproduce, reproduce_repeats=1 if q else 3)
    log("5. memory (subprocess)")
    res["load"]["memory"] = load_average()
    res["memory"] = memory(runs=10_000, duration=SHORT)
    res["load_after"] = load_average()
    res["total_s"] = time.perf_counter() - t_start
    res["targets"] = readme_table.evaluate_targets(res)

    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(res, indent=1) + "\n")
    print(readme_table.render(res))
    log(f"wrote {out} ({res['total_s']:.0f} s in all)")
    if args.page:
        readme_table.update_page(Path(args.page), res)
        log(f"rewrote the benchmark block of {args.page}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
