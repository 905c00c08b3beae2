"""hs.DigitalController: a controller stepped one sample at a time reproduces hs.simulate bit
for bit (FOFA, LOFC, PID, off-nominal plant, noise-free and noisy), through Python and through
its C entry point; its status and its input checks."""

from __future__ import annotations

import ctypes
import math
from typing import NamedTuple

import numpy as np
import pytest
from numba import njit

import hydroservo as hs
from hydroservo.fields import ParamSet, param, paramset
from hydroservo.simulation.digital import (
    C_INIT_PROTOTYPE,
    C_STEP_PROTOTYPE,
    ControllerStopped,
)
from hydroservo.simulation.noise import kernel_seed

DT = 5e-4
#: Off nominal: heavier load, softer oil, more friction (all within the plant's bounds).
OFF_NOMINAL = hs.PlantParams(m=60.0, beta_e=1.5e8, B=150.0)
CONTROLLERS = [hs.FOFA(), hs.LOFC(), hs.PID()]
NOISE_Y, NOISE_P = 2e-7, 2e3


@njit(cache=True)
def loop_noise(seed, n, noise_y, noise_p):
    """The draws of the loop's noise (numba's own np.random stream, which the loop's generator,
    hydroservo.simulation.noise, reproduces for the run's seed; y before P_L)."""
    np.random.seed(seed)
    out = np.zeros((n, 2))
    for k in range(n):
        if noise_y > 0.0:
            out[k, 0] = np.random.standard_normal()
        if noise_p > 0.0:
            out[k, 1] = np.random.standard_normal()
    return out


def measured(res):
    """(y, P_L) as the loop measured them. SimulationResult logs the measured y but not the
    measured P_L; the P_L noise is reconstructed from the run's seed, and the y it gives with
    it is checked against res.y_meas (which proves the reconstruction)."""
    if res.pressure_noise_std == 0.0:
        return res.y_meas, res.x[:, 2]
    z = loop_noise(kernel_seed(res.seed), res.u.size, res.noise_std, res.pressure_noise_std)
    assert np.array_equal(res.x[:, 0] + res.noise_std * z[:, 0], res.y_meas)
    return res.y_meas, res.x[:, 2] + res.pressure_noise_std * z[:, 1]


def replay(dc, res, check_estimates=True):
    y, p = measured(res)
    dc.reset(y[0], p[0])
    u = np.empty(res.u.size)
    for k in range(u.size):
        if check_estimates and res.theta_hat is not None:  # the loop logs the state before the update
            assert np.array_equal(dc.theta_hat, res.theta_hat[k]) and np.array_equal(dc.x_hat, res.x_hat[k])
        u[k] = dc.step(y[k], p[k], res.x_ref[k])
        assert dc.aux == res.aux[k]
    return u


@pytest.mark.parametrize("noisy", [False, True], ids=["noise-free", "noisy"])
@pytest.mark.parametrize("ctrl", CONTROLLERS, ids=lambda c: c.name)
def test_replay_is_bit_identical(ctrl, noisy):
    noise = dict(noise_std=NOISE_Y, pressure_noise_std=NOISE_P, seed=11) if noisy else {}
    # the default PID lags 1 cm behind the first 2 s of sine2 on this plant, past the default
    # lost-tracking bound: the replay is about every sample, so the bound is lifted
    res = hs.simulate(OFF_NOMINAL, ctrl, "sine2", duration=2.0, dt=DT, delay_samples=0, tracking_bound=1.0,
                      **noise)
    assert res.status == "ok" and res.u.size == 4001
    dc = hs.DigitalController(ctrl, DT)
    u = replay(dc, res)
    assert np.array_equal(u, res.u)
    assert dc.status == hs.Status.OK and dc.k == u.size
    if res.valve_root is not None:
        assert dc.valve_root == res.valve_root[-1]


def test_replay_again_after_reset_and_on_a_point_to_point_reference():
    res = hs.simulate(OFF_NOMINAL, hs.FOFA(), "p2p", duration=1.0, dt=DT, x0=(0.002, 0.0, 0.0))
    dc = hs.DigitalController(hs.FOFA(), DT)
    first = replay(dc, res, check_estimates=False)
    assert np.array_equal(replay(dc, res), first) and np.array_equal(first, res.u)


