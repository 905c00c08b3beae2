"""Scalar summaries of a run, against numpy computations written here."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

import hydroservo as hs


def synthetic(n=2001, dt=1e-3, seed=0, with_estimates=True, status="ok"):
    """A SimulationResult-like object with known arrays."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * dt
    x = np.column_stack([np.sin(t) + 1e-3 * rng.standard_normal(n), np.cos(t), np.zeros(n)])
    x_ref = np.column_stack([np.sin(t), np.cos(t), -np.sin(t), -np.cos(t)])
    x_ob = np.column_stack([x[:, 0], x[:, 1], -np.sin(t), 2 * np.sin(t)])
    u = np.cumsum(rng.standard_normal(n)) * 0.01
    x_hat = x_ob + 1e-4 * rng.standard_normal((n, 4)) if with_estimates else None
    theta = np.tile([0.1, 200.0, 1.0], (n, 1)) if with_estimates else None
    return SimpleNamespace(
        t=t, x=x, x_ref=x_ref, x_ob=x_ob, u=u, x_hat=x_hat, theta_hat=theta, dt=dt,
        plant=hs.PlantParams(), controller=hs.FOFA(),
        error=x[:, 0] - x_ref[:, 0], status=status, t_stop=float(t[-1]), ok=status == "ok",
        duration=float(t[-1]), summary=None, steady_window=None, log_every=1,
    )


@pytest.mark.parametrize("window", [0.25, 0.5, 1.0, 1.999])
def test_metrics_against_numpy(window):
    r = synthetic()
    m = hs.metrics(r, steady_window=window)
    e = r.error
    k = round(window / r.dt)  # samples in the final window (t > t_end − W)
    assert m["max_abs_error"] == np.max(np.abs(e))
    assert m["rms_error"] == pytest.approx(np.sqrt(np.mean(e**2)), rel=1e-14)
    assert m["final_abs_error"] == abs(e[-1])
    assert m["steady_max_abs_error"] == np.max(np.abs(e[-k:]))
    assert m["max_abs_u"] == np.max(np.abs(r.u))
    tv = np.sum(np.abs(np.diff(r.u)))
    assert m["u_total_variation_per_s"] == pytest.approx(tv / (r.t[-1] - r.t[0]), rel=1e-12)
    # the total variation over the window [t_end − W, t_end]: k differences
    steady_tv = np.sum(np.abs(np.diff(r.u[-(k + 1):])))
    assert m["steady_u_total_variation_per_s"] == pytest.approx(steady_tv / (k * r.dt), rel=1e-9)
    rms_obs = np.sqrt(np.mean((r.x_hat[-k:] - r.x_ob[-k:]) ** 2, axis=0))
    assert m["observer_rms_error"] == pytest.approx(list(rms_obs), rel=1e-12)
    assert m["theta_hat_final"] == [0.1, 200.0, 1.0]
    assert m["status"] == "ok" and m["completed"] is True and m["t_stop"] == r.t_stop
    assert m["steady_window"] == window


def test_steady_window_longer_than_the_run_is_the_whole_run():
    r = synthetic(n=301)  # 0.3 s
    m = hs.metrics(r, steady_window=5.0)
    assert m["steady_max_abs_error"] == m["max_abs_error"]
    # Σ|Δu| over the run divided by the time actually covered, not by the nominal window
    assert m["steady_u_total_variation_per_s"] == pytest.approx(m["u_total_variation_per_s"], rel=1e-12)


def test_metrics_without_estimates():
    m = hs.metrics(synthetic(with_estimates=False))
    assert m["theta_hat_final"] is None and m["observer_rms_error"] is None


def test_metrics_of_an_empty_run():
    r = synthetic()
    r.t, r.u, r.error = r.t[:0], r.u[:0], r.error[:0]
    r.status, r.ok = "theta1_nonpositive", False
    m = hs.metrics(r)
    assert m == {"status": "theta1_nonpositive", "t_stop": r.t_stop, "completed": False}


@pytest.mark.parametrize("steady_window", [0.0, -1.0])
def test_metrics_window_must_be_positive(steady_window):
    with pytest.raises(hs.ParameterError, match=rf"steady_window = {steady_window} "):
        hs.metrics(synthetic(), steady_window=steady_window)


