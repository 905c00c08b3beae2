"""Running summaries of a closed-loop run, accumulated sample by sample inside the compiled
loop (so a metrics-only batch keeps no time series), and replayed from logged series by the
same kernel (:func:`hydroservo.metrics`): one definition of every metric.
"""

from __future__ import annotations

import math
from collections import namedtuple

import numpy as np
from numba import njit

#: Accumulator entries, in kernel order.
ACC_NAMES = (
    "n", "max_abs_e", "k_peak", "peak_e", "sum_e2", "final_e",
    "n_steady", "steady_max_abs_e", "steady_min_e", "steady_max_e",
    "max_abs_u", "n_sat", "tv", "tv_steady", "n_du_steady",
    "theta1_min", "theta1_final", "theta2_final", "theta3_final", "n_theta1_floor",
)
A = namedtuple("AccSlots", ACC_NAMES)(*range(len(ACC_NAMES)))
N_ACC = len(ACC_NAMES)


def new_accumulator() -> np.ndarray:
    acc = np.zeros(N_ACC)
    reset(acc)
    return acc


@njit(cache=True)
def reset(acc):
    for i in range(acc.shape[0]):
        acc[i] = 0.0
    acc[A.steady_min_e] = np.inf
    acc[A.steady_max_e] = -np.inf
    acc[A.theta1_min] = np.inf
    acc[A.theta1_final] = np.nan
    acc[A.theta2_final] = np.nan
    acc[A.theta3_final] = np.nan


@njit(cache=True)
def accumulate(acc, k, e, u, u_prev, steady, sat_level, has_theta, th1, th2, th3, th1_floor):
    """Add sample ``k`` (error e, command u, the previous command, θ̂ before the update)."""
    ae = abs(e)
    acc[A.n] += 1.0
    if ae > acc[A.max_abs_e] or k == 0:
        acc[A.max_abs_e] = ae
        acc[A.k_peak] = k
        acc[A.peak_e] = e
    acc[A.sum_e2] += e * e
    acc[A.final_e] = e
    au = abs(u)
    if au > acc[A.max_abs_u]:
        acc[A.max_abs_u] = au
    if au >= sat_level:
        acc[A.n_sat] += 1.0
    if k > 0:
        du = abs(u - u_prev)
        acc[A.tv] += du
        if steady:
            acc[A.tv_steady] += du
            acc[A.n_du_steady] += 1.0
    if steady:
        acc[A.n_steady] += 1.0
        if ae > acc[A.steady_max_abs_e]:
            acc[A.steady_max_abs_e] = ae
        if e < acc[A.steady_min_e]:
            acc[A.steady_min_e] = e
        if e > acc[A.steady_max_e]:
            acc[A.steady_max_e] = e
    if has_theta:
        if th1 < acc[A.theta1_min]:
            acc[A.theta1_min] = th1
        if th1 <= th1_floor:
            acc[A.n_theta1_floor] += 1.0
        acc[A.theta1_final] = th1
        acc[A.theta2_final] = th2
        acc[A.theta3_final] = th3


@njit(cache=True)
def replay(acc, e, u, theta, steady_from, sat_level, th1_floor):
    """Accumulate logged series: ``steady_from`` is the first sample of the steady window."""
    reset(acc)
    has_theta = theta.shape[0] == e.shape[0]
    for k in range(e.shape[0]):
        up = u[k - 1] if k > 0 else 0.0
        if has_theta:
            accumulate(acc, k, e[k], u[k], up, k >= steady_from, sat_level, True,
                       theta[k, 0], theta[k, 1], theta[k, 2], th1_floor)
        else:
            accumulate(acc, k, e[k], u[k], up, k >= steady_from, sat_level, False, 0.0, 0.0, 0.0, 0.0)


def steady_start(n_samples: int, dt: float, steady_window: float) -> int:
    """First sample k of the final ``steady_window`` seconds of a run of ``n_samples`` samples
    (t_k = k·dt, planned end t = (n_samples − 1)·dt): t_k >= t_end − window + dt/2."""
    t_end = (n_samples - 1) * dt
    return max(math.ceil((t_end - steady_window + 0.5 * dt) / dt - 1e-9), 0)


def saturation_level(u_max: float) -> float:
    """|u| at or above which a sample counts as saturated."""
    return u_max * (1.0 - 1e-12)


#: The scalar metrics of a run, one number each (a batch's columns, a sweep store's columns).
SCALAR_METRICS = ("max_abs_error", "steady_max_abs_error", "rms_error", "final_abs_error", "chattering_amplitude",
                  "peak_error", "t_peak", "max_abs_u", "u_saturated_fraction", "u_total_variation_per_s",
                  "steady_u_total_variation_per_s", "theta1_hat_min", "theta1_hat_floor_fraction")
#: The columns of :func:`metric_columns`, in order: the scalar metrics, then the θ̂ entries of the
#: accumulator that :func:`to_dict` reports.
COLUMNS = SCALAR_METRICS + ("theta1_final", "theta2_final", "theta3_final", "n_theta1_floor")
M = namedtuple("MetricSlots", COLUMNS)(*range(len(COLUMNS)))
#: The columns that exist only for a run that reached its final window, and only for a controller
#: with estimates θ̂ (NaN in :func:`metric_columns`, None in :func:`to_dict`, otherwise).
STEADY_METRICS = ("steady_max_abs_error", "chattering_amplitude")
THETA_METRICS = ("theta1_hat_min", "theta1_hat_floor_fraction", "theta1_final", "theta2_final", "theta3_final",
                 "n_theta1_floor")


