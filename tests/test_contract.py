"""The controller↔loop contract: state declarations, hs.check_controller on the built-ins and on
broken controllers (each failure named), self-registration of the built-ins, and the loop
reading θ̂ where the declaration puts it."""

from __future__ import annotations

import ast
import contextlib
import inspect
from pathlib import Path
from typing import NamedTuple

import numba
import numpy as np
import pytest
from numba import njit

import hydroservo as hs
from hydroservo import registry
from hydroservo.controllers import fofa, lofc, pid, pidff
from hydroservo.fields import ParamSet, param, paramset
from hydroservo.plants import cylinder, servo_valve
from hydroservo.plants.cylinder import saturate

SRC = Path(hs.__file__).parent


# --------------------------------------------------------------------------- declarations


def test_the_builtin_declarations_give_the_sizes_and_slots():
    assert fofa.STATE.size == 18 and lofc.STATE.size == 14 and pid.STATE.size == 6
    for name, state in (("fofa", fofa.STATE), ("lofc", lofc.STATE), ("pid", pid.STATE)):
        entry = registry.controller_entry(name)
        assert entry.state is state and entry.state_size == state.size and entry.logged == state.logged
    assert fofa.STATE.x_hat_slots == (0, 1, 2, 3) and fofa.STATE.theta_slots == (4, 5, 6)
    assert pid.STATE.theta_slots == (-1, -1, -1) and pid.STATE.logged == ()
    assert fofa.STATE.slots.phi_f3 == 17 and fofa.S_PF == fofa.STATE.index("phi_f1")
    assert [registry.controller_entry(n).has_estimates for n in ("fofa", "lofc", "pid")] == [True, True, False]


@pytest.mark.parametrize("kwargs, match", [
    (dict(logged=("a", "a")), "used once"),
    (dict(logged=("a", "b"), x_hat=("a", "b")), "4 slot names"),
    (dict(logged=("a",), internal=("t1", "t2", "t3"), theta_hat=("t1", "t2", "t3")), "internal slot"),
    (dict(logged=("a", "b", "c"), theta_hat=("a", "b", "z")), "not a slot"),
    (dict(internal=("2x",)), "identifier"),
    (dict(internal="abc"), "sequence of slot names"),
])
def test_a_bad_declaration_is_refused_naming_the_field(kwargs, match):
    with pytest.raises((hs.ParameterError, hs.ParameterTypeError), match=match):
        hs.ControllerState(**kwargs)


def test_estimates_are_the_declared_columns():
    state = hs.ControllerState(logged=("theta1_hat", "q", "x1_hat", "x2_hat", "theta2_hat", "x3_hat", "x4_hat",
                                       "theta3_hat"),
                               x_hat=("x1_hat", "x2_hat", "x3_hat", "x4_hat"),
                               theta_hat=("theta1_hat", "theta2_hat", "theta3_hat"))
    logged = np.arange(16.0).reshape(2, 8)
    x_hat, theta_hat = state.estimates(logged)
    np.testing.assert_array_equal(x_hat, logged[:, [2, 3, 5, 6]])
    np.testing.assert_array_equal(theta_hat, logged[:, [0, 4, 7]])
    assert state.theta_slots == (0, 4, 7)
    assert hs.ControllerState(internal=("a",)).estimates(logged[:, :0]) == (None, None)
    view, _ = fofa.STATE.estimates(np.zeros((3, 7)))
    assert view.base is not None  # consecutive columns: a view, as before


def test_the_short_form_names_the_slots_and_finds_the_usual_estimates():
    state = hs.ControllerState.short_form(9, registry.X_HAT_NAMES + registry.THETA_HAT_NAMES)
    assert state.size == 9 and state.internal == ("slot7", "slot8") and state.theta_slots == (4, 5, 6)
    assert hs.ControllerState.short_form(2).internal == ("slot0", "slot1")
    with pytest.raises(hs.ParameterError, match="state_size"):
        hs.ControllerState.short_form(1, ("a", "b"))


# --------------------------------------------------------------------------- registration


def test_registry_imports_no_controller_or_plant_module():
    tree = ast.parse((SRC / "registry.py").read_text(encoding="utf-8"))
    imported = [(n.module or "") + ":" + ",".join(a.name for a in n.names)
                for n in ast.walk(tree) if isinstance(n, (ast.Import, ast.ImportFrom))]
    assert not [m for m in imported if "controllers" in m or "plants" in m], imported
    assert "_register_builtins" not in (SRC / "registry.py").read_text(encoding="utf-8")


