"""The scenario layer: a Scenario is one closed-loop run, run_scenarios runs many (the one
batching layer of sweeps, the envelope, the tuner and the report)."""

from __future__ import annotations

import numpy as np
import pytest

import hydroservo as hs
from hydroservo import registry
from hydroservo.fields import field_specs

SHORT = hs.RunSettings(duration=1.0)


def _plants():
    """One instance of every registered plant model (defaults)."""
    return [e.cls() for e in registry.plants().values()]


@pytest.mark.parametrize("plant", _plants(), ids=lambda p: type(p).__name__)
def test_outcome_equals_simulate_for_every_plant_model(plant):
    """Each scenario's outcome is the run simulate gives with the same inputs: every registered
    plant model, mixed controllers, an initial offset, noise and delay, in one call."""
    settings = SHORT.replace(x0_offset=0.01, noise_std=1e-6, delay_samples=1)
    scenarios = [hs.Scenario(plant, c, "sine2", settings, seed=3) for c in (hs.FOFA(), hs.LOFC(), hs.PID())]
    outcomes = hs.run_scenarios(scenarios, keep=["series", "metrics", "series"])
    for sc, o in zip(scenarios, outcomes):
        ref = hs.simulate(plant, sc.controller, "sine2", 1.0, seed=3, noise_std=1e-6, delay_samples=1,
                          x0=(0.01, 0.0, 0.0))
        assert o.status == ref.status and o.t_stop == ref.t_stop
        assert o.metrics["max_abs_error"] == hs.metrics(ref)["max_abs_error"]
        assert o.metrics["rms_error"] == hs.metrics(ref)["rms_error"]
    assert outcomes[0].result is not None and outcomes[1].result is None
    np.testing.assert_array_equal(outcomes[0].result.u, outcomes[0].scenario.simulate().u)


@pytest.mark.parametrize("settings", [SHORT.replace(x0_offset=0.01, noise_std=1e-6, delay_samples=1), SHORT],
                         ids=["offset, noise, delay", "plain"])
def test_simulate_metrics_is_the_series_run_without_its_series(settings):
    """Scenario.simulate_metrics: the metrics of every sample and the provenance that
    Scenario.simulate gives, from one metrics-only run that keeps no series."""
    sc = hs.Scenario(hs.PlantParams(), hs.FOFA(), "sine2", settings, seed=3)
    full, only = sc.simulate(), sc.simulate_metrics()
    assert len(only) == 1 and only.status[0] == full.status and only.t_stop[0] == full.t_stop
    expected = hs.metrics(full)
    got = only.metrics_of(0)
    assert {k: got[k] for k in got} == {k: expected[k] for k in got}
    assert only.info_of(0) == {**full.info(), "log_every": None}
    with pytest.raises(hs.ParameterError, match="series"):
        only[0]


def test_initial_offset_is_relative_to_the_reference_start():
    ref = hs.PointToPoint(waypoints=((1.0, 0.1),), start=0.02)
    sc = hs.Scenario(hs.PlantParams(), hs.LOFC(), ref, hs.RunSettings(duration=0.5, x0_offset=-0.005))
    assert sc.x0() == pytest.approx((0.015, 0.0, 0.0))
    assert sc.simulate().x[0, 0] == pytest.approx(0.015)


def test_groups_by_shared_settings_and_keeps_order():
    """Scenarios of different Ts and durations run in separate batches; outcomes keep order."""
    scen = [hs.Scenario(hs.PlantParams(), hs.LOFC(), "sine2", hs.RunSettings(dt=dt, duration=d))
            for dt, d in ((5e-4, 0.5), (1e-3, 0.5), (5e-4, 0.25), (1e-3, 0.5))]
    outs = hs.run_scenarios(scen)
    assert [o.scenario for o in outs] == scen
    assert [o.t_stop for o in outs] == [0.5, 0.5, 0.25, 0.5]


def test_on_error_record_keeps_going():
    """A scenario whose run raises is recorded with status 'error' and its message; the others run."""
    bad = hs.Scenario(hs.PlantParams(), hs.LOFC(), lambda t: (np.where(t > 0.1, np.nan, 0 * t), 0 * t, 0 * t, 0 * t),
                      SHORT)
    good = hs.Scenario(hs.PlantParams(), hs.LOFC(), "sine2", SHORT)
    with pytest.raises(hs.ParameterError, match="reference"):
        hs.run_scenarios([bad, good])
    outs = hs.run_scenarios([bad, good], on_error="record")
    assert outs[0].status == "error" and "reference" in outs[0].message and not outs[0].ok
    assert outs[1].ok


@pytest.mark.parametrize("field, value", [("dt", -1.0), ("duration", 0.0), ("substeps", 0), ("delay_samples", 2),
                                          ("noise_std", -1e-6), ("position_limit", 0.0), ("steady_window", np.nan),
                                          ("disturbance", "wind"), ("x0_offset", "a")])
def test_run_settings_errors_name_the_field(field, value):
    with pytest.raises((hs.ParameterError, hs.ParameterTypeError), match=f"RunSettings.{field}"):
        hs.RunSettings(**{field: value})


def test_simulate_defaults_are_the_run_settings_defaults():
    """One declaration: simulate's and simulate_batch's defaults are RunSettings' field defaults."""
    import inspect

    defaults = hs.RunSettings()
    for func in (hs.simulate, hs.simulate_batch):
        params = inspect.signature(func).parameters
        for name in field_specs(hs.RunSettings):
            if name in params:
                assert params[name].default == getattr(defaults, name), (func.__name__, name)


def test_scenario_rejects_what_is_not_registered():
    with pytest.raises(hs.ParameterTypeError, match="plant"):
        hs.Scenario(object(), hs.FOFA())
    with pytest.raises(hs.ParameterTypeError, match="settings"):
        hs.Scenario(hs.PlantParams(), hs.FOFA(), "sine2", {"dt": 1e-3})


def test_a_runs_result_does_not_depend_on_the_runs_it_is_batched_with():
    """Substeps are derived per scenario: a nominal run batched with a stiff plant (βe × 10: 3 RK4
    steps per sample against the nominal plant's 1) is the nominal run alone, bit for bit."""
    from hydroservo.simulation.settings import RunSettings

    settings = RunSettings(duration=1.0)
    nominal = hs.Scenario(hs.PlantParams(), hs.FOFA(), "sine2", settings)
    stiff = hs.Scenario(hs.PlantParams(beta_e=2e9), hs.FOFA(), "sine2", settings)
    assert stiff.plant.substeps_for(settings.dt) > nominal.plant.substeps_for(settings.dt)
    alone = hs.run_scenarios([nominal], keep="series")[0].result
    together = hs.run_scenarios([stiff, nominal], keep="series")[1].result
    np.testing.assert_array_equal(alone.x, together.x)
    np.testing.assert_array_equal(alone.u, together.u)