@njit(cache=True)
def metric_rows(acc, dt, has_theta, t0, out):
    """``out[j, i]``: column j of :data:`COLUMNS` for run i of the accumulators ``acc`` (runs ×
    :data:`N_ACC`); NaN where the run has no such figure. The one definition of each metric."""
    for i in range(acc.shape[0]):
        for j in range(out.shape[0]):
            out[j, i] = np.nan
        n = acc[i, A.n]
        if n == 0.0:  # a run of no sample has no metric
            continue
        span = max((n - 1.0) * dt, dt)
        out[M.max_abs_error, i] = acc[i, A.max_abs_e]
        out[M.rms_error, i] = math.sqrt(acc[i, A.sum_e2] / n)
        out[M.final_abs_error, i] = abs(acc[i, A.final_e])
        out[M.peak_error, i] = acc[i, A.peak_e]
        out[M.t_peak, i] = t0 + acc[i, A.k_peak] * dt
        out[M.max_abs_u, i] = acc[i, A.max_abs_u]
        out[M.u_saturated_fraction, i] = acc[i, A.n_sat] / n
        out[M.u_total_variation_per_s, i] = acc[i, A.tv] / span
        out[M.steady_u_total_variation_per_s, i] = acc[i, A.tv_steady] / (max(acc[i, A.n_du_steady], 1.0) * dt)
        if acc[i, A.n_steady] > 0.0:  # the run reached its final window
            out[M.steady_max_abs_error, i] = acc[i, A.steady_max_abs_e]
            out[M.chattering_amplitude, i] = 0.5 * (acc[i, A.steady_max_e] - acc[i, A.steady_min_e])
        if has_theta[i]:
            out[M.theta1_hat_min, i] = acc[i, A.theta1_min]
            out[M.theta1_hat_floor_fraction, i] = acc[i, A.n_theta1_floor] / n
            out[M.theta1_final, i] = acc[i, A.theta1_final]
            out[M.theta2_final, i] = acc[i, A.theta2_final]
            out[M.theta3_final, i] = acc[i, A.theta3_final]
            out[M.n_theta1_floor, i] = acc[i, A.n_theta1_floor]


_HAS_THETA = {True: np.ones(1, dtype=np.bool_), False: np.zeros(1, dtype=np.bool_)}  # one run's flag, as metric_rows reads it


def metric_columns(acc: np.ndarray, dt: float, has_theta, t0: float = 0.0) -> dict:
    """The scalar metrics of :func:`hydroservo.metrics` for every row of an accumulator array
    (runs × :data:`N_ACC`), each a column (:func:`metric_rows`): for a batch at once and
    (:func:`to_dict`) for one run. NaN where a run has no such figure: every one for a run of no
    sample, :data:`STEADY_METRICS` for a run that stopped before its final window,
    :data:`THETA_METRICS` where ``has_theta`` (one bool, or one per row) is false."""
    acc = np.ascontiguousarray(np.atleast_2d(acc), dtype=np.float64)
    theta = np.broadcast_to(np.asarray(has_theta, dtype=np.bool_), acc.shape[:1])
    out = np.empty((len(COLUMNS), acc.shape[0]))
    metric_rows(acc, float(dt), np.ascontiguousarray(theta), float(t0), out)
    return dict(zip(COLUMNS, out))


def to_dict(acc: np.ndarray, dt: float, steady_window: float, has_theta: bool, t0: float = 0.0) -> dict:
    """The metrics of :func:`hydroservo.metrics` from one run's accumulator (:func:`metric_rows`
    of it); the steady figures are None when the run stopped before its final window, and θ̂'s
    when the controller has none; empty for a run of no sample."""
    if acc[A.n] == 0:
        return {}
    out = np.empty((len(COLUMNS), 1))
    metric_rows(np.ascontiguousarray(acc, dtype=np.float64).reshape(1, N_ACC), float(dt), _HAS_THETA[bool(has_theta)],
                float(t0), out)
    c = dict(zip(COLUMNS, out[:, 0].tolist()))
    steady = acc[A.n_steady] > 0

    def kept(name, present):
        return c[name] if present else None

    return {
        "max_abs_error": c["max_abs_error"],
        "steady_max_abs_error": kept("steady_max_abs_error", steady),
        "rms_error": c["rms_error"],
        "final_abs_error": c["final_abs_error"],
        "chattering_amplitude": kept("chattering_amplitude", steady),
        "peak_error": c["peak_error"],
        "t_peak": c["t_peak"],
        "max_abs_u": c["max_abs_u"],
        "u_saturated_fraction": c["u_saturated_fraction"],
        "u_total_variation_per_s": c["u_total_variation_per_s"],
        "steady_u_total_variation_per_s": c["steady_u_total_variation_per_s"],
        "theta_hat_final": [c["theta1_final"], c["theta2_final"], c["theta3_final"]] if has_theta else None,
        "theta1_hat_min": kept("theta1_hat_min", has_theta),
        "theta1_hat_at_floor": bool(c["n_theta1_floor"] > 0) if has_theta else None,
        "theta1_hat_floor_fraction": kept("theta1_hat_floor_fraction", has_theta),
        "steady_window": float(steady_window),
    }
