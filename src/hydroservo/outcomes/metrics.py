"""Scalar summaries of a closed-loop run.

Every metric is defined once, by the accumulator kernel of :mod:`hydroservo.outcomes.summary`, which the
compiled loop runs online (so :func:`hydroservo.simulate_batch` needs no series) and which
:func:`metrics` replays over a result's series for another steady window.
"""

from __future__ import annotations

import math

import numpy as np

from .. import _validate as v
from ..errors import ParameterError, ParameterTypeError
from .summary import new_accumulator, replay, saturation_level, steady_start, to_dict

__all__ = ["tracking_metrics", "steady_mask", "DEFAULT_STEADY_WINDOW"]

#: Final window [s] of the steady-state metrics unless a run or call says otherwise.
DEFAULT_STEADY_WINDOW = 5.0


def steady_mask(result, steady_window: float) -> np.ndarray:
    """Boolean mask of the samples in the final ``steady_window`` seconds of the planned run
    (t >= duration − window + dt/2)."""
    return result.t >= result.duration - steady_window + 0.5 * result.dt


def tracking_metrics(result, steady_window: float | None = None) -> dict:
    """Tracking and control metrics of a :class:`~hydroservo.SimulationResult` (the numbers of
    :func:`hydroservo.metrics`, without the verdict's warnings).

    Parameters
    ----------
    result : SimulationResult
    steady_window : float, optional
        Length of the final window [s] of the *planned* run over which the steady-state
        figures are taken; default: the window the run was simulated with (5 s).

    Returns
    -------
    dict
        ``max_abs_error`` [m], ``steady_max_abs_error`` [m] (max |e| over the final window),
        ``rms_error`` [m], ``final_abs_error`` [m] (|e| at the last sample),
        ``max_abs_u`` [V], ``u_saturated_fraction`` (share of samples at the plant's ±u_max),
        ``u_total_variation_per_s`` [V/s] (chattering index: Σ|Δu| / T),
        ``steady_u_total_variation_per_s`` (the same over the final window),
        ``chattering_amplitude`` [m] (half the peak-to-peak of e over the final window),
        ``peak_error`` [m] and ``t_peak`` [s] (signed e where |e| is largest, and when),
        ``theta_hat_final``, ``theta1_hat_min``, ``theta1_hat_at_floor`` (θ̂1 reached its
        lower bound: the adaptation is pinned) and ``theta1_hat_floor_fraction`` (share of
        samples there), all None without θ̂; ``observer_rms_error`` (x̂i − xi over the final
        window, or None; x̂4 estimates the whole unknown input d + θᵀΦ − θ̂ᵀΦ̂ of its model, so
        its error against d also holds the parameter mismatch; the one figure read from the
        series, so for a decimated run that of its kept samples), ``status``, ``t_stop``,
        and ``completed``. A run that stopped before the final window has None as its steady
        figures.
    """
    if not hasattr(result, "summary") or not hasattr(result, "t") or not hasattr(result, "status"):
        raise ParameterTypeError("result", result, "a hydroservo.SimulationResult (from simulate or a batch)")
    own = getattr(result, "steady_window", None)
    if steady_window is not None:
        window = v.positive("steady_window", steady_window)
    else:
        window = DEFAULT_STEADY_WINDOW if own is None else own
    if result.t.size == 0:
        return {"status": str(result.status), "t_stop": result.t_stop, "completed": False}
    has_theta = result.theta_hat is not None
    if result.summary is not None and own is not None and math.isclose(window, own):
        acc = result.summary
    else:
        if result.log_every != 1:
            raise ParameterError("steady_window", steady_window,
                                 f"the run's own window ({own} s): its series are decimated, so other windows "
                                 "cannot be recomputed")
        acc = new_accumulator()
        n_planned = int(round(result.duration / result.dt)) + 1
        floor = -np.inf if not has_theta else result.controller.theta_min[0] + 1e-12 * max(
            1.0, abs(result.controller.theta_min[0]))
        replay(acc, np.ascontiguousarray(result.error), np.ascontiguousarray(result.u),
               np.ascontiguousarray(result.theta_hat) if has_theta else np.zeros((0, 3)),
               steady_start(n_planned, result.dt, window), saturation_level(result.plant.u_max), floor)
    out = to_dict(acc, result.dt, window, has_theta, float(result.t[0]))
    out["observer_rms_error"] = None
    if result.x_hat is not None:
        steady = steady_mask(result, window)
        if steady.any():
            err = result.x_hat[steady] - result.x_ob[steady]
            out["observer_rms_error"] = [float(x) for x in np.sqrt(np.mean(err**2, axis=0))]
    out.update(status=str(result.status), t_stop=float(result.t_stop), completed=bool(result.ok))
    return out
