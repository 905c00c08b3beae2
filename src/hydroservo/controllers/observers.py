"""State and disturbance observers: the Levant finite-time observer of eq. (16) and the
linear extended-state observer (ESO) of the LOFC baseline (paper's ref. [39]).

Both estimate ``x̂ = (x̂1, x̂2, x̂3, x̂4)`` = position, velocity, acceleration and the lumped
disturbance d of eq. (8) from the measured position. Their model term ``θ̂ᵀΦ`` with
``Φ = (R·u, −x̂2, −x̂3)`` is computed by the controller that owns them.

Both are advanced once per controller sample by :func:`observer_update`: explicit Euler, or
Euler plus Taylor terms (the project default; docs/interpretation.md, "Observer discretisation").
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .. import _validate as val
from ..errors import ParameterError
from ..fast_functions import fast_variant, two_thirds_power
from ..plants.cylinder import sign

__all__ = ["levant_differentiator", "LEVANT_GAINS"]

#: Levant's recursive differentiator gains for this order, first line to last.
LEVANT_GAINS = (3.0, 2.0, 1.5, 1.1)


@njit(cache=True)
def spow(x, a):
    """``|x|^a · sign(x)``."""
    return math.pow(abs(x), a) * sign(x)


@fast_variant(of=spow)
@njit(cache=True)
def spow_fast(x, a):
    """:func:`spow` in the fast loop: ``|x|^(2/3)`` by :func:`~hydroservo.fast_functions.two_thirds_power`
    (any other power by ``math.pow``; the test folds away where ``a`` is a constant)."""
    if a == 2.0 / 3.0:
        return two_thirds_power(abs(x)) * sign(x)
    return math.pow(abs(x), a) * sign(x)


@njit(cache=True)
def spow_half(x):
    """``|x|^(1/2) · sign(x)`` with a square root (cheaper than the general power)."""
    return math.sqrt(abs(x)) * sign(x)


@njit(cache=True)
def spow_three_quarters(x):
    """``|x|^(3/4) · sign(x)`` as √|x|·√√|x| (two square roots instead of a power)."""
    r = math.sqrt(abs(x))
    return r * math.sqrt(r) * sign(x)


@njit(cache=True)
def levant_powers(lip):
    """(L^(1/4), L^(1/3), L^(1/2)): the Lipschitz factors of eq. (16), computed once."""
    return lip**0.25, lip ** (1.0 / 3.0), math.sqrt(lip)


@njit(cache=True)
def levant_upper(x1h, x2h, x3h, y, l4, l3, g1, g2):
    """eq. (16), lines 1-2: the rates of x̂1 and x̂2 (neither needs u); ``l4, l3`` = L^(1/4), L^(1/3)."""
    r1 = -g1 * l4 * spow_three_quarters(x1h - y) + x2h  # eq. (16), line 1
    r2 = -g2 * l3 * spow(x2h - r1, 2.0 / 3.0) + x3h  # eq. (16), line 2
    return r1, r2


@njit(cache=True)
def levant_lower(x3h, x4h, r2, model, l2, lip, g3, g4):
    """eq. (16), lines 3-4: the rates of x̂3 and x̂4; ``model`` is θ̂ᵀΦ, ``l2`` = L^(1/2)."""
    r3 = model - g3 * l2 * spow_half(x3h - r2) + x4h  # eq. (16), line 3
    r4 = -g4 * lip * sign(x4h - (r3 - model))  # eq. (16), line 4
    return r3, r4


@njit(cache=True)
def eso_upper(x1h, x2h, x3h, y, omega0):
    """Linear ESO, lines 1-2: rates of x̂1 and x̂2 (neither needs u).

    All four observer poles sit at −ω0 (bandwidth parameterisation, (s+ω0)^4 → gains
    4ω0, 6ω0², 4ω0³, ω0⁴). Same model as eq. (9) with x4 = d as the extended state.
    """
    err = y - x1h
    return x2h + 4.0 * omega0 * err, x3h + 6.0 * omega0**2 * err


@njit(cache=True)
def eso_lower(x4h, x1h, y, model, omega0):
    """Linear ESO, lines 3-4: rates of x̂3 and x̂4; ``model`` is θ̂ᵀΦ."""
    err = y - x1h
    return model + x4h + 4.0 * omega0**3 * err, omega0**4 * err


# Observer discretisations (docs/interpretation.md, "Observer discretisation").
DISC_EULER, DISC_TAYLOR = 0, 1
DISCRETISATIONS = {"euler": DISC_EULER, "taylor": DISC_TAYLOR}


@njit(cache=True)
def observer_update(st, i0, r1, r2, r3, r4, model, dt, method):
    """Advance the estimates ``st[i0:i0+4]`` by one sample.

    ``method = DISC_EULER``: explicit Euler, x̂ ← x̂ + dt·r. ``DISC_TAYLOR``: Euler plus the
    Taylor terms of the chain of integrators (Livne & Levant 2014, "proper discretization"),
    x̂1 ← x̂1 + dt·r1 + dt²/2·x̂3 + dt³/6·(θ̂ᵀΦ + x̂4), x̂2 ← x̂2 + dt·r2 + dt²/2·(θ̂ᵀΦ + x̂4),
    which removes the half-sample lead (+dt·ẍ/2 on x̂2) explicit Euler puts on x̂2 and x̂3.
    """
    x3h, x4h = st[i0 + 2], st[i0 + 3]
    st[i0] += dt * r1
    st[i0 + 1] += dt * r2
    st[i0 + 2] += dt * r3
    st[i0 + 3] += dt * r4
    if method == DISC_TAYLOR:
        jerk = model + x4h
        st[i0] += 0.5 * dt * dt * x3h + dt * dt * dt / 6.0 * jerk
        st[i0 + 1] += 0.5 * dt * dt * jerk


@njit(cache=True)
def levant_run(y, dt, lip, gains, xh0, method):
    """Run the observer of eq. (16) with θ̂ᵀΦ = 0 over samples ``y``: a pure differentiator.

    Row k of the result is the estimate at t_k (before the update that uses y[k]).
    """
    n = y.shape[0]
    out = np.empty((n, 4))
    st = xh0.copy()
    l4, l3, l2 = levant_powers(lip)
    for k in range(n):
        for i in range(4):
            out[k, i] = st[i]
        r1, r2 = levant_upper(st[0], st[1], st[2], y[k], l4, l3, gains[0], gains[1])
        r3, r4 = levant_lower(st[2], st[3], r2, 0.0, l2, lip, gains[2], gains[3])
        observer_update(st, 0, r1, r2, r3, r4, 0.0, dt, method)
    return out


def levant_differentiator(
    y, dt: float, L: float = 5000.0, gains=LEVANT_GAINS, x0=None, discretisation: str = "taylor"
) -> np.ndarray:
    """Estimate a signal and its first three derivatives with the observer of eq. (16).

    With no model term (θ̂ᵀΦ = 0) eq. (16) is Levant's third-order robust exact
    differentiator: for a signal whose fourth derivative is bounded by ``L`` the errors fall
    in finite time to a set set by the sampling, and stay of order ``ε^((n−i+1)/(n+1))`` with
    noise of size ε (Remark 1). With ``discretisation="euler"`` the derivative estimates carry
    first-order errors (x̂2 settles on the secant slope, an offset dt/2·f''); ``"taylor"``
    removes that half-sample lead (see :func:`observer_update`).

    Parameters
    ----------
    y : array_like, shape (n,)
        Samples of the signal at spacing ``dt``.
    dt : float
        Sampling period [s].
    L : float
        Lipschitz constant (bound of the fourth derivative).
    gains : sequence of 4 floats
        v1..v4 of eq. (16).
    x0 : sequence of 4 floats, optional
        Initial estimate; defaults to ``(y[0], 0, 0, 0)``.
    discretisation : {"taylor", "euler"}
        How the estimates are advanced between samples.

    Returns
    -------
    numpy.ndarray, shape (n, 4)
        Row k: estimates of (f, f', f'', f''') at sample k.
    """
    ys = np.asarray(y, dtype=float)
    if ys.ndim != 1 or ys.size < 2:
        raise ParameterError("y", ys.shape, "a 1-D array of at least 2 samples")
    if not np.all(np.isfinite(ys)):
        raise ParameterError("y", "contains NaN/inf", "finite samples only")
    g = np.array(val.positive_vector("gains", gains, 4))
    xh0 = np.array([ys[0], 0.0, 0.0, 0.0] if x0 is None else val.vector("x0", x0, 4))
    if not isinstance(discretisation, str) or discretisation not in DISCRETISATIONS:
        raise ParameterError("discretisation", discretisation, f"one of {sorted(DISCRETISATIONS)}")
    return levant_run(ys, val.positive("dt", dt), val.positive("L", L), g, xh0, DISCRETISATIONS[discretisation])
