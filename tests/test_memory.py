"""No run fills the machine: a call's memory is estimated before anything is allocated, and a
call past a safe share of the available memory is refused with the figures and the ways out."""

from __future__ import annotations

import json
import subprocess
import sys
import tracemalloc

import numpy as np
import pytest

import hydroservo as hs
from hydroservo.simulation import memory


def test_a_run_too_long_for_the_machine_is_refused_at_once():
    with pytest.raises(memory.MemoryBudgetError, match=r"GB.*available.*decimate") as info:
        hs.simulate(hs.PlantParams(), hs.FOFA(), "sine2", duration=1e6)
    assert isinstance(info.value, ValueError) and info.value.field == "duration"


def test_the_cli_says_so_in_one_line_and_exits_2(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "hydroservo", "run", "--case", "sine2", "--controller", "fofa",
                           "--duration", "1e6", "--out", str(tmp_path / "out")], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 2
    assert len(proc.stderr.strip().splitlines()) == 1 and "GB" in proc.stderr and "Traceback" not in proc.stderr
    assert not (tmp_path / "out").exists()


def test_the_cli_names_its_own_ways_out_and_decimate_fits(tmp_path, monkeypatch, capsys):
    """``hydroservo run`` refused past the safe share names ``--decimate N`` (not the library's
    keyword), and the same run with ``--decimate 10`` fits: its logs take a tenth."""
    from hydroservo.cli import main

    seen = []
    original = memory.check_memory

    def record(estimate, **kwargs):
        seen.append((estimate, kwargs["keep_series"]))
        return original(estimate, **kwargs, available=10**15)

    argv = ["run", "--case", "sine2", "--controller", "lofc", "--duration", "100", "--no-figures"]
    monkeypatch.setattr("hydroservo.simulation.execute.check_memory", record)
    monkeypatch.setattr("hydroservo.analysis.feasibility.check_memory", record)
    assert main([*argv, "--decimate", "10", "--out", str(tmp_path / "probe")]) == 0
    decimated = max(e for e, series in seen if series)
    seen.clear()
    assert main([*argv, "--out", str(tmp_path / "probe_full")]) == 0
    full = max(e for e, series in seen if series)
    others = max(e for e, series in seen if not series)  # the feasibility check's samples
    assert full > 2 * max(decimated, others)
    monkeypatch.undo()
    capsys.readouterr()

    limit = (full + max(decimated, others)) / 2  # the safe share of what this fake machine has
    monkeypatch.setattr(memory, "available_bytes", lambda: int(limit / memory.SAFE_SHARE))
    assert main([*argv, "--out", str(tmp_path / "full")]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "--decimate N" in err and "keep=" not in err and "GB" in err
    assert not (tmp_path / "full").exists()
    assert "--metrics-only" in err
    assert main([*argv, "--decimate", "10", "--out", str(tmp_path / "decimated")]) == 0
    data = np.loadtxt(tmp_path / "decimated" / "timeseries.csv", delimiter=",", skiprows=1)
    assert data.shape[0] == 200_000 // 10 + 1
    assert main([*argv, "--metrics-only", "--out", str(tmp_path / "metrics")]) == 0  # no logs at all
    assert sorted(p.name for p in (tmp_path / "metrics").iterdir()) == ["metrics.json"]


def test_a_long_metrics_only_cli_run_is_streamed_where_its_series_could_not_be_kept(tmp_path, monkeypatch,
                                                                                     capsys):
    """``hydroservo run --metrics-only``: a run of more than one streamed segment plans one
    segment's memory, so it runs on a machine that refuses the same run with its series."""
    from hydroservo.cli import main
    from hydroservo.simulation.inputs import STREAM_SAMPLES

    seen = []
    original = memory.check_memory

    def record(estimate, **kwargs):
        seen.append(estimate)
        return original(estimate, **kwargs, available=10**15)

    duration = 2.5 * STREAM_SAMPLES * 5e-4  # 2.5 segments of sine2 at the paper's dt
    argv = ["run", "--case", "sine2", "--controller", "lofc", "--duration", f"{duration:g}"]
    monkeypatch.setattr("hydroservo.simulation.execute.check_memory", record)
    assert main([*argv, "--metrics-only", "--out", str(tmp_path / "probe")]) == 0
    planned = max(seen)
    n = int(round(duration / 5e-4)) + 1
    assert planned < 8 * 16 * n / 2  # a segment's worth, not the run's
    monkeypatch.undo()
    monkeypatch.setattr(memory, "available_bytes", lambda: int(2 * planned / memory.SAFE_SHARE))
    assert main([*argv, "--no-figures", "--out", str(tmp_path / "series")]) == 2
    assert "--metrics-only" in capsys.readouterr().err
    assert main([*argv, "--metrics-only", "--out", str(tmp_path / "metrics")]) == 0
    assert json.loads((tmp_path / "metrics" / "metrics.json").read_text())["completed"]


def test_a_batch_keeping_series_is_refused_where_metrics_only_would_fit():
    """The estimate counts the kept logs: the same batch fits with keep='metrics'."""
    n_runs, duration = 64, 2.0
    est = {keep: memory.estimate_bytes(int(duration / 5e-4) + 1, 1, n_refs=1, n_tables=2,
                                       runs_kept=n_runs if keep == "series" else 0, rows=int(duration / 5e-4) + 1,
                                       width=3 + 11 + 4) for keep in ("series", "metrics")}
    avail = int((est["series"] + est["metrics"]) / 2 / memory.SAFE_SHARE)
    with pytest.raises(memory.MemoryBudgetError, match="keep='metrics'"):
        memory.check_memory(est["series"], n=4001, dt=5e-4, keep_series=True, available=avail)
    memory.check_memory(est["metrics"], n=4001, dt=5e-4, keep_series=False, available=avail)


def test_estimate_bounds_what_a_run_really_allocates():
    """The estimate is of the right size: within a small factor of the peak that tracemalloc
    measures for a 20 s run keeping its series (numpy reports its buffers to tracemalloc)."""
    hs.simulate(hs.PlantParams(), hs.LOFC(), "sine2", duration=0.1)  # compile first
    tracemalloc.start()
    try:
        hs.simulate(hs.PlantParams(), hs.LOFC(), "sine2", duration=20.0)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    entry = hs.registry.controller_entry("lofc")
    n = 40001
    est = memory.estimate_bytes(n, 1, n_refs=1, n_tables=2, runs_kept=1, rows=n, width=3 + len(entry.logged) + 4)
    assert 0.5 * peak <= est <= 5.0 * peak, (est, peak)


def test_a_long_metrics_only_run_allocates_about_its_reference_and_table(monkeypatch):
    """A metrics-only run at a tiny dt (the fairness study's 1 µs PID) holds its reference
    (n × 4 floats) and its one disturbance table, not their time grids nor copies: its peak is
    within the estimate. (Arrays this large are not remembered across calls; the cap is lowered
    so that a short run behaves as a 20 M-sample one.)"""
    from hydroservo.simulation import inputs
    from hydroservo.simulation.batch import simulate_batch

    monkeypatch.setattr(inputs, "_CACHE_MAX_BYTES", 0)
    dt, duration = 1e-6, 0.5
    simulate_batch(hs.PlantParams(), hs.PID.paper_literal(), "sine2", duration=0.01, dt=dt)  # compile first
    tracemalloc.start()
    try:
        b = simulate_batch(hs.PlantParams(), hs.PID.paper_literal(), "sine2", duration=duration, dt=dt)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    n = round(duration / dt) + 1
    est = memory.estimate_bytes(n, b.substeps, n_refs=1, n_tables=2, runs_kept=0, rows=n, width=0)
    floats = 8 * (4 * n + 2 * (n - 1) * b.substeps + 1)  # the reference and the flow table
    assert peak <= 1.3 * floats <= 1.3 * est, (peak, floats, est)


def test_noise_larger_than_the_stroke_is_refused():
    """σ_y above the travel is a unit error, not a sensor: refused naming noise_std, in one run
    and in a batch."""
    with pytest.raises(hs.ParameterError, match="noise_std.*stroke"):
        hs.simulate(hs.PlantParams(), hs.LOFC(), "sine2", duration=0.1, noise_std=2.0)
    with pytest.raises(hs.ParameterError, match="noise_std.*stroke"):
        hs.simulate_batch(hs.PlantParams(stroke=0.1), hs.LOFC(), "sine2", duration=0.1, noise_std=[0.0, 0.5])
    assert hs.simulate(hs.PlantParams(), hs.LOFC(), "sine2", duration=0.1, noise_std=1e-3).ok
