"""Sweeps: seeded points, the SQLite store, resume after SIGKILL, bad files, reports.

Short runs (0.5-1 s) and few points keep this file fast; the Dask backends are in
test_sweep_dask.py.
"""

from __future__ import annotations

import json
import os
import signal
import sqlite3
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import hydroservo as hs
from hydroservo.experiments.sweep import Choice, Scale, Sweep, Uniform, parse_sweep
from hydroservo.experiments.sweep.run import ERROR, run_chunk
from hydroservo.outcomes.results import json_safe

SRC = str(Path(hs.__file__).resolve().parents[1])

SMALL = """\
[sweep]
name = "small"
cases = ["sine2", "p2p"]
controllers = ["fofa", "lofc", "pid"]
duration = 0.5
steady_window = 0.2
seeds = 2
seed = 11

[grid]
"simulation.noise_std" = [0.0, 2e-6]

[random]
n = 3
"plant.beta_e" = { scale = [0.5, 2.0], log = true }
"plant.m" = { uniform = [28.0, 52.0] }
"plant.B" = { normal = [100.0, 50.0], bounds = [0.0, 300.0] }
"simulation.dt" = { values = [2.5e-4, 5e-4] }
"simulation.x0_offset" = { uniform = [-0.01, 0.01] }
"""


@pytest.fixture(scope="module")
def small() -> Sweep:
    return parse_sweep(SMALL, "small.toml")


@pytest.fixture(scope="module")
def reference_rows(small):
    """The small sweep run once, in one chunk, in this process."""
    return pd.DataFrame(run_chunk(small, range(small.n_runs)))


def _env():
    env = dict(os.environ)
    env["PYTHONPATH"] = SRC + os.pathsep + env.get("PYTHONPATH", "")
    return env


def _cli(*args, **kw):
    return subprocess.run([sys.executable, "-m", "hydroservo", *args], env=_env(), capture_output=True, text=True,
                          timeout=120, **kw)


def _same(a: pd.DataFrame, b: pd.DataFrame) -> None:
    """Identical rows: same ids, every value equal (NaN where the other has NaN)."""
    a = a.sort_values("id").reset_index(drop=True)
    b = b.sort_values("id").reset_index(drop=True)[list(a.columns)]
    pd.testing.assert_frame_equal(a, b, check_dtype=False, check_exact=True)


# --------------------------------------------------------------------------- points


def test_layout_counts_and_grid(small):
    assert small.n_points == 2 * 3
    assert small.n_runs == small.n_points * 2 * 3 * 2
    specs = small.runs(range(small.n_runs))
    assert [s.id for s in specs] == list(range(small.n_runs))
    # every (point, case, controller, seed index) exactly once
    assert len({(s.point, s.case, s.controller, s.seed_index) for s in specs}) == small.n_runs
    # each grid value with each random draw
    levels = pd.Series([s.factors["simulation.noise_std"] for s in specs]).value_counts()
    assert set(levels.index) == {0.0, 2e-6} and levels.nunique() == 1


def test_values_depend_only_on_the_run_id(small):
    ids = np.random.default_rng(0).permutation(small.n_runs)
    shuffled = {s.id: s for s in small.runs(ids)}
    for k in range(small.n_runs):
        assert small.run(k) == shuffled[k]
    # the same draw for every controller, case and grid value (common random numbers)
    first = [s for s in shuffled.values() if s.point % small.n == 1]
    assert len({s.factors["plant.m"] for s in first}) == 1
    assert len({s.noise_seed for s in first if s.seed_index == 0}) == 1
    assert len({s.noise_seed for s in first}) == 2
    # draws stay inside their bounds; the log-uniform scale is a factor on the nominal value
    nominal = hs.PlantParams().beta_e
    for s in shuffled.values():
        assert 28.0 <= s.factors["plant.m"] <= 52.0 and 0.0 <= s.factors["plant.B"] <= 300.0
        assert 0.5 <= s.factors["plant.beta_e"] / nominal <= 2.0


def test_adding_a_factor_keeps_the_other_draws(small):
    more = parse_sweep(SMALL + '"plant.kt" = { scale = [0.5, 2.0] }\n', "more.toml")
    for k in (0, 17, small.n_runs - 1):
        a, b = small.run(k).factors, more.run(k).factors
        assert {key: b[key] for key in a} == a and "plant.kt" in b
    other_seed = parse_sweep(SMALL.replace("seed = 11", "seed = 12"), "s12.toml")
    assert other_seed.run(5).factors["plant.m"] != small.run(5).factors["plant.m"]


