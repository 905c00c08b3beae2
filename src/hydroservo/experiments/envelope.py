"""The robustness envelope: the plants, noise levels, timings and initial errors over which a
controller's defaults must hold (issue "A comparison that holds off the nominal plant").

One definition, used by the tests, the tuner, the sweeps and the report. A point of the
envelope fixes every factor; :func:`evaluate` runs a controller on a list of points through
:func:`hydroservo.simulate_batch` (grouped by sampling period, which a batch shares).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field

import numpy as np

from .. import _validate as v
from ..analysis.feasibility import Feasibility, run_feasibility
from ..simulation.settings import RunSettings
from .scenario import Scenario, metric_arrays, run_scenarios
from ..errors import ParameterError
from ..plants.cylinder import PlantParams
from ..signals.references import REFERENCE_NAMES, reference

__all__ = ["Factor", "ENVELOPE", "ENVELOPE_RELATIVE", "B_ABSOLUTE", "B_RELATIVE", "relative_form", "EnvelopePoint",
           "corners", "sample", "thinned", "evaluate", "EnvelopeResult",
           "nominal_point"]


@dataclass(frozen=True)
class Factor:
    """One dimension of the envelope.

    ``kind`` says how ``low``/``high`` read: ``"factor"`` multiplies the nominal plant's value,
    ``"absolute"`` is the value itself, ``"choice"`` picks from ``values``.
    """

    name: str  # dotted config key: plant.*, simulation.*
    kind: str
    low: float = 0.0
    high: float = 0.0
    values: tuple = ()
    unit: str = ""
    doc: str = ""
    log: bool = False  # sample log-uniformly (factor kinds with low > 0)

    def at(self, u: float):
        """The factor's value at the unit coordinate ``u`` ∈ [0, 1] (0: low, 1: high)."""
        if self.kind == "choice":
            return self.values[min(int(u * len(self.values)), len(self.values) - 1)]
        if self.log and self.low > 0:
            return float(self.low * (self.high / self.low) ** u)
        return float(self.low + (self.high - self.low) * u)

    @property
    def extremes(self) -> tuple:
        return (self.values[0], self.values[-1]) if self.kind == "choice" else (self.low, self.high)


#: The envelope. The true plant varies; every controller keeps its own nominal design values
#: (e.g. its Ps), as a controller built from the data sheet would.
ENVELOPE: tuple[Factor, ...] = (
    Factor("plant.m", "factor", 0.5, 2.0, unit="×", doc="load mass", log=True),
    Factor("plant.kt", "factor", 0.5, 2.0, unit="×", doc="valve flow gain", log=True),
    Factor("plant.beta_e", "factor", 0.5, 2.0, unit="×", doc="bulk modulus", log=True),
    Factor("plant.B", "absolute", 0.0, 500.0, unit="N·s/m", doc="viscous friction"),
    Factor("plant.Ct", "factor", 0.0, 5.0, unit="×", doc="internal leakage"),
    Factor("plant.Ps", "factor", 0.8, 1.2, unit="×", doc="true supply pressure (controllers keep their nominal Ps)"),
    Factor("simulation.noise_std", "absolute", 0.0, 1e-5, unit="m", doc="position measurement noise σ_y"),
    Factor("simulation.dt", "absolute", 1e-4, 1e-3, unit="s", doc="sampling period Ts"),
    Factor("simulation.delay_samples", "choice", values=(0, 1), doc="computation delay [samples]"),
    Factor("simulation.x0_offset", "absolute", -0.05, 0.05, unit="m", doc="initial position offset y(0) − x_d(0)"),
)
#: Viscous friction as the shipped :data:`ENVELOPE` has it: absolute, 0-500 N·s/m (the robustness
#: and fairness studies read it so; on the paper's plant, B = 100, it is B × 0-5).
B_ABSOLUTE = next(f for f in ENVELOPE if f.name == "plant.B")


def relative_form(factor: Factor) -> Factor:
    """``factor`` with a ``plant.*`` absolute range made relative to the paper plant's value
    (``plant.B``: :data:`B_RELATIVE`); other factors as they are."""
    if not factor.name.startswith("plant.") or factor.kind != "absolute":
        return factor
    base = getattr(PlantParams(), factor.name.split(".", 1)[1])
    return Factor(factor.name, "factor", factor.low / base, factor.high / base, unit="×",
                  doc=f"{factor.doc} (relative to the base plant's)", log=factor.log)


