"""Fair baselines: the tuned defaults of PID and LOFC meet their bars, and the fairness study
re-evaluates the committed tuning data."""

from __future__ import annotations

import math

import numpy as np
import pytest

import hydroservo as hs
from hydroservo.linear import loop as analysis
from hydroservo.experiments import envelope
from hydroservo.plants.cylinder import PlantParams
from hydroservo.experiments.studies import fairness
from hydroservo.report.figures import write_fairness_figures
from hydroservo.report.sections import fairness as fair_section

from _core_helpers import physical_rhs


def _steady(ctrl, case="sine2", noise=0.0, seeds=(0,)):
    ref = hs.reference(case)
    b = hs.simulate_batch(PlantParams(), ctrl, ref, duration=ref.default_duration, seeds=list(seeds),
                          noise_std=noise)
    assert list(b.status) == ["ok"] * len(seeds)
    return np.asarray(b.metrics["steady_max_abs_error"])


def test_the_previous_default_pid_tracked_sine2_within_1e4_with_a_stable_sampled_loop():
    pid = fairness.tuned_controllers()["pid"]
    assert _steady(pid)[0] <= 1e-4
    for delay in (0, 1):
        assert analysis.analyze_pid_loop(PlantParams(), pid, 5e-4, delay).spectral_radius < 1.0


def test_default_lofc_is_at_least_as_good_as_the_papers_on_sine2():
    assert _steady(hs.LOFC())[0] <= 1.02e-4


@pytest.mark.parametrize("noise", [1e-6, 3e-6, 1e-5])
def test_default_lofc_has_no_noise_cliff(noise):
    """The old default jumped from 1.9e-4 m (1 µm) to 0.25 m (3 µm) with θ̂1 at its floor."""
    err = _steady(hs.LOFC(), noise=noise, seeds=(0, 1, 2))
    assert np.all(err <= 10 * noise + 1e-5)
    assert err.max() / err.min() < 3  # no seed falls off


def _fair_score(ctrl) -> float:
    """The fair objective recomputed here from the runs' error series: the worst max |e| over the
    final 5 s over sine1, sine2, p2p on the nominal plant at Ts = 0.5 ms, noise-free and at
    σ_y = 1e-5 m with seeds 0 and 1 (what ``fairness_tuned.json`` says was minimised)."""
    worst = 0.0
    for case in ("sine1", "sine2", "p2p"):
        for noise, seeds in ((0.0, (0,)), (1e-5, (0, 1))):
            for seed in seeds:
                r = hs.simulate(PlantParams(), ctrl, case, duration=hs.reference(case).default_duration, dt=5e-4,
                                noise_std=noise, seed=seed)
                assert r.status == "ok", (case, noise, seed)
                e = np.asarray(r.x_ref)[:, 0] - np.asarray(r.x)[:, 0]  # x_d − y, not r.error
                final = e[r.t >= r.t[-1] - 5.0 + 0.5 * r.dt]
                worst = max(worst, float(np.max(np.abs(final))))
    return worst


@pytest.mark.parametrize("name", ["pid", "lofc", "fofa"])
def test_the_stored_tuned_points_score_the_recorded_best_value_of_the_tuning(name):
    """The stored tuned points (the defaults before the selection study): their objective,
    recomputed from their own runs, is the best value the tuner recorded in the committed data
    (and lower than where it started). FOFA was tuned with law (A14) and no pre-filter: its stored
    fields have the law (until 2026-12-24 they had the composite law, and scored 3.0e-5 against the
    recorded 2.24e-5) and the ranking's common pre-filter, so it is scored here with reach_time 0."""
    rec = fairness.load_tuned()["controllers"][name]
    assert rec["objective"]["metric"] == "steady_max_abs_error" and rec["objective"]["runs"] == 9
    ctrl = fairness.tuned_controllers()[name]
    if name == "fofa":
        assert ctrl.adaptation == "paper" and ctrl.reach_time == 0.3
        ctrl = ctrl.replace(reach_time=0.0)
    score = _fair_score(ctrl)
    assert score == pytest.approx(rec["best_value"], rel=1e-9)
    assert score < rec["start_value"]


def test_tuning_data_records_objective_budget_and_seed():
    data = fairness.load_tuned()
    assert data["budget"] == fairness.FAIR_BUDGET and data["seed"] == fairness.FAIR_SEED
    assert data["objective"]["description"] == fairness.fair_objective().text()
    for name in ("fofa", "lofc", "pid"):
        rec = data["controllers"][name]
        assert rec["budget"] == data["budget"] and rec["evaluations"] <= rec["budget"]
        assert rec["best_value"] <= rec["start_value"]
        assert rec["constraints"]["ok"]


def test_study_ranks_and_says_who_wins(tmp_path):
    rec = fairness.study(n=1, pid_continuous=False)
    assert len(rec.results) == 4
    keys = [(r.n_points - r.completed, r.worst) for r in rec.results]
    assert keys == sorted(keys)
    assert sum(rec.wins.values()) == len(rec.point_labels)
    sentence = fair_section.sentence(rec)
    assert f"{rec.results[0].label} ranks first" in sentence
    for b, f, count, _ in rec.beats:
        assert (f"{b} beats {f} on {count}" in sentence) if count else (f"{b} beats {f} nowhere" in sentence)
    md = fair_section.render_markdown(rec)
    assert f"budget {rec.budget}" in md and "| rank |" in md
    paths = write_fairness_figures(rec, tmp_path)
    assert all(p.is_file() and p.stat().st_size > 1000 for p in paths)