def test_python_objects_round_trip_through_toml():
    sw = Sweep(name="py", cases=("sine1",), controllers=("fofa", "pid"), duration=0.5, seeds=1, seed=3,
               grid={"simulation.delay_samples": [0, 1]},
               random={"plant.kt": Scale(0.5, 2.0, log=True), "plant.B": Uniform(0.0, 200.0),
                       "simulation.dt": Choice((2.5e-4, 5e-4))}, n=4)
    back = parse_sweep(sw.to_toml(), "back.toml")
    assert back.n_runs == sw.n_runs == 2 * 4 * 1 * 2
    assert [back.run(k) for k in range(back.n_runs)] == [sw.run(k) for k in range(sw.n_runs)]


def test_chunking_and_order_do_not_change_rows(small, reference_rows):
    ids = list(range(small.n_runs))
    parts = [ids[i::5] for i in range(5)][::-1]  # interleaved chunks, last first
    rows = pd.DataFrame([r for part in parts for r in run_chunk(small, part, threads=1)])
    _same(reference_rows, rows)
    # a run is the same as hs.simulate with its inputs
    r = reference_rows.iloc[37]
    spec = small.run(37)
    sc = small.scenario(spec)
    x0 = (hs.reference(spec.case).evaluate(np.zeros(1))[0, 0] + sc.settings.x0_offset, 0.0, 0.0)
    res = hs.simulate(sc.plant, sc.controller, spec.case, sc.duration, sc.settings.dt, seed=spec.noise_seed,
                      noise_std=sc.settings.noise_std, x0=x0, steady_window=small.steady_window)
    assert hs.metrics(res)["steady_max_abs_error"] == r["steady_max_abs_error"]


# --------------------------------------------------------------------------- bad files

_HEAD = '[sweep]\nname = "bad"\ncases = ["sine2"]\ncontrollers = ["fofa"]\nduration = 1.0\n'


@pytest.mark.parametrize("body, line, needles", [
    (_HEAD + '\n[grid]\n"plant.mass" = [30.0]\n', 8, ["plant.mass", "unknown key", "plant.* keys: m, A"]),
    (_HEAD + '\n[grid]\n"plant.m" = [40.0]\n"valve.kt" = [1.0]\n', 9, ["valve.kt", "unknown table", "plant"]),
    (_HEAD + 'sedes = 3\n', 6, ["sweep.sedes", "unknown key", "seeds"]),
    (_HEAD + '\n[random]\nn = 4\n"plant.m" = { uniform = [52.0, 28.0] }\n', 9, ["plant.m", "low 52.0 > high 28.0"]),
    (_HEAD + '\n[random]\nn = 0\n"plant.m" = { uniform = [28.0, 52.0] }\n', 8, ["random.n", "n = 0", ">= 1"]),
    (_HEAD + 'seeds = 0\n', 6, ["sweep.seeds", "seeds = 0", "an integer >= 1"]),
    (_HEAD + '\n[random]\nn = 2\n"plant.m" = { uniform = [-5.0, 52.0] }\n', 9, ["plant.m", "-5.0", "a number > 0"]),
    (_HEAD + '\n[grid]\n"plant.Ct" = [0.0, -1e-12]\n', 8, ["plant.Ct", "-1e-12", "a number >= 0"]),
    (_HEAD.replace('["sine2"]', '["sine2", "sine3"]'), 3, ["sweep.cases", "unknown case 'sine3'", "sine1, sine2, p2p"]),
    (_HEAD.replace('["fofa"]', '["fofa", "mpc"]'), 4, ["sweep.controllers", "unknown controller 'mpc'", "fofa, lofc, pid"]),
    (_HEAD + '\n[grid]\n"simulation.dt" = [5e-4, 3e-4]\n', 8, ["simulation.dt", "whole multiple"]),
    (_HEAD + '\n[random]\nn = 2\n"simulation.delay_samples" = { uniform = [0, 1] }\n', 9,
     ["simulation.delay_samples", "needs a list", "values = [...]"]),
    (_HEAD + '\n[random]\nn = 2\n"fofa.gamma" = { uniform = [0.0, 1.0] }\n', 9, ["fofa.gamma", "scale"]),
    (_HEAD + '\n[random]\nn = 2\n"plant.kt" = { scale = [0.0, 2.0], log = true }\n', 9, ["plant.kt", "log-uniform low"]),
    (_HEAD + '\n[grid]\n"plant.m" = [40.0]\n\n[random]\nn = 2\n"plant.m" = { uniform = [30.0, 50.0] }\n', 12,
     ["plant.m", "both a grid key and a random key"]),
    (_HEAD + '\n[sweeps]\nx = 1\n', 7, ["sweeps", "unknown table", "[sweep], [grid], [random]"]),
])
def test_bad_file_names_key_line_and_what_is_allowed(body, line, needles):
    with pytest.raises(hs.ConfigError) as info:
        parse_sweep(body, "bad.toml")
    msg = str(info.value)
    assert msg.startswith(f"bad.toml:{line}: "), msg
    for needle in needles:
        assert needle in msg, (needle, msg)


