"""Desired trajectories x1d with their first three derivatives (Section 4, Assumption 4).

Every reference evaluates to an array of shape (n, 4): (x1d, ẋ1d, ẍ1d, x⃛1d) at the given
times. The analytic ones are numba kernels; a user can pass any callable, or samples
(t, x) that are smoothed by a quintic smoothing spline and differentiated analytically.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np
from numba import njit

from . import _validate as v
from .errors import ParameterError, ParameterTypeError

__all__ = ["Sine", "PointToPoint", "CallableReference", "SampledReference", "reference", "REFERENCE_NAMES"]


@njit(cache=True)
def sine_kernel(t, amplitude, omega, rate):
    """``a·sin(ωt)·(1 − e^(−rate·t))`` and its derivatives (Section 4.1, cases 1-2)."""
    out = np.empty((t.shape[0], 4))
    for i in range(t.shape[0]):
        s, c = math.sin(omega * t[i]), math.cos(omega * t[i])
        e = math.exp(-rate * t[i])
        g, g1, g2, g3 = 1.0 - e, rate * e, -rate**2 * e, rate**3 * e
        out[i, 0] = amplitude * s * g
        out[i, 1] = amplitude * (omega * c * g + s * g1)
        out[i, 2] = amplitude * (-omega**2 * s * g + 2.0 * omega * c * g1 + s * g2)
        out[i, 3] = amplitude * (-omega**3 * c * g - 3.0 * omega**2 * s * g1 + 3.0 * omega * c * g2 + s * g3)
    return out


@njit(cache=True)
def blend7(tau):
    """7th-order rest-to-rest blend 35τ⁴ − 84τ⁵ + 70τ⁶ − 20τ⁷ on [0, 1] and 3 derivatives.

    Value, velocity, acceleration and jerk are 0 at τ = 0 and at τ = 1 (except value = 1),
    so the trajectory is C³ as Assumption 4 asks.
    """
    if tau <= 0.0:
        return 0.0, 0.0, 0.0, 0.0
    if tau >= 1.0:
        return 1.0, 0.0, 0.0, 0.0
    t2 = tau * tau
    t3 = t2 * tau
    t4 = t3 * tau
    b0 = t4 * (35.0 - 84.0 * tau + 70.0 * t2 - 20.0 * t3)
    b1 = t3 * (140.0 - 420.0 * tau + 420.0 * t2 - 140.0 * t3)
    b2 = t2 * (420.0 - 1680.0 * tau + 2100.0 * t2 - 840.0 * t3)
    b3 = tau * (840.0 - 5040.0 * tau + 8400.0 * t2 - 4200.0 * t3)
    return b0, b1, b2, b3


@njit(cache=True)
def p2p_kernel(t, start, starts, targets, move_time):
    """Sum of rest-to-rest moves: from the previous level to ``targets[j]`` from ``starts[j]``."""
    out = np.zeros((t.shape[0], 4))
    for i in range(t.shape[0]):
        prev = start
        out[i, 0] = start
        for j in range(starts.shape[0]):
            b0, b1, b2, b3 = blend7((t[i] - starts[j]) / move_time)
            h = targets[j] - prev
            out[i, 0] += h * b0
            out[i, 1] += h * b1 / move_time
            out[i, 2] += h * b2 / move_time**2
            out[i, 3] += h * b3 / move_time**3
            prev = targets[j]
    return out


@dataclass(frozen=True)
class Sine:
    """``amplitude·sin(omega·t)·(1 − e^(−rate·t))`` [m] (Section 4.1)."""

    amplitude: float = 0.5
    omega: float = math.pi
    rate: float = 0.05
    name: str = "sine"
    default_duration: float = 20.0

    def __post_init__(self):
        object.__setattr__(self, "amplitude", v.real("Sine.amplitude", self.amplitude))
        object.__setattr__(self, "omega", v.positive("Sine.omega", self.omega))
        object.__setattr__(self, "rate", v.nonnegative("Sine.rate", self.rate))

    def evaluate(self, t) -> np.ndarray:
        """(x1d, ẋ1d, ẍ1d, x⃛1d) at times ``t``, shape (n, 4)."""
        return sine_kernel(np.asarray(t, dtype=float), self.amplitude, self.omega, self.rate)


@dataclass(frozen=True)
class PointToPoint:
    """Rest-to-rest moves with the C³ blend of :func:`blend7` (Section 4.2; the paper does
    not define its curve).

    Parameters
    ----------
    waypoints : sequence of (t_start, target)
        Each move starts at ``t_start`` [s] and reaches ``target`` [m] ``move_time`` later.
    move_time : float
        Duration of each move [s].
    start : float
        Initial level [m].
    """

    waypoints: tuple = ((1.0, 0.5), (8.0, 0.0))
    move_time: float = 2.0
    start: float = 0.0
    name: str = "p2p"
    default_duration: float = 15.0

    def __post_init__(self):
        mt = v.positive("PointToPoint.move_time", self.move_time)
        object.__setattr__(self, "move_time", mt)
        object.__setattr__(self, "start", v.real("PointToPoint.start", self.start))
        try:
            wp = tuple((float(a), float(b)) for a, b in self.waypoints)
        except (TypeError, ValueError):
            raise ParameterTypeError("PointToPoint.waypoints", self.waypoints, "a sequence of (t_start, target) pairs") from None
        if not wp or not all(math.isfinite(a) and math.isfinite(b) for a, b in wp):
            raise ParameterError("PointToPoint.waypoints", self.waypoints, "at least one pair of finite numbers")
        for (t0, _), (t1, _) in zip(wp, wp[1:]):
            if t1 < t0 + mt:
                raise ParameterError("PointToPoint.waypoints", self.waypoints,
                                     f"moves that do not overlap: each start >= previous start + move_time ({mt} s)")
        object.__setattr__(self, "waypoints", wp)

    def evaluate(self, t) -> np.ndarray:
        starts = np.array([w[0] for w in self.waypoints])
        targets = np.array([w[1] for w in self.waypoints])
        return p2p_kernel(np.asarray(t, dtype=float), self.start, starts, targets, self.move_time)


@dataclass(frozen=True)
class CallableReference:
    """Any user function ``f(t) -> (x, ẋ, ẍ, x⃛)``, called on an array of times (or, if
    that fails, once per sample)."""

    func: Callable
    name: str = "callable"
    default_duration: float = 20.0

    def __post_init__(self):
        if not callable(self.func):
            raise ParameterTypeError("reference", self.func, "a callable returning (x, ẋ, ẍ, x⃛)")

    def evaluate(self, t) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        try:
            out = np.column_stack([np.broadcast_to(np.asarray(c, dtype=float), t.shape) for c in self.func(t)])
        except Exception:
            out = np.array([[float(c) for c in self.func(float(ti))] for ti in t])
        if out.shape != (t.size, 4):
            raise ParameterError("reference", f"output of shape {out.shape}", "a callable returning 4 values (x, ẋ, ẍ, x⃛)")
        return out


@dataclass(frozen=True)
class SampledReference:
    """A reference given as samples (t, x), e.g. from a CSV file.

    The samples are fitted by a quintic smoothing spline (``scipy.interpolate.UnivariateSpline``
    with k = 5), whose first three derivatives are continuous, and differentiated analytically.

    Parameters
    ----------
    t, x : array_like
        Strictly increasing times [s] and positions [m].
    smoothing : float, optional
        The spline's ``s`` (sum of squared residuals allowed). ``None`` estimates the noise
        level σ from third differences (for white noise var(Δ³x) = 20σ²) and uses n·σ².
    """

    t: np.ndarray
    x: np.ndarray
    smoothing: float | None = None
    name: str = "csv"

    def __post_init__(self):
        t = np.asarray(self.t, dtype=float)
        x = np.asarray(self.x, dtype=float)
        if t.ndim != 1 or x.shape != t.shape or t.size < 6:
            raise ParameterError("reference samples", (t.shape, x.shape), "two 1-D arrays of equal length >= 6")
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(x))):
            raise ParameterError("reference samples", "contain NaN/inf", "finite values only")
        if np.any(np.diff(t) <= 0):
            raise ParameterError("reference samples t", "not strictly increasing", "strictly increasing times")
        if self.smoothing is not None:
            v.nonnegative("SampledReference.smoothing", self.smoothing)
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "x", x)

    @property
    def default_duration(self) -> float:
        return float(self.t[-1] - self.t[0])

    @property
    def smoothing_used(self) -> float:
        if self.smoothing is not None:
            return float(self.smoothing)
        d3 = np.diff(self.x, 3)
        sigma = 1.4826 * np.median(np.abs(d3 - np.median(d3))) / math.sqrt(20.0)
        return float(self.x.size * sigma**2)

    def evaluate(self, t) -> np.ndarray:
        from scipy.interpolate import UnivariateSpline

        t = np.asarray(t, dtype=float)
        lo, hi = self.t[0], self.t[-1]
        if t.size and (t.min() < lo - 1e-12 or t.max() > hi + 1e-9):
            raise ParameterError("duration", float(t.max() - lo), f"within the reference samples' span [{lo}, {hi}] s")
        spline = UnivariateSpline(self.t, self.x, k=5, s=self.smoothing_used)
        return np.column_stack([spline(t, nu=i) for i in range(4)])

    @classmethod
    def from_csv(cls, path, smoothing: float | None = None) -> "SampledReference":
        """Read two columns (t, x) from a CSV file; lines starting with ``#`` are comments and a
        non-numeric first (non-comment) row is a header."""
        import csv

        rows = []
        header_seen = False
        with open(path, newline="") as fh:
            for i, row in enumerate(csv.reader(fh)):
                if not row or row[0].strip().startswith("#"):
                    continue
                try:
                    rows.append((float(row[0]), float(row[1])))
                except (ValueError, IndexError):
                    if not rows and not header_seen:
                        header_seen = True
                        continue  # header: the first row that is not blank or a comment
                    raise ParameterError(f"{path}: line {i + 1}", row, "two numeric columns t, x") from None
        if not rows:
            raise ParameterError(str(path), "no data rows", "a CSV with two numeric columns t, x")
        data = np.array(rows)
        return cls(data[:, 0] - data[0, 0], data[:, 1], smoothing)


#: Named references of the paper's Section 4.
REFERENCE_NAMES = ("sine1", "sine2", "p2p")


def reference(name: str, **kwargs):
    """A named reference of Section 4: ``"sine1"`` (π rad/s), ``"sine2"`` (0.5π rad/s) or
    ``"p2p"`` (point-to-point). Keyword arguments override the reference's fields."""
    if name in ("sine1", "sine2"):
        v.check_fields("Sine", Sine, kwargs)
    elif name == "p2p":
        v.check_fields("PointToPoint", PointToPoint, kwargs)
    if name == "sine1":
        return Sine(**{"omega": math.pi, "name": "sine1", **kwargs})
    if name == "sine2":
        return Sine(**{"omega": 0.5 * math.pi, "name": "sine2", **kwargs})
    if name == "p2p":
        return PointToPoint(**{"name": "p2p", **kwargs})
    raise ParameterError("reference", name, f"one of {', '.join(REFERENCE_NAMES)}")
