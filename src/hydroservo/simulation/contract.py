""":func:`check_controller`: run a controller through the controller↔loop contract of
:mod:`hydroservo.controllers.interface` and say what is missing or wrong (as Gymnasium's
``check_env`` does for an environment).

Each check builds on the ones before it (no kernel is run without a parameter array and a state
declaration, no closed loop without kernels that work); a check that cannot run for want of an
earlier one is reported as skipped, with the reason.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import registry
from ..errors import ParameterTypeError
from ..fields import ParamSet, field_specs
from .contract_kernels import ContractCheck, _bounds, _Checks, _closed_loop, _init, _step

__all__ = ["check_controller", "ContractCheck", "ContractReport", "ControllerContractError"]



@dataclass(frozen=True)
class ContractReport:
    """What :func:`check_controller` found, check by check."""

    controller: str  # the class's name
    checks: tuple

    @property
    def ok(self) -> bool:
        """True when no check failed (skipped checks only follow a failed one)."""
        return not self.failures

    @property
    def failures(self) -> tuple:
        return tuple(c for c in self.checks if c.passed is False)

    @property
    def names(self) -> tuple:
        return tuple(c.name for c in self.checks)

    def __getitem__(self, name: str) -> ContractCheck:
        for c in self.checks:
            if c.name == name:
                return c
        raise KeyError(name)

    def __str__(self) -> str:
        head = f"{self.controller}: " + ("meets the controller contract" if self.ok else
                                         f"{len(self.failures)} of {len(self.checks)} checks failed")
        return "\n".join([head, *(f"  {c}" for c in self.checks)])

    def raise_if_failed(self) -> "ContractReport":
        """Raise :class:`ControllerContractError` if a check failed; else return the report."""
        if not self.ok:
            raise ControllerContractError(self)
        return self


class ControllerContractError(ParameterTypeError):
    """A controller does not meet the controller↔loop contract: ``report`` has every check,
    ``failures`` the failed ones (their names and messages are in the exception's text)."""

    def __init__(self, report: ContractReport):
        self.report = report
        self.failures = report.failures
        self.field = f"controller {report.controller}"
        self.value = report.controller
        self.allowed = "a controller that meets the contract of hydroservo.controllers.interface"
        text = "; ".join(f"{c.name}: {c.message}" for c in self.failures)
        Exception.__init__(self, f"controller {report.controller} does not meet the controller contract "
                                 f"({', '.join(c.name for c in self.failures)} failed): {text}")

    def __reduce__(self):
        return type(self), (self.report,)


def check_controller(controller, *, strict: bool = False, run: bool = True) -> ContractReport:
    """Run a registered controller through the controller↔loop contract.

    Parameters
    ----------
    controller : class, instance or registered name
        The controller's parameter class (checked with its defaults, ``cls()``), an instance
        (checked with its values) or the name it is registered under.
    strict : bool
        Raise :class:`ControllerContractError` (a :class:`~hydroservo.ParameterTypeError`)
        naming every failed check, instead of returning the report.
    run : bool
        Include the closed-loop check (a 0.2 s run on the nominal plant; for a controller
        registered from outside the package it compiles the loop, some seconds).

    Returns
    -------
    ContractReport
        The checks in order, each passed / failed / skipped with a message; ``report.ok``.

    The checks: ``registered`` (a registry entry for the class), ``parameters`` (a
    :func:`~hydroservo.fields.paramset` class, defaults that construct, ``to_array()`` a 1-D
    float array), ``design plant`` (a positive ``u_max``; ``Ps`` too for a controller that
    declares x̂ and θ̂, whose R = √(Ps − sign(u)·P_L) needs it), ``theta bounds`` (a controller
    that declares θ̂ has ``theta_min``, ``theta_max``: Ω_θ of eq. 12), ``dispatch tag`` (an empty
    NamedTuple class of its own), ``state declaration`` (a
    :class:`~hydroservo.registry.ControllerState` whose x̂/θ̂ names are logged slots),
    ``init`` (an njit kernel that compiles on the declared state and sets every logged slot),
    ``step`` (compiles, returns (u, aux, R, status) with finite floats and status OK on the
    nominal inputs), ``array bounds`` (init and step write nothing past the declared state, and,
    run as plain Python, index neither ``st`` past the declared size nor ``cp`` past the packed
    parameters) and ``closed loop`` (``simulate`` on the
    nominal plant ends ok with finite u and logged state).
    """
    c = _Checks()
    entry, inst = _registered(c, controller)
    cp = _parameters(c, entry, inst)
    _design_plant(c, entry, inst)
    _theta_bounds(c, entry, inst)
    tag_ok = _tag(c, entry)
    state = _state(c, entry)
    ready = cp is not None and state is not None
    init_ok = _init(c, entry, cp, state) if ready else c.skip("init", "the parameter array and the state declaration")
    step_ok = _step(c, entry, cp, state) if ready and init_ok else c.skip("step", "a working init")
    if ready and init_ok and step_ok:
        bounds_ok = _bounds(c, entry, cp, state)
    else:
        bounds_ok = c.skip("array bounds", "working init and step kernels")
    if not run:
        c.add("closed loop", None, "not run (run=False)")
    elif step_ok and bounds_ok and tag_ok:
        _closed_loop(c, inst)
    else:
        c.skip("closed loop", "working kernels within their arrays and a dispatch tag")
    name = getattr(entry.cls, "__name__", str(entry.cls)) if entry else _name_of(controller)
    report = ContractReport(name, tuple(c.items))
    return report.raise_if_failed() if strict else report


# --------------------------------------------------------------------------- the checks


def _name_of(obj) -> str:
    if isinstance(obj, str):
        return obj
    return obj.__name__ if isinstance(obj, type) else type(obj).__name__


def _registered(c: _Checks, controller):
    """The entry and the instance to check (None, None where there is none)."""
    if isinstance(controller, str):
        entry = registry.controllers().get(controller.lower())
    else:
        cls = controller if isinstance(controller, type) else type(controller)
        entry = next((e for e in registry.controllers().values() if e.cls is cls), None)
    if entry is None:
        c.add("registered", False, f"{_name_of(controller)} is not a registered controller: end its module with "
              "hydroservo.register_controller(name, cls, tag, init, step, state=ControllerState(...))")
        return None, None
    c.add("registered", True, f"registered as {entry.name!r} (display {entry.display!r})")
    if isinstance(controller, (str, type)):
        try:
            return entry, entry.cls()
        except Exception as exc:  # noqa: BLE001 - reported below
            return entry, exc
    return entry, controller


def _parameters(c: _Checks, entry, inst):
    """The packed parameter array, or None."""
    name = "parameters"
    if entry is None:
        c.skip(name, "a registry entry")
        return None
    cls = entry.cls
    if not (issubclass(cls, ParamSet) and "_LAYOUT" in cls.__dict__):
        c.add(name, False, f"{cls.__name__} is not a parameter set: declare it with @paramset on a "
              "hydroservo.fields.ParamSet subclass (fields with param(...)) so that it has to_array()")
        return None
    if isinstance(inst, Exception):
        c.add(name, False, f"{cls.__name__}() fails ({type(inst).__name__}: {inst}): every field needs a "
              "default that passes its own checks")
        return None
    try:
        cp = inst.to_array()
    except Exception as exc:  # noqa: BLE001
        c.add(name, False, f"{cls.__name__}.to_array() fails: {type(exc).__name__}: {exc}")
        return None
    if not (isinstance(cp, np.ndarray) and cp.ndim == 1 and cp.dtype == np.float64):
        c.add(name, False, f"{cls.__name__}.to_array() returns {type(cp).__name__}, not a 1-D float64 array")
        return None
    c.add(name, True, f"{cls.__name__}: {len(field_specs(cls))} fields, {cp.size} packed values")
    return np.ascontiguousarray(cp)


def _design_plant(c: _Checks, entry, inst) -> None:
    name = "design plant"
    if entry is None or isinstance(inst, Exception) or inst is None:
        c.skip(name, "an instance of the parameter class")
        return
    need = ["u_max"] + (["Ps"] if entry.has_estimates else [])
    specs = field_specs(entry.cls) if issubclass(entry.cls, ParamSet) else {}
    missing = [f for f in need if f not in specs]
    if missing:
        why = {"u_max": "the saturation of its command [V]",
               "Ps": "the supply pressure its valve root R = √(Ps − sign(u)·P_L) assumes [Pa] (it declares x̂ "
                     "and θ̂, so its R is logged and forms Φ)"}
        c.add(name, False, "; ".join(f"no field {f!r}: {why[f]}" for f in missing)
              + " (a controller carries its own design plant; the loop never passes it the true one)")
        return
    bad = [f for f in need if not (isinstance(getattr(inst, f), float) and getattr(inst, f) > 0.0)]
    if bad:
        c.add(name, False, ", ".join(f"{f} = {getattr(inst, f)!r}" for f in bad) + ": a number > 0")
        return
    c.add(name, True, ", ".join(f"{f} = {getattr(inst, f):g}" for f in need))


def _theta_bounds(c: _Checks, entry, inst) -> None:
    name = "theta bounds"
    if entry is None or isinstance(inst, Exception) or inst is None:
        c.skip(name, "an instance of the parameter class")
        return
    if not entry.state.theta_hat:
        c.add(name, True, "no θ̂ declared")
        return
    bad = [f for f in ("theta_min", "theta_max")
           if not (isinstance(getattr(inst, f, None), tuple) and len(getattr(inst, f)) == 3)]
    if bad:
        c.add(name, False, " and ".join(f"no 3-vector field {f!r}" for f in bad) + ": a controller that declares "
              "θ̂ has the bounds of Ω_θ (eq. 12), against which the metrics and warnings judge θ̂")
        return
    c.add(name, True, f"Ω_θ = [{inst.theta_min}, {inst.theta_max}]")


def _tag(c: _Checks, entry) -> bool:
    name = "dispatch tag"
    if entry is None:
        return c.skip(name, "a registry entry")
    tag = entry.tag
    if not (isinstance(tag, type) and issubclass(tag, tuple) and getattr(tag, "_fields", None) == ()):
        return c.add(name, False, f"{tag!r} is not an empty NamedTuple class: declare "
                     f"class {entry.cls.__name__}Tag(NamedTuple) with no fields")
    others = [e.name for e in (*registry.controllers().values(), *registry.plants().values())
              if e.tag is tag and e is not entry]
    if others:
        return c.add(name, False, f"{tag.__name__} is also the tag of {others[0]!r}: each controller needs its "
                     "own (the loop picks the kernels by tag)")
    return c.add(name, True, tag.__name__)


def _state(c: _Checks, entry):
    """The state declaration, or None."""
    name = "state declaration"
    if entry is None:
        c.skip(name, "a registry entry")
        return None
    state = entry.state
    if not isinstance(state, registry.ControllerState):
        c.add(name, False, f"{state!r} is not a hydroservo.ControllerState")
        return None
    try:  # the declaration's own checks, again (its fields may have been replaced since)
        registry.ControllerState(state.logged, state.internal, state.x_hat, state.theta_hat)
    except (ValueError, TypeError) as exc:
        c.add(name, False, str(exc))
        return None
    parts = [f"{state.size} slots", f"logged: {', '.join(state.logged) or 'none'}"]
    parts.append(f"x̂: {', '.join(state.x_hat)}" if state.x_hat else "no x̂")
    parts.append(f"θ̂: {', '.join(state.theta_hat)}" if state.theta_hat else "no θ̂")
    if state.internal and all(n == f"slot{i}" for i, n in enumerate(state.internal, len(state.logged))):
        parts.append("short form (state_size=): the slots have no names; declare state=ControllerState(...)")
    c.add(name, True, "; ".join(parts))
    return state