def test_cli_refuses_a_bad_file_before_any_run(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(_HEAD + '\n[random]\nn = 3\n"plant.beta_e" = { scale = [2.0, 0.5] }\n', encoding="utf-8")
    store = tmp_path / "s.sqlite"
    proc = _cli("sweep", str(bad), "--store", str(store))
    assert proc.returncode == 2
    assert f"{bad}:9: plant.beta_e: low 2.0 > high 0.5" in proc.stderr
    assert "Traceback" not in proc.stderr
    assert not store.exists()


# --------------------------------------------------------------------------- runs that fail


def test_runs_that_diverge_or_raise_are_stored_and_the_sweep_goes_on(tmp_path):
    d = hs.FOFA.paper_literal()  # the sweep's configuration
    high = tuple((t + h) / 2 for t, h in zip(d.theta0, d.theta_max))  # valid theta0 with the printed bounds
    low_max = tuple((t + x) / 2 for t, x in zip(d.theta0, high))  # valid theta_max with the printed theta0
    sw = Sweep(name="fail", cases=("sine1",), controllers=("fofa", "pid"), duration=1.0, steady_window=0.5,
               configuration="paper", seeds=1,
               grid={"fofa.theta0": [d.theta0, high], "fofa.theta_max": [d.theta_max, low_max]})
    outcome = hs.run_sweep(sw, tmp_path / "f.sqlite")
    df = hs.load_sweep(tmp_path / "f.sqlite")
    assert outcome.ran == len(df) == sw.n_runs == 8
    fofa = df[df["controller"] == "fofa"].set_index("point")
    # the one impossible combination: theta0 above theta_max
    err = fofa.loc[3]
    assert err["status"] == ERROR and "theta0" in err["message"] and np.isnan(err["steady_max_abs_error"])
    # the paper's printed FOFA gains drive θ̂1 to 0 (README): stored with when and why
    div = fofa.loc[0]
    assert div["status"] == hs.Status.THETA1_NONPOSITIVE.value and 0 < div["t_stop"] < 1.0
    assert div["message"] == hs.Status(div["status"]).describe(div["t_stop"])
    # PID's runs, after and between those, are all there
    assert (df[df["controller"] == "pid"]["status"] != ERROR).all()


# --------------------------------------------------------------------------- store, resume


def test_store_rejects_duplicates_and_keeps_provenance(tmp_path, small, reference_rows):
    from hydroservo.experiments.store import SweepStore

    path = tmp_path / "s.sqlite"
    with SweepStore.create(path, small, hs.__version__) as db:
        rows = reference_rows.to_dict("records")[:5]
        db.insert(rows)
        with pytest.raises(sqlite3.IntegrityError):
            db.insert(reference_rows.to_dict("records")[4:8])  # run 4 again: the whole chunk is refused
        assert db.count() == 5
        assert list(db.missing_ids()[:3]) == [5, 6, 7]
        meta = db.meta()
    assert meta["sweep_text"] == SMALL and meta["hydroservo_version"] == hs.__version__
    base = json.loads(meta["base"])  # the configuration the factors were applied to
    assert set(base) == {"plant", *small.controllers}
    for name in small.controllers:
        assert base[name] == json.loads(json.dumps(json_safe(small.base_fields()[name])))
        assert base[name]["reach_time"] == small.base_controller(name).reach_time
    with pytest.raises(hs.ConfigError, match="exists already"):
        SweepStore.create(path, small, hs.__version__)
    other = parse_sweep(SMALL.replace("n = 3", "n = 4"), "other.toml")
    with pytest.raises(hs.ConfigError, match="text differs"):
        hs.run_sweep(other, path, resume=True)


def _count(path: Path) -> int:
    try:
        with sqlite3.connect(f"file:{path}?mode=ro", uri=True, timeout=5) as conn:
            return conn.execute("SELECT COUNT(*) FROM runs").fetchone()[0]
    except sqlite3.OperationalError:  # not created yet
        return 0


#: The sweep CLI in a child that SIGKILLs itself while it computes its third chunk, the two before
#: it stored: a kill partway through at the same point on any machine (a kill timed by polling
#: the store from outside came too late under load, once the whole sweep was stored).
_KILLED_CHILD = """
import os, signal, sys
from hydroservo.experiments.sweep import run as sweep_run
from hydroservo.cli.app import main

compute, calls = sweep_run.run_chunk, []

def run_chunk(sweep, ids, threads=None):
    calls.append(ids)
    rows = compute(sweep, ids, threads)
    if len(calls) == 3:  # computed, not yet stored
        os.kill(os.getpid(), signal.SIGKILL)
    return rows

sweep_run.run_chunk = run_chunk
sys.exit(main(sys.argv[1:]))
"""


def test_resume_after_sigkill_runs_exactly_the_missing_ids(tmp_path, small, reference_rows):
    sweep_file = tmp_path / "small.toml"
    sweep_file.write_text(SMALL, encoding="utf-8")
    sw = parse_sweep(SMALL, str(sweep_file))
    store = tmp_path / "killed.sqlite"
    child = tmp_path / "killed_child.py"
    child.write_text(_KILLED_CHILD, encoding="utf-8")
    proc = subprocess.run([sys.executable, str(child), "sweep", str(sweep_file), "--store", str(store), "--chunk", "3",
                           "--quiet"], env=_env(), capture_output=True, text=True, timeout=120)
    assert proc.returncode == -signal.SIGKILL, proc.stderr
    partial = _count(store)
    assert partial == 6 < sw.n_runs  # the two whole chunks stored before the kill, nothing of the third
    proc2 = _cli("sweep", str(sweep_file), "--store", str(store), "--resume")
    assert proc2.returncode == 0, proc2.stderr
    assert f"stored {sw.n_runs - partial} runs" in proc2.stdout
    assert proc2.stderr == ""  # no progress bar when stderr is not a terminal
    df = hs.load_sweep(store)
    assert df["id"].tolist() == list(range(sw.n_runs))  # every id once
    _same(pd.DataFrame(run_chunk(sw, range(sw.n_runs))), df)


# --------------------------------------------------------------------------- export, report


def test_export_csv_and_report(tmp_path, small, reference_rows):
    store = tmp_path / "s.sqlite"
    hs.run_sweep(small, store, chunk=7)
    df = hs.load_sweep(store)
    _same(reference_rows, df)
    csv = tmp_path / "s.csv"
    proc = _cli("sweep-export", str(store), "--csv", str(csv))
    assert proc.returncode == 0, proc.stderr
    back = pd.read_csv(csv, keep_default_na=False, na_values=[""])
    assert back["id"].tolist() == list(range(small.n_runs))
    np.testing.assert_array_equal(back["steady_max_abs_error"].to_numpy(), df["steady_max_abs_error"].to_numpy())
    np.testing.assert_array_equal(back["plant.m"].to_numpy(), df["plant.m"].to_numpy())

    proc = _cli("sweep-report", str(store), "--out", str(tmp_path / "rep"))
    assert proc.returncode == 0, proc.stderr
    text = (tmp_path / "rep" / "SUMMARY.md").read_text(encoding="utf-8")
    for png in ("error_distribution.png", "error_vs_factors.png", "failure_map.png", "win_map.png"):
        assert (tmp_path / "rep" / png).stat().st_size > 1000 and f"]({png})" in text


def test_summary_figures_agree_with_the_rows(small, reference_rows):
    from hydroservo.experiments.sweep.report import STEADY, summary_table, winners

    df = reference_rows.copy()
    df.loc[df.index[:4], "status"] = "pressure_limit"  # pretend a few diverged
    summary = summary_table(df)
    for r in summary.to_dict("records"):
        g = df[(df["case"] == r["case"]) & (df["controller"] == r["controller"])]
        ok = g[g["status"] == "ok"][STEADY]
        assert r["median"] == pytest.approx(np.median(ok), rel=1e-12)
        assert r["worst"] == ok.max()
        assert r["diverged"] == (g["status"] != "ok").sum()
    w = winners(df)
    assert len(w) == small.n_points * len(small.cases) * small.seeds
    for case, g in summary.groupby("case"):
        assert g["best_share"].sum() == pytest.approx(1.0)
    # a comparison's winner has the smallest steady error of that point, case and seed
    some = w.iloc[5]
    rivals = df[(df["point"] == some["point"]) & (df["case"] == some["case"]) & (df["seed_index"] == some["seed_index"])]
    assert rivals.loc[rivals[STEADY].idxmin(), "controller"] == some["winner"]


def test_shipped_studies():
    root = Path(__file__).resolve().parents[1] / "examples"
    rob = hs.load_sweep_file(root / "robustness.toml")
    assert set(rob.cases) == {"sine1", "sine2", "p2p"} and set(rob.controllers) == {"fofa", "lofc", "pid"}
    assert rob.n_runs // len(rob.controllers) >= 3000
    for key in ("plant.m", "plant.kt", "plant.beta_e", "plant.B", "plant.Ct", "plant.Ps", "simulation.noise_std",
                "simulation.dt", "simulation.delay_samples", "simulation.x0_offset"):
        assert key in rob.factor_keys
    noise = hs.load_sweep_file(root / "noise.toml")
    assert noise.seeds >= 4 and "simulation.noise_std" in noise.grid


def test_default_path_imports_no_dask(tmp_path):
    code = ("import sys, hydroservo as hs\n"
            f"sw = hs.Sweep(name='t', cases=('p2p',), controllers=('pid',), duration=0.1, steady_window=0.05)\n"
            f"hs.run_sweep(sw, {str(tmp_path / 'x.sqlite')!r})\n"
            "bad = [m for m in sys.modules if m.split('.')[0] in ('dask', 'distributed')]\n"
            "assert not bad, bad\n")
    proc = subprocess.run([sys.executable, "-c", code], env=_env(), capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr


def test_the_claim_sentence_says_each_comparison_as_it_is():
    """A winner that fails more often than one rival and less often than another is said so."""
    pd = pytest.importorskip("pandas")
    from hydroservo.experiments.sweep import report as sr
    from hydroservo.experiments.sweep import tables

    rows = []
    fails = {"fofa": 3, "lofc": 1, "pid": 8}  # of 10 comparisons each; fofa wins where it completes
    for point in range(10):
        for ctrl, n_fail in fails.items():
            ok = point >= n_fail
            err = {"fofa": 1e-6, "lofc": 1e-5, "pid": 1e-4}[ctrl]
            rows.append({**{k: 0 for k in tables._KEYS}, "point": point, "controller": ctrl,
                         "status": "ok" if ok else "pressure_limit", sr.STEADY: err if ok else np.nan,
                         "case": "sine2"})
    df = pd.DataFrame(rows)
    summary = df.assign(runs=1, diverged=(df["status"] != "ok").astype(int), errors=0)
    text = sr.claim_sentence(df, summary, [])
    assert "FOFA wins the most comparisons" in text
    assert "more often than LOFC (10.0 %)" in text and "less often than PID (80.0 %)" in text
    assert "about as often" not in text


@pytest.mark.skipif(sys.platform != "linux", reason="uses a Linux pseudo-terminal")
def test_a_terminal_gets_a_progress_bar_with_eta(tmp_path):
    """On a terminal (a pseudo-terminal 100 columns wide) the sweep shows tqdm's bar with the
    run count and its rate/ETA field; off a terminal it stays quiet (tested above)."""
    import fcntl
    import os
    import pty
    import struct
    import subprocess
    import termios

    sweep_file = tmp_path / "bar.toml"
    sweep_file.write_text('[sweep]\nname = "bar"\ncases = ["sine2"]\ncontrollers = ["pid"]\nduration = 1.0\n'
                          'steady_window = 0.5\nseeds = 40\nseed = 1\n', encoding="utf-8")
    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 30, 100, 0, 0))
    proc = subprocess.Popen([sys.executable, "-m", "hydroservo", "sweep", str(sweep_file), "--store",
                             str(tmp_path / "bar.sqlite")], stdin=slave, stdout=slave, stderr=slave)
    os.close(slave)
    out = b""
    while True:
        try:
            data = os.read(master, 4096)
        except OSError:  # the terminal closed with the process
            break
        if not data:
            break
        out += data
    assert proc.wait(timeout=300) == 0
    text = out.decode(errors="replace")
    assert "sweep bar: 100%" in text and "40/40" in text and "run/s]" in text


