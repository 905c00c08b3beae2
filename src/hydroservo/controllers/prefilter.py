"""The reference pre-filter for an initial offset, the same for every built-in controller.

A run that starts off the reference (y(0) ≠ x_d(0)) asks a step of its controller. Each
controller's field ``reach_time`` T [s] removes that offset along a smooth path instead: it
tracks x_d + δ0·(1 − b(t/T)) with δ0 = y(0) − x_d(0) and b the C³ blend of
:func:`hydroservo.signals.references.blend7` (docs/interpretation.md, "Reaching from an initial
error"). It is a pre-filter of the reference, not part of any control law, so every controller
gets the same one with the same default (issue 14, item 4: a comparison in which only FOFA had
it favoured FOFA); ``reach_time = 0`` tracks x_d from the first sample, as the paper does.
"""

from __future__ import annotations

from numba import njit

from ..fields import ParamSet, param, paramset
from ..signals.references import blend7

#: Default blend time T [s], every controller's.
DEFAULT_REACH_TIME = 0.3
#: The two state slots the pre-filter keeps, in this order: its sample counter (−1 once the blend
#: is over) and δ0.
BLEND_STATE = ("blend_k", "blend_delta0")


@paramset
class OffsetBlendParams(ParamSet):
    """The pre-filter's field, inherited by every built-in controller's parameter class."""

    reach_time: float = param(DEFAULT_REACH_TIME, "nonnegative", unit="s",
                              doc="Time T over which an initial offset y(0) − x_d(0) is removed along a C³ "
                                  "blend added to the reference (the same pre-filter for every controller); "
                                  "0 tracks x_d from the first sample (the paper).")


@njit(cache=True)
def offset_blend(st, i_k, y0, xd, xd1, xd2, xd3, t_reach, dt):
    """The reference sample (x_d, ẋ_d, ẍ_d, x⃛_d) with the initial offset blended out over
    ``t_reach``; ``st[i_k]``, ``st[i_k + 1]`` are the pre-filter's slots (:data:`BLEND_STATE`,
    zero at the first sample), ``y0`` the controller's position at this sample (its δ0 is taken
    at the first one). ``t_reach = 0``: the reference unchanged, the slots untouched.

    The counter becomes −1 at the first sample whose τ = k·dt/T reaches 1 (τ only grows): from
    the next sample on, b = (1, 0, 0, 0) and the sums below are ``x_d + δ0·0``, ``ẋ_d − δ0·0`` …
    (the same values bit for bit, signed zeros included), formed without blend7 and its four
    divisions per sample."""
    if t_reach <= 0.0:
        return xd, xd1, xd2, xd3
    k = st[i_k]
    if k == 0.0:
        st[i_k + 1] = y0 - xd
    d0 = st[i_k + 1]
    if k < 0.0:  # past the blend: b = (1, 0, 0, 0), so d0·(1 − b0) = d0·b_i/T^i = d0·0
        z = d0 * 0.0
        return xd + z, xd1 - z, xd2 - z, xd3 - z
    tau = k * dt / t_reach
    st[i_k] = k + 1.0 if tau < 1.0 else -1.0
    b0, b1, b2, b3 = blend7(tau)
    return (xd + d0 * (1.0 - b0), xd1 - d0 * b1 / t_reach, xd2 - d0 * b2 / (t_reach * t_reach),
            xd3 - d0 * b3 / (t_reach * t_reach * t_reach))
