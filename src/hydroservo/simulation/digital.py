"""A controller on the rig: :class:`DigitalController`, one sample at a time from a real loop.

:func:`hydroservo.simulate` runs a controller inside the compiled closed loop
(:mod:`hydroservo.simulation.kernel`). On a test rig the loop is the rig's: every period a
measurement comes in and a voltage must go out. :class:`DigitalController` holds one
controller's packed parameters (``ctrl.to_array()``) and its state array and advances them
through the same compiled step as the loop, so that replaying a simulated run's measurements
gives its voltages bit for bit::

    dc = hs.DigitalController(hs.FOFA(), dt=5e-4)
    dc.reset(y0, p_load0)                   # the loop's k = 0: the controller's init kernel
    while rig.running:
        y, p_load = rig.measure()
        u = dc.step(y, p_load, (x, xdot, xddot, xdddot))   # x_ref at this sample
        rig.apply(u)

For a loop written in C there is a ``cfunc`` with a C signature (:attr:`DigitalController.c_signature`,
:attr:`~DigitalController.c_address`), working on the same state and parameter arrays
(:attr:`~DigitalController.state_address`, :attr:`~DigitalController.params_address` and their
lengths), so that a C loop can call it directly or copy the arrays and own them.
"""

from __future__ import annotations

import ctypes
import math

import numpy as np
from numba import carray, cfunc, njit, types

from .. import _validate as v
from .. import status as st
from ..errors import HydroservoError, ParameterError
from ..registry import entry_for_controller
from ..status import Status
from .dispatch import controller_init, controller_step
from .inputs import readonly

__all__ = [
    "C_INIT_PROTOTYPE",
    "C_INIT_SIGNATURE",
    "C_STEP_PROTOTYPE",
    "C_STEP_SIGNATURE",
    "ControllerStopped",
    "DigitalController",
]


class ControllerStopped(HydroservoError, RuntimeError):
    """:meth:`DigitalController.step` after the controller reported a status other than "ok"
    (or before :meth:`~DigitalController.reset`)."""


@njit(cache=True)
def init_kernel(tag, state, cp, y0):
    """The controller's init kernel on its state, as the loop calls it at k = 0."""
    controller_init(tag, state, cp, y0)


@njit(cache=True)
def step_kernel(tag, state, cp, y, p_load, xd, xd1, xd2, xd3, dt):
    """One controller sample, as the loop's step 3: (u, aux, R, status code); a non-finite u
    or aux is reported as status NONFINITE, as the loop does."""
    u, aux, root, code = controller_step(tag, state, cp, y, p_load, xd, xd1, xd2, xd3, dt)
    if code == st.OK and not (math.isfinite(u) and math.isfinite(aux)):
        code = st.NONFINITE
    return u, aux, root, code


# Controllers registered from outside the package: compiled per process, not cached on disk
# (for the reason given at hydroservo.simulation.kernel.LOOPS).
_init_uncached = njit(init_kernel.py_func)
_step_uncached = njit(step_kernel.py_func)

#: The C signature of the step entry point (:attr:`DigitalController.c_address`). ``state`` and
#: ``params`` are the controller's arrays (lengths :attr:`~DigitalController.state_size`,
#: :attr:`~DigitalController.params_size`); ``x_ref`` holds 4 doubles (x, ẋ, ẍ, x⃛); the voltage
#: goes to ``*u_out``; the return value is a :class:`hydroservo.Status` code (0: ok).
C_STEP_SIGNATURE = ("int hydroservo_step(double *state, const double *params, double y, double p_load, "
                    "const double *x_ref, double dt, double *u_out)")
#: The C signature of the init entry point (:attr:`DigitalController.c_init_address`): the loop's k = 0.
C_INIT_SIGNATURE = "void hydroservo_init(double *state, const double *params, double y0)"

_P = ctypes.POINTER(ctypes.c_double)
#: ``ctypes`` prototypes of the two entry points: ``C_STEP_PROTOTYPE(dc.c_address)`` is callable.
C_STEP_PROTOTYPE = ctypes.CFUNCTYPE(ctypes.c_int, _P, _P, ctypes.c_double, ctypes.c_double, _P, ctypes.c_double, _P)
C_INIT_PROTOTYPE = ctypes.CFUNCTYPE(None, _P, _P, ctypes.c_double)

_D = types.CPointer(types.float64)
_C_STEP_TYPE = types.int32(_D, _D, types.float64, types.float64, _D, types.float64, _D)
_C_INIT_TYPE = types.void(_D, _D, types.float64)
_cfuncs: dict = {}  # (controller name, tag, state size, params size) -> (step cfunc, init cfunc)


