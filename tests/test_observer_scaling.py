"""The observers on other cylinders (issue 12, items 2, 5 and 6): the generated cylinders are seeded
and in their ranges, the rules ``for_plant`` uses for FOFA's bound L and LOFC's ESO bandwidth ω0
are the stored study's choices, each choice follows from the stored design summaries by the one
documented rule, a rerun of part of the study reproduces what it stores, and the fault it fixes
is real (a published cylinder's 2 Hz sine from rest, 0.9 mm off before, within 1e-5 m now)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import hydroservo as hs
from hydroservo.config import load_config
from hydroservo.controllers import interface
from hydroservo.experiments.generated_cylinders import F_H_RANGE, RANGES, generated_cylinders
from hydroservo.experiments.studies import generated_set as gs
from hydroservo.experiments.studies import observer_scaling as osc
from hydroservo.experiments.studies.family import sine_from_rest
from hydroservo.report.sections.observer_scaling import observer_scaling_section

DATA = osc.load_study()
ROOT = Path(__file__).resolve().parent.parent
PUBLISHED = sorted((ROOT / "examples" / "cylinders").glob("*.toml"))


FOFA_REC, LOFC_REC = DATA["controllers"]["fofa"], DATA["controllers"]["lofc"]


def _summaries(block) -> dict:
    return {float(e): s for e, s in block["summaries"].items()}


# --------------------------------------------------------------------------- generated cylinders
def test_generated_cylinders_are_seeded_and_within_their_ranges():
    a, b = generated_cylinders(3, 12), generated_cylinders(3, 12)
    assert a == b and a != generated_cylinders(4, 12) and len(a) == 12
    for p in a:
        f_h = p.hydraulic_natural_frequency / (2 * math.pi)
        assert F_H_RANGE[0] <= f_h <= F_H_RANGE[1]
        for name in ("m", "A", "stroke", "beta_e", "Ps", "Ct", "B"):
            lo, hi = RANGES[name]
            assert lo <= getattr(p, name) <= hi, name
        assert RANGES["Vt_per_swept"][0] <= p.Vt / (p.A * p.stroke) <= RANGES["Vt_per_swept"][1]
        speed = interface.valve_speed(p)
        assert RANGES["valve_speed"][0] * (1 - 1e-12) <= speed <= RANGES["valve_speed"][1] * (1 + 1e-12)


def test_the_generated_set_spans_more_than_the_published_one():
    f_h = [p.hydraulic_natural_frequency / (2 * math.pi) for p in generated_cylinders(gs.DESIGN_SEED)]
    m = [p.m for p in generated_cylinders(gs.DESIGN_SEED)]
    assert min(f_h) < 5 and max(f_h) > 50 and min(m) < 40 and max(m) > 500


@pytest.mark.parametrize("seed, n, field", [(-1, 3, "seed"), (1, 0, "n"), (1, "3", "n"), (1.5, 3, "seed")])
def test_generated_cylinders_refuse_bad_input(seed, n, field):
    with pytest.raises((hs.ParameterError, hs.ParameterTypeError), match=f"generated_cylinders.{field}"):
        generated_cylinders(seed, n)


# --------------------------------------------------------------------------- the rules and their choices
def test_for_plant_uses_the_studys_choices():
    assert FOFA_REC["chosen"] == interface.OBSERVER_BOUND_EXPONENT
    assert LOFC_REC["chosen"] == interface.ESO_BANDWIDTH_EXPONENT
    for name, rec in DATA["controllers"].items():
        assert osc.choose(_summaries(rec["design"])) == rec["chosen"], name
        assert tuple(rec["exponents"]) == osc.RULES[name].exponents and rec["field"] == osc.RULES[name].field
    heavy = generated_cylinders(gs.DESIGN_SEED)[0]
    r = interface.plant_time_scales(heavy)[0]
    assert hs.FOFA.for_plant(heavy).L == pytest.approx(hs.FOFA().L * r ** FOFA_REC["chosen"], rel=1e-14)
    assert hs.FOFA.for_plant(heavy) == osc.designed("fofa", heavy, FOFA_REC["chosen"])
    assert hs.LOFC.for_plant(heavy) == osc.designed("lofc", heavy, LOFC_REC["chosen"])
    assert hs.LOFC.for_plant(heavy).omega0 == pytest.approx(hs.LOFC().omega0 * r ** LOFC_REC["chosen"], rel=1e-14)
    for name in osc.RULES:  # r_ω = 1: the paper's studies unchanged
        assert osc.designed(name, hs.PlantParams(), 3.0) == osc.RULES[name].cls()


def test_the_rule_before_is_the_previous_for_plant():
    plant = generated_cylinders(gs.DESIGN_SEED)[5]
    r = interface.plant_time_scales(plant)[0]
    assert osc.designed("fofa", plant, FOFA_REC["before"]).L == hs.FOFA().L
    assert osc.designed("lofc", plant, LOFC_REC["before"]).omega0 == interface.scaled_rate(hs.LOFC().omega0, r)


def _summary(misses=0, off=10, noisy=4, p90=1e-5, runs=20):
    return {"nominal": {"runs": runs, "completed": runs, "within_bar": runs - misses},
            "off-nominal": {"runs": 20, "completed": off}, "noisy": {"runs": 4, "completed": noisy, "p90_error": p90}}


def test_the_choice_rule_ranks_nominal_misses_then_off_nominal_then_noise():
    assert osc.choose({0.0: _summary(misses=2, off=20), 1.0: _summary(misses=1, off=0)}) == 1.0
    assert osc.choose({0.0: _summary(off=12), 1.0: _summary(off=13, noisy=0)}) == 1.0
    assert osc.choose({0.0: _summary(noisy=3, p90=1e-9), 1.0: _summary(noisy=4, p90=1.0)}) == 1.0
    assert osc.choose({0.0: _summary(p90=2e-5), 1.0: _summary(p90=1e-5)}) == 1.0
    assert osc.choose({2.0: _summary(), 1.0: _summary()}) == 1.0  # equals: the smaller power


def test_the_design_set_is_what_the_docstring_says():
    cases = gs.study_cases(gs.DESIGN_SEED)
    assert {c.kind for c in cases} == set(gs.KINDS)
    assert len(cases) == FOFA_REC["design"]["runs"] == LOFC_REC["design"]["runs"]
    off = [c for c in cases if c.kind == "off-nominal"]
    assert {c.variant for c in off} == {1, -1}
    for c in off[:6]:
        for field, k in gs.OFF_NOMINAL:
            assert getattr(c.plant, field) == pytest.approx(getattr(c.nominal, field) * k ** c.variant, rel=1e-15)
    noisy = [c for c in cases if c.kind == "noisy"]
    assert {c.noise_std for c in noisy} == {gs.NOISE} and {c.reference.name for c in noisy} == {"sine2", "p2p"}
    held = gs.study_cases(gs.HELD_OUT_SEED)
    assert not {c.cylinder for c in held} & {c.cylinder for c in cases}
    assert {c.seed for c in held if c.kind == "noisy"}.isdisjoint({c.seed for c in noisy})


@pytest.fixture(scope="module")
def design_cases():
    return gs.study_cases(gs.DESIGN_SEED)


def _same_summary(got, stored):
    for kind, s in stored.items():
        for k, v in s.items():
            if isinstance(v, float):
                assert got[kind][k] == pytest.approx(v, rel=1e-9), (kind, k)
            else:
                assert got[kind][k] == v, (kind, k)


@pytest.mark.parametrize("name, exponent", [("fofa", 0.0), ("fofa", 2.0), ("fofa", 2.25), ("lofc", 0.5),
                                            ("lofc", 0.75)])
def test_a_rerun_of_the_design_set_scores_what_is_stored(design_cases, name, exponent):
    got = gs.summary(design_cases, osc.run_exponent(name, design_cases, exponent))
    _same_summary(got, DATA["controllers"][name]["design"]["summaries"][str(exponent)])


@pytest.mark.parametrize("name", ["fofa", "lofc"])
def test_a_rerun_of_the_published_held_out_family_is_what_is_stored(name):
    cases = gs.published_cases(PUBLISHED)
    assert [c.reference.name for c in cases] == DATA["held_out_cases"]["published"]["reference"]
    for e, stored in DATA["controllers"][name]["held_out"]["published"]["runs"].items():
        runs = osc.run_exponent(name, cases, float(e))
        assert [r["status"] for r in runs] == stored["status"]
        for got, want in zip(runs, stored["error"]):
            assert (got["error"] is None and want is None) or got["error"] == pytest.approx(want, rel=1e-9)


def test_fofa_is_better_on_both_held_out_sets_with_the_choice():
    for name, block in FOFA_REC["held_out"].items():
        before, after = (block["summaries"][str(float(k))]["nominal"] for k in (FOFA_REC["before"], FOFA_REC["chosen"]))
        assert after["within_bar"] > before["within_bar"] and after["completed"] >= before["completed"], name


def test_the_fault_it_fixes():
    """hopsan_pressure_feedback (35.6 Hz), a 1 cm sine from rest at 2 Hz: the bound of the paper's
    plant leaves FOFA 0.9 mm off; the scaled one within the issue's 1e-5 m."""
    plant = load_config(ROOT / "examples" / "cylinders" / "hopsan_pressure_feedback.toml").plant
    ref = sine_from_rest(0.01, 2.0)
    before = hs.simulate(plant, osc.designed("fofa", plant, 0.0), ref, 8.0, steady_window=3.0)
    after = hs.simulate(plant, hs.FOFA.for_plant(plant), ref, 8.0, steady_window=3.0)
    assert before.ok and hs.metrics(before)["steady_max_abs_error"] > 1e-4
    assert after.ok and hs.metrics(after)["steady_max_abs_error"] <= gs.BAR