def test_an_infeasible_ranking_point_is_kept_apart_and_blames_no_controller(monkeypatch):
    """A point whose valve is 10⁴× too small for sine2 (hs.feasibility: velocity) is taken out
    of the ranking before any controller runs on it, and the envelope description names it;
    every controller's counts are those of the other points."""
    from hydroservo.experiments import envelope as env

    good = [env.nominal_point("sine2")]
    bad = env.nominal_point("sine2", **{"plant.kt": 1e-4})
    assert not env.evaluate(hs.LOFC(), [bad], duration=2.0).ok.any()  # run, it would count as a failure
    monkeypatch.setattr(fairness, "ranking_points", lambda n, seed: good + [bad])
    rec = fairness.study(n=1, pid_continuous=False, duration=2.0)
    assert rec.infeasible == ((bad.label(), "velocity"),) and rec.point_labels == (good[0].label(),)
    assert all(r.n_points == 1 for r in rec.results)
    assert f"1 more kept apart, infeasible for their plant: {bad.label()} (velocity)" in rec.envelope


def test_pid_continuous_study_from_stored_runs():
    data = fairness.load_tuned()
    pc = fairness.pid_continuous_study(simulate_cases=(), stored=data["pid_continuous"])
    assert pc.continuous_stable and 1e-6 < pc.max_stable_dt < 5e-6 and pc.sampled_radius_05ms > 1
    assert set(pc.simulated) == {"sine1", "sine2", "p2p"}
    assert "continuous-time PID?" in fair_section.pid_continuous_text(pc)


def test_lofc_default_starts_from_the_nominal_theta():
    """θ̂(0) of the default LOFC is the θ of the nominal plant: the θ for which the plant's jerk
    is θ1·R·u − θ2·ẏ − θ3·ÿ (eq. 9), identified here by least squares from the right-hand side
    of eqs. (1), (2), (5) at random states, and eq. (10) at the printed Section 4 values."""
    plant = PlantParams()
    rng = np.random.default_rng(0)
    rows, jerks = [], []
    for _ in range(40):
        u = rng.uniform(-10.0, 10.0)
        x = (rng.uniform(-0.1, 0.1), rng.uniform(-0.2, 0.2), rng.uniform(-0.9, 0.9) * plant.Ps)
        v, acc, dp = physical_rhs(plant, u)(0.0, x)
        jerks.append((plant.A * dp - plant.B * acc) / plant.m)  # d/dt of eq. (1)
        rows.append((math.sqrt(plant.Ps - np.sign(u) * x[2]) * u, -v, -acc))
    theta, *_ = np.linalg.lstsq(np.array(rows), np.array(jerks), rcond=None)
    np.testing.assert_allclose(hs.LOFC().theta0, theta, rtol=1e-9)
    # eq. (10) at Section 4's m = 40 kg, A = 2e-4 m², Vt = 2e-3 m³, βe = 200 MPa, Ct = 7e-12,
    # kt = 9.25e-8 and the project's B = 100 N·s/m (not printed)
    assert hs.LOFC().theta0 == pytest.approx((0.185, 407.0, 5.3), rel=1e-12)


def test_paper_literal_lofc_is_unchanged_by_the_new_defaults():
    p = hs.LOFC.paper_literal()
    assert (p.k1, p.k2, p.kL, p.omega0) == (8.0, 5.0, 5.0, 300.0)
    assert p.theta0 == (0.1, 200.0, 1.0) and p.gamma == (2.0, 3920.0, 200.0)


def test_hs_tune_best_value_is_the_objective_of_its_best_gains():
    """``hs.tune`` returns gains whose objective, recomputed here from a simulated error series
    (max |e| over the last 0.5 s of a 1.5 s sine2 run), is the best value it reports, and better
    than that of the (hand-detuned) LOFC it started from."""
    from hydroservo.experiments.tuning import Objective, search_space

    objective = Objective.build(cases=("sine2",), duration=1.5, steady_window=0.5)
    space = search_space("lofc", base_overrides=dict(k1=100.0, k2=10.0, kL=5.0, omega0=300.0))

    def score(ctrl):
        r = hs.simulate(PlantParams(), ctrl, "sine2", duration=1.5, dt=5e-4)
        assert r.status == "ok"
        e = np.asarray(r.x_ref)[:, 0] - np.asarray(r.x)[:, 0]
        return float(np.max(np.abs(e[r.t >= 1.0 + 0.5 * r.dt])))

    res = hs.tune("lofc", objective, budget=8, popsize=4, seed=0, space=space)
    assert isinstance(res.best, hs.LOFC) and res.best.theta0 == PlantParams().theta
    assert res.start_value == pytest.approx(score(hs.LOFC(k1=100.0, k2=10.0, kL=5.0, omega0=300.0,
                                                          theta0=PlantParams().theta)), rel=1e-9)
    assert res.best_value == pytest.approx(score(res.best), rel=1e-9)
    assert res.best_value < 0.1 * res.start_value
