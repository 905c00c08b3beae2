"""Arrays on the stack of the compiled loop: the controller's, the plant's and the metrics' state.

The loop (:mod:`hydroservo.simulation.kernel`) hands its kernels plain float64 arrays, as the
contract says (``st``, ``x``, ``acc``). Allocated on the heap, their entries live in memory:
every sample loads them and stores them back, and LLVM must assume that a store into one of them
may change the parameter arrays, so it reloads those too. Allocated here, in the loop's own stack
frame, with a size that is a compile-time constant, the same arrays are *local*: once the
kernels are inlined into the loop, LLVM promotes each entry to a register (SROA), and with no
store left to alias them, it hoists the parameter loads and what is computed from them alone
(``exp(−ω_f·dt)``, for instance) out of the sample loop. The kernels are unchanged; only where
their arrays live changes.

An array made here has no owner (a null meminfo): it lives exactly as long as the call of the
compiled function that made it, and must never be returned or stored. Only the loop makes them.
"""

from __future__ import annotations

from llvmlite import ir
from numba.core import cgutils, types
from numba.extending import intrinsic

from .. import registry

__all__ = ["borrowed", "local_zeros", "local_state", "local_params", "params_size"]

_ARRAY = types.Array(types.float64, 1, "C")


def _stack_array(context, builder, n: int, source=None):
    """An array struct of ``n`` float64 in an alloca of the current function's entry block:
    zeros, or the first ``n`` entries of the data pointer ``source``."""
    dbl = ir.DoubleType()
    with builder.goto_entry_block():
        slab = builder.alloca(ir.ArrayType(dbl, max(n, 1)))
    data = builder.bitcast(slab, dbl.as_pointer())
    for i in range(n):  # filled where the array is made (the loop makes it once per run)
        index = [ir.IntType(64)(i)]
        value = dbl(0.0) if source is None else builder.load(builder.gep(source, index, inbounds=True))
        builder.store(value, builder.gep(data, index, inbounds=True))
    ary = context.make_array(_ARRAY)(context, builder)
    intp = context.get_value_type(types.intp)
    context.populate_array(ary, data=data, shape=[intp(n)], strides=[intp(8)], itemsize=intp(8), meminfo=None)
    return ary._getvalue()


@intrinsic
def local_zeros(typingctx, n):
    """``np.zeros(n)`` on the caller's stack; ``n`` must be a compile-time constant (a global)."""
    if not isinstance(n, types.IntegerLiteral):
        return None
    size = n.literal_value

    def codegen(context, builder, sig, args):
        return _stack_array(context, builder, size)

    return _ARRAY(n), codegen


@intrinsic
def local_state(typingctx, tag):
    """``np.zeros(size)`` on the caller's stack, ``size`` the state size that the registered
    controller or plant model of dispatch tag ``tag`` declares (its state declaration, its
    ``STATE_NAMES``)."""
    entry = registry.by_tag(getattr(tag, "instance_class", None))
    if entry is None:
        return None
    size = entry.state_size if isinstance(entry, registry.ControllerEntry) else len(entry.state_names)

    def codegen(context, builder, sig, args):
        return _stack_array(context, builder, size)

    return _ARRAY(tag), codegen


def params_size(entry) -> int | None:
    """The length of the parameter array of a registered controller or plant model (its class's
    packed layout, :func:`hydroservo.fields.paramset`), or None where its class does not say."""
    size = getattr(entry.cls, "N_PACKED", None)
    return size if isinstance(size, int) and size > 0 else None


@intrinsic
def local_params(typingctx, tag, params):
    """A copy of ``params`` (a run's parameter array) on the caller's stack, of the length that the
    class registered with dispatch tag ``tag`` packs (:func:`params_size`; the caller checks
    ``params`` has it); ``params`` itself where the class does not declare a length."""
    entry = registry.by_tag(getattr(tag, "instance_class", None))
    if entry is None or not (isinstance(params, types.Array) and params.ndim == 1
                             and params.dtype == types.float64):
        return None
    size = params_size(entry)

    def codegen(context, builder, sig, args):
        if size is None:
            context.nrt.incref(builder, params, args[1])
            return args[1]
        source = context.make_array(params)(context, builder, args[1])
        return _stack_array(context, builder, size, source.data)

    return (_ARRAY if size is not None else params)(tag, params), codegen


@intrinsic
def borrowed(typingctx, arr):
    """``arr`` without its owner (a null meminfo): the same data, for a caller that holds ``arr``
    itself for longer than the result is used. Passing an owned array into an inlined kernel
    costs an atomic increment and decrement of its reference count every time (inside the
    sample loop, where numba's reference-count pruning cannot pair them); a borrowed one
    costs nothing."""
    if not isinstance(arr, types.Array):
        return None

    def codegen(context, builder, sig, args):
        ary = context.make_array(arr)(context, builder, args[0])
        ary.meminfo = cgutils.get_null_value(ary.meminfo.type)
        ary.parent = cgutils.get_null_value(ary.parent.type)
        return ary._getvalue()

    return arr(arr), codegen