def test_the_builtins_register_themselves_in_order():
    assert list(registry.controllers()) == ["fofa", "lofc", "pid", "pidff"]
    assert list(registry.plants()) == ["ideal_valve", "servo_valve", "two_chamber"]
    for module, name in ((fofa, "fofa"), (lofc, "lofc"), (pid, "pid"), (pidff, "pidff")):
        entry = registry.controller_entry(name)
        assert entry.cls.__module__ == module.__name__ and entry.step.py_func.__module__ == module.__name__
        assert "register_controller(" in inspect.getsource(module).rsplit("\n\n\n", 1)[-1]
    for module, name in ((cylinder, "ideal_valve"), (servo_valve, "servo_valve")):
        entry = registry.plant_entry(name)
        assert entry.cls.__module__ == module.__name__
        assert entry.outputs is cylinder.outputs and entry.check is cylinder.check_state


def test_a_plant_without_outputs_gets_the_paper_plants_at_dispatch():
    from hydroservo.simulation import dispatch

    class OtherTag(NamedTuple):
        pass

    @paramset
    class OtherPlant(hs.PlantParams):
        pass

    entry = hs.register_plant("other_plant_for_test", OtherPlant, OtherTag, cylinder.sample_step)
    try:
        assert entry.outputs is None and entry.check is None
        tag_type = numba.typeof(OtherTag())
        assert dispatch._plant_kernel(tag_type, "outputs") is cylinder.outputs
        assert dispatch._plant_kernel(tag_type, "check") is cylinder.check_state
    finally:
        registry._PLANTS.pop("other_plant_for_test")


def test_state_and_state_size_together_are_refused():
    with pytest.raises(hs.ParameterError, match="state_size"):
        hs.register_controller("twice", type("Twice", (), {}), None, None, None, state=pid.STATE, state_size=4)
    with pytest.raises(hs.ParameterTypeError, match="ControllerState"):
        hs.register_controller("neither", type("Neither", (), {}), None, None, None)
    assert "twice" not in registry.controllers() and "neither" not in registry.controllers()


def test_the_loop_takes_no_layout_from_the_number_of_logged_values():
    text = "\n".join(p.read_text(encoding="utf-8") for p in SRC.rglob("*.py"))
    assert "n_logged >= 7" not in text and "logged[:7]" not in text and "logged[:, 4:7]" not in text


# --------------------------------------------------------------------------- check_controller: built-ins


@pytest.mark.parametrize("ctrl", [hs.FOFA, hs.LOFC, hs.PID, hs.FOFA.paper_literal(), "lofc"],
                         ids=["FOFA", "LOFC", "PID", "FOFA-paper", "by-name"])
def test_the_builtins_meet_the_contract(ctrl):
    report = hs.check_controller(ctrl)
    assert report.ok and all(c.passed for c in report.checks), str(report)
    assert report.names == ("registered", "parameters", "design plant", "theta bounds", "dispatch tag",
                            "state declaration",
                            "init", "step", "array bounds", "closed loop")
    assert "meets the controller contract" in str(report)


# --------------------------------------------------------------------------- check_controller: broken ones


@paramset
class Gains(ParamSet):
    """A minimal controller's gains."""

    kp: float = param(5.0, "nonnegative", unit="V/m", doc="Proportional gain.")
    u_max: float = param(10.0, "positive", unit="V", doc="Saturation of the command.")


P = Gains.SLOTS
ONE = hs.ControllerState(internal=("e_prev",))


# The kernels of this file are not cached: a cached copy of a test kernel holds its own compiled
# copy of the package helper it calls (saturate), which numba's cache does not see change, and
# whose stale symbol could then serve the package's own kernels in the same process.
@njit
def good_init(st, cp, y0):
    st[0] = 0.0


@njit
def good_step(st, cp, y, p_meas, xd, xd1, xd2, xd3, dt):
    st[0] = xd - y
    return saturate(cp[P.kp] * (xd - y), cp[P.u_max]), xd - y, 0.0, 0


def _init_python(st, cp, y0):  # not compiled
    st[0] = 0.0


@njit
def init_leaves_logged(st, cp, y0):
    st[1] = 0.0


@njit
def step_eight_args(st, cp, y, p_meas, xd, xd1, xd2, dt):
    return 0.0, 0.0, 0.0, 0


@njit
def step_three_values(st, cp, y, p_meas, xd, xd1, xd2, xd3, dt):
    return 0.0, 0.0, 0


@njit
def step_nan(st, cp, y, p_meas, xd, xd1, xd2, xd3, dt):
    return np.nan, 0.0, 0.0, 0


@njit
def step_bad_status(st, cp, y, p_meas, xd, xd1, xd2, xd3, dt):
    return 0.0, 0.0, 0.0, 3


