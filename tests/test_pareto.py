"""Pareto fronts (issue 14, item 5): the non-dominated filter and the knee, the objectives with
failures counted as failures, the margin constraint, the search's seed, the stored fronts and the
report's table generated from them, the figure, the CLI and bad input."""

from __future__ import annotations

import copy
import json
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from matplotlib.image import imread

import hydroservo as hs
from hydroservo.cli import main
from hydroservo.errors import ParameterError, ParameterTypeError
from hydroservo.experiments.studies import pareto as study
from hydroservo.experiments.tuning.constraints import MIN_GAIN_MARGIN_DB, MIN_PHASE_MARGIN_DEG
from hydroservo.experiments.tuning.pareto import (ACTIVITY_PENALTY, FAILURE_PENALTY, evaluate_design, knee_index,
                                                  loop_violation, non_dominated, pareto_search)
from hydroservo.experiments.tuning.pareto_design import DesignRun, DesignSet, SineFromRest, default_design_set
from hydroservo.plotting import plot_pareto_fronts
from hydroservo.report.sections.pareto import knee_table, render_markdown

# Short runs: 1.5 s with a 0.5 s steady window.
FAST = dict(duration=1.5, steady_window=0.5)
ONE_WEIGHT = [(1 / 3, 1 / 3, 1 / 3)]


def _run(tracking_bound=None, **kw) -> DesignRun:
    s = hs.RunSettings(dt=5e-4, tracking_bound=tracking_bound, **{**FAST, **kw})
    return DesignRun(hs.PlantParams(), hs.reference("sine2"), s, 0, label="sine2 nominal")


def _tiny_design(n_env: int = 2) -> DesignSet:
    return default_design_set(n_env, 0, references={"sine2": hs.reference("sine2")}, **FAST)


# --------------------------------------------------------------------------- the front and the knee
points_st = st.lists(st.tuples(*(st.sampled_from([0.5, 1.0, 2.0, 3.0]),) * 3), min_size=1, max_size=25)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(points_st)
def test_the_front_is_the_non_dominated_set(pts):
    p = np.array(pts, dtype=float)
    keep = non_dominated(p)
    front = p[keep]

    def dominates(a, b):
        return np.all(a <= b) and np.any(a < b)

    for i in range(front.shape[0]):  # nothing on the front is dominated, by anything
        assert not any(dominates(q, front[i]) for q in p)
    for j in set(range(len(p))) - set(keep):  # everything left out is dominated or a repeat of a kept point
        assert any(dominates(f, p[j]) for f in front) or any(np.array_equal(f, p[j]) for f in front)
    assert len({tuple(r) for r in front}) == len(front)


def test_non_dominated_on_a_known_set_and_bad_input():
    p = np.array([[1, 3, 1], [3, 1, 1], [2, 2, 2], [3, 3, 3], [1, 3, 1]], dtype=float)
    assert list(non_dominated(p)) == [0, 1, 2]
    with pytest.raises(ParameterError, match="points"):
        non_dominated([1.0, 2.0])
    with pytest.raises(ParameterError, match="NaN"):
        non_dominated([[1.0, math.nan, 1.0]])


def test_the_knee_is_the_balanced_point_among_those_that_complete():
    front = np.array([[1e-8, 1.5, 100.0],   # best nominal, but fails on the envelope
                      [1e-7, 1e-4, 10.0],   # balanced
                      [1e-4, 1e-3, 1.0],
                      [1e-6, 1e-5, 1000.0]])
    assert knee_index(front) == 1
    assert knee_index(front[[0]]) == 0  # every point fails: the knee is still one of them
    with pytest.raises(ParameterError, match="front"):
        knee_index(np.zeros((0, 3)))
    with pytest.raises(ParameterError, match="front"):
        knee_index([[1.0, -1.0, 1.0]])