def test_a_sweep_over_another_plant_model_varies_its_own_keys(tmp_path):
    """plant_model = "servo_valve" makes plant.tau_v a factor; its runs are the plant model's,
    identical to hs.simulate on the same plant."""
    text = ('[sweep]\nname = "spool"\ncases = ["sine2"]\ncontrollers = ["lofc"]\nduration = 0.5\n'
            'plant_model = "servo_valve"\n\n[grid]\n"plant.tau_v" = [0.0, 2e-3]\n')
    sw = parse_sweep(text, "spool.toml")
    assert parse_sweep(sw.to_toml(), "back.toml").plant_model == "servo_valve"
    rows = run_chunk(sw, list(range(sw.n_runs)), threads=1)
    for k, row in enumerate(rows):
        sc = sw.scenario(sw.run(k))
        assert isinstance(sc.plant, hs.ServoValvePlantParams) and sc.plant.tau_v == row["plant.tau_v"]
        res = hs.simulate(sc.plant, sc.controller, "sine2", 0.5, seed=sc.seed)
        assert row["status"] == res.status == "ok"
        assert row["max_abs_error"] == hs.metrics(res)["max_abs_error"]
        assert row["rms_error"] == hs.metrics(res)["rms_error"]
    with pytest.raises(hs.ConfigError, match="plant.tau_v"):
        parse_sweep(text.replace('plant_model = "servo_valve"\n', ""), "ideal.toml")
    with pytest.raises(hs.ConfigError, match="plant_model"):
        parse_sweep(text.replace('"servo_valve"', '"hydrostatic"'), "bad.toml")


