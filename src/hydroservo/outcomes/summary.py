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


#: The columns that exist only for a run that reached its final window, and only for a controller
#: with estimates θ̂ (:func:`metric_columns` leaves them NaN, :func:`to_dict` None, otherwise).
STEADY_METRICS = ("steady_max_abs_error", "chattering_amplitude")
THETA_METRICS = ("theta1_hat_min", "theta1_hat_floor_fraction", "theta1_final", "theta2_final", "theta3_final",
                 "n_theta1_floor")


def metric_columns(acc: np.ndarray, dt: float, has_theta, t0: float = 0.0) -> dict:
    """The scalar metrics of :func:`hydroservo.metrics` for every row of an accumulator array
    (runs × :data:`N_ACC`), each a column: one definition of each metric, for a batch at once
    and (:func:`to_dict`) for one run. NaN where a run has no such figure: every one for a run
    of no sample, :data:`STEADY_METRICS` for a run that stopped before its final window,
    :data:`THETA_METRICS` where ``has_theta`` (one bool, or one per row) is false. Beside the
    metrics, the θ̂ entries of the accumulator that :func:`to_dict` reports (θ̂'s final values,
    the count of samples at the floor) are columns too."""
    acc = np.atleast_2d(acc)
    a = {name: acc[:, i] for i, name in enumerate(ACC_NAMES)}
    n = a["n"]
    ran = n > 0
    steady = ran & (a["n_steady"] > 0)
    theta = ran & np.broadcast_to(np.asarray(has_theta, dtype=bool), n.shape)
    with np.errstate(divide="ignore", invalid="ignore"):  # a run of no sample: masked below
        span = np.maximum((n - 1) * dt, dt)
        values = {
            "max_abs_error": a["max_abs_e"],
            "steady_max_abs_error": a["steady_max_abs_e"],
            "rms_error": np.sqrt(a["sum_e2"] / n),
            "final_abs_error": np.abs(a["final_e"]),
            "chattering_amplitude": 0.5 * (a["steady_max_e"] - a["steady_min_e"]),
            "peak_error": a["peak_e"],
            "t_peak": t0 + a["k_peak"] * dt,
            "max_abs_u": a["max_abs_u"],
            "u_saturated_fraction": a["n_sat"] / n,
            "u_total_variation_per_s": a["tv"] / span,
            "steady_u_total_variation_per_s": a["tv_steady"] / (np.maximum(a["n_du_steady"], 1.0) * dt),
            "theta1_hat_min": a["theta1_min"],
            "theta1_hat_floor_fraction": a["n_theta1_floor"] / n,
            "theta1_final": a["theta1_final"], "theta2_final": a["theta2_final"], "theta3_final": a["theta3_final"],
            "n_theta1_floor": a["n_theta1_floor"],
        }
    return {name: np.where(steady if name in STEADY_METRICS else theta if name in THETA_METRICS else ran, value, np.nan)
            for name, value in values.items()}


def to_dict(acc: np.ndarray, dt: float, steady_window: float, has_theta: bool, t0: float = 0.0) -> dict:
    """The metrics of :func:`hydroservo.metrics` from one run's accumulator (:func:`metric_columns`
    of it); the steady figures are None when the run stopped before its final window, and θ̂'s
    when the controller has none; empty for a run of no sample."""
    if acc[A.n] == 0:
        return {}
    c = {name: float(col[0]) for name, col in metric_columns(acc, dt, has_theta, t0).items()}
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
