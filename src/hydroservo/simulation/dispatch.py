"""The one dispatch point of the compiled loop: controller and plant calls by dispatch tag.

Each registered controller and plant model has a tag, an empty ``NamedTuple`` class; the loop
receives an instance of it, so numba compiles (and caches on disk) one specialised loop per
(controller, plant model) pair, and the overloads below pick the kernels from the registry
at compile time. No ``if kind == ...`` chain anywhere.

What the loop needs to know of a controller's state beyond the kernels — where θ̂ sits — comes
from its :class:`~hydroservo.registry.ControllerState` declaration, as compile-time constants
(:func:`controller_theta_slots`). A plant model registered without ``outputs`` or ``check``
gets those of :data:`hydroservo.registry.PAPER_PLANT`, looked up here.

Every kernel reaches the loop through :func:`inlined`, which compiles it (and what it calls) to be
inlined into the loop: that is what lets the loop keep the kernels' arrays in registers
(:mod:`hydroservo.simulation.kernel`, "How it is compiled").
"""

from __future__ import annotations

import types
from typing import NamedTuple

from numba import njit
from numba.core.registry import CPUDispatcher
from numba.extending import overload

from .. import registry
from ..fast_functions import FAST_VARIANTS
from .settings import ARITHMETIC

_INLINED: dict = {False: {}, True: {}}  # the clones, by arithmetic (fast or not)
#: How a clone is compiled: inlined into its caller, and without the CPython and cfunc wrappers
#: that numba would otherwise generate and compile for a function callable from Python (a clone
#: is called from compiled code only). The wrappers were a quarter of the compile time of a
#: cold first ``simulate`` of FOFA (13.2 → 9.6 s, four alternating pairs); the inlined code, and
#: every result, are the same bit for bit.
_INLINE = {"forceinline": True, "no_cpython_wrapper": True, "no_cfunc_wrapper": True}


#: LLVM's fast-math flags of ``arithmetic="fast"`` (:data:`~.settings.ARITHMETIC`): not ``nnan`` and
#: ``ninf``, so that a NaN or an infinity is still one, and the loop's checks of them still stop a run
#: that diverges (with those two, LLVM folds ``isfinite`` to true); not ``afn`` either, which measured
#: no faster (docs/performance.md, "Fast arithmetic"). ``reassoc`` is where the speed is.
FAST_MATH = frozenset(("contract", "arcp", "nsz", "reassoc"))


def arithmetic_options(fast: bool) -> dict:
    """numba's compile options of one arithmetic: :data:`FAST_MATH` for the fast one, none else."""
    return {"fastmath": set(FAST_MATH)} if fast else {}


def inlined(kernel, fast: bool = False):
    """``kernel`` compiled to be inlined into its caller (numba's ``forceinline``: LLVM's
    ``alwaysinline``), and so, recursively, every numba kernel it calls by a global name: the
    same source and code object, with its globals pointing at the inlined versions of its
    callees. Inlined, the arrays a kernel reads and writes are the loop's own, which LLVM keeps
    in registers (:mod:`hydroservo.simulation.stack`); an out-of-line call would make it keep
    them in memory. (numba's own ``inline="always"`` does the same on numba's IR, at many times
    the compile time.) One clone per kernel and arithmetic (``fast``: compiled with
    :data:`FAST_MATH`, and the kernel's substitute in :data:`~hydroservo.fast_functions.FAST_VARIANTS`
    where it has one), made on first use and compiled, not cached, with the loop that uses it
    (the loop itself is cached)."""
    if not isinstance(kernel, CPUDispatcher):
        return kernel
    if fast:
        kernel = FAST_VARIANTS.get(kernel, kernel)
    clones = _INLINED[fast]
    hit = clones.get(kernel)
    if hit is None:
        clones[kernel] = kernel  # while its callees are cloned: a recursive kernel calls itself out of line
        func = kernel.py_func
        clone = types.FunctionType(func.__code__, {**func.__globals__, **inlined_callees(func, fast)}, func.__name__,
                                   func.__defaults__, func.__closure__)
        hit = clones[kernel] = njit(**_INLINE, **arithmetic_options(fast))(clone)
    return hit


def kernel_callees(func) -> dict:
    """The numba kernels the Python function ``func`` calls by a global name: {name: kernel}."""
    return {name: value for name, value in func.__globals__.items()
            if isinstance(value, CPUDispatcher) and name in func.__code__.co_names}


def inlined_callees(func, fast: bool = False) -> dict:
    """:func:`kernel_callees` of ``func``, each as :func:`inlined` (``fast`` or not): the globals to
    rebind it with. For the fast loop every kernel it reaches must be a fast clone: numba compiles a
    callee with the flags of the caller that first compiles it (its fastmath is inherited where the
    callee sets none), and that compilation would then serve, and be cached for, every exact caller
    too (the noise generator's stream changed so, before this rule)."""
    return {name: inlined(value, fast) for name, value in kernel_callees(func).items()}