# --------------------------------------------------------------------------- feasibility

FEAS = """\
[sweep]
name = "feas"
cases = ["sine1", "p2p"]
controllers = ["fofa", "lofc"]
duration = 3.0
steady_window = 1.0
seeds = 1
seed = 3

[grid]
"plant.Ps" = [7e6, 2e5]
"""


def test_an_infeasible_point_is_flagged_and_not_counted_as_a_controller_failure(tmp_path):
    """Point 1's true supply is 0.2 MPa (the controllers keep their 7 MPa): the references ask
    more force and flow than the cylinder has. Its runs are stored with feasible = 0 and the
    limits, and the summary, the comparisons and the CLI line keep them apart; point 0's runs
    are feasible and judged as before."""
    from hydroservo.experiments.sweep.report import (
        conclusion,
        feasibility_sentence,
        markdown_table,
        summary_table,
        winners,
    )

    sweep_file = tmp_path / "feas.toml"
    sweep_file.write_text(FEAS, encoding="utf-8")
    store = tmp_path / "feas.sqlite"
    proc = _cli("sweep", str(sweep_file), "--store", str(store))
    assert proc.returncode == 0, proc.stderr
    df = hs.load_sweep(store)
    bad, good = df[df["point"] == 1], df[df["point"] == 0]
    assert (bad["feasible"] == 0).all() and set(bad["infeasible_limits"]) == {"velocity,force"}
    assert (good["feasible"] == 1).all() and good["infeasible_limits"].isna().all()
    assert (good["status"] == "ok").all()
    failed_apart = int((bad["status"] != "ok").sum())
    assert failed_apart >= 1  # a run that did not complete ... which no controller is blamed for
    assert f"{len(bad)} infeasible, not counted" in proc.stdout and f"({len(good)} ok;" in proc.stdout

    summary = summary_table(df)
    for r in summary.to_dict("records"):
        assert (r["runs"], r["infeasible"], r["ok"], r["diverged"], r["errors"]) == (2, 1, 1, 0, 0)
    assert len(winners(df)) == len(good) // 2  # the feasible comparisons only
    assert "infeasible (not counted)" in markdown_table(summary)
    assert "does not complete 0 of its 2 feasible runs (0.0 %)" in conclusion(df, summary)
    assert feasibility_sentence(df).startswith(f"{len(bad)} run(s) (2 point × case) ask more than their plant")

    proc = _cli("sweep-report", str(store), "--out", str(tmp_path / "rep"))
    assert proc.returncode == 0, proc.stderr
    assert "kept apart, not counted" in (tmp_path / "rep" / "SUMMARY.md").read_text(encoding="utf-8")


