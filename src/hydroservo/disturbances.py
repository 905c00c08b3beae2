"""External inputs of the plant: the load force L(t) and the flow error Q_E(t) of eqs. (1)-(2).

The paper specifies its disturbance as the lumped term d(t) = 2 sin t of eq. (6). Eq. (7)
maps physical inputs onto d; the map is inverted exactly by putting d on the flow error,
``Q_E = d · m V_t / (4 A β_e)`` with L = 0 (docs/interpretation.md, "Disturbance").
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from .errors import ParameterError, ParameterTypeError

__all__ = ["Disturbance", "paper_disturbance", "PAPER_DISTURBANCE"]


def paper_disturbance(t):
    """d(t) = 2 sin t, the lumped disturbance of Section 4 [m/s³]."""
    return 2.0 * np.sin(t)


def evaluate_signal(name: str, func: Callable, t: np.ndarray) -> np.ndarray:
    """Evaluate a user function of time on ``t`` (vectorised if it can be), checked finite."""
    if not callable(func):
        raise ParameterTypeError(name, func, "a callable of time t [s]")
    try:
        out = np.broadcast_to(np.asarray(func(t), dtype=float), t.shape).copy()
    except Exception:
        out = np.array([float(func(float(ti))) for ti in t])
    if not np.all(np.isfinite(out)):
        bad = float(t[np.argmax(~np.isfinite(out))])
        raise ParameterError(name, f"non-finite value at t = {bad}", "finite values at every time")
    return out


@dataclass(frozen=True)
class Disturbance:
    """Inputs that act on the plant besides the valve.

    Parameters
    ----------
    lumped : callable, optional
        d(t) of eq. (6) [m/s³], realised as the flow error ``d·mV_t/(4Aβ_e)`` (eq. 7).
    force : callable, optional
        External force L(t) [N] of eq. (1).
    flow_error : callable, optional
        Flow error Q_E(t) [m³/s] of eq. (2); added to the one from ``lumped``.
    """

    lumped: Callable | None = None
    force: Callable | None = None
    flow_error: Callable | None = None

    def grids(self, plant, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """L(t) and Q_E(t) on the times ``t``."""
        force = np.zeros_like(t) if self.force is None else evaluate_signal("disturbance.force", self.force, t)
        flow = np.zeros_like(t) if self.flow_error is None else evaluate_signal(
            "disturbance.flow_error", self.flow_error, t)
        if self.lumped is not None:
            flow = flow + plant.flow_per_lumped_disturbance * evaluate_signal("disturbance.lumped", self.lumped, t)
        return force, flow


PAPER_DISTURBANCE = Disturbance(lumped=paper_disturbance)


def as_disturbance(value) -> Disturbance:
    """``"paper"`` → d = 2 sin t; ``None`` → none; a callable → lumped d(t); or a Disturbance."""
    if value is None:
        return Disturbance()
    if isinstance(value, str):
        if value == "paper":
            return PAPER_DISTURBANCE
        raise ParameterError("disturbance", value, "'paper', None, a callable d(t) or a Disturbance")
    if isinstance(value, Disturbance):
        return value
    if callable(value):
        return Disturbance(lumped=value)
    raise ParameterTypeError("disturbance", value, "'paper', None, a callable d(t) or a Disturbance")