def _entry(tag_type, what: str):
    cls = getattr(tag_type, "instance_class", None)
    entry = registry.by_tag(cls)
    if entry is None:
        raise TypeError(f"no registered {what} has the dispatch tag {tag_type}")
    return entry


def _plant_kernel(tag_type, name: str):
    """The plant model's ``outputs`` or ``check`` kernel, or the paper plant's where it has none."""
    kernel = getattr(_entry(tag_type, "plant model"), name)
    return kernel if kernel is not None else getattr(registry.plant_entry(registry.PAPER_PLANT), name)


class Calls(NamedTuple):
    """The dispatch functions of one arithmetic, for the compiled loop to call by tag: each calls
    the registered kernel of the tag's controller or plant model, inlined (:func:`inlined`)."""

    controller_init: object
    controller_step: object
    plant_sample: object
    plant_outputs: object
    plant_check: object


def _calls(fast: bool) -> Calls:
    """The dispatch functions whose kernels are compiled with ``fast`` arithmetic (or not), each
    a Python stub that numba replaces by an overload at compile time."""

    def controller_init(tag, st, cp, y0):
        """Initialise the controller's state from the first measurement (compiled code only)."""
        raise NotImplementedError("called from compiled code only")

    def controller_step(tag, st, cp, y, p_meas, xd, xd1, xd2, xd3, dt):
        """One controller sample; returns (u, aux, R, status) (compiled code only)."""
        raise NotImplementedError("called from compiled code only")

    def plant_sample(tag, x, u, k, nsub, dt, force_tab, force_scale, flow_tab, flow_scale, pp):
        """One held-input sample of the plant; returns a status code (compiled code only)."""
        raise NotImplementedError("called from compiled code only")

    def plant_outputs(tag, x):
        """What the sensors see, (y, P_L) (compiled code only)."""
        raise NotImplementedError("called from compiled code only")

    def plant_check(tag, x, position_limit):
        """The plant model's divergence check after a sample; a status code (compiled code only)."""
        raise NotImplementedError("called from compiled code only")

    @overload(plant_outputs, jit_options=_INLINE)
    def _plant_outputs(tag, x):
        outputs = inlined(_plant_kernel(tag, "outputs"), fast)

        def impl(tag, x):
            return outputs(x)

        return impl

    @overload(plant_check, jit_options=_INLINE)
    def _plant_check(tag, x, position_limit):
        check = inlined(_plant_kernel(tag, "check"), fast)

        def impl(tag, x, position_limit):
            return check(x, position_limit)

        return impl

    @overload(controller_init, jit_options=_INLINE)
    def _controller_init(tag, st, cp, y0):
        init = inlined(_entry(tag, "controller").init, fast)

        def impl(tag, st, cp, y0):
            init(st, cp, y0)

        return impl

    @overload(controller_step, jit_options=_INLINE)
    def _controller_step(tag, st, cp, y, p_meas, xd, xd1, xd2, xd3, dt):
        step = inlined(_entry(tag, "controller").step, fast)

        def impl(tag, st, cp, y, p_meas, xd, xd1, xd2, xd3, dt):
            return step(st, cp, y, p_meas, xd, xd1, xd2, xd3, dt)

        return impl

    @overload(plant_sample, jit_options=_INLINE)
    def _plant_sample(tag, x, u, k, nsub, dt, force_tab, force_scale, flow_tab, flow_scale, pp):
        sample = inlined(_entry(tag, "plant model").sample_step, fast)

        def impl(tag, x, u, k, nsub, dt, force_tab, force_scale, flow_tab, flow_scale, pp):
            return sample(x, u, k, nsub, dt, force_tab, force_scale, flow_tab, flow_scale, pp)

        return impl

    return Calls(controller_init, controller_step, plant_sample, plant_outputs, plant_check)


#: The dispatch functions by arithmetic (:data:`ARITHMETIC`): the kernels as written, or compiled fast.
CALLS = {name: _calls(name == "fast") for name in ARITHMETIC}
controller_init, controller_step, plant_sample, plant_outputs, plant_check = CALLS["exact"]


def controller_theta_slots(tag):
    """The slots (i1, i2, i3) of θ̂ in the controller's state, or (−1, −1, −1) if it declares
    none: constants of the compiled loop (compiled code only)."""
    raise NotImplementedError("called from compiled code only")


def controller_n_logged(tag):
    """The number of logged slots the controller declares: a constant of the compiled loop
    (compiled code only)."""
    raise NotImplementedError("called from compiled code only")


@overload(controller_theta_slots)
def _controller_theta_slots(tag):
    i1, i2, i3 = _entry(tag, "controller").state.theta_slots

    def impl(tag):
        return i1, i2, i3

    return impl


@overload(controller_n_logged)
def _controller_n_logged(tag):
    n = len(_entry(tag, "controller").logged)

    def impl(tag):
        return n

    return impl