def test_a_feasible_sweep_flags_nothing(reference_rows):
    from hydroservo.experiments.sweep.report import (
        feasibility_sentence,
        markdown_table,
        summary_table,
    )

    assert (reference_rows["feasible"] == 1).all() and reference_rows["infeasible_limits"].isna().all()
    summary = summary_table(reference_rows)
    assert (summary["infeasible"] == 0).all() and "infeasible" not in markdown_table(summary)
    assert feasibility_sentence(reference_rows).startswith("Every run's reference is feasible")


def _as_version_1(path: Path, keep: int) -> None:
    """Make a store what a version-1 hydroservo wrote: no feasibility columns, the first ``keep`` runs."""
    with sqlite3.connect(path) as conn:
        conn.execute("DELETE FROM runs WHERE id >= ?", (keep,))
        conn.execute('ALTER TABLE runs DROP COLUMN "feasible"')
        conn.execute('ALTER TABLE runs DROP COLUMN "infeasible_limits"')
        conn.execute("UPDATE meta SET value = '1' WHERE key = 'schema_version'")


def test_a_store_from_before_the_feasibility_columns_resumes_and_is_completed(tmp_path, small, reference_rows):
    """A version-1 store (no feasible column) is still read and reported (feasibility: not
    recorded, every run counted) and still resumes: the columns are added, filled for the runs
    it held, and the rows are those of a fresh sweep."""
    from hydroservo.experiments.store import SweepStore
    from hydroservo.experiments.sweep.report import feasibility_sentence, summary_table

    store = tmp_path / "old.sqlite"
    hs.run_sweep(small, store)
    _as_version_1(store, keep=10)
    old = hs.load_sweep(store)
    assert "feasible" not in old and len(old) == 10
    assert (summary_table(old)["infeasible"] == 0).all()
    assert feasibility_sentence(old).startswith("Feasibility was not recorded")
    outcome = hs.run_sweep(small, store, resume=True)
    assert outcome.ran == small.n_runs - 10
    with SweepStore.open(store) as db:
        assert db.has_feasibility and db.meta()["schema_version"] == "2"
    df = hs.load_sweep(store)
    _same(reference_rows, df)  # the added columns hold what a fresh sweep stores


