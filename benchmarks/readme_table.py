"""The benchmark block of docs/performance.md, rendered from the JSON that ``benchmarks/run.py`` writes.

Run::

    python3 benchmarks/readme_table.py [benchmarks/results.json] [--page docs/performance.md]

prints the Markdown, and with ``--page`` rewrites the block between ``<!-- benchmarks:start -->``
and ``<!-- benchmarks:end -->`` of that file in place (nothing else in the file is touched). No computation
happens here beyond comparing each measured figure with its target: every number comes from the JSON.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

#: Issue 15's target for the 1,000 × 20 s batch on 2 threads [s] (the table and the prose read it).
BIG_CASE_TARGET_S = 2.5
__all__ = ["TARGETS", "evaluate_targets", "render", "update_block", "update_page", "START", "END"]

#: The page that holds the benchmark block (relative to the repository root).
PAGE = "docs/performance.md"

START = "<!-- benchmarks:start -->"
END = "<!-- benchmarks:end -->"


def _get(res: dict, *path):
    """res[path[0]][path[1]]…, or None where any step is missing."""
    cur = res
    for key in path:
        if not isinstance(cur, dict) or key not in cur or cur[key] is None:
            return None
        cur = cur[key]
    return cur


# (id, what, op, limit, unit, where in the JSON) — the targets of issue 15 ("At the floor"), and
# those of issue 5 that it keeps (the python-control and NumPy ratios, the thread scaling).
TARGETS = (
    ("fofa_metrics_ns", "FOFA sample, metrics-only, 1 thread", "<=", 100.0, "ns",
     ("per_sample", "controllers", "fofa", "metrics_ns")),
    ("fofa_fast_metrics_ns", "FOFA sample, metrics-only, 1 thread, `arithmetic=\"fast\"`", "<=", 100.0, "ns",
     ("per_sample", "controllers", "fofa", "fast_metrics_ns")),
    ("fofa_simulate_ns", "FOFA sample, whole `simulate` call with full logs, 1 thread", "<=", 150.0, "ns",
     ("per_sample", "controllers", "fofa", "simulate_ns")),
    ("fofa_vs_control", "FOFA: python-control loop time / ours", ">=", 1000.0, "x",
     ("reference_loops", "controllers", "fofa", "control", "ratio")),
    ("fofa_vs_numpy", "FOFA: plain NumPy loop time / ours", ">=", 300.0, "x",
     ("reference_loops", "controllers", "fofa", "numpy", "ratio")),
    ("batch_scaling", "batch speed-up, 1 → 2 threads", ">=", 1.8, "x", ("batch", "scaling", "speedup")),
    ("batch_thread_ns", "batch, per run-sample per thread (largest batch, 2 threads)", "<=", 100.0, "ns",
     ("batch", "scaling", "ns_per_sample_per_thread")),
    ("batch_thread_fast_ns", "batch, per run-sample per thread, `arithmetic=\"fast\"`", "<=", 100.0, "ns",
     ("batch", "scaling", "fast_ns_per_sample_per_thread")),
    ("big_case_s", "1,000 runs of a 20 s case, 2 threads", "<=", BIG_CASE_TARGET_S, "s", ("big_case", "wall_s")),
    ("big_case_fast_s", "1,000 runs of a 20 s case, 2 threads, `arithmetic=\"fast\"`", "<=", BIG_CASE_TARGET_S, "s",
     ("big_case", "fast_wall_s")),
    ("reproduce_cold_s", "`hydroservo reproduce`, cold (empty numba cache)", "<=", 35.0, "s",
     ("startup", "reproduce", "cold_s")),
    ("reproduce_warm_s", "`hydroservo reproduce`, warm", "<=", 15.0, "s", ("startup", "reproduce", "warm_s")),
    ("reproduce_peak_mb", "`hydroservo reproduce`, peak memory (largest process)", "<=", 1000.0, "MB",
     ("startup", "reproduce", "peak_mb")),
)


def _target(tid: str) -> tuple:
    """(op, limit, unit) of the target ``tid`` of :data:`TARGETS`."""
    return next((op, limit, unit) for t, _, op, limit, unit, _ in TARGETS if t == tid)


def _fmt(value: float | None, unit: str) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "not measured"
    if unit == "ns":
        return f"{value:,.0f} ns"
    if unit == "x":
        return f"{value:,.0f}×" if value >= 10 else f"{value:.2f}×"
    if unit == "s":
        return f"{value:.2f} s" if value < 10 else f"{value:.1f} s"
    if unit == "MB":
        return f"{value:,.0f} MB" if value >= 10 else f"{value:.1f} MB"
    return f"{value:.3g} {unit}"


def _target_text(op: str, limit: float, unit: str) -> str:
    sign = "≤" if op == "<=" else "≥"
    return f"{sign} {limit:,g}{'×' if unit == 'x' else ' ' + unit}"


def evaluate_targets(res: dict) -> list[dict]:
    """Each target of :data:`TARGETS` with its measured value and whether it is met (None: not measured)."""
    out = []
    for tid, what, op, limit, unit, path in TARGETS:
        value = _get(res, *path)
        met = None if value is None else bool(value <= limit if op == "<=" else value >= limit)
        out.append({"id": tid, "what": what, "op": op, "limit": limit, "unit": unit, "value": value,
                    "target": _target_text(op, limit, unit), "measured": _fmt(value, unit), "met": met})
    return out


def _verdict(met: bool | None) -> str:
    return "—" if met is None else ("met" if met else "**missed**")


def _check(value: float | None, op: str, limit: float) -> str:
    if value is None:
        return "—"
    return _verdict(value <= limit if op == "<=" else value >= limit)


def _e(x: float | None) -> str:
    return "—" if x is None else f"{x:.1e}"


def _c_loop_paragraph(c: dict | None) -> list[str]:
    """The paragraph of the C comparison (``run.c_loop_part``); none for a JSON without it."""
    if c is None:
        return []
    head = "**The same FOFA loop in C** (`benchmarks/c_loop.py`, `benchmarks/c/fofa_loop.c`"
    if c.get("skipped"):
        return [f"{head}): not measured ({c['skipped']}).", ""]
    same = " and ".join(f"-{opt} {'yes' if ok else '**no**'}" for opt, ok in c["same_bits"].items())
    q = c["ratio_quartiles"]
    return [f"{head}; {c['compiler']}, `{c['flags']}`; its accumulator the package's bit for bit: {same}; "
            f"{c['rounds']} alternating rounds, paired): C {c['c_ns']['O3']:,.0f} ns per sample at -O3 and "
            f"{c['c_ns']['O2']:,.0f} at -O2, the package's exact loop {c['package_ns']:,.0f}. The package's time over "
            f"C's: {c['ratio']['O3']:.2f} at -O3 (quartiles {q['O3'][0]:.2f}-{q['O3'][1]:.2f}), "
            f"{c['ratio']['O2']:.2f} at -O2 ({q['O2'][0]:.2f}-{q['O2'][1]:.2f}).", ""]


def render(res: dict) -> str:
    """The Markdown of the performance section (without the markers)."""
    m = res.get("machine", {})
    lines = []
    versions = ", ".join(f"{label} {m[key]}" for key, label in (("python", "Python"), ("numpy", "NumPy"),
                                                                 ("numba", "numba"), ("control", "python-control"))
                         if m.get(key))
    load = ""
    if res.get("load_before") and res.get("load_after"):
        load = (f" (load average {res['load_before'][0]:.2f} at the start, {res['load_after'][0]:.2f} at the end: "
                "the machine is shared, so read medians and ratios)")
    total = f"; the whole benchmark took {res['total_s']:.0f} s" if res.get("total_s") is not None else ""
    lines.append(f"Measured by `python3 benchmarks/run.py`{' --quick' if res.get('mode') == 'quick' else ''} "
                 f"on {res.get('date', 'an unrecorded date')}, on **{m.get('cpu', 'an unrecorded CPU')}**, "
                 f"{m.get('cores', '?')} cores{load}; {versions}, on {m.get('platform', '?')}{total}. "
                 "Medians after compilation; a sample is one period Ts = 0.5 ms of one run. "
                 "Raw figures: `benchmarks/results.json`; this section is "
                 "regenerated from it by `benchmarks/readme_table.py`.")
    if res.get("load"):
        lines += ["", "1-minute load average at the start of each part: "
                  + ", ".join(f"{k.replace('_', ' ')} {v[0]:.2f}" for k, v in res["load"].items() if v) + "."]
    lines.append("")

    # targets
    lines += ["**Targets of issue 15** (and of issue 5 where issue 15 sets none)", "", "| quantity | target | measured | |", "|---|---|---|---|"]
    for t in evaluate_targets(res):
        lines.append(f"| {t['what']} | {t['target']} | {t['measured']} | {_verdict(t['met'])} |")
    lines.append("")

    c_part = _c_loop_paragraph(res.get("c_loop"))
    # per sample
    ps = res.get("per_sample")
    if ps:
        lines += [f"**Cost per closed-loop sample** ({ps['reference']}, {ps['duration']:g} s, noise-free, "
                  f"d = 2 sin t, 1 thread; metrics-only = `simulate_batch(..., keep=\"metrics\")` over "
                  f"{ps['runs_metrics']} runs; median wall time of {ps['repeats']}, in brackets the median process CPU "
                  "time: where it is well below the wall time, the run waited for a core)", "",
                  "| controller | metrics-only [ns/sample] | target | metrics-only, `arithmetic=\"fast\"` "
                  "[ns/sample] | whole `simulate` call, full logs [ns/sample] | target |", "|---|---|---|---|---|---|"]
        def fast_cell(c: dict) -> str:  # the fast loop's figure and its ratio to the exact one, where measured
            f = c.get("fast_metrics_ns")
            if f is None:
                return "—"
            cpu = f" (CPU {c['fast_metrics_cpu_ns']:,.0f})" if c.get("fast_metrics_cpu_ns") is not None else ""
            return f"{f:,.0f}{cpu}, {f / c['metrics_ns']:.2f}× exact"

        for name, c in ps["controllers"].items():
            fofa = name == "fofa"
            cpu_m = f" (CPU {c['metrics_cpu_ns']:,.0f})" if c.get("metrics_cpu_ns") is not None else ""
            cpu_s = f" (CPU {c['simulate_cpu_ns']:,.0f})" if c.get("simulate_cpu_ns") is not None else ""
            lines.append(f"| {c.get('display', name)} | {c['metrics_ns']:,.0f}{cpu_m} | "
                         f"{'≤ 100, ' + _check(c['metrics_ns'], '<=', 100) if fofa else '—'} | "
                         f"{fast_cell(c)} | "
                         f"{c['simulate_ns']:,.0f}{cpu_s} | "
                         f"{'≤ 150, ' + _check(c['simulate_ns'], '<=', 150) if fofa else '—'} |")
        lines.append("")
    lines += c_part

    # reference loops
    rlp = res.get("reference_loops")
    if rlp:
        dur = f"NumPy loop {rlp['numpy_duration']:g} s"
        if rlp.get("control_duration"):
            dur += f", python-control {rlp['control_duration']:g} s"
        lines += [f"**The same loops written by a user** (`benchmarks/reference_loops.py`; {dur} of "
                  f"{rlp['reference']}, each beside a `hs.simulate` call on the same inputs and duration; FOFA "
                  "here is law (A14), `hs.FOFA.scaled_paper_law()`, which the user-style loops re-implement; "
                  "ratio = their time / ours; agreement = max |Δy| [m], max |Δu| [V] over the run)", "",
                  "| controller | ours [ns/sample] | NumPy loop [ns/sample] | ratio (target ≥ 300×) | max \\|Δy\\|, "
                  "\\|Δu\\| | ours [ns/sample] | python-control [ns/sample] | ratio (target ≥ 1,000×) | max \\|Δy\\|, "
                  "\\|Δu\\| |", "|---|---|---|---|---|---|---|---|---|"]
        for name, c in rlp["controllers"].items():
            disp = _get(res, "per_sample", "controllers", name, "display") or name.upper()
            cells = [disp]
            for label, limit in (("numpy", 300.0), ("control", 1000.0)):
                r = c.get(label)
                if r is None:
                    cells += ["—"] * 4
                    continue
                cells += [f"{r['ours_ns']:,.0f}", f"{r['ns']:,.0f}",
                          f"{_fmt(r['ratio'], 'x')}, {_check(r['ratio'], '>=', limit)}",
                          f"{_e(r['max_dy'])}, {_e(r['max_du'])}"]
            lines.append("| " + " | ".join(cells) + " |")
        lines.append("")

    # batch
    b = res.get("batch")
    if b:
        case = b["case"]
        lines += [f"**Batch throughput** (whole `simulate_batch` call; {case['duration']:g} s of {case['reference']} "
                  f"with {case['controller'].upper()} per run, {case['samples_per_run']:,} samples, noise-free, "
                  "default plant; cores busy = process CPU time / wall time: below 2 with 2 threads, the run "
                  "shared the cores with other work)", ""]
        ths = b["threads"]
        head = "| runs |" + "".join(f" {t} thread{'s' if t > 1 else ''}: wall [s] | runs/s | ns/sample |" for t in ths)
        if len(ths) == 2:
            head += " cores busy, 2 threads | speed-up 1 → 2 threads (target ≥ 1.8×) |"
        lines += [head, "|---" * (1 + 3 * len(ths) + 2 * (len(ths) == 2)) + "|"]
        for runs in sorted({r["runs"] for r in b["rows"]}):
            by = {r["threads"]: r for r in b["rows"] if r["runs"] == runs}
            row = f"| {runs:,} |"
            for t in ths:
                r = by.get(t)
                row += (f" {r['wall_s']:.3g} | {r['runs_per_s']:,.0f} | {r['ns_per_sample']:,.0f} |" if r
                        else " — | — | — |")
            if len(ths) == 2 and 1 in by and 2 in by:
                busy = by[2].get("cpu_s")
                row += f" {busy / by[2]['wall_s']:.2f} |" if busy is not None else " — |"
                s = by[1]["wall_s"] / by[2]["wall_s"]
                row += f" {s:.2f}×{', ' + _check(s, '>=', 1.8) if runs == b['scaling']['runs'] else ''} |"
            lines.append(row)
        lines.append("")
        sc = b.get("scaling") or {}
        if sc.get("fast_t2_s") is not None:
            lines += [f"With `arithmetic=\"fast\"`, the {sc['runs']:,} runs on 2 threads: {sc['fast_t2_s']:.3g} s, "
                      f"{sc['fast_ns_per_sample_per_thread']:,.0f} ns per run-sample per thread (exact: "
                      f"{sc['ns_per_sample_per_thread']:,.0f}).", ""]
    bc = res.get("big_case")
    if bc:
        lines += [f"**{bc['runs']:,} runs of a {bc['duration']:g} s case** (the issue's example: β_e over "
                  f"1.4e8 … 2.6e8 Pa, seeds 0 … {bc['runs'] - 1}, {bc['noise_std'] * 1e6:g} µm noise, FOFA, sine2) on "
                  f"{bc['threads']} threads: **{bc['wall_s']:.2f} s** (target ≤ {BIG_CASE_TARGET_S:g} s: "
                  f"{_check(bc['wall_s'], '<=', BIG_CASE_TARGET_S)}), {bc['ns_per_sample']:,.0f} ns/sample"
                  + (f", process CPU time {bc['cpu_s']:.1f} s ({bc['cpu_s'] / bc['wall_s']:.2f} cores busy)"
                     if bc.get("cpu_s") is not None else "") + "; "
                  + f"{bc['ok']:,} of {bc['runs']:,} runs ok; median of {bc['repeats']}."
                  + (f" With `arithmetic=\"fast\"`: **{bc['fast_wall_s']:.2f} s** "
                     f"({_check(bc['fast_wall_s'], '<=', BIG_CASE_TARGET_S)}), {bc['fast_ok']:,} runs ok."
                     if bc.get("fast_wall_s") is not None else ""), ""]

    ds = res.get("duration_scaling")
    if ds:
        lines += [f"**Cost against duration** (FOFA, {ds['reference']}, {ds['runs']} runs, {ds['threads']} thread; "
                  "linear growth means a constant cost per sample)", "",
                  "| duration [s] | samples per run | wall [s] | ns/sample | CPU [s] |", "|---|---|---|---|---|"]
        for r in ds["rows"]:
            cpu = f"{r['cpu_s']:.3g}" if r.get("cpu_s") is not None else "—"
            lines.append(f"| {r['duration']:g} | {r['samples_per_run']:,} | {r['wall_s']:.3g} | "
                         f"{r['ns_per_sample']:,.0f} | {cpu} |")
        lines += ["", f"Largest / smallest cost per sample: {ds['spread']:.2f}.", ""]

    st = res.get("startup")
    if st:
        c = st["compile"]
        names = c["controllers"]
        disp = [(_get(res, "per_sample", "controllers", n, "display") or n.upper()) for n in names]
        rp_caption = st.get("reproduce") or {}
        pairs = rp_caption.get("repeats") or len(rp_caption.get("cold_runs_s") or []) or 1
        lines += ["**Start-up** (fresh subprocesses; compile = first `simulate` call of each controller with an "
                  "empty numba cache minus a warm call, in that order; cache load = the same with the cache "
                  "that run filled; `reproduce`: "
                  + (f"the median of {pairs} pairs of a cold run (an empty cache) and a warm one (that cache)"
                     if pairs > 1 else "one cold run (an empty cache) and one warm run (that cache)") + ")",
                  "", "| quantity | target | measured | |", "|---|---|---|---|",
                  f"| compile time ({' / '.join(disp)}) | — | "
                  f"{' / '.join('%.1f' % c['compile_s'][n] for n in names)} s (total {c['compile_total_s']:.1f} s) | |",
                  f"| cache load ({' / '.join(disp)}) | — | "
                  f"{' / '.join('%.2f' % c['cache_load_s'][n] for n in names)} s | |",
                  f"| `import hydroservo` (cold / warm cache) | — | {c['cold_import_s']:.2f} / "
                  f"{c['warm_import_s']:.2f} s | |"]
        rp = st.get("reproduce")
        if rp:
            cold, warm, peak = (_target(t) for t in ("reproduce_cold_s", "reproduce_warm_s", "reproduce_peak_mb"))
            def spread(kind: str) -> str:  # the runs behind a median, where there were several
                runs = rp.get(f"{kind}_runs_s") or []
                return f" (median of {len(runs)}: {min(runs):.1f}-{max(runs):.1f} s)" if len(runs) > 1 else ""

            lines += [f"| `hydroservo reproduce`, cold (empty cache, figures included) | "
                      f"{_target_text(*cold)} | {_fmt(rp['cold_s'], 's')}{spread('cold')} | "
                      f"{_check(rp['cold_s'], *cold[:2])} |",
                      f"| `hydroservo reproduce`, warm | {_target_text(*warm)} | {_fmt(rp['warm_s'], 's')}"
                      f"{spread('warm')} | {_check(rp['warm_s'], *warm[:2])} |"]
            if rp.get("peak_mb") is not None:
                lines.append(f"| `hydroservo reproduce`, peak resident memory of its largest process | "
                             f"{_target_text(*peak)} | {_fmt(rp['peak_mb'], 'MB')} | {_check(rp['peak_mb'], *peak[:2])} |")
        lines.append("")

    mem = res.get("memory")
    if mem:
        lines += [f"**Memory of a {mem['runs']:,}-run metrics-only batch** ({mem['duration']:g} s of "
                  f"{mem['reference']}, FOFA, {mem['threads']} threads, in a fresh subprocess after a warm-up "
                  "call; RSS = resident memory of the whole process, peak = its high-water mark `VmHWM`"
                  f"{', reset just before the batch' if mem.get('hwm_reset') else ' (not reset: an upper bound)'}; "
                  "tracemalloc = the Python heap, NumPy arrays included, in a second identical batch)", "",
                  "| quantity | measured |", "|---|---|",
                  f"| RSS just before the batch | {_fmt(mem['rss_start_mb'], 'MB')} |",
                  f"| peak RSS during the batch | {_fmt(mem['hwm_after_mb'], 'MB')} |",
                  f"| peak RSS above the start | {_fmt(mem['peak_above_start_mb'], 'MB')} "
                  f"({mem['bytes_per_run']:,.0f} bytes per run) |",
                  f"| tracemalloc peak during the batch | {_fmt(mem['tracemalloc_peak_mb'], 'MB')} |", ""]
    return "\n".join(lines).rstrip() + "\n"


def update_block(text: str, block: str) -> str:
    """``text`` with what lies between :data:`START` and :data:`END` replaced by ``block``."""
    if text.count(START) != 1 or text.count(END) != 1 or text.index(START) > text.index(END):
        raise ValueError(f"expected one {START} … {END} block, in that order")
    head, rest = text.split(START, 1)
    _, tail = rest.split(END, 1)
    return f"{head}{START}\n{block.rstrip()}\n{END}{tail}"


def update_page(path: Path, res: dict) -> None:
    """Rewrite the benchmark block of the Markdown file ``path`` (normally :data:`PAGE`) from ``res``."""
    path = Path(path)
    path.write_text(update_block(path.read_text(encoding="utf-8"), render(res)), encoding="utf-8")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("json", nargs="?", default=str(Path(__file__).resolve().parent / "results.json"))
    ap.add_argument("--page", "--readme", dest="page", default=None, metavar=PAGE,
                    help="rewrite the block in this file (--readme: its former name)")
    args = ap.parse_args(argv)
    res = json.loads(Path(args.json).read_text())
    if args.page:
        update_page(Path(args.page), res)
    else:
        print(render(res), end="")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