# --------------------------------------------------------------------------- objectives and failures
def test_failures_count_as_failures_lost_tracking_included():
    """A run that stops with lost_tracking scores 1-2 m, on the nominal objective and in the
    envelope percentile, and a failed nominal run makes the activity the stated penalty."""
    ok, lost = _run(), _run(tracking_bound=1e-9)
    lofc = hs.LOFC()
    assert hs.run_scenarios([lost.scenario(lofc)])[0].status == "lost_tracking"
    good = DesignSet([ok], [ok] * 10)
    ev = evaluate_design([lofc], good)
    assert ev.nominal_error[0] < 1e-2 and ev.envelope_p90[0] < 1e-2 and ev.envelope_failures[0] == 0
    assert 0 < ev.activity[0] < ACTIVITY_PENALTY and ev.nominal_failures[0] == 0

    one_bad = DesignSet([ok], [ok] * 9 + [lost])  # 10 % fail: the nearest-rank p90 is a completed run's
    ev = evaluate_design([lofc], one_bad)
    assert ev.envelope_failures[0] == 1 and ev.envelope_p90[0] < FAILURE_PENALTY
    two_bad = DesignSet([ok], [ok] * 8 + [lost] * 2)  # 20 % fail: the p90 is a failure
    ev = evaluate_design([lofc], two_bad)
    assert ev.envelope_failures[0] == 2 and FAILURE_PENALTY <= ev.envelope_p90[0] <= 2 * FAILURE_PENALTY

    bad_nominal = DesignSet([ok, lost], [ok])
    ev = evaluate_design([lofc], bad_nominal)
    assert FAILURE_PENALTY <= ev.nominal_error[0] <= 2 * FAILURE_PENALTY
    assert ev.nominal_failures[0] == 1 and ev.activity[0] == ACTIVITY_PENALTY and math.isnan(ev.chattering[0])


def test_an_infeasible_run_is_skipped_and_no_candidate_is_charged_for_it():
    """A run whose valve is 10⁴× too small for sine2 (hs.feasibility: velocity) is moved out of
    the envelope list into ``skipped`` when the set is built: the objectives are those of the
    feasible runs alone (bit for bit), the provenance names it, and a list with no feasible run is
    refused, naming it. Without the skip, the run stops and costs the candidate a failure."""
    ok = _run()
    bad = DesignRun(hs.PlantParams().replace(kt=hs.PlantParams().kt * 1e-4), hs.reference("sine2"), ok.settings, 0,
                    label="sine2: kt=0.0001×")
    lofc = hs.LOFC()
    assert not hs.run_scenarios([bad.scenario(lofc)])[0].ok  # the controller would be blamed
    with_bad = DesignSet([ok], [ok] * 9 + [bad] * 2)
    assert len(with_bad.envelope) == 9 and [(n, r.label) for n, r, _ in with_bad.skipped] == [("envelope", bad.label)] * 2
    assert with_bad.skipped[0][2].limits == ("velocity",)
    ev, ref = evaluate_design([lofc], with_bad), evaluate_design([lofc], DesignSet([ok], [ok] * 9))
    assert ev.envelope_failures[0] == 0 and ev.envelope_p90[0] == ref.envelope_p90[0] < FAILURE_PENALTY
    d = with_bad.to_dict()
    assert [(x["label"], x["list"], x["limits"]) for x in d["skipped"]] == [(bad.label, "envelope", ["velocity"])] * 2
    assert "skipped" not in DesignSet([ok], [ok]).to_dict()  # a feasible set stores as before
    with pytest.raises(ParameterError, match=r"DesignSet.nominal.*sine2: kt=0.0001×: not feasible: velocity"):
        DesignSet([bad], [ok])


def test_the_objectives_are_the_runs_metrics():
    design = _tiny_design(2)
    ctrl = hs.LOFC()
    ev = evaluate_design([ctrl], design)
    outs = hs.run_scenarios(design.scenarios(ctrl))
    nom, env = outs[:len(design.nominal)], outs[len(design.nominal):]
    assert ev.nominal_error[0] == pytest.approx(max(o.metrics["steady_max_abs_error"] for o in nom))
    assert ev.activity[0] == pytest.approx(max(o.metrics["steady_u_total_variation_per_s"] for o in nom))
    assert ev.chattering[0] == pytest.approx(max(o.metrics["chattering_amplitude"] for o in nom))
    vals = sorted(o.metrics["steady_max_abs_error"] if o.ok else 1.0 for o in env)
    assert ev.envelope_p90[0] == pytest.approx(vals[math.ceil(0.9 * len(vals)) - 1], rel=1e-12) or \
        ev.envelope_p90[0] >= FAILURE_PENALTY


# --------------------------------------------------------------------------- margins
def test_loop_violation_is_the_margin_rule():
    design = _tiny_design(1)
    old = hs.PID(kp=11.35, ki=6650.0, kd=9.61, tau_d=8.45e-6)  # the v0.1 tuned PID: conditionally stable
    assert loop_violation(old, design) > 0 and loop_violation(hs.PID.paper_literal(), design) >= 3.0
    low = hs.PID(kp=1.0, ki=1.0, kd=0.01, tau_d=1e-3)
    assert loop_violation(low, design) == 0.0
    assert loop_violation(hs.FOFA(), design) == 0.0 and loop_violation(hs.LOFC(), design) == 0.0


