"""The per-sample rule of :func:`hydroservo.feasibility`, compiled: what a reference needs
against what the cylinder has, sample by sample (the module docstring of
:mod:`hydroservo.analysis.feasibility` gives the rules and their equations), in one pass.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["VELOCITY", "FORCE", "TRAVEL", "limit_ratio", "worst_samples"]


@njit(cache=True, error_model="numpy")
def limit_ratio(need, capacity):
    """need / capacity of one limit: 0 where nothing is needed, inf where the capacity is 0 (or
    the quotient is undefined)."""
    ratio = need / capacity if need > 0.0 else 0.0
    if ratio != ratio:  # NaN
        return np.inf
    return ratio


#: Rows of :func:`worst_samples`' output: the limits it checks sample by sample.
VELOCITY, FORCE, TRAVEL = 0, 1, 2


@njit(cache=True, error_model="numpy")
def worst_samples(x, m, B, A, Ps, kt, u_max, Ct, force_d, speed_d, half_stroke, out):
    """The velocity, force and travel limits over the reference samples ``x`` (rows x_d, ẋ_d,
    ẍ_d, x⃛_d): for each, the first sample where need / capacity is largest, written to
    ``out[limit] = (ratio, need, capacity, k)`` (rows :data:`VELOCITY`, :data:`FORCE`,
    :data:`TRAVEL`; ``half_stroke`` inf: no stroke, the travel row unread). Returns the lowest
    and highest x_d (the run's span, for the start check's tracking bound).

    The rules of :mod:`hydroservo.analysis.feasibility`, per sample: P_need = (m·|ẍ_d| + B·|ẋ_d| + F_d)/A;
    v_cap = max(k_t·u_max·√max(Ps − P_need, 0) − C_t·P_need, 0)/A against |ẋ_d| + v_d; the force
    m·|ẍ_d| + B·|ẋ_d| + F_d against Ps·A; |x_d| against half the stroke; each ratio
    :func:`limit_ratio`'s."""
    stall = Ps * A
    lo, hi = np.inf, -np.inf
    for k in range(x.shape[0]):
        pos, vel, acc = x[k, 0], abs(x[k, 1]), abs(x[k, 2])
        lo, hi = min(lo, pos), max(hi, pos)
        force_need = m * acc + B * vel + force_d
        p_need = force_need / A
        root = math.sqrt(max(Ps - p_need, 0.0))
        v_cap = max(kt * u_max * root - Ct * p_need, 0.0) / A
        for row, need, cap in ((VELOCITY, vel + speed_d, v_cap), (FORCE, force_need, stall),
                               (TRAVEL, abs(pos), half_stroke)):
            ratio = limit_ratio(need, cap)
            if k == 0 or ratio > out[row, 0]:  # strictly: the first of equal ratios stays
                out[row, 0], out[row, 1], out[row, 2], out[row, 3] = ratio, need, cap, k
    return lo, hi