# --------------------------------------------------------------------------- the report and the docs
def test_the_report_section_is_worded_from_the_stored_study():
    text = observer_scaling_section(DATA)
    s = _summaries(FOFA_REC["design"])[FOFA_REC["chosen"]]["nominal"]
    assert f"{s['within_bar']} of {s['runs']}" in text
    pub = FOFA_REC["held_out"]["published"]["summaries"]
    assert f"{pub['0.0']['nominal']['within_bar']} of {pub['0.0']['nominal']['runs']}" in text
    assert f"L = L_default·r_ω^{FOFA_REC['chosen']:g} **(chosen)**" in text
    assert f"ω0 = ω0_default·r_ω^{LOFC_REC['chosen']:g} **(chosen)**" in text
    for e in FOFA_REC["exponents"][1:]:
        assert f"| L = L_default·r_ω^{e:g}" in text
    gen = LOFC_REC["held_out"]["generated"]["summaries"]
    before, after = gen[str(float(LOFC_REC["before"]))]["noisy"], gen[str(float(LOFC_REC["chosen"]))]["noisy"]
    assert f"the noisy runs' p90 {before['p90_error']:.2g} → {after['p90_error']:.2g} m" in text


def test_the_docs_quote_the_stored_study():
    text = " ".join((ROOT / "docs" / "interpretation.md").read_text(encoding="utf-8").split())
    part = text[text.index("FOFA's observer bound L (eq. 16"):]
    part = part[:part.index("The other FOFA/LOFC fields")]
    block, cases = FOFA_REC["held_out"]["published"], DATA["held_out_cases"]["published"]
    for key, words in (("0.0", "ended {bad} of the reference family's {n} feasible references above 1e-5 m, the worst "
                                "({ref}) {mm:.0f} mm off"),
                       (str(FOFA_REC["chosen"]), "with r_ω², {bad} (the worst {mm:.0f} mm off, the same sine)")):
        s = block["summaries"][key]["nominal"]
        err, ref = max((e, r) for e, r in zip(block["runs"][key]["error"], cases["reference"]) if e is not None)
        ref = ref.replace("sine from rest ", "a ").replace(" m ", " m sine from rest at ")
        assert words.format(bad=s["runs"] - s["within_bar"], n=s["runs"], ref=ref, mm=1e3 * err) in part
    gen = FOFA_REC["held_out"]["generated"]["summaries"]
    ratio = gen[str(FOFA_REC["chosen"])]["noisy"]["p90_error"] / gen["0.0"]["noisy"]["p90_error"]
    assert "noise passes about four times more" in part and 3.5 < ratio < 4.5
    gen = LOFC_REC["held_out"]["generated"]["summaries"]
    ratio = gen[str(float(LOFC_REC["before"]))]["noisy"]["p90_error"] / gen[str(LOFC_REC["chosen"])]["noisy"]["p90_error"]
    assert f"its noisy runs' p90 {ratio:.0f} times lower" in part
    b, a = (gen[str(float(k))] for k in (LOFC_REC["before"], LOFC_REC["chosen"]))
    assert (f"Held out it completes {b['nominal']['completed'] - a['nominal']['completed']} nominal and "
            f"{b['off-nominal']['completed'] - a['off-nominal']['completed']} off-nominal runs fewer, but ends "
            f"{a['off-nominal']['within_bar']} instead of {b['off-nominal']['within_bar']} of the "
            f"{a['off-nominal']['runs']} off-nominal runs within the bar") in part
    d = _summaries(LOFC_REC["design"])
    gaps = [d[LOFC_REC["chosen"]]["off-nominal"]["completed"] - d[x]["off-nominal"]["completed"] for x in (0.75, 1.0)]
    assert f"{gaps[0]} and {gaps[1]} off-nominal runs more completed" in part


def test_the_figure_draws_each_set_and_refuses_none():
    from hydroservo.plotting import plot_observer_scaling
    from hydroservo.report.sections.observer_scaling import observer_scaling_figure_data

    data = observer_scaling_figure_data(DATA)
    assert list(data) == ["FOFA: generated cylinders (held-out seed)", "FOFA: published cylinders, reference family",
                          "LOFC: generated cylinders (held-out seed)", "LOFC: published cylinders, reference family"]
    fig = plot_observer_scaling(data, bar=gs.BAR)
    assert len(fig.axes) == 4
    drawn = sum(np.isfinite(line.get_ydata()).sum() for line in fig.axes[1].lines if line.get_marker() in ("o", "x"))
    stored = sum(e is not None for key in ("0.0", str(FOFA_REC["chosen"]))
                 for e in FOFA_REC["held_out"]["published"]["runs"][key]["error"])
    assert drawn == stored > 0
    with pytest.raises(ValueError, match="sets is empty"):
        plot_observer_scaling({}, bar=gs.BAR)