def test_infeasible_pid_candidates_are_not_on_the_front():
    res = pareto_search("pid", _tiny_design(1), budget=5, popsize=4, weights=ONE_WEIGHT, seed=2)
    assert res.infeasible > 0  # some candidates were refused, not simulated
    assert res.u.shape[0] == res.evaluations - res.infeasible
    gm = 10 ** (MIN_GAIN_MARGIN_DB / 20)
    for i in res.front:
        ctrl = res.controller_at(int(i))
        for d in (0, 1):
            m = hs.loop_margins(hs.PlantParams(), ctrl, delay_samples=d)
            assert m.stable and m.upper_gain_margin >= gm * (1 - 1e-3)
            assert not m.lower_gain_margin > (1 + 1e-3) / gm
            assert m.worst_phase_margin >= MIN_PHASE_MARGIN_DEG * (1 - 1e-3)


# --------------------------------------------------------------------------- the search
def test_the_search_is_a_function_of_its_seed_and_its_front_is_non_dominated():
    design = _tiny_design(2)
    a = pareto_search("lofc", design, budget=9, popsize=4, weights=ONE_WEIGHT, seed=3)
    b = pareto_search("lofc", design, budget=9, popsize=4, weights=ONE_WEIGHT, seed=3)
    np.testing.assert_array_equal(a.objectives, b.objectives)
    assert list(a.front) == list(b.front) and a.knee == b.knee
    fr = a.objectives[a.front]
    assert sorted(non_dominated(fr)) == list(range(len(fr)))
    assert sorted(non_dominated(a.objectives)) == sorted(a.front)  # the front is the archive's non-dominated set
    assert a.evaluations == 9 and a.front_rows()[a.knee]["knee"]
    rec = a.record()
    assert rec["budget"] == 9 and rec["seed"] == 3 and len(rec["front"]) == len(a.front)


def test_the_design_set_is_one_argument_built_from_scenarios():
    d = _tiny_design(2)
    ctrl = hs.LOFC()
    again = DesignSet.from_scenarios(d.scenarios(ctrl)[:1], d.scenarios(ctrl)[1:], "from scenarios")
    ea, eb = evaluate_design([ctrl], d), evaluate_design([ctrl], again)
    np.testing.assert_array_equal(ea.objectives(), eb.objectives())
    assert len(d.envelope) == 2 and d.to_dict()["envelope"][0]["reference"] == "sine2"


def test_the_default_design_set_has_references_beyond_the_papers():
    d = default_design_set()
    names = {r.label.split(":")[0] for r in d.nominal}
    assert names == {"sine2", "sine-from-rest", "p2p-fast"}
    assert len(d.envelope) == 24 and all(r.settings.duration == pytest.approx(10.0, abs=1e-3) for r in d.envelope)
    sfr = SineFromRest(0.25, math.pi)
    x, xd, *_ = sfr(np.array([0.0]))
    assert x[0] == 0.0 and xd[0] == pytest.approx(0.25 * math.pi)  # starts at rest position, moving


# --------------------------------------------------------------------------- bad input
@pytest.mark.parametrize("kwargs, err, match", [
    (dict(controller="nope"), ParameterError, "controller"),
    (dict(controller=3), ParameterTypeError, "controller"),
    (dict(design="sine2"), ParameterTypeError, "design"),
    (dict(budget=4), ParameterError, "budget"),
    (dict(budget=9.5), ParameterTypeError, "budget"),
    (dict(weights=[(1, -1, 1)]), ParameterError, "weights"),
    (dict(weights=[(1, 1)]), ParameterError, "weights"),
    (dict(popsize=1), ParameterError, "popsize"),
    (dict(space=hs.experiments.tuning.search_space("pid")), ParameterError, "space"),
])
def test_bad_input_is_refused_by_name(kwargs, err, match):
    args = dict(controller="lofc", design=_tiny_design(1), budget=9, popsize=4, weights=ONE_WEIGHT)
    args.update(kwargs)
    with pytest.raises(err, match=match):
        pareto_search(args.pop("controller"), **args)


def test_bad_design_sets_are_refused():
    with pytest.raises(ParameterError, match="nominal"):
        DesignSet([], [_run()])
    with pytest.raises(ParameterTypeError, match=r"envelope\[0\]"):
        DesignSet([_run()], ["sine2"])
    with pytest.raises(ParameterTypeError, match="Scenario"):
        DesignSet.from_scenarios([_run()], [])
    with pytest.raises(ParameterError, match="n_envelope"):
        default_design_set(0)
    with pytest.raises(ParameterError, match="duration"):
        default_design_set(1, duration=4.0)
    with pytest.raises(ParameterError, match="duration"):
        DesignRun(hs.PlantParams(), hs.reference("sine2"), hs.RunSettings())
    with pytest.raises(ParameterError, match="amplitude"):
        SineFromRest(-1.0)


