"""The caches that keep a short ``simulate`` call cheap (issue 15) never go stale: each value
they remember is that of the object it was computed from, and a replaced frozen object gets its own."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import hydroservo as hs
from hydroservo.errors import ParameterError
from hydroservo.registry import ControllerState
from hydroservo.signals.disturbances import Disturbance, SineDisturbance
from hydroservo.signals.references import Sine
from hydroservo.simulation import execute as ex, noise
from hydroservo.simulation.inputs import evaluate_reference, reference_span
from hydroservo.simulation.settings import default_tracking_bound


def test_kernel_seed_is_numpys_seed_sequence_value_for_every_seed():
    for seed in (0, 1, 7, 2**31, 2**64 + 3, np.int64(5)):
        want = int(np.random.SeedSequence(int(seed)).generate_state(1, dtype=np.uint32)[0])
        assert noise.kernel_seed(seed) == want
        assert noise.kernel_seed(seed) == want  # remembered: the same value again
    # None draws fresh entropy each time (nothing remembered)
    assert len({noise.kernel_seed(None) for _ in range(8)}) > 1


def test_named_references_are_made_once_and_unknown_names_still_raise():
    ref = ex.as_reference("sine2")
    assert ref is ex.as_reference("sine2")
    assert ref == hs.reference("sine2")
    with pytest.raises(ParameterError, match="reference"):
        ex.as_reference("sine3")
    assert "sine3" not in ex._NAMED_REFERENCES


def test_a_replaced_sine_disturbance_gets_its_own_unit_table():
    sine = SineDisturbance(2.0, 1.0, 0.0)
    assert sine.unit == SineDisturbance(1.0, 1.0, 0.0)
    other = dataclasses.replace(sine, omega=3.0, phase=0.5)
    assert other.unit == SineDisturbance(1.0, 3.0, 0.5)
    assert sine.unit.omega == 1.0  # the first instance keeps its own
    plant = hs.PlantParams()
    _, (key, unit, scale, _) = Disturbance(lumped=other).kernel_tables(plant)
    assert key == ("sine", 3.0, 0.5) and unit is other.unit
    assert scale == 2.0 * plant.flow_per_lumped_disturbance


def test_the_remembered_span_is_that_of_each_reference():
    n, dt = 4001, 5e-4
    for ref in (Sine(amplitude=0.5), Sine(amplitude=0.2), dataclasses.replace(Sine(amplitude=0.5), omega=2.0)):
        x = evaluate_reference(ref, n=n, dt=dt)
        assert not x.flags.writeable  # the cached evaluation
        assert reference_span(ref, x) == float(np.ptp(x[:, 0]))
        assert reference_span(ref, x) == float(np.ptp(x[:, 0]))


def test_a_user_reference_whose_values_change_gets_its_new_bound():
    class Ramp:
        default_duration = 1.0

        def __init__(self):
            self.slope = 0.1

        def evaluate(self, t):
            t = np.asarray(t, dtype=float)
            return np.column_stack([self.slope * t, np.full_like(t, self.slope), 0 * t, 0 * t])

    ramp = Ramp()
    plant, ctrl = hs.PlantParams(), hs.PID()
    bounds = []
    for slope in (0.1, 0.3):
        ramp.slope = slope
        res = hs.simulate(plant, ctrl, ramp, 1.0, 5e-4, noise_std=0.0)
        run = ex.Run(plant, ctrl, ramp, 0, 0.0, 0.0, 0, np.zeros(3), hs.simulation.single.as_disturbance("paper"))
        raw = ex.execute([run], res.t.size, 5e-4, res.substeps, 10.0, 5.0, keep_series=False)
        assert raw.tracking_bounds[0] == default_tracking_bound(res.x_ref[:, 0], plant, res.x_ref[0, 0])
        bounds.append(raw.tracking_bounds[0])
    assert bounds[0] != bounds[1]


def test_a_replaced_state_declaration_gets_its_own_slots():
    state = ControllerState(logged=("a", "b", "c", "d", "e", "f", "g"), x_hat=("a", "b", "c", "d"),
                            theta_hat=("e", "f", "g"))
    assert state.x_hat_slots == (0, 1, 2, 3) and state.theta_hat_slots == (4, 5, 6)
    other = dataclasses.replace(state, logged=("g", "f", "e", "d", "c", "b", "a"))
    assert other.x_hat_slots == (6, 5, 4, 3) and other.theta_hat_slots == (2, 1, 0)
    assert state.x_hat_slots == (0, 1, 2, 3)


@pytest.mark.parametrize("row", [np.arange(3.0), [1.0, 2.0], np.ones((2, 3)), 4.0])
def test_stacked_is_np_stack(row):
    from hydroservo.simulation.inputs import stacked

    one = stacked([row])
    want = np.stack([row])
    assert one.shape == want.shape and one.dtype == want.dtype and np.array_equal(one, want)
    if isinstance(row, np.ndarray):
        assert not np.shares_memory(one, row)


def test_a_replaced_controller_or_plant_is_simulated_with_its_own_values():
    plant, ctrl = hs.PlantParams(), hs.FOFA()
    a = hs.simulate(plant, ctrl, "sine2", 0.2, 5e-4, noise_std=0.0)
    b = hs.simulate(plant.replace(Ps=0.9 * plant.Ps), ctrl.replace(L=2 * ctrl.L), "sine2", 0.2, 5e-4, noise_std=0.0)
    c = hs.simulate(plant, ctrl, "sine2", 0.2, 5e-4, noise_std=0.0)
    assert not np.array_equal(a.u, b.u)
    assert np.array_equal(a.u, c.u) and np.array_equal(a.x, c.x) and np.array_equal(a.x_ob, c.x_ob)
    assert np.array_equal(a.summary, c.summary)


def test_the_span_cache_keeps_no_array_alive():
    import gc
    import weakref

    from hydroservo.simulation import inputs

    ref = Sine(amplitude=0.123)
    x = evaluate_reference(ref, n=2001, dt=5e-4)
    span = reference_span(ref, x)
    gone = weakref.ref(x)
    inputs._reference_cache.clear()
    del x
    gc.collect()
    assert gone() is None
    again = evaluate_reference(ref, n=2001, dt=5e-4)  # a new array: its span computed again, the same
    assert reference_span(ref, again) == span == float(np.ptp(again[:, 0]))