def _c_entry_points(entry, n_params: int):
    """The cfuncs of a controller (compiled on first use, once per process)."""
    key = (entry.name, entry.tag, entry.state_size, n_params)
    if key not in _cfuncs:
        tag_cls, n_state = entry.tag, entry.state_size
        stepper = step_kernel if entry.builtin else _step_uncached
        starter = init_kernel if entry.builtin else _init_uncached

        def c_step(state, params, y, p_load, x_ref, dt, u_out):
            s = carray(state, (n_state,))
            cp = carray(params, (n_params,))
            u, _, _, code = stepper(tag_cls(), s, cp, y, p_load, x_ref[0], x_ref[1], x_ref[2], x_ref[3], dt)
            u_out[0] = u
            return code

        def c_init(state, params, y0):
            starter(tag_cls(), carray(state, (n_state,)), carray(params, (n_params,)), y0)

        _cfuncs[key] = (cfunc(_C_STEP_TYPE, nopython=True)(c_step), cfunc(_C_INIT_TYPE, nopython=True)(c_init))
    return _cfuncs[key]


def _fast(dispatcher, args):
    """The compiled entry point of ``dispatcher`` for the types of ``args`` (no type dispatch
    on each call: about half the cost of a call); the dispatcher itself where numba does not
    expose it. Safe here because every argument is converted to its declared type first."""
    from numba import typeof
    from numba.core.typing.typeof import Purpose

    sig = tuple(typeof(a, Purpose.argument) for a in args)
    dispatcher.compile(sig)
    cres = getattr(dispatcher, "overloads", {}).get(sig)
    return getattr(cres, "entry_point", None) or dispatcher


def _real(name: str, value) -> float:
    """``value`` as a finite float, or a ParameterError/ParameterTypeError naming ``name``."""
    return v.real(name, value)


