"""The sampled-data simulator: seeding, early stops, disturbances, eq. (6)/(9) equivalence, export."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import hydroservo as hs

from _core_helpers import all_finite, paper_form_rhs, result_arrays

DT = 5e-4
CONTROLLERS = {"fofa": hs.FOFA(), "lofc": hs.LOFC(), "pid": hs.PID()}


def lumped_from_force(plant, force, force_rate):
    """d(t) of eq. (7) for a load force L(t) alone: L̇/m + 4β_e·C_t/(m·V_t)·L."""
    return lambda t: force_rate(t) / plant.m + 4 * plant.beta_e * plant.Ct / (plant.m * plant.Vt) * force(t)


# --------------------------------------------------------------------------- seeding


@pytest.mark.parametrize("name", list(CONTROLLERS))
def test_same_seed_same_run_different_seed_different_run(plant, name):
    kw = dict(duration=1.0, noise_std=1e-6, pressure_noise_std=1e4)
    a = hs.simulate(plant, CONTROLLERS[name], "sine1", seed=123, **kw)
    b = hs.simulate(plant, CONTROLLERS[name], "sine1", seed=123, **kw)
    c = hs.simulate(plant, CONTROLLERS[name], "sine1", seed=124, **kw)
    for x, y in zip(result_arrays(a), result_arrays(b)):
        if x is not None:
            np.testing.assert_array_equal(x, y)
    assert not np.array_equal(a.y_meas, c.y_meas)
    assert not np.array_equal(a.u, c.u)
    assert a.seed == 123 and c.seed == 124


def test_unseeded_runs_differ(plant):
    a = hs.simulate(plant, hs.PID(), "sine1", duration=0.2, noise_std=1e-6, seed=None)
    b = hs.simulate(plant, hs.PID(), "sine1", duration=0.2, noise_std=1e-6, seed=None)
    assert not np.array_equal(a.y_meas, b.y_meas)


def test_measurement_noise_has_the_requested_statistics(plant):
    sigma = 2e-6
    res = hs.simulate(plant, hs.FOFA(), "sine1", duration=4.0, noise_std=sigma, seed=9)
    n = res.y_meas - res.x[:, 0]
    assert abs(np.mean(n)) < 5 * sigma / math.sqrt(n.size)
    assert np.std(n) == pytest.approx(sigma, rel=0.05)
    assert abs(np.corrcoef(n[1:], n[:-1])[0, 1]) < 0.05  # white


def test_noise_free_measurement_is_the_position(plant):
    res = hs.simulate(plant, hs.FOFA(), "sine1", duration=0.5)
    np.testing.assert_array_equal(res.y_meas, res.x[:, 0])


# --------------------------------------------------------------------------- time base and bookkeeping


@pytest.mark.parametrize("case, default", [("sine1", 20.0), ("sine2", 20.0), ("p2p", 15.0)])
def test_default_duration_is_the_references(plant, case, default):
    assert hs.reference(case).default_duration == default


def test_time_base_and_shapes(plant):
    res = hs.simulate(plant, hs.LOFC(), "p2p", duration=0.75, dt=2.5e-4)
    n = 3000
    assert res.status == "ok" and res.ok and res.message == "completed"
    np.testing.assert_allclose(res.t, np.arange(n + 1) * 2.5e-4, rtol=0, atol=1e-15)
    assert res.t_stop == 0.75 and res.duration == 0.75 and res.dt == 2.5e-4
    shapes = [(n + 1,), (n + 1, 4), (n + 1, 3), (n + 1, 4), (n + 1,), (n + 1,), (n + 1, 4), (n + 1, 3), (n + 1,)]
    assert [a.shape for a in result_arrays(res)] == shapes
    np.testing.assert_array_equal(res.x_ref, hs.reference("p2p").evaluate(res.t))
    np.testing.assert_array_equal(res.error, res.x[:, 0] - res.x_ref[:, 0])


def test_initial_state_is_respected(plant):
    x0 = (0.01, -0.02, 3e5)
    res = hs.simulate(plant, hs.PID(), "sine1", duration=0.1, x0=x0)
    np.testing.assert_array_equal(res.x[0], x0)


def test_closed_loop_voltage_is_saturated(plant):
    """The controller clips its command to its own u_max."""
    # 0.05 V: below the default's unclipped peak on sine1 (0.13 V), so the clip is active
    res = hs.simulate(plant, hs.FOFA(u_max=0.05), "sine1", duration=2.0)
    assert np.all(np.abs(res.u) <= 0.05)
    assert np.max(np.abs(res.u)) == 0.05


def test_the_valve_clips_to_the_true_plants_u_max(plant):
    """The plant's valve clips what reaches it, whatever the controller commands: a plant
    with u_max = 0.2 moves exactly as the same plant driven by the clipped command."""
    u = 5.0 * np.sin(np.arange(400) * 5e-4 * 20.0)
    small = plant.replace(u_max=0.2)
    a = hs.simulate_open_loop(small, u, duration=0.2)
    b = hs.simulate_open_loop(plant, np.clip(u, -0.2, 0.2), duration=0.2)
    np.testing.assert_array_equal(a.x, b.x)


def test_closed_loop_plant_substeps_converge(plant):
    """The plant integration is already converged at one RK4 step per sample."""
    a = hs.simulate(plant, hs.PID(), "sine2", duration=2.0, substeps=1)
    b = hs.simulate(plant, hs.PID(), "sine2", duration=2.0, substeps=4)
    scale = np.max(np.abs(b.x), axis=0)
    assert np.all(np.max(np.abs(a.x - b.x), axis=0) < 1e-7 * scale)
    assert b.substeps == 4


def test_x_ob_acceleration_is_eq1_and_the_derivative_of_velocity(plant):
    force = lambda t: 150.0 * np.sin(4.0 * t)  # noqa: E731
    # LOFC: a smooth command (the property is the plant's; FOFA's super-twisting u switches within a sample)
    res = hs.simulate(plant, hs.LOFC(), "sine2", duration=2.0,
                      disturbance=hs.Disturbance(force=force, lumped=hs.paper_disturbance))
    y, v, p_load = res.x.T
    np.testing.assert_allclose(res.x_ob[:, 0], y, rtol=0, atol=0)
    np.testing.assert_allclose(res.x_ob[:, 1], v, rtol=0, atol=0)
    acc = (plant.A * p_load - plant.B * v + force(res.t)) / plant.m
    np.testing.assert_allclose(res.x_ob[:, 2], acc, rtol=1e-12, atol=1e-12 * np.max(np.abs(acc)))
    # ÿ is the derivative of ẏ: u is held, so ÿ is smooth inside each sample interval and
    # the trapezoid rule per interval is accurate to O(dt³)
    trap = 0.5 * res.dt * (acc[1:] + acc[:-1])
    assert np.max(np.abs(np.diff(v) - trap)) < 1e-4 * res.dt * np.max(np.abs(acc))


# --------------------------------------------------------------------------- disturbances


@pytest.mark.parametrize("name", list(CONTROLLERS))
def test_paper_disturbance_is_exactly_2_sin_t(plant, name):
    res = hs.simulate(plant, CONTROLLERS[name], "sine1", duration=7.0, disturbance="paper")
    np.testing.assert_allclose(res.x_ob[:, 3], 2.0 * np.sin(res.t), rtol=0, atol=1e-12)
    np.testing.assert_allclose(res.disturbance_true, 2.0 * np.sin(res.t), rtol=0, atol=1e-12)


def test_paper_is_the_default_disturbance(plant):
    a = hs.simulate(plant, hs.PID(), "sine1", duration=0.5)
    b = hs.simulate(plant, hs.PID(), "sine1", duration=0.5, disturbance="paper")
    np.testing.assert_array_equal(a.x, b.x)


def test_no_disturbance_is_zero(plant):
    res = hs.simulate(plant, hs.FOFA(), "sine1", duration=1.0, disturbance=None)
    assert np.all(res.x_ob[:, 3] == 0.0)
    assert np.any(res.x_ob[:, 3] != hs.simulate(plant, hs.FOFA(), "sine1", duration=1.0).x_ob[:, 3])


def test_callable_lumped_disturbance(plant):
    d = lambda t: 5.0 * np.cos(3.0 * t) - 1.0  # noqa: E731
    res = hs.simulate(plant, hs.PID(), "sine1", duration=1.0, disturbance=d)
    np.testing.assert_allclose(res.x_ob[:, 3], d(res.t), rtol=0, atol=1e-12)


def test_force_disturbance_maps_onto_d_by_eq7(plant):
    force = lambda t: 200.0 * np.sin(3.0 * t)  # noqa: E731
    rate = lambda t: 600.0 * np.cos(3.0 * t)  # noqa: E731
    res = hs.simulate(plant, hs.PID(), "sine1", duration=2.0, disturbance=hs.Disturbance(force=force))
    d = lumped_from_force(plant, force, rate)(res.t)
    # L̇ is a central difference on the half-step grid (h = dt/2): error ≤ h²/6·|L'''|/m
    h = res.dt / 2
    tol = h**2 / 6 * 200.0 * 27.0 / plant.m * 2 + 1e-12  # one-sided at t = 0 is O(h·L'')
    np.testing.assert_allclose(res.x_ob[1:-1, 3], d[1:-1], rtol=0, atol=tol)
    assert abs(res.x_ob[0, 3] - d[0]) < h * 200.0 * 9.0 / plant.m


@pytest.mark.parametrize("which", ["paper", "force"])
def test_open_loop_plant_is_eq9_with_the_lumped_disturbance(plant, which):
    """Eqs. (1), (2), (5) with the disturbance realised physically equal eq. (9) in (y, ẏ, ÿ)
    with d(t) of eq. (7) (integrated independently, ZOH segment by segment)."""
    if which == "paper":
        dist, force, d = "paper", None, hs.paper_disturbance
    else:
        force = lambda t: 200.0 * np.sin(3.0 * t)  # noqa: E731
        dist = hs.Disturbance(force=force)
        d = lumped_from_force(plant, force, lambda t: 600.0 * np.cos(3.0 * t))
    levels, hold = [0.8, -0.4, 0.0, 1.5, -1.0], 60
    u = np.repeat(levels, hold)
    res = hs.simulate_open_loop(plant, u, u.size * DT, DT, disturbance=dist)
    assert res.status == "ok"
    x = np.zeros(3)
    ref = [x]
    for j, level in enumerate(levels):
        sol = solve_ivp(paper_form_rhs(plant, level, d, force), (j * hold * DT, (j + 1) * hold * DT), x,
                        method="DOP853", rtol=1e-12, atol=[1e-15, 1e-13, 1e-10],
                        t_eval=np.arange(j * hold + 1, (j + 1) * hold + 1) * DT)
        ref.extend(sol.y.T)
        x = sol.y[:, -1]
    ref = np.array(ref)
    f = np.zeros(res.t.size) if force is None else force(res.t)
    acc = (plant.A * res.x[:, 2] - plant.B * res.x[:, 1] + f) / plant.m
    ours = np.column_stack([res.x[:, 0], res.x[:, 1], acc])
    assert np.all(np.max(np.abs(ours - ref), axis=0) < 1e-7 * np.max(np.abs(ref), axis=0))


# --------------------------------------------------------------------------- early stops


def test_open_loop_pressure_limit(plant):
    """10 V held against a force beyond A·Ps: P_L is driven to Ps; the run says so."""
    force = lambda t: -2000.0 + 0.0 * t  # noqa: E731
    assert 2000.0 > plant.A * plant.Ps
    res = hs.simulate_open_loop(plant, np.full(2000, 10.0), 1.0, DT, disturbance=hs.Disturbance(force=force))
    assert res.status == "pressure_limit" and not res.ok
    assert "Ps" in res.message and f"{res.t_stop:.4f}" in res.message
    assert 0 < len(res.t) < 2001 and res.t_stop < 1.0
    assert res.x.shape == (res.t.size, 3) and res.u.size == res.t.size - 1
    assert all_finite(res.t, res.x, res.u)
    assert np.all(np.abs(res.x[:, 2]) < plant.Ps)
    assert np.max(res.x[:, 2]) > 0.95 * plant.Ps  # it was stopped at the bound, not earlier


@pytest.mark.parametrize("name", list(CONTROLLERS))
def test_closed_loop_pressure_limit_with_a_huge_force(plant, name):
    force = lambda t: 5000.0 + 0.0 * t  # noqa: E731
    res = hs.simulate(plant, CONTROLLERS[name], "sine1", duration=2.0, disturbance=hs.Disturbance(force=force),
                      tracking_bound=10.0)  # the pressure limit, not the lost tracking that comes first
    assert res.status == "pressure_limit"
    assert 0 < res.t.size and res.t_stop < 2.0
    assert res.t_stop == pytest.approx(res.t[-1] + res.dt)
    for a in result_arrays(res):
        if a is not None:
            assert a.shape[0] == res.t.size
    assert all_finite(*result_arrays(res))
    assert np.all(np.abs(res.x[:, 2]) < plant.Ps)


def test_position_limit_stops_the_run(plant):
    res = hs.simulate(plant, hs.FOFA(), "sine1", duration=4.0, position_limit=0.05)
    assert np.max(np.abs(hs.reference("sine1").evaluate(res.t)[:, 0])) < 0.05  # not yet reached
    assert np.max(np.abs(hs.reference("sine1").evaluate(np.arange(8001) * DT)[:, 0])) > 0.05
    assert res.status == "position_limit" and res.t_stop < 4.0
    assert "position limit" in res.message
    assert np.all(np.abs(res.x[:, 0]) <= 0.05)
    assert all_finite(*result_arrays(res))
    ol = hs.simulate_open_loop(plant, np.full(4000, 10.0), 2.0, DT, position_limit=0.05)
    assert ol.status == "position_limit"
    assert np.all(np.abs(ol.x[:, 0]) <= 0.05) and ol.t_stop < 2.0  # the sample past the limit is not kept, as in closed loop


# --------------------------------------------------------------------------- export


def short_runs(plant):
    return [hs.simulate(plant, hs.FOFA(), "sine1", duration=0.25, noise_std=1e-6, seed=1),
            hs.simulate(plant, hs.PID(), "p2p", duration=0.25)]


def test_to_csv_round_trip(plant, tmp_path):
    for i, res in enumerate(short_runs(plant)):
        path = res.to_csv(tmp_path / f"run{i}.csv")
        assert path.exists()
        header = path.read_text().splitlines()[0].split(",")
        cols = res.columns()
        assert header == list(cols)
        data = np.loadtxt(path, delimiter=",", skiprows=1)
        assert data.shape == (res.t.size, len(cols))
        for j, (name, col) in enumerate(cols.items()):
            np.testing.assert_allclose(data[:, j], col, rtol=1e-9, atol=1e-300, err_msg=name)
    assert "x1_hat" in short_runs(plant)[0].columns() and "x1_hat" not in short_runs(plant)[1].columns()


def test_to_npz_round_trip(plant, tmp_path):
    for i, res in enumerate(short_runs(plant)):
        path = res.to_npz(tmp_path / f"run{i}.npz")
        with np.load(path) as z:
            for name, col in res.columns().items():
                np.testing.assert_array_equal(z[name], col, err_msg=name)
            info = json.loads(str(z["info"]))
        assert info["status"] == res.status and info["seed"] == res.seed
        assert info["controller"] == res.controller.name
        assert info["theta_true"] == list(plant.theta)
        assert info["dt"] == res.dt and info["duration"] == res.duration


def test_columns_are_the_arrays(plant):
    res = short_runs(plant)[0]
    cols = res.columns()
    np.testing.assert_array_equal(cols["y"], res.x[:, 0])
    np.testing.assert_array_equal(cols["P_L"], res.x[:, 2])
    np.testing.assert_array_equal(cols["d"], res.x_ob[:, 3])
    np.testing.assert_array_equal(cols["x4_hat"], res.x_hat[:, 3])
    np.testing.assert_array_equal(cols["theta3_hat"], res.theta_hat[:, 2])
    np.testing.assert_array_equal(cols["error"], res.error)


# --------------------------------------------------------------------------- regressor and excitation


def test_logged_valve_root_is_the_root_of_eq5_at_the_measured_pressure(plant):
    res = hs.simulate(plant, hs.FOFA(), "sine2", duration=2.0)
    s = np.sign(res.u)
    expected = np.sqrt(plant.Ps - s * res.x[:, 2])  # noise-free: measured P_L = P_L
    assert np.allclose(res.valve_root, expected, rtol=1e-12)
    assert np.allclose(res.regressor, np.column_stack([expected * res.u, -res.x_hat[:, 1], -res.x_hat[:, 2]]))
    assert hs.simulate(plant, hs.PID(), "sine2", duration=0.5).regressor is None


def test_smooth_loop_regressor_is_collinear_along_theta(plant):
    """θᵀΦ = ẋ3 − d is small along a smooth tracking run, so Φ1 ≈ −(θ2/θ1)Φ2 − (θ3/θ1)Φ3 and the
    weakest direction of the scaled Gram matrix is the common scale of θ (LOFC: smooth u)."""
    from hydroservo.analysis.regressor import regressor_excitation

    ex = regressor_excitation(hs.simulate(plant, hs.LOFC(), "sine2"), window=10.0)
    assert ex["r2_phi1_on_phi23"] > 0.99
    assert ex["cos_to_theta_scale"] > 0.99
    np.testing.assert_allclose(ex["coefficients"][0], ex["theta_ratios"][0], rtol=0.03)
    assert ex["condition_number"] > 1e3


def test_regressor_excitation_refuses_a_pid_run(plant):
    from hydroservo.analysis.regressor import regressor_excitation

    with pytest.raises(hs.ParameterError, match="result"):
        regressor_excitation(hs.simulate(plant, hs.PID(), "sine2", duration=1.0))
