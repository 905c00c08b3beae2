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
from ...analysis.feasibility import feasibility
from ...plants.cylinder import PlantParams
from ...signals.references import MultiSine, PointToPoint, Sine
from ...signals.sampled import SampledReference
from ...simulation.settings import RunSettings
from ..scenario import Scenario, run_scenarios

__all__ = ["DURATION", "WINDOW", "BAR", "CONTROLLERS", "family", "FamilyRun", "run_family"]

DURATION, WINDOW = 8.0, 3.0
#: The issue's accuracy bar for FOFA and LOFC: final-window max |e| [m].
BAR = 1e-5
CONTROLLERS = ("fofa", "lofc", "pid", "pidff")
AMPLITUDES = (0.001, 0.01, 0.05, 0.15, 0.3)  # [m]; a quarter of the paper's 1.2 m stroke is 0.3 m
FREQUENCIES = (0.05, 0.5, 2.0)  # [Hz]
MOVES = (0.002, 0.02, 0.1, 0.3)  # [m]


def _sampled_sine(amplitude: float = 0.02, hz: float = 0.3) -> SampledReference:
    """A sine given as 2 ms samples, faded in over 1 s (the path of ``--reference-csv``)."""
    t = np.arange(0.0, DURATION + 1e-9, 2e-3)
    s = np.minimum(t, 1.0)
    fade = s ** 3 * (10 - 15 * s + 6 * s ** 2)
    return SampledReference(t, amplitude * fade * np.sin(2 * math.pi * hz * t), name=f"samples {amplitude:g} m {hz:g} Hz")


def _chirp(amplitude: float = 0.01, f0: float = 0.1, f1: float = 2.0) -> SampledReference:
    t = np.arange(0.0, DURATION + 1e-9, 1e-3)
    s = np.minimum(t, 1.0)
    fade = s ** 3 * (10 - 15 * s + 6 * s ** 2)
    phase = 2 * math.pi * (f0 * t + 0.5 * (f1 - f0) * t * t / DURATION)
    return SampledReference(t, amplitude * fade * np.sin(phase), name=f"chirp {amplitude:g} m {f0:g}-{f1:g} Hz")


def family() -> dict:
    """{name: reference} of the family, in the order of the report's table."""
    out = {}
    for a in AMPLITUDES:
        for f in FREQUENCIES:
            name = f"sine from rest {a:g} m {f:g} Hz"
            out[name] = Sine(a, 2 * math.pi * f, rate=math.inf, name=name, default_duration=DURATION)
    for h in MOVES:
        out[f"p2p {h:g} m"] = PointToPoint(waypoints=((1.0, h), (4.0, 0.0)), name=f"p2p {h:g} m",
                                           default_duration=DURATION)
    out["multisine"] = MultiSine(name="multisine", default_duration=DURATION)
    chirp = _chirp()
    out[chirp.name] = chirp
    samples = _sampled_sine()
    out[samples.name] = samples
    return out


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


def run_family(plant: PlantParams | None = None, controllers=CONTROLLERS) -> list[FamilyRun]:
    """Every reference of :func:`family` with every default controller on ``plant`` (default:
    the paper's), noise-free, :data:`DURATION` s, the final :data:`WINDOW` s judged."""
    plant = PlantParams() if plant is None else plant
    refs = family()
    settings = RunSettings(duration=DURATION, steady_window=WINDOW)
    feas = {}
    for name, ref in refs.items():
        f = feasibility(plant, ref, DURATION)
        broken = [c.name for c in f.checks if not c.met]
        feas[name] = (bool(f.feasible), broken[0] if broken else "")
    scen = [Scenario(plant, registry.controller_entry(c).cls(), ref, settings, 0, label=name, tags={"controller": c})
            for c in controllers for name, ref in refs.items()]
    out = []
    for sc, o in zip(scen, run_scenarios(scen, on_error="record")):
        err = o.metrics.get("steady_max_abs_error")
        out.append(FamilyRun(sc.label, sc.tags["controller"], *feas[sc.label], str(o.status), float(o.t_stop),
                             float(err) if err is not None and o.ok else math.nan))
    return out