def test_metrics_of_a_real_run(plant):
    res = hs.simulate(plant, hs.FOFA(), "sine1", duration=3.0, noise_std=1e-7, seed=4)
    m = res.metrics(steady_window=1.0)
    assert m == hs.metrics(res, steady_window=1.0)
    e = res.x[:, 0] - res.x_ref[:, 0]
    last = res.t > res.t[-1] - 1.0 + 1e-9
    assert last.sum() == 2000
    assert m["max_abs_error"] == np.max(np.abs(e))
    assert m["steady_max_abs_error"] == np.max(np.abs(e[last]))
    assert m["rms_error"] == pytest.approx(np.sqrt(np.mean(e**2)), rel=1e-12)
    assert m["final_abs_error"] == abs(e[-1])
    assert m["max_abs_u"] == np.max(np.abs(res.u)) <= plant.u_max
    tv = np.abs(np.diff(res.u))
    assert m["u_total_variation_per_s"] == pytest.approx(tv.sum() / 3.0, rel=1e-12)
    assert m["steady_u_total_variation_per_s"] == pytest.approx(tv[-2000:].sum() / 1.0, rel=1e-12)
    assert m["theta_hat_final"] == list(res.theta_hat[-1])
    obs = np.sqrt(np.mean((res.x_hat[last] - res.x_ob[last]) ** 2, axis=0))
    assert m["observer_rms_error"] == pytest.approx(list(obs), rel=1e-12)


def test_metrics_of_a_stopped_run(plant):
    res = hs.simulate(plant, hs.FOFA.paper_literal(), "sine1", duration=5.0)
    m = res.metrics()
    assert m["status"] == "theta1_nonpositive" and m["completed"] is False
    assert m["t_stop"] == res.t_stop < 5.0
    assert m["max_abs_error"] == np.max(np.abs(res.error))
    assert np.isfinite(m["rms_error"])


@pytest.mark.parametrize("bad", ["x", 3.0, None, {"t": [0.0]}])
def test_metrics_refuses_what_is_not_a_result(bad):
    with pytest.raises(hs.ParameterTypeError, match=r"^result = .* expected a hydroservo\.SimulationResult"):
        hs.metrics(bad)


def test_metrics_carry_the_runs_warnings(plant):
    saturated = hs.metrics(hs.simulate(plant, hs.PID.paper_literal(), "sine1", duration=1.0))
    assert [w["code"] for w in saturated["warnings"]] == ["u_saturated"]
    assert saturated["warnings"][0]["value"] == pytest.approx(saturated["u_saturated_fraction"])
    assert hs.metrics(hs.simulate(plant, hs.FOFA(), "sine2", duration=6.0))["warnings"] == []


def test_a_batchs_metric_columns_are_each_runs_metrics_from_its_series(plant):
    """simulate_batch computes its metrics as columns over every run at once
    (``summary.metric_columns``); each entry must be that run's metric as NumPy computes it from
    the run's own series, NaN where the run has no such figure: θ̂ for a PID, the steady window for
    a run that stopped before it."""
    ctrls = [hs.FOFA(), hs.PIDFF(), hs.FOFA.paper_literal(), hs.LOFC(), hs.PID()]
    batch = hs.simulate_batch(plant, ctrls, "sine1", 6.0, keep="series")
    m = batch.metrics
    assert list(batch.status) == ["ok", "ok", "theta1_nonpositive", "ok", "lost_tracking"]
    assert batch.t_stop[2] < 1.0 < batch.t_stop[4] < 6.0  # one stopped before its final 5 s, one inside them
    for i in range(len(ctrls)):
        r = batch[i]
        e = r.error
        assert m["max_abs_error"][i] == np.max(np.abs(e))
        assert m["rms_error"][i] == pytest.approx(np.sqrt(np.mean(e**2)), rel=1e-12)
        assert m["final_abs_error"][i] == abs(e[-1])
        assert m["max_abs_u"][i] == np.max(np.abs(r.u))
        steady = r.t >= 6.0 - 5.0 + 0.5 * r.dt  # the planned run's final 5 s
        if steady.any():
            assert m["steady_max_abs_error"][i] == np.max(np.abs(e[steady]))
        else:
            assert np.isnan(m["steady_max_abs_error"][i]) and np.isnan(m["chattering_amplitude"][i])
        if r.theta_hat is None:
            assert np.isnan(m["theta1_hat_min"][i]) and np.isnan(m["theta1_hat_floor_fraction"][i])
        else:
            assert m["theta1_hat_min"][i] == np.min(r.theta_hat[:, 0])
