"""FOFA's super-twisting term sampled implicitly (issue 14, item 8): the closed form against an
independent root-finder, chattering-free on its nominal dynamics, the explicit sampling kept as
printed, the study's stored runs reproduced, and the stability argument's assumption measured.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq

import hydroservo as hs
from hydroservo.analysis.composite import observer_input_rate
from hydroservo.controllers.fofa import implicit_super_twisting
from hydroservo.errors import ParameterError, ParameterTypeError
from hydroservo.experiments.studies import selection as sel
from hydroservo.experiments.studies import super_twisting as stw


def _implicit_by_root_finding(s, un, b1, b2, h):
    """The implicit equation s⁺ + h·b1·|s⁺|^½·ξ + h²·b2·ξ = s + h·u_n, ξ ∈ Sgn(s⁺), solved by
    bisection on s⁺ (its left side is increasing in s⁺, with a jump of 2h²b2 at 0)."""
    sigma = s + h * un
    if abs(sigma) <= h * h * b2:
        return 0.0
    sg = math.copysign(1.0, sigma)
    f = lambda x: x + h * b1 * math.sqrt(abs(x)) * sg + h * h * b2 * sg - sigma  # noqa: E731
    return brentq(f, 0.0, sigma, xtol=1e-300, rtol=1e-15, maxiter=500)


@settings(max_examples=300, deadline=None)
@given(s=st.floats(-1e3, 1e3), un=st.floats(-50, 50), b1=st.floats(0.1, 2e3), b2=st.floats(1e-4, 10.0),
       h=st.sampled_from([1e-4, 5e-4, 1e-3]))
def test_the_closed_form_solves_the_implicit_equation(s, un, b1, b2, h):
    u_st, un_next = implicit_super_twisting(s, un, b1, b2, h)
    s_next = s + h * u_st  # the nominal sliding dynamics the scheme is implicit in
    ref = _implicit_by_root_finding(s, un, b1, b2, h)
    assert s_next == pytest.approx(ref, rel=1e-9, abs=1e-12 * (abs(s) + h * abs(un)) + 1e-300)
    xi = (un - un_next) / (h * b2)  # the selection of Sgn(s⁺) the scheme took
    tol = 1e-9 + 4e-16 * (abs(un) + abs(s) / h) / (h * b2)  # the rounding of the difference above
    assert -1.0 - tol <= xi <= 1.0 + tol
    if ref != 0.0:
        assert xi == pytest.approx(math.copysign(1.0, ref), abs=tol)
        assert u_st == pytest.approx(un_next - b1 * math.sqrt(abs(ref)) * math.copysign(1.0, ref), rel=1e-9, abs=1e-9)


def _nominal_loop(step, s0, n=400, h=5e-4, b1=916.0, b2=0.18, disturbance=0.0):
    """ṡ = u_st + disturbance sampled at h with the super-twisting term held over each sample."""
    s, un, out = s0, 0.0, []
    for _ in range(n):
        u, un = step(s, un, b1, b2, h)
        s = s + h * (u + disturbance)
        out.append(s)
    return np.array(out)


def _explicit(s, un, b1, b2, h):
    return un - b1 * math.sqrt(abs(s)) * math.copysign(1.0, s) if s != 0.0 else un, un - h * b2 * np.sign(s)


def test_implicit_lands_on_the_surface_and_stays_where_explicit_chatters():
    imp = _nominal_loop(implicit_super_twisting, 40.0)
    exp = _nominal_loop(_explicit, 40.0)
    assert np.all(imp[200:] == 0.0)  # finite time, then exactly on s = 0: no discretisation chattering
    # the explicit sampling oscillates at the scale (h·β1/2)² where its gain passes 2/h
    assert np.abs(exp[200:]).max() > 0.1 * (5e-4 * 916.0 / 2) ** 2
    assert np.all(np.sign(exp[201:]) != np.sign(exp[200:-1]))  # period-2 chattering


def test_implicit_rejects_a_constant_perturbation_to_order_h():
    s = _nominal_loop(implicit_super_twisting, 1.0, n=4000, disturbance=0.1)  # |d| < b2 = 0.18
    assert np.abs(s[-1000:]).max() < 0.1 * 5e-4 * 2  # the integral term takes the perturbation over


def test_explicit_sampling_is_still_the_paper_law_and_the_presets_pin_it():
    assert hs.FOFA.paper_literal().st_discretisation == "explicit"
    assert hs.FOFA.scaled_paper_law().st_discretisation == "explicit"
    with pytest.raises(ParameterError, match="st_discretisation"):
        hs.FOFA(st_discretisation="tustin")


def test_implicit_sampling_cuts_fofa_activity_on_the_nominal_plant():
    """Same gains, noise-free sine2: the implicit sampling's u moves far less, at least as accurately."""
    base = hs.FOFA()
    runs = {d: hs.simulate(hs.PlantParams(), base.replace(st_discretisation=d), "sine2").metrics()
            for d in ("explicit", "implicit")}
    tv = {d: m["steady_u_total_variation_per_s"] for d, m in runs.items()}
    assert tv["implicit"] < tv["explicit"] / 10.0
    assert runs["implicit"]["steady_max_abs_error"] < 2.0 * runs["explicit"]["steady_max_abs_error"]


DATA = stw.load_study()