@njit
def step_past_the_state(st, cp, y, p_meas, xd, xd1, xd2, xd3, dt):
    st[1] = xd - y  # a second slot that was never declared
    return 0.0, 0.0, 0.0, 0


@njit
def step_reads_past_the_state(st, cp, y, p_meas, xd, xd1, xd2, xd3, dt):
    return st[1], 0.0, 0.0, 0


@njit
def step_reads_past_the_params(st, cp, y, p_meas, xd, xd1, xd2, xd3, dt):
    return cp[2], 0.0, 0.0, 0


def _new_class(base=Gains):
    """A fresh parameter class (the registry refuses one class under two names)."""
    return paramset(type("Broken", (base,), {"__doc__": "A broken controller's gains.", "__annotations__": {}}))


@contextlib.contextmanager
def _registered(cls=None, tag=None, init=good_init, step=good_step, state=ONE):
    cls = cls or _new_class()
    tag = tag or NamedTuple("BrokenTag", [])
    hs.register_controller("broken", cls, tag, init, step, state=state)
    try:
        yield cls
    finally:
        registry.unregister_controller("broken")


def _failed(report) -> list[str]:
    return [c.name for c in report.failures]


def test_a_minimal_good_controller_passes_without_the_closed_loop():
    with _registered() as cls:
        report = hs.check_controller(cls, run=False)
        assert report.ok, str(report)
        assert report["closed loop"].passed is None and "run=False" in report["closed loop"].message


def test_an_unregistered_controller_is_named_and_the_rest_skipped():
    report = hs.check_controller(_new_class())
    assert _failed(report) == ["registered"] and "register_controller" in report["registered"].message
    assert all(c.passed is None for c in report.checks[1:])


def test_a_class_without_to_array():
    class NotAParamSet:
        u_max = 10.0

    with _registered(cls=NotAParamSet):
        report = hs.check_controller(NotAParamSet)
    assert "parameters" in _failed(report) and "@paramset" in report["parameters"].message
    assert report["init"].passed is None


def test_missing_design_plant_fields():
    @paramset
    class NoUmax(ParamSet):
        """Gains without a saturation."""

        kp: float = param(1.0, "real", doc="Gain.")

    with _registered(cls=NoUmax):
        report = hs.check_controller(NoUmax, run=False)
    assert "design plant" in _failed(report) and "'u_max'" in report["design plant"].message
    model_based = hs.ControllerState(logged=registry.X_HAT_NAMES + registry.THETA_HAT_NAMES,
                                     x_hat=registry.X_HAT_NAMES, theta_hat=registry.THETA_HAT_NAMES)
    with _registered(state=model_based, init=njit(lambda st, cp, y0: st.fill(0.0))) as cls:
        report = hs.check_controller(cls, run=False)
    assert _failed(report) == ["design plant", "theta bounds"] and "'Ps'" in report["design plant"].message
    assert "'theta_min' and no 3-vector field 'theta_max'" in report["theta bounds"].message


@pytest.mark.parametrize("tag, match", [(object, "not an empty NamedTuple"), (fofa.FOFATag, "also the tag of 'fofa'")],
                         ids=["not-a-namedtuple", "shared"])
def test_a_bad_dispatch_tag(tag, match):
    with _registered(tag=tag) as cls:
        report = hs.check_controller(cls)
    assert _failed(report) == ["dispatch tag"] and match in report["dispatch tag"].message
    assert report["closed loop"].passed is None


@pytest.mark.parametrize("kwargs, check, match", [
    (dict(init=_init_python), "init", "not a numba kernel"),
    (dict(init=init_leaves_logged, state=hs.ControllerState(logged=("shown",), internal=("e",))), "init",
     "leaves logged slot(s) shown unset"),
    (dict(step=step_eight_args), "step", "does not compile or run"),
    (dict(step=step_three_values), "step", "returns 3 values"),
    (dict(step=step_nan), "step", "must be finite"),
    (dict(step=step_bad_status), "step", "status nonfinite"),
    (dict(step=step_past_the_state), "array bounds", "writes st[1], past the declared state of 1 slots"),
    (dict(step=step_reads_past_the_state), "array bounds", "indexes past the declared state of 1 slots"),
    (dict(step=step_reads_past_the_params), "array bounds", "indexes past the packed parameters (2 values)"),
], ids=["init-not-njit", "init-leaves-logged", "step-signature", "step-arity", "step-nan", "step-status",
        "writes-past-the-state", "reads-past-the-state", "reads-past-the-params"])
