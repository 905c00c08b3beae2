"""Scalar summaries of a closed-loop run."""

from __future__ import annotations

import numpy as np

from .errors import ParameterError

__all__ = ["metrics"]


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
        ``max_abs_u`` [V], ``u_total_variation_per_s`` [V/s] (chattering index: Σ|Δu| / T),
        ``steady_u_total_variation_per_s`` (the same over the final window),
        ``theta_hat_final`` (or None), ``observer_rms_error`` (x̂i − xi over the final
        window, or None), ``status``, ``t_stop``, ``completed``.
        A run that stopped early is summarised over what it computed; ``completed`` says so.
    """
    if steady_window <= 0:
        raise ParameterError("steady_window", steady_window, "a number > 0")
    t, e, u = result.t, result.error, result.u
    if t.size == 0:
        return {"status": result.status, "t_stop": result.t_stop, "completed": False}
    steady = t >= t[-1] - steady_window + 0.5 * result.dt
    span = max(t[-1] - t[0], result.dt)
    du = np.abs(np.diff(u))
    out = {
        "max_abs_error": float(np.max(np.abs(e))),
        "steady_max_abs_error": float(np.max(np.abs(e[steady]))),
        "rms_error": float(np.sqrt(np.mean(e**2))),
        "final_abs_error": float(abs(e[-1])),
        "max_abs_u": float(np.max(np.abs(u))),
        "u_total_variation_per_s": float(du.sum() / span),
        "steady_u_total_variation_per_s": float(du[steady[1:]].sum() / max(steady_window, result.dt)),
        "theta_hat_final": None if result.theta_hat is None else [float(v) for v in result.theta_hat[-1]],
        "observer_rms_error": None,
        "steady_window": float(steady_window),
        "status": result.status,
        "t_stop": float(result.t_stop),
        "completed": bool(result.ok),
    }
    if result.x_hat is not None:
        err = result.x_hat[steady] - result.x_ob[steady]
        out["observer_rms_error"] = [float(v) for v in np.sqrt(np.mean(err**2, axis=0))]
    return out