# --------------------------------------------------------------------------- the stored fronts
def test_the_stored_fronts_hold_every_controller_with_provenance():
    data = study.load_fronts()
    assert set(data["controllers"]) == set(study.CONTROLLERS)
    assert data["budget"] == study.PARETO_BUDGET and data["seed"] == study.PARETO_SEED
    assert data["versions"]["hydroservo"] and data["versions"]["cma"] and data["created"]
    assert data["design"]["nominal"] and data["design"]["envelope"]
    for name, rec in data["controllers"].items():
        assert rec["budget"] == data["budget"] and rec["evaluations"] <= rec["budget"]
        obj = np.array([[p["nominal_error"], p["envelope_p90"], p["activity"]] for p in rec["front"]])
        assert sorted(non_dominated(obj)) == list(range(len(obj))), name  # the stored front is non-dominated
        assert sum(p["knee"] for p in rec["front"]) == 1 and rec["front"][rec["knee"]]["knee"]
    rec = study.study()
    assert [f.name for f in rec.fronts] == list(study.CONTROLLERS)
    shared = study.shared_design_set()  # the stored fronts were searched on the selection study's design set
    assert [r["label"] for r in data["design"]["nominal"]] == [r.label for r in shared.nominal]
    assert len(data["design"]["envelope"]) == len(shared.envelope)


@pytest.mark.parametrize("name", study.CONTROLLERS)
def test_each_stored_knee_scores_its_stored_objectives_today(name):
    """A front point is stored as its fields over the class defaults (``front_controller``): if a
    default moved, the stored point would silently be another controller. Each knee, rebuilt that
    way and run on the shared design set, gives its stored three objectives."""
    data = study.load_fronts()
    rec = data["controllers"][name]
    point = rec["front"][rec["knee"]]
    ev = evaluate_design([study.front_controller(data, name, rec["knee"])], study.shared_design_set())
    for key in ("nominal_error", "envelope_p90", "activity"):
        assert float(getattr(ev, key)[0]) == pytest.approx(point[key], rel=1e-9), key


def test_the_knee_table_is_generated_from_the_stored_record():
    data = study.load_fronts()
    rec = study.records_from_data(data)
    table = knee_table(rec)
    for f in rec.fronts:
        k = f.knee_point
        line = next(x for x in table.splitlines() if x.startswith(f"| {f.display} |"))
        assert f"{k.nominal_error:.3g}" in line and f"{k.envelope_p90:.3g}" in line
        assert f"{k.envelope_failures}/{rec.n_envelope}" in line
    changed = copy.deepcopy(data)
    lofc = changed["controllers"]["lofc"]
    lofc["front"][lofc["knee"]]["nominal_error"] = 1.234e-3
    lofc["front"][lofc["knee"]]["params"]["k1"] = 4321.0
    line = next(x for x in knee_table(study.records_from_data(changed)).splitlines() if x.startswith("| LOFC |"))
    assert "0.00123" in line and "k1 = 4.32e+03" in line
    text = render_markdown(rec)
    assert f"({rec.budget} candidate evaluations)" in text and "pareto_fronts.png" in text
    assert rec.skipped == () and "were skipped" not in text  # the stored design set is feasible throughout
    skipped = copy.deepcopy(data)
    skipped["design"]["skipped"] = [{"label": "p2p: kt=0.0001×", "list": "envelope", "limits": ["velocity"]}]
    srec = study.records_from_data(skipped)
    assert srec.skipped == (("p2p: kt=0.0001×", "velocity"),)
    assert "1 design run whose reference its plant cannot follow" in render_markdown(srec)
    assert "p2p: kt=0.0001× (velocity)." in render_markdown(srec)


def test_bad_stored_data_is_refused(tmp_path):
    with pytest.raises(ParameterError, match="run_search"):
        study.load_fronts(tmp_path / "missing.json")
    with pytest.raises(ParameterError, match="budget"):
        study.records_from_data({"seed": 0})
    with pytest.raises(ParameterTypeError):
        study.records_from_data([1])
    data = study.load_fronts()
    data["controllers"]["fofa"]["knee"] = 10 ** 6
    with pytest.raises(ParameterError, match="knee"):
        study.records_from_data(data)


