"""benchmarks/readme_table.py: the benchmark block of docs/performance.md rendered from benchmark JSON.

A small synthetic result (no timing here) goes through the formatter; the checks are on what
the reader of the performance page relies on: each target beside its measured figure with the right
verdict, the machine named, every section present, and the marker block rewritten in place.
"""

from __future__ import annotations

import copy
import json
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import readme_table as rt  # noqa: E402

CPU = "Test CPU Model 9000 @ 1.00GHz"


def synthetic(fofa_metrics=80.0, fofa_sim=160.0, control_ratio=1500.0, numpy_ratio=250.0, t1=2.0, t2=1.0,
              big=2.5, cold=25.0, warm=5.0, fofa_fast=64.0, t2_fast=0.8, big_fast=2.0) -> dict:
    ctrl = {
        "fofa": {"display": "FOFA", "metrics_ns": fofa_metrics, "simulate_ns": fofa_sim, "fast_metrics_ns": fofa_fast},
        "lofc": {"display": "LOFC", "metrics_ns": 70.0, "simulate_ns": 120.0, "fast_metrics_ns": 56.0},
        "pid": {"display": "PID", "metrics_ns": 50.0, "simulate_ns": 90.0, "fast_metrics_ns": 40.0},
    }
    loops = {name: {"numpy": {"duration": 2.0, "ns": 30000.0, "ours_ns": 30000.0 / numpy_ratio, "ratio": numpy_ratio,
                              "max_dy": 1e-17, "max_du": 2e-14},
                    "control": {"duration": 1.0, "ns": 200000.0, "ours_ns": 200000.0 / control_ratio,
                                "ratio": control_ratio, "max_dy": 0.0, "max_du": 0.0}}
             for name in ctrl}
    return {
        "schema": 1, "mode": "full", "date": "2000-01-01 00:00 UTC", "total_s": 300.0,
        "machine": {"cpu": CPU, "cores": 2, "python": "3.11.7", "numpy": "2.4.6", "numba": "0.68.1",
                    "control": "0.10.2", "platform": "Linux-test"},
        "load_before": [0.5, 0.4, 0.3], "load_after": [1.5, 1.0, 0.8],
        "load": {"per_sample": [0.5, 0.4, 0.3], "batch": [1.0, 0.8, 0.5]},
        "per_sample": {"reference": "sine2", "duration": 20.0, "dt": 5e-4, "runs_metrics": 4, "repeats": 9,
                       "threads": 1, "controllers": ctrl},
        "reference_loops": {"reference": "sine2", "dt": 5e-4, "numpy_duration": 2.0, "control_duration": 1.0,
                            "repeats": 3, "ours_repeats": 15, "threads": 1, "controllers": loops},
        "batch": {"case": {"controller": "fofa", "reference": "sine2", "duration": 2.0, "dt": 5e-4, "noise_std": 0.0,
                           "samples_per_run": 4000},
                  "threads": [1, 2],
                  "rows": [{"runs": r, "threads": th, "wall_s": w * r / 10_000, "runs_per_s": 10_000 / w,
                            "ns_per_sample": 1e9 * w / (10_000 * 4000), "cpu_s": t1 * r / 10_000}
                           for r in (1, 10, 100, 1000, 10_000) for th, w in ((1, t1), (2, t2))],
                  "scaling": {"runs": 10_000, "t1_s": t1, "t2_s": t2, "speedup": t1 / t2,
                              "ns_per_sample_per_thread": 1e9 * t2 * 2 / (10_000 * 4000), "fast_t2_s": t2_fast,
                              "fast_ns_per_sample_per_thread": 1e9 * t2_fast * 2 / (10_000 * 4000)}},
        "big_case": {"runs": 1000, "duration": 20.0, "threads": 2, "noise_std": 1e-6, "wall_s": big,
                     "repeats": 3, "ok": 1000, "ns_per_sample": 1e9 * big / (1000 * 40000), "fast_wall_s": big_fast,
                     "fast_ok": 1000},
        "duration_scaling": {"controller": "fofa", "reference": "sine2", "runs": 4, "threads": 1, "repeats": 5,
                             "rows": [{"duration": d, "samples_per_run": int(d / 5e-4), "wall_s": 4 * d * 1.6e-4,
                                       "ns_per_sample": ns} for d, ns in ((5.0, 82.0), (20.0, 80.0), (80.0, 81.0))],
                             "spread": 82.0 / 80.0},
        "startup": {"compile": {"controllers": ["fofa", "lofc", "pid"], "cold_import_s": 0.9, "warm_import_s": 0.8,
                                "compile_s": {"fofa": 7.0, "lofc": 3.0, "pid": 2.5}, "compile_total_s": 12.5,
                                "cache_load_s": {"fofa": 0.2, "lofc": 0.1, "pid": 0.1}, "cache_load_total_s": 0.4},
                    "reproduce": {"cold_s": cold, "warm_s": warm, "peak_mb": 800.0}},
        "memory": {"runs": 10_000, "duration": 2.0, "threads": 2, "controller": "fofa", "reference": "sine2",
                   "keep": "metrics", "ok": 10_000, "wall_s": 3.0, "hwm_reset": True, "rss_start_mb": 160.0,
                   "hwm_after_mb": 182.0, "rss_end_mb": 180.0, "maxrss_before_mb": 300.0, "maxrss_after_mb": 300.0,
                   "tracemalloc_peak_mb": 18.0, "peak_above_start_mb": 22.0, "bytes_per_run": 2306.9},
    }