def test_the_study_compares_equal_further_effort_from_the_default():
    tuned = {n: t["fields"] for n, t in DATA["tuned"].items()}
    ctrls = stw.variants(tuned)
    assert ctrls["default"] == hs.FOFA()
    assert ctrls["default, sampled implicitly"] == hs.FOFA(st_discretisation="implicit")
    budgets = {t["evaluations"] for t in DATA["tuned"].values()}
    assert max(budgets) <= DATA["provenance"]["budget"] and max(budgets) - min(budgets) < 10  # the same effort
    for name, t in DATA["tuned"].items():
        assert tuned[name]["st_discretisation"] == stw.TUNED[name]
        assert t["best_value"] <= t["start_value"]
        assert DATA["design"][name]["score"] == pytest.approx(t["best_value"], rel=1e-9)
    # the default's design score is the selection study's (the same objective, reproduced)
    assert DATA["design"]["default"]["score"] == pytest.approx(sel.load_selection()["design"]["fofa"]["best_value"],
                                                               rel=1e-9)


def test_every_variants_design_score_is_reproduced_today():
    """The stored design scores are recomputed, not only compared with each other: each variant's
    30 design runs give its stored score (the tuned ones: their tuner's best value)."""
    ctrls = stw.variants({n: t["fields"] for n, t in DATA["tuned"].items()})
    now = stw.design_scores(ctrls)
    for name in ctrls:
        assert now[name]["score"] == pytest.approx(DATA["design"][name]["score"], rel=1e-9), name


def test_a_rerun_of_the_weak_spot_runs_reproduces_the_stored_ones():
    ctrls = stw.variants({n: t["fields"] for n, t in DATA["tuned"].items()})
    pick = [0, 3, len(stw.weak_spot_cases()) - 1]
    cases = [stw.weak_spot_cases()[i] for i in pick]
    for name in stw.VARIANTS:
        got = stw.run_weak_spots({name: ctrls[name]}, cases)[name]
        for rec, i in zip(got, pick):
            stored = DATA["weak_spots"][name][i]
            assert rec["label"] == stored["label"] and rec["status"] == stored["status"]
            assert rec["steady_max_abs_error"] == pytest.approx(stored["steady_max_abs_error"], rel=1e-9)


def test_the_observer_input_rate_is_measured_and_refused_where_undefined():
    r = hs.simulate(hs.PlantParams(), hs.FOFA(), "sine2", duration=3.0)
    rate = observer_input_rate(r, after=1.0)
    assert rate.L == hs.FOFA().L and 0.0 <= rate.share_within <= 1.0
    assert rate.median <= rate.p99 <= rate.max
    w = r.effective_disturbance  # an independent evaluation of the same definition
    k = r.t[1:] >= 1.0
    assert rate.max == pytest.approx(np.max(np.abs(np.diff(w))[k]) / r.dt)
    with pytest.raises(ParameterTypeError, match="result.controller"):
        observer_input_rate(hs.simulate(hs.PlantParams(), hs.LOFC(), "sine2", duration=1.0))
    with pytest.raises(ParameterError, match="after"):
        observer_input_rate(r, after=10.0)


def test_the_stability_arguments_assumption_fails_with_explicit_sampling_and_mostly_holds_with_implicit():
    """|ẇ| ≤ L (docs/interpretation.md, "A stability argument for the composite law") along the
    nominal sine2: the chattering explicit u makes w jump far beyond L at almost every sample; the
    implicit sampling of the same gains keeps most samples within it."""
    rates = {d: observer_input_rate(hs.simulate(hs.PlantParams(), hs.FOFA(st_discretisation=d), "sine2",
                                                duration=4.0), after=1.0) for d in ("explicit", "implicit")}
    assert rates["explicit"].share_within < 0.05 and rates["explicit"].median > 10 * rates["explicit"].L
    assert rates["implicit"].share_within > 0.5 and rates["implicit"].median < rates["implicit"].L
    assert not rates["explicit"].holds


def test_the_report_carries_the_super_twisting_section(produced_report):
    from hydroservo.report.sections.super_twisting import variant_table

    assert "FOFA's super-twisting term: explicit or implicit sampling" in produced_report.text
    assert variant_table(DATA) in produced_report.text


def test_the_lag_scan_is_reproduced_and_its_sentence_follows_the_stored_runs():
    from hydroservo.report.sections.super_twisting import lag_scan_sentence

    stored = DATA["lag_scan"]
    assert [(r["L"], r["tau_v"]) for r in stored] == [(lip, tau) for _, lip, tau in stw.lag_scan_cases()]
    pick = [stw.lag_scan_cases()[i] for i in (1, 2)]  # L = 2000 with the lag, L = 5000 without
    for rec, want in zip(stw.run_lag_scan(pick), (stored[1], stored[2])):
        assert rec["label"] == want["label"] and rec["status"] == want["status"]
        assert rec["steady_max_abs_error"] == pytest.approx(want["steady_max_abs_error"], rel=1e-9)
    lagged = [r["steady_max_abs_error"] for r in stored if r["tau_v"] > 0]
    grows = all(a < b for a, b in zip(lagged, lagged[1:]))
    assert ("grows with L at every step" in lag_scan_sentence(stored)) == grows
    assert stored[2]["steady_max_abs_error"] == pytest.approx(  # L = 5000, no lag: the default's nominal run
        DATA["weak_spots"]["default"][1]["steady_max_abs_error"], rel=1e-12)
