"""The selection study (issue 12, item 6; issue 14, items 4 and 6): every default is the result of
one tuner run on the shared design set, and the held-out ranking is computed from stored runs
that a rerun reproduces.

Runtime: about 20 s (the design set once per default, a sixth of the held-out runs).
"""

from __future__ import annotations

import numpy as np
import pytest

import hydroservo as hs
from hydroservo import registry
from hydroservo.experiments.studies import selection as sel
from hydroservo.experiments.tuning import evaluate_candidates
from hydroservo.experiments.tuning.objective import _aggregate
from hydroservo.report.sections.selection import ranking_sentence, selection_section
from hydroservo.simulation.settings import PAPER_DT

DATA = sel.load_selection()


@pytest.mark.parametrize("name", sel.CONTROLLERS)
def test_each_class_default_is_the_stored_result_of_its_tuner_run(name):
    cls = registry.controller_entry(name).cls
    assert sel.selected_controllers(DATA)[name] == cls()
    d = DATA["design"][name]
    budget = DATA["provenance"]["budget"]  # the same budget for every controller (whole generations of it)
    assert budget - 10 < d["evaluations"] <= budget
    assert d["best_value"] <= d["start_value"]


def test_each_search_starts_where_the_stored_one_started():
    """The start points a rerun searches from (:data:`START_POINTS`) score the stored start values:
    the study is defined by them, not by the class defaults, which are its results."""
    starts = [sel.study_space(name).build(sel.study_space(name).start()) for name in sel.CONTROLLERS]
    scores, _ = evaluate_candidates(starts, sel.design_objective())
    for name, score in zip(sel.CONTROLLERS, scores):
        assert score == pytest.approx(DATA["design"][name]["start_value"], rel=1e-9, abs=1e-15), name
    assert sel.study_space("pid", from_defaults=True).base() == hs.PID()  # a further search starts there


def test_every_controller_had_the_same_budget_seed_and_objective():
    assert set(DATA["design"]) == set(sel.CONTROLLERS)
    assert DATA["provenance"]["design_runs"] == len(sel.design_set())
    assert DATA["provenance"]["objective"] == sel.design_objective().to_dict()


def test_the_defaults_score_the_stored_design_values():
    defaults = [registry.controller_entry(n).cls() for n in sel.CONTROLLERS]
    scores, _ = evaluate_candidates(defaults, sel.design_objective())
    for name, score in zip(sel.CONTROLLERS, scores):
        assert score == pytest.approx(DATA["design"][name]["best_value"], rel=1e-9, abs=1e-15), name


def test_pid_and_pidff_defaults_meet_the_margins_on_the_nominal_plant():
    for name in ("pid", "pidff"):
        cons = DATA["design"][name]["constraints"]
        assert cons["ok"] and cons["margins_required"]
        for d in ("delay0", "delay1"):
            m = cons["margins"][d]
            assert m["violation"] == 0.0 and m["upper_gain_margin_db"] >= 6.0 and m["worst_phase_margin_deg"] >= 30.0
        ctrl = registry.controller_entry(name).cls()
        for delay in (0, 1):  # and python-control agrees today
            lm = hs.loop_margins(hs.PlantParams(), ctrl, PAPER_DT, delay)
            assert lm.upper_gain_margin_db >= 6.0 and lm.worst_phase_margin >= 30.0 and lm.stable


def _flat(obj, path=""):
    if isinstance(obj, dict):
        out = {}
        for k, v in obj.items():
            out.update(_flat(v, f"{path}/{k}"))
        return out
    return {path: obj}


@pytest.mark.parametrize("name", sel.CONTROLLERS)
def test_the_stored_constraints_are_what_the_constraints_say_of_the_default_today(name):
    """Every figure and verdict of the stored constraint report (margins, stability, Theorem 1) is
    the one :func:`constraint_report` gives the class default now: a stored study does not keep
    a verdict that the analysis has since corrected (the PID's "conditionally stable below
    × 1.8e-10", which loop_margins no longer finds, did)."""
    from hydroservo.experiments.tuning.constraints import constraint_report

    stored = _flat(DATA["design"][name]["constraints"])
    now = _flat(constraint_report(registry.controller_entry(name).cls()))
    assert set(stored) == set(now)
    for key, value in stored.items():
        if isinstance(value, float) and not isinstance(value, bool):
            assert now[key] == pytest.approx(value, rel=1e-5, abs=1e-12), key
        elif key != "/text":  # the text prints the same figures, rounded
            assert now[key] == value, key