class DigitalController:
    """One registered controller, stepped one sample at a time from outside the compiled loop.

    Each :meth:`step` is the loop's step 3 of :mod:`hydroservo.simulation.kernel`: u from the
    measurement, the reference sample and the state, then the state advanced by one sample
    with that u taken as the voltage applied. Replaying a :func:`hydroservo.simulate` run's
    measured y and P_L and reference (``delay_samples=0``) gives its ``u`` bit for bit.

    Parameters
    ----------
    ctrl : FOFA, LOFC, PID or another registered controller
        The controller and its gains (packed once with ``ctrl.to_array()``).
    dt : float
        The sampling period [s] the controller advances its state by at each step.
    """

    def __init__(self, ctrl, dt: float):
        self._entry = entry = entry_for_controller(ctrl)
        self._ctrl = ctrl
        self._dt = v.positive("dt", dt)
        self._cp = np.ascontiguousarray(ctrl.to_array(), dtype=np.float64)
        self._state = np.zeros(entry.state_size)
        self._tag = entry.tag()
        names = entry.logged
        self._theta_idx = _slots(names, ("theta1_hat", "theta2_hat", "theta3_hat"))
        self._xhat_idx = _slots(names, ("x1_hat", "x2_hat", "x3_hat", "x4_hat"))
        init = init_kernel if entry.builtin else _init_uncached
        step = step_kernel if entry.builtin else _step_uncached
        self._init = _fast(init, (self._tag, self._state, self._cp, 0.0))
        self._step = _fast(step, (self._tag, self._state, self._cp, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, self._dt))
        self._status: Status | None = None
        self._code = -1  # -1: not started; else the last status code
        self._k = 0
        self._u = self._aux = self._root = math.nan

    # ------------------------------------------------------------------ the loop
    def reset(self, y0: float, p_load0: float = 0.0) -> None:
        """Start at the first measurement: the controller's init kernel on y0, as the loop at
        k = 0 (the init kernels read y0 alone; ``p_load0`` is checked and otherwise unused, the
        first :meth:`step` reads the pressure). Clears a stopped status."""
        y0 = _real("y0", y0)
        _real("p_load0", p_load0)
        self._state[:] = 0.0
        self._init(self._tag, self._state, self._cp, y0)
        self._code, self._status, self._k = st.OK, Status.OK, 0
        self._u = self._aux = self._root = math.nan

    def step(self, y: float, p_load: float, x_ref) -> float:
        """The voltage u for one sample, from the measured position ``y`` [m], load pressure
        ``p_load`` [Pa] and ``x_ref = (x, ẋ, ẍ, x⃛)``, the reference at this sample.

        A status other than "ok" (e.g. θ̂1 reached 0, or a non-finite u) is kept in
        :attr:`status`; the u of that sample is returned, and further steps raise
        :class:`ControllerStopped` until :meth:`reset`."""
        if self._code:
            self._refuse()
        if type(y) is not float:
            y = _real("y", y)
        if type(p_load) is not float:
            p_load = _real("p_load", p_load)
        if type(x_ref) is np.ndarray:
            x_ref = x_ref.tolist()  # Python floats: one conversion instead of four checks
        try:
            xd, xd1, xd2, xd3 = x_ref
        except (TypeError, ValueError):
            raise ParameterError("x_ref", x_ref, "4 numbers (x, ẋ, ẍ, x⃛): the reference at this sample") from None
        if type(xd) is not float or type(xd1) is not float or type(xd2) is not float or type(xd3) is not float:
            xd, xd1, xd2, xd3 = (_real(f"x_ref[{i}]", a) for i, a in enumerate((xd, xd1, xd2, xd3)))
        total = y + p_load + xd + xd1 + xd2 + xd3
        if total - total != 0.0:  # NaN or inf somewhere (or a finite overflow: checked one by one)
            for name, a in (("y", y), ("p_load", p_load), ("x_ref[0]", xd), ("x_ref[1]", xd1),
                            ("x_ref[2]", xd2), ("x_ref[3]", xd3)):
                _real(name, a)
        u, aux, root, code = self._step(self._tag, self._state, self._cp, y, p_load, xd, xd1, xd2, xd3, self._dt)
        self._u, self._aux, self._root, self._k = u, aux, root, self._k + 1
        if code:
            self._code, self._status = code, Status.from_code(code)
        return u

    def _refuse(self):
        if self._code < 0:
            raise ControllerStopped("DigitalController.step before reset(y0, p_load0): start it at the first measurement")
        raise ControllerStopped(f"the controller stopped at step {self._k} with status {self._status.value!r} "
                                f"({self._status.text}); call reset(y0, p_load0) to start again")

    # ------------------------------------------------------------------ what can be read
    @property
    def controller(self):
        """The controller parameters it was built from."""
        return self._ctrl

    @property
    def dt(self) -> float:
        return self._dt

    @property
    def status(self) -> Status | None:
        """:class:`hydroservo.Status` after the last step ("ok" after :meth:`reset`; None before)."""
        return self._status

    @property
    def k(self) -> int:
        """Steps taken since :meth:`reset`."""
        return self._k

    @property
    def u(self) -> float:
        """The last step's u (NaN before the first step)."""
        return self._u

    @property
    def aux(self) -> float:
        """The last step's logged internal signal (FOFA: s, LOFC: e3, PID: the derivative term)."""
        return self._aux

    @property
    def valve_root(self) -> float:
        """The valve root R the last step's law used (0 where the controller has no valve model)."""
        return self._root

    @property
    def theta_hat(self) -> np.ndarray | None:
        """θ̂ (3,) now, i.e. after the last step's update (the estimate the next step uses;
        ``simulate`` logs the one *before* each step). None for a controller without it."""
        return None if self._theta_idx is None else self._state[self._theta_idx]

    @property
    def x_hat(self) -> np.ndarray | None:
        """x̂ (4,) now (after the last step's update), or None for a controller without it."""
        return None if self._xhat_idx is None else self._state[self._xhat_idx]

    @property
    def state(self) -> np.ndarray:
        """The controller's state array (a read-only view of the one :meth:`step` advances)."""
        return readonly(self._state)

    @property
    def params(self) -> np.ndarray:
        """The packed parameters (a read-only view of ``ctrl.to_array()`` as held)."""
        return readonly(self._cp)

    # ------------------------------------------------------------------ the C entry points
    c_signature = C_STEP_SIGNATURE
    c_init_signature = C_INIT_SIGNATURE

    @property
    def c_address(self) -> int:
        """Address of ``hydroservo_step`` (:data:`C_STEP_SIGNATURE`) for this controller,
        compiled on first use. It does not check its inputs and keeps no status: the caller
        stops on a non-zero return."""
        return _c_entry_points(self._entry, self._cp.size)[0].address

    @property
    def c_init_address(self) -> int:
        """Address of ``hydroservo_init`` (:data:`C_INIT_SIGNATURE`): the init kernel."""
        return _c_entry_points(self._entry, self._cp.size)[1].address

    @property
    def state_address(self) -> int:
        """Address of the state array (:attr:`state_size` doubles), the one :meth:`step` uses."""
        return self._state.ctypes.data

    @property
    def params_address(self) -> int:
        """Address of the packed parameters (:attr:`params_size` doubles)."""
        return self._cp.ctypes.data

    @property
    def state_size(self) -> int:
        return self._state.size

    @property
    def params_size(self) -> int:
        return self._cp.size

    def __repr__(self) -> str:
        return f"DigitalController({self._entry.display}, dt={self._dt}, k={self._k}, status={self._status})"


def _slots(names: tuple, wanted: tuple):
    """Indices of ``wanted`` in the controller's logged names (None unless all are there)."""
    if not all(w in names for w in wanted):
        return None
    return np.array([names.index(w) for w in wanted], dtype=np.intp)