def test_each_broken_kernel_is_named(kwargs, check, match):
    with _registered(**kwargs) as cls:
        report = hs.check_controller(cls)
    assert _failed(report) == [check], str(report)
    assert match in report[check].message, report[check].message
    assert report["closed loop"].passed is None  # no loop is compiled for a broken kernel


def test_strict_raises_a_parameter_type_error_naming_the_failures():
    with _registered(step=step_nan) as cls:
        with pytest.raises(hs.ControllerContractError, match=r"\(step failed\).*must be finite") as info:
            hs.check_controller(cls, strict=True)
    assert isinstance(info.value, hs.ParameterTypeError)
    assert [c.name for c in info.value.failures] == ["step"] and not info.value.report.ok
    import pickle

    back = pickle.loads(pickle.dumps(info.value))  # a worker's error reaches the caller whole
    assert type(back) is hs.ControllerContractError and str(back) == str(info.value)


# --------------------------------------------------------------------------- the loop reads the declaration


@paramset
class Shuffled(ParamSet):
    """P control whose θ̂ sit at slots 0, 4, 7 (not FOFA's 4..6); θ̂1 counts the samples."""

    kp: float = param(5.0, "nonnegative", unit="V/m", doc="Proportional gain.")
    u_max: float = param(10.0, "positive", unit="V", doc="Saturation of the command.")
    Ps: float = param(7e6, "positive", unit="Pa", doc="Design supply pressure.")
    theta_min: tuple = param((0.0, 0.0, 0.0), "real", size=3, doc="Lower bounds of θ̂.")
    theta_max: tuple = param((1e9, 1e9, 1e9), "real", size=3, doc="Upper bounds of θ̂.")
    nan_after: float = param(0.0, "nonnegative", doc="Return u = NaN from this sample on (0: never).")


SH = Shuffled.SLOTS
SHUFFLED = hs.ControllerState(logged=("theta1_hat", "q", "x1_hat", "x2_hat", "theta2_hat", "x3_hat", "x4_hat",
                                      "theta3_hat"), internal=("k",),
                              x_hat=("x1_hat", "x2_hat", "x3_hat", "x4_hat"),
                              theta_hat=("theta1_hat", "theta2_hat", "theta3_hat"))
Q = SHUFFLED.slots


@njit
def shuffled_init(st, cp, y0):
    for i in range(st.shape[0]):
        st[i] = 0.0
    st[Q.x1_hat] = y0
    st[Q.theta2_hat] = 20.0
    st[Q.theta3_hat] = 30.0


@njit
def shuffled_step(st, cp, y, p_meas, xd, xd1, xd2, xd3, dt):
    st[Q.k] += 1.0
    st[Q.theta1_hat] = st[Q.k]  # θ̂1 = number of steps taken
    st[Q.x1_hat] = y
    u = saturate(cp[SH.kp] * (xd - y), cp[SH.u_max])
    if cp[SH.nan_after] > 0.0 and st[Q.k] >= cp[SH.nan_after]:
        u = np.nan
    return u, 0.0, 1.0, 0


class ShuffledTag(NamedTuple):
    pass


@pytest.fixture(scope="module")
def shuffled():
    hs.register_controller("shuffled", Shuffled, ShuffledTag, shuffled_init, shuffled_step, state=SHUFFLED)
    yield Shuffled
    registry.unregister_controller("shuffled")


def test_the_loop_reads_theta_hat_from_the_declared_slots(shuffled):
    res = hs.simulate(hs.PlantParams(), Shuffled(), "sine2", 0.05)
    n = res.t.size
    np.testing.assert_array_equal(res.theta_hat[:, 0], np.arange(n))  # logged before each step
    np.testing.assert_array_equal(res.theta_hat[:, 1:], np.tile([20.0, 30.0], (n, 1)))
    np.testing.assert_array_equal(res.x_hat[1:, 0], res.y_meas[:-1])
    m = hs.metrics(res)
    assert m["theta_hat_final"] == [n - 1.0, 20.0, 30.0] and m["theta1_hat_min"] == 0.0  # the loop's accumulator
    batch = hs.simulate_batch(hs.PlantParams(), [Shuffled()], "sine2", duration=0.05)
    assert batch.metrics_of(0)["theta_hat_final"] == [n - 1.0, 20.0, 30.0]
    np.testing.assert_array_equal(res.valve_root, 1.0)


def test_a_run_that_fails_later_fails_the_closed_loop_check(shuffled):
    assert hs.check_controller(Shuffled).ok
    report = hs.check_controller(Shuffled(nan_after=100.0))
    assert _failed(report) == ["closed loop"] and "stopped" in report["closed loop"].message
