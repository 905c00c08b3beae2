"""The package's FOFA loop against the same loop written in C (``benchmarks/c/fofa_loop.c``).

``PYTHONPATH=src python3 benchmarks/c_loop.py [--time] [--opt O2|O3] [--rounds 5]``

Builds the C loop with the machine's C compiler (``cc``, or ``$CC``; ``-march=native
-ffp-contract=off``: IEEE arithmetic in the written order, as numba compiles the exact loop),
hands it the inputs the package's compiled loop receives for one FOFA run on sine2 (20 s, the
default plant and controller, noise-free, metrics only), captured at the loop's one call, and
compares the two accumulators bit for bit. With ``--time`` it then times both side by side,
alternating: the C program's own median over ``--c-repeats`` whole runs, then the package's
``simulate_batch`` call of 4 such runs in this process (the median of 11 after a warm-up), per
sample of one run; ``--rounds`` times each, and the ratio of the two paired by round (the host's
speed drifts between rounds, by a third within minutes on a shared machine). The C loop is a measuring instrument for one case,
not a second implementation: it refuses inputs that take another path (its header says which).

What it answers (docs/performance.md, "How far the loop is from C"): how much of an exact sample
is the arithmetic itself and how much is the code numba and LLVM make of it.
"""

from __future__ import annotations

import argparse
import inspect
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import hydroservo as hs
from hydroservo.outcomes.summary import ACC_NAMES
from hydroservo.simulation import groups, kernel

SOURCE = Path(__file__).with_name("c") / "fofa_loop.c"
CASE = dict(reference="sine2", duration=20.0)
#: The scalars the C program reads from meta.bin, in its order.
META = ("n", "dt", "nsub", "delay", "position_limit", "tracking_bound", "steady_from", "sat_level", "th1_floor",
        "force_scale", "flow_scale", "noise_y", "noise_p", "x0_0", "x0_1", "x0_2", "k0", "n_total", "log_every",
        "n_cp", "n_pp", "n_flow", "n_force", "n_acc")


def compiler() -> str | None:
    """The C compiler to use: ``$CC``, else ``cc``, ``gcc`` or ``clang`` on the PATH; None if none."""
    for name in filter(None, (os.environ.get("CC"), "cc", "gcc", "clang")):
        if shutil.which(name):
            return name
    return None


def package_call(runs: int = 1):
    return hs.simulate_batch(hs.PlantParams(), hs.FOFA(), CASE["reference"], CASE["duration"], keep="metrics",
                             seeds=range(runs), threads=1)


def loop_arguments() -> tuple[dict, np.ndarray]:
    """The arguments of the package's one loop call for the case (``kernel.run_many``'s, by name,
    copied as the loop received them) and the accumulator that call produced."""
    calls = []
    original = groups.run_threaded

    def spy(loop, args, threads):
        calls.append(tuple(a.copy() if isinstance(a, np.ndarray) else a for a in args))
        return original(loop, args, threads)

    groups.run_threaded = spy
    try:
        batch = package_call()
    finally:
        groups.run_threaded = original
    if len(calls) != 1:
        raise RuntimeError(f"expected one loop call, saw {len(calls)}")
    names = list(inspect.signature(kernel.run_many.py_func).parameters)
    return dict(zip(names, calls[0])), batch._raw.acc[0].copy()


def write_inputs(directory: Path, args: dict) -> None:
    """The C program's input files: parameter arrays, reference rows, input tables, scalars."""
    i = 0  # the one run
    meta = dict(n=args["refs"].shape[1], dt=args["dt"], nsub=args["nsub"], delay=args["delays"][i],
                position_limit=args["position_limit"], tracking_bound=args["tracking_bounds"][i],
                steady_from=args["steady_from"], sat_level=args["sat_levels"][i], th1_floor=args["th1_floors"][i],
                force_scale=args["force_scale"][i], flow_scale=args["flow_scale"][i], noise_y=args["noise_y"][i],
                noise_p=args["noise_p"][i], x0_0=args["x0s"][i][0], x0_1=args["x0s"][i][1], x0_2=args["x0s"][i][2],
                k0=args["k0"], n_total=args["n_total"], log_every=args["log_every"], n_cp=args["cps"].shape[1],
                n_pp=args["pps"].shape[1], n_flow=args["flow_tabs"].shape[-1], n_force=args["force_tabs"].shape[-1],
                n_acc=args["accs"].shape[1])
    np.array([float(meta[k]) for k in META]).tofile(directory / "meta.bin")
    arrays = {"cp": args["cps"][i], "pp": args["pps"][i], "ref": args["refs"][args["ref_index"][i]],
              "flow": args["flow_tabs"][args["flow_index"][i]], "force": args["force_tabs"][args["force_index"][i]]}
    for name, arr in arrays.items():
        np.ascontiguousarray(arr, dtype=np.float64).tofile(directory / f"{name}.bin")


def build(directory: Path, opt: str = "O2", extra: tuple[str, ...] = ()) -> Path:
    """Compile the C loop into ``directory`` at ``-{opt}`` with the options ``extra``; returns the executable."""
    cc = compiler()
    if cc is None:
        raise RuntimeError("no C compiler (cc, gcc or clang) on the PATH; set CC")
    exe = directory / "_".join(("fofa_loop", opt, *(e.strip("-").replace("=", "_") for e in extra)))
    subprocess.run([cc, f"-{opt}", "-march=native", "-ffp-contract=off", *extra, str(SOURCE), "-o", str(exe), "-lm"],
                   check=True, capture_output=True, text=True)
    return exe


