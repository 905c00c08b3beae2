"""External inputs of the plant: the load force L(t) and the flow error Q_E(t) of eqs. (1)-(2).

The paper specifies its disturbance as the lumped term d(t) = 2 sin t of eq. (6). Eq. (7)
maps physical inputs onto d; the map is inverted exactly by putting d on the flow error,
``Q_E = d · m V_t / (4 A β_e)`` with L = 0 (docs/interpretation.md, "Disturbance").

Every input is tabulated on the RK4 stage grid before the compiled loop runs (the loop reads
tables). A sinusoidal lumped disturbance (:class:`SineDisturbance`, the paper's) is tabulated
once as its unit sine and shared, scaled, by the runs that differ only in amplitude; the table
is remembered across calls (:func:`hydroservo.simulation.inputs.tables`).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Callable

import numpy as np

from .. import _validate as v
from ..errors import ParameterError, ParameterTypeError

__all__ = ["Disturbance", "SineDisturbance", "paper_disturbance", "PAPER_DISTURBANCE"]


@dataclass(frozen=True)
class SineDisturbance:
    """A lumped disturbance ``d(t) = amplitude·sin(omega·t + phase)`` [m/s³]; callable."""

    amplitude: float = 2.0
    omega: float = 1.0
    phase: float = 0.0

    def __post_init__(self):
        object.__setattr__(self, "amplitude", v.real("SineDisturbance.amplitude", self.amplitude))
        object.__setattr__(self, "omega", v.real("SineDisturbance.omega", self.omega))
        object.__setattr__(self, "phase", v.real("SineDisturbance.phase", self.phase))

    def __call__(self, t):
        return self.amplitude * np.sin(self.omega * np.asarray(t, dtype=float) + self.phase)

    @functools.cached_property
    def unit(self) -> "SineDisturbance":
        """The sine of amplitude 1 with this one's frequency and phase (the loop's shared table;
        made once per instance: the fields are frozen)."""
        return SineDisturbance(1.0, self.omega, self.phase)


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


_EMPTY = np.zeros(0)


@dataclass(frozen=True)
class Disturbance:
    """Inputs that act on the plant besides the valve.

    Parameters
    ----------
    lumped : callable, optional
        d(t) of eq. (6) [m/s³], realised as the flow error ``d·mV_t/(4Aβ_e)`` (eq. 7).
        A :class:`SineDisturbance` is tabulated as its unit sine, shared by the runs and calls
        that use it.
    force : callable, optional
        External force L(t) [N] of eq. (1).
    flow_error : callable, optional
        Flow error Q_E(t) [m³/s] of eq. (2); added to the one from ``lumped``.
    """

    lumped: Callable | None = None
    force: Callable | None = None
    flow_error: Callable | None = None

    @property
    def is_zero(self) -> bool:
        return self.lumped is None and self.force is None and self.flow_error is None

    def grids(self, plant, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """L(t) and Q_E(t) on the times ``t`` (every part, the analytic sine included)."""
        force = np.zeros_like(t) if self.force is None else evaluate_signal("disturbance.force", self.force, t)
        flow = np.zeros_like(t) if self.flow_error is None else evaluate_signal(
            "disturbance.flow_error", self.flow_error, t)
        if self.lumped is not None:
            flow = flow + plant.flow_per_lumped_disturbance * evaluate_signal("disturbance.lumped", self.lumped, t)
        return force, flow

    def kernel_tables(self, plant):
        """How the loop reads L(t) and Q_E(t): for each, None (zero) or ``(key, table, scale)``,
        the input being ``scale·table(t)`` with ``table(t_grid)`` evaluated once per distinct
        ``key`` in a call and shared by every run that has that key (the fourth entry names the
        input in error messages) (the paper's d = 2 sin t
        is one unit-sine table for a whole batch, scaled per plant by eq. 7)."""
        force = None if self.force is None else (("callable", id(self.force)), self.force, 1.0, "disturbance.force")
        flow_parts = []
        if self.lumped is not None:
            per = plant.flow_per_lumped_disturbance
            if isinstance(self.lumped, SineDisturbance):
                sine = self.lumped
                flow_parts.append((("sine", sine.omega, sine.phase), sine.unit, sine.amplitude * per,
                                   "disturbance.lumped"))
            else:
                flow_parts.append((("callable", id(self.lumped)), self.lumped, per, "disturbance.lumped"))
        if self.flow_error is not None:
            flow_parts.append((("callable", id(self.flow_error)), self.flow_error, 1.0, "disturbance.flow_error"))
        if not flow_parts:
            flow = None
        elif len(flow_parts) == 1:
            flow = flow_parts[0]
        else:  # several flow sources: one table of their sum, for this run alone
            def total(t, parts=tuple(flow_parts)):
                return sum(scale * evaluate_signal(name, f, t) for _, f, scale, name in parts)
            flow = (("sum", id(self), id(plant)), total, 1.0, "disturbance")
        return force, flow


PAPER_DISTURBANCE = Disturbance(lumped=SineDisturbance(2.0, 1.0, 0.0))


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