def table_rows(md: str, header_start: str) -> list[list[str]]:
    """Cells of the Markdown table whose header row starts with ``header_start``."""
    lines = md.splitlines()
    i = next(k for k, line in enumerate(lines) if line.startswith(header_start))
    rows = []
    for line in lines[i + 2:]:
        if not line.startswith("|"):
            break
        rows.append([c.strip() for c in line.strip("|").split(" | ")])
    return rows


def target_rows(md: str) -> dict[str, list[str]]:
    return {r[0]: r for r in table_rows(md, "| quantity | target | measured |")}


def test_machine_and_versions_named():
    md = rt.render(synthetic())
    assert CPU in md and "2 cores" in md
    for text in ("Python 3.11.7", "NumPy 2.4.6", "numba 0.68.1", "python-control 0.10.2", "2000-01-01"):
        assert text in md


def test_every_target_has_a_row_with_target_and_measured_figure():
    rows = target_rows(rt.render(synthetic()))
    assert len(rows) == len(rt.TARGETS)
    for _, what, op, limit, unit, _ in rt.TARGETS:
        row = rows[what]
        assert row[1] == rt._target_text(op, limit, unit)
        assert row[2] != "not measured"


@pytest.mark.parametrize("field, good, bad, what", [
    ("fofa_metrics", 99.0, 101.0, "FOFA sample, metrics-only, 1 thread"),
    ("fofa_sim", 150.0, 151.0, "FOFA sample, whole `simulate` call with full logs, 1 thread"),
    ("control_ratio", 1000.0, 999.0, "FOFA: python-control loop time / ours"),
    ("numpy_ratio", 301.0, 299.0, "FOFA: plain NumPy loop time / ours"),
    ("big", 2.5, 2.51, "1,000 runs of a 20 s case, 2 threads"),
    ("fofa_fast", 100.0, 100.5, 'FOFA sample, metrics-only, 1 thread, `arithmetic="fast"`'),
    ("big_fast", 2.5, 2.51, '1,000 runs of a 20 s case, 2 threads, `arithmetic="fast"`'),
    ("cold", 34.9, 35.1, "`hydroservo reproduce`, cold (empty numba cache)"),
    ("warm", 15.0, 15.5, "`hydroservo reproduce`, warm"),
])
def test_verdict_follows_the_measured_value(field, good, bad, what):
    assert target_rows(rt.render(synthetic(**{field: good})))[what][3] == "met"
    assert target_rows(rt.render(synthetic(**{field: bad})))[what][3] == "**missed**"


