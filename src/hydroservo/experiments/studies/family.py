"""The reference family of issue 12, item 5, on the nominal plant: sines from rest (no ramp,
1 mm to a quarter of the stroke, 0.05-2 Hz), point-to-point moves of other sizes, a chirp, a
multisine and a sampled (CSV-like) reference, for every default controller.

A reference the plant cannot follow (:func:`hydroservo.feasibility`: velocity beyond the valve's
flow, force beyond Ps·A or travel beyond the stroke) is kept apart: it is run and reported, but
no controller is blamed for it. ``tests/test_reference_family.py`` asserts the issue's bar on
this same list; the report's table (:func:`run_family`) is generated from the same runs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ... import registry
from ...plants.cylinder import PlantParams
from ...signals.references import MultiSine, PointToPoint, Sine
from ...signals.sampled import SampledReference
from ...simulation.settings import RunSettings
from ..scenario import Scenario, run_scenarios

__all__ = ["DURATION", "WINDOW", "BAR", "CONTROLLERS", "family", "FamilyRun", "run_family", "sine_from_rest", "move",
           "chirp", "sampled_sine"]

DURATION, WINDOW = 8.0, 3.0
#: The issue's accuracy bar for FOFA and LOFC: final-window max |e| [m].
BAR = 1e-5
CONTROLLERS = ("fofa", "lofc", "pid", "pidff")
AMPLITUDES = (0.001, 0.01, 0.05, 0.15, 0.3)  # [m]; a quarter of the paper's 1.2 m stroke is 0.3 m
FREQUENCIES = (0.05, 0.5, 2.0)  # [Hz]
MOVES = (0.002, 0.02, 0.1, 0.3)  # [m]


def sine_from_rest(amplitude: float, hz: float, duration: float = DURATION) -> Sine:
    """``amplitude·sin(2π·hz·t)`` from t = 0, with no ramp (ẋ_d(0) = amplitude·ω)."""
    name = f"sine from rest {amplitude:g} m {hz:g} Hz"
    return Sine(amplitude, 2 * math.pi * hz, rate=math.inf, name=name, default_duration=duration)


def move(height: float, back_at: float = 4.0, duration: float = DURATION) -> PointToPoint:
    """A point-to-point move to ``height`` at 1 s and back to 0 at ``back_at``."""
    return PointToPoint(waypoints=((1.0, height), (back_at, 0.0)), name=f"p2p {height:g} m", default_duration=duration)


def _fade(t: np.ndarray) -> np.ndarray:
    """The quintic fade-in 10s³ − 15s⁴ + 6s⁵ over the first second (s = min(t, 1))."""
    s = np.minimum(t, 1.0)
    return s ** 3 * (10 - 15 * s + 6 * s ** 2)


def sampled_sine(amplitude: float = 0.02, hz: float = 0.3, duration: float = DURATION) -> SampledReference:
    """A sine given as 2 ms samples, faded in over 1 s (the path of ``--reference-csv``)."""
    t = np.arange(0.0, duration + 1e-9, 2e-3)
    return SampledReference(t, amplitude * _fade(t) * np.sin(2 * math.pi * hz * t),
                            name=f"samples {amplitude:g} m {hz:g} Hz")


def chirp(amplitude: float = 0.01, f0: float = 0.1, f1: float = 2.0, duration: float = DURATION) -> SampledReference:
    """A linear chirp f0 → f1 over ``duration``, faded in over 1 s, given as 1 ms samples (its
    derivatives come from the smoothing spline, as a CSV reference's do)."""
    t = np.arange(0.0, duration + 1e-9, 1e-3)
    phase = 2 * math.pi * (f0 * t + 0.5 * (f1 - f0) * t * t / duration)
    return SampledReference(t, amplitude * _fade(t) * np.sin(phase), name=f"chirp {amplitude:g} m {f0:g}-{f1:g} Hz")


def family() -> dict:
    """{name: reference} of the family, in the order of the report's table."""
    refs = [sine_from_rest(a, f) for a in AMPLITUDES for f in FREQUENCIES] + [move(h) for h in MOVES]
    refs += [MultiSine(name="multisine", default_duration=DURATION), chirp(), sampled_sine()]
    return {r.name: r for r in refs}


@dataclass(frozen=True)
class FamilyRun:
    """One controller on one reference of the family."""

    reference: str
    controller: str
    feasible: bool
    limit: str  # the first limit an infeasible reference breaks ("" if feasible)
    status: str
    t_stop: float
    steady_max_abs_error: float


def run_family(plant: PlantParams | None = None, controllers=CONTROLLERS, made: dict | None = None,
               nominal: PlantParams | None = None, refs: dict | None = None) -> list[FamilyRun]:
    """Every reference of :func:`family` with every default controller on ``plant`` (default:
    the paper's), noise-free, :data:`DURATION` s, the final :data:`WINDOW` s judged.

    ``made``: {controller name: controller} to run instead of the class defaults (a
    configuration file's); ``nominal``: the plant they were designed for (default: ``plant``);
    ``refs``: {name: reference} to run instead of :func:`family`."""
    plant = PlantParams() if plant is None else plant
    refs = family() if refs is None else refs
    settings = RunSettings(duration=DURATION, steady_window=WINDOW)
    make = (lambda c: made[c]) if made is not None else (lambda c: registry.controller_entry(c).cls())
    scen = [Scenario(plant, make(c), ref, settings, 0, nominal=nominal, label=name, tags={"controller": c})
            for c in controllers for name, ref in refs.items()]
    feas = {}
    for sc in scen[:len(refs)]:  # the same plant, reference and settings for every controller
        f = sc.feasibility()  # the rule every study shares
        feas[sc.label] = (bool(f.feasible), f.limits[0] if f.limits else "")
    out = []
    for sc, o in zip(scen, run_scenarios(scen, on_error="record")):
        err = o.metrics.get("steady_max_abs_error")
        out.append(FamilyRun(sc.label, sc.tags["controller"], *feas[sc.label], str(o.status), float(o.t_stop),
                             float(err) if err is not None and o.ok else math.nan))
    return out