def test_estimates_by_name():
    dc = hs.DigitalController(hs.FOFA(), DT)
    dc.reset(0.0, 0.0)
    assert dc.theta_hat.tolist() == list(hs.FOFA().theta0) and dc.x_hat.tolist() == [0.0] * 4
    pid = hs.DigitalController(hs.PID(reach_time=0.0), DT)  # no pre-filter: the first error acts at once
    pid.reset(0.0, 0.0)
    assert pid.theta_hat is None and pid.x_hat is None
    assert pid.step(0.0, 0.0, (0.001, 0.0, 0.0, 0.0)) > 0.0 and pid.valve_root == 0.0
    with pytest.raises(ValueError):
        dc.state[0] = 1.0  # read-only views


def test_c_entry_point_from_ctypes_is_bit_identical():
    for ctrl in CONTROLLERS:
        res = hs.simulate(OFF_NOMINAL, ctrl, "sine2", duration=1.0, dt=DT)
        dc = hs.DigitalController(ctrl, DT)
        assert dc.c_signature.startswith("int hydroservo_step(double *state, const double *params")
        step, init = C_STEP_PROTOTYPE(dc.c_address), C_INIT_PROTOTYPE(dc.c_init_address)
        # the C side owns its own copies of the arrays, of the advertised lengths
        state, params = np.zeros(dc.state_size), np.array(dc.params)
        assert params.size == dc.params_size and np.array_equal(params, ctrl.to_array())
        P = ctypes.POINTER(ctypes.c_double)
        sp, pp = state.ctypes.data_as(P), params.ctypes.data_as(P)
        x_ref, u_out = np.zeros(4), np.zeros(1)
        init(sp, pp, float(res.y_meas[0]))
        dc.reset(res.y_meas[0], res.x[0, 2])
        u_c = np.empty(res.u.size)
        for k in range(res.u.size):
            x_ref[:] = res.x_ref[k]
            code = step(sp, pp, float(res.y_meas[k]), float(res.x[k, 2]), x_ref.ctypes.data_as(P), DT,
                        u_out.ctypes.data_as(P))
            assert code == 0
            u_c[k] = u_out[0]
            assert u_c[k] == dc.step(res.y_meas[k], res.x[k, 2], res.x_ref[k])
        assert np.array_equal(u_c, res.u) and np.array_equal(state, dc.state)
        # and on the object's own arrays, by address: the C call advances the object's state
        twin = hs.DigitalController(ctrl, DT)
        for d in (dc, twin):
            d.reset(res.y_meas[0], res.x[0, 2])
        twin.step(res.y_meas[0], res.x[0, 2], res.x_ref[0])
        x_ref[:] = res.x_ref[0]
        step(ctypes.cast(dc.state_address, P), ctypes.cast(dc.params_address, P), float(res.y_meas[0]),
             float(res.x[0, 2]), x_ref.ctypes.data_as(P), DT, u_out.ctypes.data_as(P))
        assert u_out[0] == res.u[0] and np.array_equal(dc.state, twin.state)


def test_theta1_reaching_zero_stops_until_reset():
    fofa = hs.FOFA(adaptation="paper", gamma=(1e4, 0.0, 0.0), theta0=(0.05, 200.0, 1.0),
                   theta_min=(-1.0, 65.0, -5.0), allow_nonpositive_theta1=True, reach_time=0.0)
    dc = hs.DigitalController(fofa, DT)
    dc.reset(0.0, 0.0)
    dc.step(0.01, 0.0, (0.0, 0.0, 0.0, 0.0))
    assert dc.status == hs.Status.OK and dc.theta_hat[0] <= 0.0
    assert dc.step(0.01, 0.0, (0.0, 0.0, 0.0, 0.0)) == 0.0
    assert dc.status is hs.Status.THETA1_NONPOSITIVE and dc.k == 2
    with pytest.raises(ControllerStopped, match="theta1_nonpositive.*reset"):
        dc.step(0.01, 0.0, (0.0, 0.0, 0.0, 0.0))
    # the C entry point returns the same code
    state = np.zeros(dc.state_size)
    P = ctypes.POINTER(ctypes.c_double)
    C_INIT_PROTOTYPE(dc.c_init_address)(state.ctypes.data_as(P), dc.params.ctypes.data_as(P), 0.0)
    step = C_STEP_PROTOTYPE(dc.c_address)
    x_ref, u = np.zeros(4), np.zeros(1)
    codes = [step(state.ctypes.data_as(P), dc.params.ctypes.data_as(P), 0.01, 0.0, x_ref.ctypes.data_as(P), DT,
                  u.ctypes.data_as(P)) for _ in range(2)]
    assert codes == [0, hs.Status.THETA1_NONPOSITIVE.code]
    dc.reset(0.0, 0.0)
    assert dc.status == "ok" and dc.theta_hat[0] == 0.05
    dc.step(0.0, 0.0, (0.0, 0.0, 0.0, 0.0))