def test_design_and_held_out_sets_share_no_reference_and_no_noise_seed():
    design = {p.case_name for p in sel.design_set()}
    held = {(r if isinstance(r, str) else r.name) for r in sel.held_out_references()}
    assert design.isdisjoint(held)
    design_seeds = {p.seed for p in sel.design_set() if p.noise_std > 0}
    held_seeds = {seed for _, _, _, s, seed, _ in sel.held_out_cases() if s.noise_std > 0}
    assert design_seeds.isdisjoint(held_seeds)


@pytest.mark.parametrize("model", sel.PLANT_MODELS)
def test_a_rerun_of_held_out_runs_reproduces_the_stored_ones(model):
    ctrls = {n: registry.controller_entry(n).cls() for n in sel.CONTROLLERS}
    scen = sel.held_out_scenarios(ctrls, model)
    pick = list(range(0, len(scen), 6))
    outcomes = hs.run_scenarios([scen[i] for i in pick], on_error="record")
    stored = [rec for n in ctrls for rec in DATA["held_out"][model][n]]
    for i, o in zip(pick, outcomes):
        rec = stored[i]
        assert rec["label"] == o.scenario.label and rec["status"] == str(o.status)
        err = o.metrics.get("steady_max_abs_error")
        if rec["steady_max_abs_error"] is None:
            assert err is None or not np.isfinite(err)
        else:
            assert err == pytest.approx(rec["steady_max_abs_error"], rel=1e-9)


def test_the_ranking_rule_is_completion_first_then_p90():
    ok = lambda e: {"label": "x", "status": "ok", "t_stop": 1.0, "steady_max_abs_error": e,  # noqa: E731
                    "steady_u_total_variation_per_s": 1.0, "chattering_amplitude": 0.0}
    lost = {"label": "y", "status": "lost_tracking", "t_stop": 0.5, "steady_max_abs_error": None,
            "steady_u_total_variation_per_s": None, "chattering_amplitude": None}
    records = {"fofa": [ok(1e-9)] * 9 + [lost], "pid": [ok(1e-2)] * 10, "lofc": [ok(1e-3)] * 10}
    order = [r["controller"] for r in sel.ranking(records)]
    assert order == ["lofc", "pid", "fofa"]  # the most accurate one failed once: last
    assert sel.ranking(records)[2]["p90_error"] == np.inf  # 1 of 10 failed: the 90th percentile is a failure
    assert sel.p90([1.0] * 9 + [np.inf]) == np.inf and sel.p90(np.arange(1.0, 11.0)) == 10.0  # the higher neighbour


def test_the_objective_counts_a_failure_before_any_accuracy():
    vals = np.array([[1e-9] * 19 + [1.5], [1e-2] * 20])  # one stopped run (at its penalty) vs none
    agg = _aggregate(vals, "fails+p90", 1.0)
    assert agg[0] > agg[1] and 1.0 <= agg[0] < 2.0 and agg[1] == pytest.approx(1e-2)


@pytest.mark.parametrize("model", sel.PLANT_MODELS)
def test_the_report_sentence_is_generated_from_the_stored_ranking(model):
    records = DATA["held_out"][model]
    sentence = ranking_sentence(records, model)
    first = sel.ranking(records)[0]
    assert registry.controller_entry(first["controller"]).display + " ranks first" in sentence
    assert f"{first['completed']}/{first['runs']} completed" in sentence
    assert sentence in selection_section(DATA, 8)


def test_the_report_carries_the_selection_section(produced_report):
    for model in sel.PLANT_MODELS:
        assert ranking_sentence(DATA["held_out"][model], model) in produced_report.text
    assert "Equal design effort, judged on held-out cases" in produced_report.text


def test_a_plant_model_that_does_not_exist_is_refused():
    with pytest.raises(hs.ParameterError, match="model"):
        sel.held_out_scenarios({"pid": hs.PID()}, model="three_chamber")