#: The envelope with every plant factor relative to the base plant (B as :data:`B_RELATIVE`):
#: what an envelope around a plant other than the paper's uses (``Objective.build(plant=...)``,
#: ``hydroservo tune --config``). On the paper's plant its points are those of :data:`ENVELOPE`.
ENVELOPE_RELATIVE: tuple[Factor, ...] = tuple(relative_form(f) for f in ENVELOPE)
#: The relative form of B: × 0-5 of the base plant's B (on the paper's plant the same values as
#: :data:`B_ABSOLUTE`, up to rounding).
B_RELATIVE = relative_form(B_ABSOLUTE)
#: Cases of the envelope: all three of the paper.
CASES = REFERENCE_NAMES


@dataclass(frozen=True)
class EnvelopePoint:
    """One point of the envelope: factor values by name, a case and a noise seed.

    ``case`` is a named reference (``"sine2"``, :func:`hydroservo.reference`) or a reference object
    (``hs.Sine(rate=math.inf)``, ``hs.PointToPoint(...)``, a sampled reference...): design and
    held-out sets use references the paper never named."""

    values: dict = field(hash=False)
    case: object = "sine2"
    seed: int = 0
    #: The factor definitions the values are read with (:data:`ENVELOPE` or :data:`ENVELOPE_RELATIVE`).
    factors: tuple = field(default=ENVELOPE, hash=False, compare=False, repr=False)

    def plant(self, nominal: PlantParams | None = None) -> PlantParams:
        """The point's plant: ``nominal`` (default ``PlantParams()``) with each plant factor applied
        (a ``"factor"`` kind multiplies the nominal's value, an ``"absolute"`` one replaces it)."""
        nominal = PlantParams() if nominal is None else nominal
        changes = {}
        for f in self.factors:
            if f.name.startswith("plant."):
                key = f.name.split(".", 1)[1]
                val = self.values[f.name]
                changes[key] = getattr(nominal, key) * val if f.kind == "factor" else val
        return nominal.replace(**changes)

    @property
    def dt(self) -> float:
        return float(self.values["simulation.dt"])

    @property
    def noise_std(self) -> float:
        return float(self.values["simulation.noise_std"])

    @property
    def delay_samples(self) -> int:
        return int(self.values["simulation.delay_samples"])

    @property
    def x0_offset(self) -> float:
        return float(self.values["simulation.x0_offset"])

    def settings(self, duration: float | None = None, steady_window: float = RunSettings.steady_window
                 ) -> RunSettings:
        """The point's run settings (Ts, noise, delay, initial offset), over ``duration``
        (None: the case's own, rounded down to a whole number of samples)."""
        dur = self.reference().default_duration if duration is None else duration
        n = math.floor(dur / self.dt + 1e-9)
        return RunSettings(dt=self.dt, duration=n * self.dt, noise_std=self.noise_std,
                           delay_samples=self.delay_samples, x0_offset=self.x0_offset, steady_window=steady_window)

    def scenario(self, controller, *, nominal: PlantParams | None = None, duration: float | None = None,
                 steady_window: float = RunSettings.steady_window) -> Scenario:
        """The point as a :class:`~hydroservo.Scenario` for ``controller``."""
        return Scenario(self.plant(nominal), controller, self.reference(),
                        self.settings(duration, steady_window), self.seed, nominal=nominal, label=self.label())

    def feasibility(self, nominal: PlantParams | None = None, duration: float | None = None) -> Feasibility:
        """Whether the point's reference is within what the point's plant (relative to ``nominal``)
        can give at the point's Ts over ``duration``: :meth:`hydroservo.Scenario.feasibility` of
        the point, without a controller (the answer does not depend on one).

        Returns
        -------
        hydroservo.Feasibility
        """
        return run_feasibility(self.plant(nominal), self.reference(), self.settings(duration))

    def reference(self):
        """The point's reference: ``case`` itself, or the named reference it names."""
        return reference(self.case) if isinstance(self.case, str) else self.case

    @property
    def case_name(self) -> str:
        """The case's name: the named case, or the reference object's ``name``."""
        return self.case if isinstance(self.case, str) else str(getattr(self.case, "name", type(self.case).__name__))

    def label(self) -> str:
        parts = []
        nominal = nominal_values(self.factors)
        for f in self.factors:
            val = self.values[f.name]
            if val != nominal[f.name]:
                parts.append(f"{f.name.split('.', 1)[1]}={val:g}{'×' if f.kind == 'factor' else ''}")
        return f"{self.case_name}: " + (", ".join(parts) if parts else "nominal")