# --------------------------------------------------------------------------- the figure
def test_the_pareto_figure_is_not_blank_and_its_axes_are_labelled(tmp_path):
    from hydroservo.report.figures import pareto_figure_data

    rec = study.study()
    path = tmp_path / "pareto.png"
    fig = plot_pareto_fronts(pareto_figure_data(rec), path, failure_level=rec.failure_penalty)
    pixels = imread(path)
    assert pixels.shape[0] > 400 and pixels.shape[1] > 800
    assert float(np.std(pixels[..., :3])) > 0.05
    unit = r"\[[^\]]+\]"
    axes = fig.axes
    assert len(axes) == 2
    import re

    assert re.search(unit, axes[0].get_xlabel()) and re.search(unit, axes[0].get_ylabel())
    assert re.search(unit, axes[1].get_xlabel()) and axes[1].get_shared_y_axes().joined(axes[0], axes[1])
    assert all(ax.get_xscale() == "log" and ax.get_yscale() == "log" for ax in axes)
    labels = [t.get_text() for leg in fig.legends for t in leg.get_texts()]
    assert "knee point" in labels and all(any(t.startswith(f.display + " (") for t in labels) for f in rec.fronts)
    with pytest.raises(ValueError):
        plot_pareto_fronts({})


# --------------------------------------------------------------------------- the CLI
def test_cli_pareto_writes_the_fronts_and_refuses_a_bad_budget(tmp_path, capsys):
    out = tmp_path / "fronts"
    code = main(["pareto", "--controller", "lofc", "--budget", "57", "--envelope-runs", "1", "--duration", "5.5",
                 "--out", str(out), "--quiet"])
    assert code == 0
    data = json.loads((out / "pareto.json").read_text())
    assert list(data["controllers"]) == ["lofc"] and data["command"]["budget"] == 57
    assert (out / "pareto_fronts.png").stat().st_size > 1000 and "| LOFC |" in (out / "PARETO.md").read_text()
    assert "LOFC:" in capsys.readouterr().out
    assert main(["pareto", "--controller", "lofc", "--budget", "10", "--out", str(tmp_path / "x"), "--quiet"]) == 2
    assert "--budget" in capsys.readouterr().err


def test_the_docs_block_is_the_stored_records():
    from pathlib import Path

    from hydroservo.report.sections.pareto import docs_block

    page = (Path(__file__).resolve().parents[1] / "docs" / "robustness.md").read_text(encoding="utf-8")
    block = page.split("<!-- pareto-knees:start -->", 1)[1].split("<!-- pareto-knees:end -->", 1)[0]
    assert block.strip() == docs_block(study.study()).strip(), "run scripts/update_docs_pareto.py"


def test_the_judged_points_are_the_knee_and_each_objectives_best():
    rec = study.study()
    for f in rec.fronts:
        picks = study.judged_points(f)
        assert f.knee in picks and picks[f.knee].startswith("knee")
        for k, attr in enumerate(("nominal_error", "envelope_p90", "activity")):
            best = min(p.objectives[k] for p in f.points)
            assert any(f.points[i].objectives[k] == best for i in picks), attr


def test_the_held_out_judgement_is_stored_for_every_judged_point_and_a_rerun_reproduces_one():
    from hydroservo.experiments.studies import selection as sel

    rec = study.study()
    stored = {(j.controller, j.index): j for j in rec.held_out}
    assert set(stored) == {(f.name, i) for f in rec.fronts for i in study.judged_points(f)}
    data = study.load_fronts()
    lofc = rec.of("lofc")
    ctrl = study.front_controller(data, "lofc", lofc.knee)
    assert ctrl.as_dict()["theta0"] == tuple(data["controllers"]["lofc"]["base_overrides"]["theta0"])
    row = sel.ranking(sel.run_held_out({"lofc": ctrl}, models=("paper",))["paper"])[0]
    want = stored[("lofc", lofc.knee)].rows["paper"]
    assert (row["completed"], row["runs"]) == (want["completed"], want["runs"])
    assert row["p90_error"] == pytest.approx(want["p90_error"], rel=1e-9)


def test_the_report_and_the_docs_carry_the_held_out_table():
    from hydroservo.report.sections.pareto import docs_block, held_out_sentence, held_out_table

    rec = study.study()
    assert held_out_table(rec) in render_markdown(rec) and held_out_table(rec) in docs_block(rec)
    knees = [j for j in rec.held_out if j.label.startswith("knee")]
    first = min(knees, key=lambda j: (-j.rows["paper"]["completed"], j.rows["paper"]["p90_error"]))
    assert f"rank on the load-pressure model, {rec.of(first.controller).display} (" in held_out_sentence(rec)