# --------------------------------------------------------------------------- references: CSV, sized

def _write_csv(path, amplitude=0.01, f=0.5, span=2.0):
    t = np.arange(0.0, span + 1e-12, 0.01)
    np.savetxt(path, np.c_[t, amplitude * np.sin(2 * np.pi * f * t) ** 2], delimiter=",", header="t,x", comments="")


def test_a_csv_case_runs_its_samples_as_hs_simulate_does(tmp_path):
    """A case that names a CSV file (relative to the sweep file) is that SampledReference: every
    run's metrics equal hs.simulate's on the same reference, plant, controller and seed; the
    file's SHA-256 is in the sweep's text, so --resume refuses a store made with other samples."""
    _write_csv(tmp_path / "move.csv")
    text = ('[sweep]\nname = "own"\ncases = ["move.csv", "sine2"]\ncontrollers = ["lofc", "pid"]\nduration = 2.0\n'
            'steady_window = 1.0\n\n[grid]\n"simulation.noise_std" = [0.0, 1e-6]\n')
    (tmp_path / "own.toml").write_text(text, encoding="utf-8")
    sw = hs.experiments.sweep.load_sweep_file(tmp_path / "own.toml")
    ref = hs.SampledReference.from_csv(tmp_path / "move.csv")
    assert np.array_equal(sw.case_reference("move.csv").x, ref.x) and "# reference move.csv sha256 " in sw.text
    rows = run_chunk(sw, list(range(sw.n_runs)), threads=1)
    for k, row in enumerate(rows):
        sc = sw.scenario(sw.run(k))
        assert sc.reference is (sw.case_reference("move.csv") if row["case"] == "move.csv" else sc.reference)
        res = sc.simulate()  # one hs.simulate call, beside the sweep's batches
        assert row["status"] == res.status and row["feasible"] == 1
        assert row["status"] == "ok" or row["controller"] == "pid"  # the 6 dB / 30° PID may lose tracking
        assert row["max_abs_error"] == hs.metrics(res)["max_abs_error"] and row["rms_error"] == hs.metrics(res)["rms_error"]
    store = tmp_path / "own.sqlite"
    proc = _cli("sweep", str(tmp_path / "own.toml"), "--store", str(store))
    assert proc.returncode == 0, proc.stderr
    assert set(hs.load_sweep(store)["case"]) == {"move.csv", "sine2"}
    _write_csv(tmp_path / "move.csv", amplitude=0.02)  # other samples under the same name
    proc = _cli("sweep", str(tmp_path / "own.toml"), "--store", str(store), "--resume")
    assert proc.returncode == 2 and "sweep" in proc.stderr