def nominal_values(envelope=ENVELOPE) -> dict:
    """Every factor at the nominal point (relative factors 1, absolute ones at the paper's values)."""
    out = {}
    for f in envelope:
        if f.kind == "factor":
            out[f.name] = 1.0
        elif f.name.startswith("plant."):
            out[f.name] = getattr(PlantParams(), f.name.split(".", 1)[1])
        elif f.name == "simulation.dt":
            out[f.name] = RunSettings.dt
        elif f.kind == "choice":
            out[f.name] = f.values[0]
        else:
            out[f.name] = 0.0
    return out


def nominal_point(case: str = "sine2", seed: int = 0, envelope=ENVELOPE, **changes) -> EnvelopePoint:
    """The nominal point, with some factors changed (by dotted name, e.g. ``**{"plant.m": 0.5}``),
    read with the factor definitions ``envelope``."""
    values = nominal_values(envelope)
    for key, val in changes.items():
        if key not in values:
            raise ParameterError("factor", key, f"one of {', '.join(values)}")
        values[key] = val
    return EnvelopePoint(values, case, seed, envelope)


def corners(names=None, cases=CASES, seed: int = 0, envelope=ENVELOPE) -> list[EnvelopePoint]:
    """Every corner over the factors ``names`` (default: all) of ``envelope``, the others nominal."""
    names = [f.name for f in envelope] if names is None else list(names)
    by_name = {f.name: f for f in envelope}
    unknown = [n for n in names if n not in by_name]
    if unknown:
        raise ParameterError("names", unknown[0], f"factors of the envelope: {', '.join(by_name)}")
    points = []
    for case in cases:
        for combo in itertools.product(*(by_name[n].extremes for n in names)):
            values = nominal_values(envelope)
            values.update(dict(zip(names, combo)))
            points.append(EnvelopePoint(values, case, seed, envelope))
    return points


def sample(n: int, seed: int = 0, cases=CASES, envelope=ENVELOPE) -> list[EnvelopePoint]:
    """``n`` points per case drawn uniformly (log-uniformly where marked) from the envelope
    ``envelope``, reproducibly from ``seed`` (point k of a case: SeedSequence(seed).spawn)."""
    n = v.integer("n", n, 1)
    points = []
    for ci, case in enumerate(cases):
        children = np.random.SeedSequence([seed, ci]).spawn(n)
        for k, child in enumerate(children):
            rng = np.random.default_rng(child)
            u = rng.random(len(envelope))
            values = {f.name: f.at(ui) for f, ui in zip(envelope, u)}
            points.append(EnvelopePoint(values, case, int(child.generate_state(1)[0]), envelope))
    return points


def thinned(n_random: int = 4, seed: int = 0) -> list[EnvelopePoint]:
    """A thinned envelope for tests: the nominal point, each factor alone at each extreme
    (the one-at-a-time corners), the all-low and all-high corners, and ``n_random`` random
    points per case."""
    points = []
    for case in CASES:
        points.append(nominal_point(case))
        for f in ENVELOPE:
            for ext in f.extremes:
                if ext != nominal_values()[f.name]:
                    points.append(nominal_point(case, **{f.name: ext}))
        for side in (0, 1):
            values = {f.name: f.extremes[side] for f in ENVELOPE}
            points.append(EnvelopePoint(values, case, 0))
    return points + sample(n_random, seed)


@dataclass(frozen=True)
class EnvelopeResult:
    """A controller on a list of envelope points: per point status and metrics (NumPy arrays)."""

    points: tuple
    status: np.ndarray
    t_stop: np.ndarray
    metrics: dict

    @property
    def ok(self) -> np.ndarray:
        return self.status == "ok"

    def worst(self, metric: str = "steady_max_abs_error"):
        """(value, point) of the worst completed run (NaN-safe; stopped runs count as inf)."""
        vals = np.where(self.ok, self.metrics[metric], np.inf)
        vals = np.where(np.isnan(vals), np.inf, vals)
        i = int(np.argmax(vals))
        return float(vals[i]), self.points[i]


def evaluate(controller, points, *, duration: float | None = None, nominal: PlantParams | None = None,
             steady_window: float = RunSettings.steady_window, threads: int | None = None,
             progress: bool = False) -> EnvelopeResult:
    """Run ``controller`` on every point (each point's case, plant, noise, Ts, delay and initial
    offset); returns per-point status and metrics. ``duration`` defaults to each case's own."""
    points = list(points)
    if not points:
        raise ParameterError("points", points, "at least one envelope point")
    outcomes = run_scenarios([p.scenario(controller, nominal=nominal, duration=duration,
                                         steady_window=steady_window) for p in points],
                             threads=threads, progress=progress)
    return EnvelopeResult(tuple(points), np.array([o.status for o in outcomes]).astype(str),
                          np.array([o.t_stop for o in outcomes]), metric_arrays(outcomes))
