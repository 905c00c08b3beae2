"""Elementary functions of ``arithmetic="fast"``, and which kernel each one stands in for.

The fast loop (:data:`hydroservo.simulation.settings.ARITHMETIC`) is the exact loop compiled with
LLVM's fast-math flags, plus the substitutions declared here: a kernel registered with
:func:`fast_variant` is compiled into the fast loop in place of the kernel it names, and never into
the exact one. A substitute computes the same function to a few units in the last place by other
means; it is not a second copy of an equation of the paper (the equations call the function by its
name, once, in their kernels).

The one substitute so far is the power ``|x|^(2/3)`` of the Levant observer (eq. (16), line 2):
glibc's ``pow`` is 25 ns on the sample's chain of dependent operations (docs/performance.md, "The
chain's own length"); :func:`two_thirds_power` gives the same value to 2 units in the last place in
15 ns (``benchmarks/chain_latency.py``), by a first guess of the inverse cube root from the bits of
the argument and two third-order corrections.
"""

from __future__ import annotations

import math

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.core.registry import CPUDispatcher
from numba.extending import intrinsic

__all__ = ["FAST_VARIANTS", "fast_variant", "two_thirds_power"]

#: The substitutes of the fast loop: {kernel: the kernel compiled in its place}.
FAST_VARIANTS: dict = {}


def fast_variant(of):
    """Declare the decorated numba kernel as ``of``'s substitute in the fast loop (same signature)."""
    if not isinstance(of, CPUDispatcher):
        raise TypeError(f"fast_variant(of=...) takes a numba kernel, not {of!r}")

    def register(kernel):
        if not isinstance(kernel, CPUDispatcher):
            raise TypeError(f"a fast variant must be a numba kernel, not {kernel!r}")
        FAST_VARIANTS[of] = kernel
        return kernel

    return register


@intrinsic
def _bits(typingctx, x):
    """The IEEE-754 bits of a float64 as a uint64 (a register move, no memory)."""
    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.IntType(64))

    return types.uint64(types.float64), codegen


@intrinsic
def _float(typingctx, i):
    """The float64 whose IEEE-754 bits are the uint64 ``i``."""
    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.DoubleType())

    return types.float64(types.uint64), codegen


#: The first guess of a^(-1/3) has the bits K − bits(a)/3: the exponent divided by 3, its
#: remainder carried into the mantissa, a linear fit of the mantissa in between. K = (4/3)·bits(1.0)
#: gives 1 at a = 1; this K, lowered, balances the guess's error over a period of three binades
#: (within 3.7 % of a^(-1/3) everywhere: `tests/test_fast_functions.py`).
_GUESS = np.uint64(0x553EE00000000000)
_THIRD = np.uint64(3)
#: Inside this range the guess and two corrections reach full precision; outside it (zero,
#: subnormals, the extremes, inf, NaN) the function falls back to ``math.pow``.
_LOW, _HIGH = 1e-300, 1e300


@njit(cache=True)
def two_thirds_power(a):
    """``a^(2/3)`` for ``a ≥ 0`` (NaN for a NaN), within 2 units in the last place of the exact
    value (``tests/test_fast_functions.py``). ``math.pow(a, 2/3)`` is within one of a^0.6666…6, the
    exponent rounded to a double, which is up to 230 units from a^(2/3) at the ends of the range.

    z ≈ a^(-1/3) from the bits of ``a``, then twice z ← z·(1 + e/3 + 2e²/9 + 14e³/81) with
    e = 1 − a·z³: the series of (1 − e)^(-1/3) to third order, so each correction takes the
    relative error δ to about 12·δ⁴ (3.7 % → 2e-5 → 1e-16). The result is a·z, formed inside the
    second correction. Multiplications only, no division and no library call."""
    if not (_LOW <= a <= _HIGH):
        return math.pow(a, 2.0 / 3.0)
    z = _float(_GUESS - _bits(a) // _THIRD)
    az = a * z
    e = 1.0 - az * (z * z)
    z = z + (z * e) * ((1.0 / 3.0 + e * (2.0 / 9.0)) + (e * e) * (14.0 / 81.0))
    az = a * z
    e = 1.0 - az * (z * z)
    return az + (az * e) * ((1.0 / 3.0 + e * (2.0 / 9.0)) + (e * e) * (14.0 / 81.0))