@pytest.mark.parametrize("t2, verdict", [(1.0, "met"), (1.2, "**missed**")])
def test_scaling_verdict_in_targets_and_batch_table(t2, verdict):
    md = rt.render(synthetic(t1=2.0, t2=t2))
    assert target_rows(md)["batch speed-up, 1 → 2 threads"][3] == verdict
    rows = table_rows(md, "| runs |")
    assert [r[0] for r in rows] == ["1", "10", "100", "1,000", "10,000"]
    assert rows[-1][-1] == f"{2.0 / t2:.2f}×, {verdict}"
    assert rows[-1][-2] == f"{2.0 / t2:.2f}"  # cores busy: CPU time 2 s over the 2-thread wall time


def test_measured_figures_rendered_from_the_json():
    res = synthetic(fofa_metrics=87.4, fofa_sim=142.6)
    res["per_sample"]["controllers"]["lofc"].update(metrics_cpu_ns=65.2, simulate_cpu_ns=110.0)
    md = rt.render(res)
    per_sample = {r[0]: r for r in table_rows(md, "| controller | metrics-only")}
    assert per_sample["FOFA"][1] == "87" and per_sample["FOFA"][4] == "143"
    assert per_sample["FOFA"][2] == "≤ 100, met" and per_sample["FOFA"][5] == "≤ 150, met"
    assert per_sample["FOFA"][3] == "64, 0.73× exact"  # the fast loop beside the exact one
    assert per_sample["PID"][2] == "—"  # the targets are FOFA's
    assert per_sample["LOFC"][1] == "70 (CPU 65)" and per_sample["LOFC"][4] == "120 (CPU 110)"
    loops = {r[0]: r for r in table_rows(md, "| controller | ours [ns/sample] | NumPy")}
    assert set(loops) == {"FOFA", "LOFC", "PID"}
    assert loops["FOFA"][3] == "250×, **missed**" and loops["FOFA"][7] == "1,500×, met"
    assert loops["FOFA"][4] == "1.0e-17, 2.0e-14"
    durations = table_rows(md, "| duration [s] |")
    assert [r[0] for r in durations] == ["5", "20", "80"] and [r[3] for r in durations] == ["82", "80", "81"]
    assert "7.0 / 3.0 / 2.5 s (total 12.5 s)" in md
    assert "22 MB (2,307 bytes per run)" in md and "182 MB" in md


def test_repeated_reproduce_runs_show_their_median_and_range():
    res = synthetic()
    res["startup"]["reproduce"].update(cold_s=34.0, warm_s=14.2, cold_runs_s=[36.5, 33.1, 34.0],
                                       warm_runs_s=[14.9, 14.2, 13.8])
    md = rt.render(res)
    assert "| `hydroservo reproduce`, cold (empty cache, figures included) | ≤ 35 s | 34.0 s (median of 3: " \
           "33.1-36.5 s) | met |" in md
    assert "| `hydroservo reproduce`, warm | ≤ 15 s | 14.2 s (median of 3: 13.8-14.9 s) | met |" in md
    targets = {t["id"]: t for t in rt.evaluate_targets(res)}
    assert targets["reproduce_warm_s"]["met"] and targets["reproduce_cold_s"]["measured"] == "34.0 s"


def test_missing_parts_are_said_not_invented():
    res = synthetic()
    del res["startup"]["reproduce"], res["reference_loops"]["controllers"]["fofa"]["control"]
    rows = target_rows(rt.render(res))
    for what in ("`hydroservo reproduce`, cold (empty numba cache)", "FOFA: python-control loop time / ours"):
        assert rows[what][2] == "not measured" and rows[what][3] == "—"
    assert {t["id"]: t["met"] for t in rt.evaluate_targets(res)}["reproduce_warm_s"] is None


