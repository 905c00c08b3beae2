"""Scalar summaries of a closed-loop run."""

from __future__ import annotations

import numpy as np

from .errors import ParameterError

__all__ = ["metrics", "steady_mask"]


def steady_mask(result, steady_window: float) -> np.ndarray:
    """Boolean mask of the samples in the final ``steady_window`` seconds of a run."""
    return result.t >= result.t[-1] - steady_window + 0.5 * result.dt


def metrics(result, steady_window: float = 5.0) -> dict:
    """Tracking and control metrics of a :class:`~hydroservo.SimulationResult`.

    Parameters
    ----------
    result : SimulationResult
    steady_window : float
        Length of the final window [s] over which the steady-state figures are taken.

    Returns
    -------
    dict
        ``max_abs_error`` [m], ``steady_max_abs_error`` [m] (max |e| over the final window),
        ``rms_error`` [m], ``final_abs_error`` [m] (|e| at the last sample),
        ``max_abs_u`` [V], ``u_saturated_fraction`` (share of samples at ±u_max),
        ``u_total_variation_per_s`` [V/s] (chattering index: Σ|Δu| / T),
        ``steady_u_total_variation_per_s`` (the same over the final window),
        ``chattering_amplitude`` [m] (half the peak-to-peak of e over the final window),
        ``peak_error`` [m] and ``t_peak`` [s] (signed e where |e| is largest, and when),
        ``theta_hat_final``, ``theta1_hat_min`` and ``theta1_hat_at_floor`` (θ̂1 reached its
        lower bound: the adaptation is pinned), all None for PID; ``observer_rms_error``
        (x̂i − xi over the final window, or None; note that x̂4 estimates the whole unknown
        input d + θᵀΦ − θ̂ᵀΦ̂ of its model, so its error against d also holds the parameter
        mismatch), ``status``, ``t_stop``, ``completed``.
        A run that stopped early is summarised over what it computed; ``completed`` says so.
    """
    if steady_window <= 0:
        raise ParameterError("steady_window", steady_window, "a number > 0")
    t, e, u = result.t, result.error, result.u
    if t.size == 0:
        return {"status": result.status, "t_stop": result.t_stop, "completed": False}
    steady = steady_mask(result, steady_window)
    span = max(t[-1] - t[0], result.dt)
    du = np.abs(np.diff(u))
    k_peak = int(np.argmax(np.abs(e)))
    e_steady = e[steady]
    out = {
        "max_abs_error": float(np.max(np.abs(e))),
        "steady_max_abs_error": float(np.max(np.abs(e_steady))),
        "rms_error": float(np.sqrt(np.mean(e**2))),
        "final_abs_error": float(abs(e[-1])),
        "chattering_amplitude": float(0.5 * (e_steady.max() - e_steady.min())),
        "peak_error": float(e[k_peak]),
        "t_peak": float(t[k_peak]),
        "max_abs_u": float(np.max(np.abs(u))),
        "u_saturated_fraction": float(np.mean(np.abs(u) >= result.plant.u_max * (1.0 - 1e-12))),
        "u_total_variation_per_s": float(du.sum() / span),
        # per second of time actually covered: the window, or the whole run if that is shorter
        "steady_u_total_variation_per_s": float(du[steady[1:]].sum() / (max(int(steady[1:].sum()), 1) * result.dt)),
        "theta_hat_final": None if result.theta_hat is None else [float(v) for v in result.theta_hat[-1]],
        "theta1_hat_min": None,
        "theta1_hat_at_floor": None,
        "observer_rms_error": None,
        "steady_window": float(steady_window),
        "status": result.status,
        "t_stop": float(result.t_stop),
        "completed": bool(result.ok),
    }
    if result.theta_hat is not None:
        th1 = float(np.min(result.theta_hat[:, 0]))
        floor = result.controller.theta_min[0]
        out["theta1_hat_min"] = th1
        out["theta1_hat_at_floor"] = bool(th1 <= floor + 1e-12 * max(1.0, abs(floor)))
    if result.x_hat is not None:
        err = result.x_hat[steady] - result.x_ob[steady]
        out["observer_rms_error"] = [float(v) for v in np.sqrt(np.mean(err**2, axis=0))]
    return out