def run_c(exe: Path, directory: Path, repeats: int = 0) -> dict:
    """The C program's accumulator (by name), n_valid, status and, with ``repeats``, its timing."""
    out = subprocess.run([str(exe), str(repeats), str(directory)], check=True, capture_output=True, text=True).stdout
    res: dict = {"acc": {}}
    for line in out.splitlines():
        f = line.split()
        if f[0] == "ACC":
            res["acc"][f[2]] = float.fromhex(f[3])
        elif f[0] in ("N_VALID", "STATUS"):
            res[f[0].lower()] = int(f[1])
        elif f[0] == "TIMING":
            res["median_ns"] = float(f[f.index("median_ns_per_sample") + 1])
            res["min_ns"] = float(f[f.index("min_ns_per_sample") + 1])
    return res


def differences(package_acc: np.ndarray, c_acc: dict) -> list[str]:
    """The accumulator entries whose bits differ (NaN equals NaN)."""
    def bits(x):
        return np.float64(x).view(np.int64)

    return [name for name, p in zip(ACC_NAMES, package_acc)
            if not (bits(p) == bits(c_acc[name]) or (np.isnan(p) and np.isnan(c_acc[name])))]


def package_ns_per_sample(reps: int = 11, runs: int = 4) -> float:
    """The package's call of ``runs`` runs, the median of ``reps`` after a warm-up, per run-sample."""
    package_call(runs)
    samples = runs * round(CASE["duration"] / hs.RunSettings().dt)
    times = []
    for _ in range(reps):
        t0 = time.perf_counter_ns()
        package_call(runs)
        times.append((time.perf_counter_ns() - t0) / samples)
    return statistics.median(times)


def paired_rounds(exes: dict, directory: Path, rounds: int, repeats: int) -> list[dict]:
    """``rounds`` rounds, alternating: each C build's own median over ``repeats`` runs, then the
    package's (:func:`package_ns_per_sample`); one dict a round, {build: ns, "package": ns}."""
    rows = []
    for _ in range(rounds):
        row = {opt: run_c(exe, directory, repeats)["median_ns"] for opt, exe in exes.items()}
        row["package"] = package_ns_per_sample()
        rows.append(row)
    return rows


def paired_ratio(rows: list[dict], opt: str) -> tuple[float, tuple[float, float]]:
    """The package's time over the C build ``opt``'s, paired by round: the median and the quartiles
    (the host's speed drifts between rounds, so a round's two figures are compared with each other)."""
    ratios = sorted(r["package"] / r[opt] for r in rows)
    return statistics.median(ratios), (ratios[len(ratios) // 4], ratios[(3 * len(ratios)) // 4])


#: What gcc 12's -O3 enables over -O2 (gcc's manual, "Optimize Options").
O3_OPTIONS = ("-fgcse-after-reload", "-fipa-cp-clone", "-floop-interchange", "-floop-unroll-and-jam", "-fpeel-loops",
              "-fpredictive-commoning", "-fsplit-loops", "-fsplit-paths", "-ftree-loop-distribution",
              "-ftree-partial-pre", "-funswitch-loops", "-fvect-cost-model=dynamic", "-fversion-loops-for-strides")


def each_o3_option(directory: Path, rounds: int, repeats: int) -> None:
    """The C loop at -O2 plus each of :data:`O3_OPTIONS`, and at -O3, timed against -O2 in turn."""
    base = build(directory, "O2")
    variants = {"-O3": build(directory, "O3")}
    for option in O3_OPTIONS:
        variants[option] = build(directory, "O2", (option,))
    for name, exe in variants.items():
        ratios = []
        for _ in range(rounds):
            b = run_c(base, directory, repeats)["median_ns"]
            ratios.append(run_c(exe, directory, repeats)["median_ns"] / b)
        label = name if name == "-O3" else f"-O2 {name}"
        print(f"  {label:<32} / -O2: median {statistics.median(ratios):.3f} of {rounds} pairs", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--time", action="store_true", help="time the two side by side after the check")
    ap.add_argument("--opt", default="O3", choices=("O2", "O3"), help="the C compiler's optimisation level")
    ap.add_argument("--rounds", type=int, default=15)
    ap.add_argument("--c-repeats", type=int, default=21)
    ap.add_argument("--each-o3-option", action="store_true",
                    help="time the C loop built at -O2 with each option -O3 adds (gcc 12), against -O2")
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        directory = Path(tmp)
        args, package_acc = loop_arguments()
        write_inputs(directory, args)
        exe = build(directory, a.opt)
        c = run_c(exe, directory)
        differ = differences(package_acc, c["acc"])
        print(f"C loop ({compiler()} -{a.opt}) against the package: "
              + ("the accumulators are the same bit for bit" if not differ else f"{', '.join(differ)} differ"))
        if differ:
            sys.exit(1)
        if a.each_o3_option:
            each_o3_option(directory, a.rounds, a.c_repeats)
        if a.time:
            rows = paired_rounds({a.opt: exe}, directory, a.rounds, a.c_repeats)
            for r, row in enumerate(rows):
                print(f"round {r + 1}: C {row[a.opt]:.1f} ns/sample, package {row['package']:.1f} ns/sample, "
                      f"package / C {row['package'] / row[a.opt]:.2f}")
            median, (q1, q3) = paired_ratio(rows, a.opt)
            print(f"median of the rounds: C {statistics.median(r[a.opt] for r in rows):.1f}, package "
                  f"{statistics.median(r['package'] for r in rows):.1f} ns/sample; package / C, paired by round: "
                  f"median {median:.2f}, quartiles {q1:.2f}-{q3:.2f}")


if __name__ == "__main__":
    main()