def test_nonfinite_output_is_a_status():
    dc = hs.DigitalController(hs.PID(), DT)
    dc.reset(0.0, 0.0)
    u = dc.step(-1e308, 0.0, (1e308, 0.0, 0.0, 0.0))  # e overflows: finite inputs, non-finite law
    assert not math.isfinite(u) and dc.status is hs.Status.NONFINITE
    with pytest.raises(ControllerStopped, match="nonfinite"):
        dc.step(0.0, 0.0, (0.0, 0.0, 0.0, 0.0))


def test_bad_inputs_get_clear_errors():
    with pytest.raises(hs.ParameterTypeError, match="controller"):
        hs.DigitalController(hs.PlantParams(), DT)
    with pytest.raises(hs.ParameterError, match="dt"):
        hs.DigitalController(hs.FOFA(), 0.0)
    dc = hs.DigitalController(hs.FOFA(), DT)
    with pytest.raises(ControllerStopped, match="before reset"):
        dc.step(0.0, 0.0, (0.0, 0.0, 0.0, 0.0))
    with pytest.raises(hs.ParameterError, match="y0"):
        dc.reset(float("nan"), 0.0)
    with pytest.raises(hs.ParameterTypeError, match="p_load0"):
        dc.reset(0.0, "1e5")
    dc.reset(0.0, 0.0)
    ref = (0.0, 0.0, 0.0, 0.0)
    for args, name in [((float("nan"), 0.0, ref), "y ="), ((0.0, float("inf"), ref), "p_load ="),
                       ((0.0, 0.0, (0.0, float("nan"), 0.0, 0.0)), r"x_ref\[1\]"),
                       ((0.0, 0.0, np.array([0.0, 0.0, -np.inf, 0.0])), r"x_ref\[2\]")]:
        with pytest.raises(hs.ParameterError, match=name):
            dc.step(*args)
    for args, name in [(("0.1", 0.0, ref), "y ="), ((0.0, None, ref), "p_load ="), ((0.0, 0.0, (0.0, "a", 0.0, 0.0)),
                                                                                  r"x_ref\[1\]"),
                       ((True, 0.0, ref), "y =")]:
        with pytest.raises(hs.ParameterTypeError, match=name):
            dc.step(*args)
    for bad in [(0.0, 0.0, 0.0), 0.5, np.zeros(5)]:
        with pytest.raises(hs.ParameterError, match="x_ref"):
            dc.step(0.0, 0.0, bad)
    assert dc.k == 0 and dc.status == "ok"  # nothing was stepped
    # integers and numpy scalars are numbers too, with the same result as floats
    a = dc.step(np.float64(0.001), 0, (0, 0.0, 0.0, 0.0))
    dc.reset(0.0, 0.0)
    assert dc.step(0.001, 0.0, (0.0, 0.0, 0.0, 0.0)) == a


class ToyTag(NamedTuple):
    """Dispatch tag of a controller registered from outside the package."""


@paramset
class Toy(ParamSet):
    """u = kp·(x_d − y) + kv·ẋ_d, with a running sum of the error in its state."""

    kp: float = param(5.0, "nonnegative", unit="V/m", doc="Proportional gain.")
    kv: float = param(0.817, "nonnegative", unit="V·s/m", doc="Velocity feed-forward.")


@njit
def toy_init(st, cp, y0):
    st[0] = 0.0


@njit
def toy_step(st, cp, y, p_meas, xd, xd1, xd2, xd3, dt):
    st[0] += xd - y
    return cp[0] * (xd - y) + cp[1] * xd1, st[0], 0.0, 0


def test_a_controller_registered_from_outside():
    hs.register_controller("toy_rig", Toy, ToyTag, toy_init, toy_step, state_size=1, logged=("error_sum",))
    try:
        res = hs.simulate(OFF_NOMINAL, Toy(), "sine2", duration=0.5, dt=DT)
        dc = hs.DigitalController(Toy(), DT)
        assert np.array_equal(replay(dc, res), res.u) and dc.theta_hat is None and dc.x_hat is None
        state = np.zeros(1)
        P = ctypes.POINTER(ctypes.c_double)
        x_ref, u = np.array([0.01, 0.1, 0.0, 0.0]), np.zeros(1)
        code = C_STEP_PROTOTYPE(dc.c_address)(state.ctypes.data_as(P), dc.params.ctypes.data_as(P), 0.0, 0.0,
                                              x_ref.ctypes.data_as(P), DT, u.ctypes.data_as(P))
        assert code == 0 and u[0] == 5.0 * 0.01 + 0.817 * 0.1 and state[0] == 0.01
    finally:
        hs.registry.unregister_controller("toy_rig")