@pytest.mark.parametrize("body, needles", [
    ('cases = ["missing.csv"]', ("cases", "cannot read the reference file 'missing.csv'")),
    ('cases = ["bad.csv"]', ("cases", "reference file 'bad.csv'", "header")),
    ('cases = ["sine2"]\nsize_to_plant = 1', ("size_to_plant", "true or false")),
    ('cases = ["sine9"]', ("unknown case 'sine9'", "or a CSV file")),
])
def test_a_bad_case_or_size_to_plant_names_the_key(tmp_path, body, needles):
    (tmp_path / "bad.csv").write_text("a,b\n0,0\n1,1\n", encoding="utf-8")
    path = tmp_path / "s.toml"
    path.write_text(f'[sweep]\nname = "s"\n{body}\ncontrollers = ["lofc"]\nduration = 1.0\n', encoding="utf-8")
    with pytest.raises(hs.ConfigError) as info:
        hs.experiments.sweep.load_sweep_file(path)
    assert all(n in str(info.value) for n in needles), str(info.value)


def test_size_to_plant_sizes_the_named_cases_for_the_base_plant(tmp_path):
    """On a short cylinder (the Esposito example, stroke 0.25 m) the paper's 0.5 m sine is
    infeasible; with size_to_plant = true the case is hs.reference(case, plant=base), feasible,
    and the designed LOFC completes it; the key round-trips through to_toml."""
    from hydroservo.config import load_config

    src = Path(__file__).resolve().parents[1] / "examples" / "cylinders" / "esposito_ex17_2.toml"
    (tmp_path / "esposito.toml").write_text(src.read_text(encoding="utf-8") + "\n[design]\n", encoding="utf-8")
    cfg = load_config(tmp_path / "esposito.toml")  # LOFC.for_plant of the cylinder
    text = '[sweep]\nname = "sized"\ncases = ["sine2"]\ncontrollers = ["lofc"]\n'  # 20 s: 0.5 m of travel
    plain = parse_sweep(text, "s.toml")
    sized = parse_sweep(text + "size_to_plant = true\n", "s.toml")
    plain, sized = (dataclasses_replace(s, config=cfg) for s in (plain, sized))
    expected = hs.reference("sine2", plant=cfg.plant)
    assert sized.case_reference("sine2") == expected != plain.case_reference("sine2")
    assert parse_sweep(sized.to_toml(), "back.toml").size_to_plant
    rows = {name: run_chunk(s, [0], threads=1)[0] for name, s in (("plain", plain), ("sized", sized))}
    assert rows["plain"]["feasible"] == 0 and rows["sized"]["feasible"] == 1 and rows["sized"]["status"] == "ok"


def dataclasses_replace(obj, **changes):
    import dataclasses

    return dataclasses.replace(obj, **changes)


def test_the_fingerprint_tells_configurations_apart(small):
    from hydroservo.experiments.sweep.report import fingerprint

    base = small.base_fields()
    assert fingerprint(base) == fingerprint(json.loads(json.dumps(json_safe(base))))  # what a store keeps
    changed = {**base, small.controllers[0]: {**base[small.controllers[0]], "k1": 1.0}}
    assert fingerprint(changed) != fingerprint(base)


def test_the_docs_robustness_block_was_run_with_todays_defaults():
    """docs/robustness.md's sweep block names the fingerprint of the configuration its store ran;
    it must be today's, or the block describes other defaults (rerun the sweep, then
    scripts/update_readme_sweep.py)."""
    from hydroservo.experiments.sweep import load_sweep_file
    from hydroservo.experiments.sweep.report import fingerprint

    root = Path(__file__).resolve().parent.parent
    text = (root / "docs" / "robustness.md").read_text(encoding="utf-8")
    block = text.split("<!-- sweep-summary:start -->", 1)[1].split("<!-- sweep-summary:end -->", 1)[0]
    today = fingerprint(load_sweep_file(root / "examples" / "robustness.toml").base_fields())
    assert f"fingerprint `{today}`" in block
