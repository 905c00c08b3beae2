"""Lost tracking is a status: |e| = |x_d − y| beyond the run's tracking bound stops the run."""

from __future__ import annotations

import numpy as np
import pytest

import hydroservo as hs
from hydroservo.experiments.sweep.run import run_chunk
from hydroservo.experiments.sweep.spec import Sweep
from hydroservo.experiments.tuning import Objective, evaluate_candidates
from hydroservo.simulation.settings import RunSettings, default_tracking_bound

WEAK_P = hs.PID(kp=1.0, ki=0.0, kd=0.0)  # a weak P: 0.2 m and more behind sine2


def default_bound(case, plant, dt=5e-4):
    """The default bound of a full run of ``case`` from rest on its start."""
    ref = hs.reference(case)
    return default_tracking_bound(ref.evaluate(np.arange(round(ref.default_duration / dt) + 1) * dt)[:, 0], plant)


def test_status_is_appended_and_its_code_is_the_last():
    assert hs.Status.LOST_TRACKING.value == "lost_tracking"
    assert list(hs.Status)[-1] is hs.Status.LOST_TRACKING
    assert hs.Status.from_code(hs.Status.LOST_TRACKING.code) is hs.Status.LOST_TRACKING


def test_default_rule():
    plant = hs.PlantParams()
    assert default_tracking_bound([0.0, 0.5], plant) == pytest.approx(0.1)  # 20 % of the range
    assert default_tracking_bound([0.2, 0.2], plant) == pytest.approx(0.01)  # at least 1 cm
    assert default_tracking_bound([-5.0, 5.0], plant) == pytest.approx(plant.stroke / 2)  # at most stroke/2
    assert default_tracking_bound([0.0, 0.5], plant, -0.05) == pytest.approx(0.15)  # plus the initial error


def test_a_run_that_starts_off_the_reference_is_reaching_not_lost(plant):
    r = hs.simulate(plant, hs.FOFA(), "sine2", duration=2.0, x0=(0.05, 0.0, 0.0))
    assert r.ok and abs(r.x_ref[0, 0] - r.x[0, 0]) == pytest.approx(0.05)


def test_weak_p_on_sine2_loses_tracking_and_keeps_its_data(plant):
    r = hs.simulate(plant, WEAK_P, "sine2")
    assert r.status == hs.Status.LOST_TRACKING and not r.ok
    e = np.abs(r.x_ref[:, 0] - r.x[:, 0])
    bound = default_bound("sine2", plant)
    # stopped at the sample that lost tracking, that sample kept, every earlier one inside
    assert r.t[-1] == pytest.approx(r.t_stop) and 0 < r.t_stop < r.reference.default_duration
    assert e[-1] > bound and np.all(e[:-1] <= bound)
    assert r.message == hs.Status.LOST_TRACKING.describe(r.t_stop) and "tracking" in r.message
    assert r.metrics()["max_abs_error"] == pytest.approx(e.max())


def test_an_explicit_bound_is_per_call(plant):
    r = hs.simulate(plant, WEAK_P, "sine2", duration=2.0, tracking_bound=1.0)
    assert r.ok
    r = hs.simulate(plant, WEAK_P, "sine2", duration=2.0, tracking_bound=0.015)
    assert r.status == "lost_tracking"
    assert np.abs(r.x_ref[-1, 0] - r.x[-1, 0]) > 0.015
    b = hs.simulate_batch(plant, [WEAK_P, hs.PID()], "sine2", duration=2.0, tracking_bound=0.015)
    assert list(b.status) == ["lost_tracking", "ok"]
    assert b.t_stop[0] == pytest.approx(r.t_stop) and b.t_stop[1] == pytest.approx(2.0)
    with pytest.raises(hs.errors.ParameterError, match="tracking_bound"):
        hs.simulate(plant, WEAK_P, "sine2", duration=1.0, tracking_bound=-1.0)
    assert RunSettings(tracking_bound=0.1).tracking_bound == 0.1


@pytest.mark.parametrize("case", ["sine1", "sine2", "p2p"])
def test_the_model_based_defaults_and_pidff_stay_far_inside(plant, case):
    b = hs.simulate_batch(plant, [hs.FOFA(), hs.LOFC(), hs.PIDFF()], case)
    assert list(b.status) == ["ok"] * 3
    bound = default_bound(case, plant)
    assert np.all(b.metrics["max_abs_error"][:2] < 1e-3 * bound)  # ~1e-6 m against ≥ 0.1 m
    assert b.metrics["max_abs_error"][2] < 0.2 * bound  # PIDFF's 1.4-12 mm


def test_the_margin_held_pid_loses_tracking_on_sine1_and_stays_inside_elsewhere(plant):
    b = hs.simulate_batch(plant, hs.PID(), ["sine1", "sine2", "p2p"], duration=15.0)
    assert list(b.status) == ["lost_tracking", "ok", "ok"]  # lowest gain crossover 4.0 rad/s, near sine1's π rad/s


def test_a_sweep_row_and_the_tuner_count_it_as_a_failure():
    sw = Sweep(name="lost", cases=("sine2",), controllers=("pid", "lofc"), duration=2.0, steady_window=0.5, seeds=1,
               grid={"pid.kp": [1.0], "pid.ki": [0.0], "pid.kd": [0.0]})  # the weak P; LOFC as it is
    rows = {r["controller"]: r for r in run_chunk(sw, range(sw.n_runs))}
    lost = rows["pid"]
    assert lost["status"] == "lost_tracking" and 0 < lost["t_stop"] < 2.0 and "tracking" in lost["message"]
    assert rows["lofc"]["status"] == "ok"
    obj = Objective.build(cases=("sine2",), duration=2.0, steady_window=0.5)
    scores, values = evaluate_candidates([WEAK_P, hs.LOFC()], obj)
    assert np.all(values[0] > obj.penalty) and scores[0] > obj.penalty  # the penalty of a stopped run
    assert scores[1] < 1e-2


def test_the_old_lofc_off_its_noise_cliff_now_says_so(plant):
    """The pre-tuning LOFC with 1e-5 m noise on sine2 used to 'complete' with only warnings
    (tests/test_verdict.py): it is a run that lost tracking."""
    from test_verdict import OLD_LOFC

    r = hs.simulate(plant, OLD_LOFC, "sine2", noise_std=1e-5, seed=0)
    assert r.status == "lost_tracking" and 5.0 < r.t_stop < 8.0
