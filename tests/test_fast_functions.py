"""The elementary functions of ``arithmetic="fast"`` (:mod:`hydroservo.fast_functions`).

``two_thirds_power`` is judged against an independent reference, the cube root of a² in exact
integer arithmetic (correctly rounded to 80 bits, far beyond a double), compiled as the exact
loop compiles it and as the fast loop does; outside its range it must be ``math.pow``. The
substitution itself: the fast loop compiles ``spow_fast`` where the kernels call ``spow``, and the
exact loop never does."""

import functools
import math
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numba import njit

from hydroservo import fast_functions as ff
from hydroservo.controllers import observers
from hydroservo.simulation import dispatch

#: The promise of the docstring, in units in the last place of the exact value (measured: at most
#: 1.23 over 10^5 log-uniform draws, either compilation).
ULPS = 2


def _exact(a: float) -> Fraction:
    """a^(2/3) to 80 bits: the integer cube root of a², scaled by 2^(3k)."""
    num, den = a.as_integer_ratio()  # den is a power of two
    d = den.bit_length() - 1
    k = 80 - math.floor(2.0 / 3.0 * math.log2(a))
    shift = 3 * k - 2 * d
    s = num * num << shift if shift >= 0 else (num * num) >> -shift
    r = 1 << ((s.bit_length() + 2) // 3)  # Newton from above: the floor of s^(1/3)
    while True:
        nxt = (2 * r + s // (r * r)) // 3
        if nxt >= r:
            break
        r = nxt
    return Fraction(r, 1 << k) if k >= 0 else Fraction(r << -k)


def _ulps(value: float, a: float) -> float:
    exact = _exact(a)
    return float(abs(Fraction(value) - exact) / Fraction(math.ulp(float(exact))))


@functools.cache
def _vectorised(fast: bool):
    """two_thirds_power over an array, compiled as the exact loop compiles it or as the fast one."""
    f = njit(**dispatch.arithmetic_options(fast))(ff.two_thirds_power.py_func)

    @njit(**dispatch.arithmetic_options(fast))
    def many(xs):
        out = np.empty_like(xs)
        for i in range(xs.size):
            out[i] = f(xs[i])
        return out

    return many


@pytest.fixture(scope="module", params=[False, True], ids=["exact-flags", "fast-flags"])
def power(request):
    return _vectorised(request.param)


def test_two_thirds_power_is_within_its_ulps_of_the_exact_value_over_the_whole_range(power):
    rng = np.random.default_rng(7)
    xs = np.concatenate([np.exp(rng.uniform(math.log(1e-300), math.log(1e300), 3000)),
                         rng.uniform(1.0, 8.0, 1000),  # one period of the guess, densely
                         [1.0, 2.0, 4.0, 8.0, 27.0, 1e-300, 1e300, 1.0 - 2**-53, 1.0 + 2**-52]])
    worst = max(_ulps(float(v), float(x)) for v, x in zip(power(xs), xs))
    assert worst <= ULPS


@settings(max_examples=300, deadline=None)
@given(st.floats(min_value=1e-300, max_value=1e300))
def test_two_thirds_power_is_within_its_ulps_for_any_double_in_range(a):
    assert _ulps(float(_vectorised(False)(np.array([a]))[0]), a) <= ULPS


@pytest.mark.parametrize("a", [0.0, 5e-324, 1e-310, 1e-301, 1e301, 1.7e308, math.inf, math.nan, -1.0])
def test_outside_its_range_two_thirds_power_is_math_pow(a, power):
    got = float(power(np.array([a]))[0])
    want = math.pow(a, 2.0 / 3.0) if a >= 0 else math.nan
    assert got == want or (math.isnan(got) and math.isnan(want))


def test_the_first_guess_is_within_its_stated_error_of_the_inverse_cube_root():
    @njit
    def guesses(xs):
        out = np.empty_like(xs)
        for i in range(xs.size):
            out[i] = ff._float(ff._GUESS - ff._bits(xs[i]) // ff._THIRD)
        return out

    xs = np.exp(np.linspace(math.log(1e-300), math.log(1e300), 200_001))
    rel = np.abs(guesses(xs) * np.cbrt(xs) - 1.0)
    assert 0.03 < rel.max() < 0.037


def test_the_fast_loop_compiles_the_substitute_and_the_exact_loop_the_kernel():
    assert ff.FAST_VARIANTS[observers.spow] is observers.spow_fast
    assert dispatch.inlined(observers.spow, True).py_func.__code__ is observers.spow_fast.py_func.__code__
    assert dispatch.inlined(observers.spow, False).py_func.__code__ is observers.spow.py_func.__code__
    # and what the observer's kernel calls by name, in each loop
    upper = {a: dispatch.inlined(observers.levant_upper, a == "fast").py_func.__globals__["spow"] for a in ("exact", "fast")}
    assert upper["fast"].py_func.__code__ is observers.spow_fast.py_func.__code__
    assert upper["exact"].py_func.__code__ is observers.spow.py_func.__code__


@pytest.mark.parametrize("x", [-3.5e-4, -1e-9, 0.0, 2e-6, 0.7])
def test_spow_fast_is_the_signed_power_to_its_ulps(x):
    fast = observers.spow_fast(x, 2.0 / 3.0)
    if x == 0.0:
        assert fast == 0.0
    else:
        assert math.copysign(1.0, fast) == math.copysign(1.0, x)
        assert _ulps(abs(fast), abs(x)) <= ULPS
    assert observers.spow_fast(x, 0.6) == observers.spow(x, 0.6)  # any other power is math.pow's


@pytest.mark.parametrize("bad", [max, lambda x: x, 3.0])
def test_fast_variant_takes_numba_kernels_only(bad):
    with pytest.raises(TypeError, match="numba kernel"):
        ff.fast_variant(of=bad)
    with pytest.raises(TypeError, match="numba kernel"):
        ff.fast_variant(of=observers.spow)(bad)