def test_evaluated_targets_are_json_serialisable_and_match_render():
    res = synthetic(fofa_metrics=120.0)
    targets = json.loads(json.dumps(rt.evaluate_targets(res)))
    by_id = {t["id"]: t for t in targets}
    assert by_id["fofa_metrics_ns"]["met"] is False and by_id["fofa_metrics_ns"]["value"] == 120.0
    assert by_id["batch_scaling"]["met"] is True


def test_update_block_rewrites_only_between_markers(tmp_path):
    before = f"# title\n\nintro\n\n{rt.START}\nold table\n{rt.END}\n\n## next\ntext\n"
    path = tmp_path / "performance.md"
    path.write_text(before)
    res = synthetic()
    rt.update_page(path, res)
    after = path.read_text()
    assert "old table" not in after
    assert after.startswith(f"# title\n\nintro\n\n{rt.START}\n") and after.endswith(f"{rt.END}\n\n## next\ntext\n")
    assert rt.render(res).rstrip() in after
    rt.update_page(path, res)  # idempotent
    assert path.read_text() == after
    changed = copy.deepcopy(res)
    changed["machine"]["cpu"] = "Other CPU"
    rt.update_page(path, changed)
    assert "Other CPU" in path.read_text() and CPU not in path.read_text()


@pytest.mark.parametrize("text", ["no markers", f"{rt.END}\n{rt.START}\n", f"{rt.START}\n{rt.START}\n{rt.END}\n"])
def test_update_block_refuses_bad_markers(text):
    with pytest.raises(ValueError, match="benchmarks:start"):
        rt.update_block(text, "x")


def test_performance_page_has_one_block_rendered_from_the_stored_json():
    root = Path(__file__).resolve().parents[1]
    page = (root / rt.PAGE).read_text(encoding="utf-8")
    assert page.count(rt.START) == 1 and page.count(rt.END) == 1
    assert rt.START not in (root / "README.md").read_text(encoding="utf-8")
    res = json.loads((root / "benchmarks" / "results.json").read_text(encoding="utf-8"))
    # the block is the stored JSON's, untouched by hand
    assert rt.update_block(page, rt.render(res)) == page, \
        f"re-render it: python3 benchmarks/readme_table.py --page {rt.PAGE}"


C_LOOP = {"compiler": "cc (Test) 1.0", "flags": "-march=native -ffp-contract=off", "rounds": 15,
          "same_bits": {"O3": True, "O2": True}, "package_ns": 121.0, "c_ns": {"O3": 107.0, "O2": 120.0},
          "ratio": {"O3": 1.13, "O2": 1.01}, "ratio_quartiles": {"O3": [1.06, 1.21], "O2": [0.95, 1.04]}}


@pytest.mark.parametrize("part, says", [
    (C_LOOP, ["C 107 ns per sample at -O3 and 120 at -O2", "exact loop 121", "1.13 at -O3 (quartiles 1.06-1.21)",
              "1.01 at -O2 (0.95-1.04)", "bit for bit: -O3 yes and -O2 yes", "cc (Test) 1.0"]),
    ({**C_LOOP, "same_bits": {"O3": False, "O2": True}}, ["-O3 **no** and -O2 yes"]),
    ({"skipped": "no C compiler on the PATH"}, ["not measured (no C compiler on the PATH)"]),
], ids=["measured", "bits-differ", "no-compiler"])
def test_the_c_loop_comparison_is_rendered_as_measured(part, says):
    md = rt.render({**synthetic(), "c_loop": part})
    (line,) = [x for x in md.splitlines() if x.startswith("**The same FOFA loop in C**")]
    for text in says:
        assert text in line


def test_a_json_without_the_c_loop_part_renders_no_such_paragraph():
    assert "The same FOFA loop in C" not in rt.render(synthetic())
