"""The design set of a Pareto search (:func:`hydroservo.experiments.tuning.pareto.pareto_search`):
which runs measure a candidate's nominal accuracy, which its robustness over the envelope.

A :class:`DesignSet` is two lists of :class:`DesignRun` (a plant, a reference, run settings and
a noise seed: a :class:`~hydroservo.Scenario` without its controller):

* ``nominal``: the design plant (the one the controller is designed for) at the paper's
  Ts = 0.5 ms, noise-free, no delay, no initial offset, one run per design reference;
* ``envelope``: points of the robustness envelope (:mod:`hydroservo.experiments.envelope`:
  plant factors, noise, Ts, delay, initial offset), each with one of the design references.

:func:`default_design_set` builds the one the report's fronts use; any other list of scenarios
becomes a design set through :meth:`DesignSet.from_scenarios` (their controllers are replaced by
each candidate), which is the one seam a shared design-set definition plugs into.

**Infeasible runs are skipped**, as the tuner's objective skips them
(:class:`~hydroservo.experiments.tuning.Objective`): a run whose reference asks more than its
plant has (:func:`hydroservo.analysis.feasibility.run_feasibility`, the rule every study shares)
is taken out of ``nominal`` or ``envelope`` when the set is built and kept in
:attr:`DesignSet.skipped`, so that no candidate is charged for it; the stored provenance names it.
A list left with no feasible run is refused, naming each run and the limit it breaks.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ... import _validate as v
from ...errors import ParameterError, ParameterTypeError
from ...analysis.feasibility import run_feasibility
from ...plants.cylinder import PlantParams
from ...signals.references import CallableReference, PointToPoint, reference as named_reference
from ...simulation.settings import PAPER_DT, RunSettings
from .. import envelope as env
from ..scenario import Scenario

__all__ = ["DesignRun", "DesignSet", "SineFromRest", "design_references", "default_design_set",
           "DEFAULT_ENVELOPE_RUNS", "DEFAULT_DESIGN_SEED", "DEFAULT_DURATION"]

#: Envelope runs per design reference of :func:`default_design_set`.
DEFAULT_ENVELOPE_RUNS = 8
#: Seed of the envelope sample of :func:`default_design_set`.
DEFAULT_DESIGN_SEED = 0
#: Duration of every run of :func:`default_design_set` [s] (the final 5 s are the steady window).
DEFAULT_DURATION = 10.0


@dataclass(frozen=True)
class SineFromRest:
    """``x_d(t) = a·sin(ωt)`` from t = 0, without the paper's start-up ramp: the reference
    starts at the cylinder's rest position but with velocity a·ω, a step in ẋ_d that every
    controller meets at t = 0 (wrap it in :class:`~hydroservo.CallableReference`).

    Parameters
    ----------
    amplitude : float
        a [m].
    omega : float
        ω [rad/s].
    """

    amplitude: float = 0.25
    omega: float = math.pi

    def __post_init__(self) -> None:
        object.__setattr__(self, "amplitude", v.positive("SineFromRest.amplitude", self.amplitude))
        object.__setattr__(self, "omega", v.positive("SineFromRest.omega", self.omega))

    def __call__(self, t):
        a, w = self.amplitude, self.omega
        s, c = np.sin(w * t), np.cos(w * t)
        return a * s, a * w * c, -a * w ** 2 * s, -a * w ** 3 * c


def design_references() -> dict:
    """The default design references, by name: the paper's ``sine2`` (0.5 m at 0.5π rad/s with
    its start-up ramp), ``sine-from-rest`` (0.25 m at π rad/s from t = 0 with no ramp:
    :class:`SineFromRest`) and ``p2p-fast`` (0.3 m up in 1 s at t = 0.5 s and back at t = 5 s,
    the paper's C³ blend: :class:`~hydroservo.PointToPoint`)."""
    return {
        "sine2": named_reference("sine2"),
        "sine-from-rest": CallableReference(SineFromRest(0.25, math.pi), name="sine-from-rest",
                                            default_duration=DEFAULT_DURATION),
        "p2p-fast": PointToPoint(waypoints=((0.5, 0.3), (5.0, 0.0)), move_time=1.0, name="p2p-fast",
                                 default_duration=DEFAULT_DURATION),
    }


@dataclass(frozen=True, eq=False)
class DesignRun:
    """One run of a design set: everything of a :class:`~hydroservo.Scenario` but the controller.

    Parameters
    ----------
    plant : PlantParams or another registered plant
        The true plant of the run.
    reference : reference object
        What the cylinder tracks (a named reference, :class:`~hydroservo.CallableReference`, ...).
    settings : RunSettings
        Ts, duration, noise, delay, initial offset, steady window.
    seed : int
        Seed of the measurement noise.
    nominal : plant, optional
        The plant the controller is designed for (default: ``plant``).
    label : str
        What the run is, for tables.
    """

    plant: object
    reference: object
    settings: RunSettings
    seed: int = 0
    nominal: object = None
    label: str = ""

    def __post_init__(self) -> None:
        if not isinstance(self.settings, RunSettings):
            raise ParameterTypeError("DesignRun.settings", self.settings, "a hydroservo.RunSettings")
        if self.settings.duration is None:
            raise ParameterError("DesignRun.settings.duration", None, "a duration [s] (every run of a design set "
                                 "states its own)")
        if self.settings.duration <= self.settings.steady_window:
            raise ParameterError("DesignRun.settings.duration", self.settings.duration,
                                 f"a duration longer than the steady window ({self.settings.steady_window:g} s)")
        object.__setattr__(self, "seed", v.integer("DesignRun.seed", self.seed, 0))

    def scenario(self, controller) -> Scenario:
        """This run with ``controller``."""
        return Scenario(self.plant, controller, self.reference, self.settings, self.seed,
                        nominal=self.nominal, label=self.label)

    def to_dict(self) -> dict:
        s = self.settings
        return {"label": self.label, "reference": getattr(self.reference, "name", type(self.reference).__name__),
                "dt": s.dt, "duration": s.duration, "noise_std": s.noise_std, "delay_samples": s.delay_samples,
                "x0_offset": s.x0_offset, "steady_window": s.steady_window, "seed": self.seed}


def _runs(name: str, runs) -> tuple:
    if isinstance(runs, (str, bytes)) or not hasattr(runs, "__iter__"):
        raise ParameterTypeError(f"DesignSet.{name}", runs, "a sequence of DesignRun")
    runs = tuple(runs)
    if not runs:
        raise ParameterError(f"DesignSet.{name}", runs, "at least one DesignRun")
    for i, r in enumerate(runs):
        if not isinstance(r, DesignRun):
            raise ParameterTypeError(f"DesignSet.{name}[{i}]", r, "a hydroservo.experiments.tuning.DesignRun")
    return runs


@dataclass(frozen=True, eq=False)
class DesignSet:
    """The runs a Pareto search scores a candidate on.

    Parameters
    ----------
    nominal : sequence of DesignRun
        The nominal-accuracy runs (objective 1, and the control activity of objective 3).
    envelope : sequence of DesignRun
        The envelope runs (objective 2: a high percentile of their errors).
    description : str
        One line for the provenance of a stored result.

    Attributes
    ----------
    skipped : tuple of (str, DesignRun, Feasibility)
        The runs taken out because their reference is infeasible for their plant: which list
        (``"nominal"`` or ``"envelope"``), the run and its feasibility (filled when the set is
        built; module docstring).
    """

    nominal: tuple
    envelope: tuple
    description: str = ""
    meta: dict = field(default_factory=dict)
    skipped: tuple = field(default=(), init=False)

    def __post_init__(self) -> None:
        if not isinstance(self.description, str):
            raise ParameterTypeError("DesignSet.description", self.description, "a string")
        skipped = []
        for name in ("nominal", "envelope"):
            runs, kept = _runs(name, getattr(self, name)), []
            for r in runs:
                f = run_feasibility(r.plant, r.reference, r.settings)
                (kept if f.feasible else skipped).append(r if f.feasible else (name, r, f))
            if not kept:
                raise ParameterError(f"DesignSet.{name}", [r.label for r in runs],
                                     "at least one run whose reference its plant can follow; every one is "
                                     "infeasible (hs.feasibility): "
                                     + "; ".join(f"{r.label}: {f.message}" for n, r, f in skipped if n == name))
            object.__setattr__(self, name, tuple(kept))
        object.__setattr__(self, "skipped", tuple(skipped))

    @classmethod
    def from_scenarios(cls, nominal, envelope, description: str = "") -> "DesignSet":
        """A design set from :class:`~hydroservo.Scenario` objects (their controllers are ignored:
        each candidate replaces them)."""
        def conv(name, scs):
            if isinstance(scs, (str, bytes)) or not hasattr(scs, "__iter__"):
                raise ParameterTypeError(f"DesignSet.{name}", scs, "a sequence of hydroservo.Scenario")
            out = []
            for i, sc in enumerate(scs):
                if not isinstance(sc, Scenario):
                    raise ParameterTypeError(f"DesignSet.{name}[{i}]", sc, "a hydroservo.Scenario")
                st = sc.settings if sc.settings.duration is not None else sc.settings.replace(duration=sc.duration)
                out.append(DesignRun(sc.plant, sc.reference, st, 0 if sc.seed is None else sc.seed, sc.nominal,
                                     sc.label))
            return out

        return cls(conv("nominal", nominal), conv("envelope", envelope), description)

    @property
    def n_runs(self) -> int:
        return len(self.nominal) + len(self.envelope)

    def scenarios(self, controller) -> list:
        """Every run with ``controller``: the nominal runs, then the envelope runs."""
        return [r.scenario(controller) for r in self.nominal + self.envelope]

    def loops(self) -> list:
        """The distinct (design plant, Ts) of the nominal runs: where a loop controller's margins
        are checked (with delay 0 and 1)."""
        seen, out = set(), []
        for r in self.nominal:
            pl = r.nominal if r.nominal is not None else r.plant
            key = (pl.to_array().tobytes() if hasattr(pl, "to_array") else repr(pl), r.settings.dt)
            if key not in seen:
                seen.add(key)
                out.append((pl, r.settings.dt))
        return out

    def to_dict(self) -> dict:
        """Provenance: the description and every run's label and settings."""
        out = {"description": self.description, **self.meta,
               "nominal": [r.to_dict() for r in self.nominal], "envelope": [r.to_dict() for r in self.envelope]}
        if self.skipped:  # only where there are some: stored fronts without any read the same
            out["skipped"] = [{**r.to_dict(), "list": name, "limits": list(f.limits), "message": f.message}
                              for name, r, f in self.skipped]
        return out


def default_design_set(n_envelope: int = DEFAULT_ENVELOPE_RUNS, seed: int = DEFAULT_DESIGN_SEED, *,
                       references: dict | None = None, duration: float = DEFAULT_DURATION,
                       plant: PlantParams | None = None, steady_window: float = 5.0) -> DesignSet:
    """The default design set: each design reference once on the nominal plant (Ts = 0.5 ms,
    noise-free, no delay, no offset), and ``n_envelope`` envelope points per reference
    (:func:`hydroservo.experiments.envelope.sample` of ``n_envelope × len(references)`` points,
    ``seed``, handed to the references in turn), every run ``duration`` long.

    Parameters
    ----------
    n_envelope : int
        Envelope runs per reference (≥ 1).
    seed : int
        Seed of the envelope sample (and so of each point's noise seed).
    references : dict, optional
        name → reference object (default :func:`design_references`).
    duration : float
        Length of every run [s]; longer than the 5 s steady window.
    plant : PlantParams, optional
        The nominal plant (default ``PlantParams()``); envelope points are relative to it.
    steady_window : float
        The final window [s] every metric is taken over (shorter than ``duration``).
    """
    n_envelope = v.integer("n_envelope", n_envelope, 1)
    seed = v.integer("seed", seed, 0)
    duration = v.positive("duration", duration)
    steady_window = v.positive("steady_window", steady_window)
    if duration <= steady_window:
        raise ParameterError("duration", duration, f"a duration longer than the steady window ({steady_window:g} s)")
    refs = design_references() if references is None else references
    if not isinstance(refs, dict) or not refs:
        raise ParameterTypeError("references", refs, "a non-empty dict name -> reference")
    base = PlantParams() if plant is None else plant
    factors = env.ENVELOPE if plant is None else env.ENVELOPE_RELATIVE
    names = list(refs)
    nominal = []
    for name in names:
        st = RunSettings(dt=PAPER_DT, duration=math.floor(duration / PAPER_DT + 1e-9) * PAPER_DT,
                         steady_window=steady_window)
        nominal.append(DesignRun(base, refs[name], st, 0, base, f"{name}: nominal"))
    pts = env.sample(n_envelope * len(names), seed, cases=("sine2",), envelope=factors)
    envelope_runs = []
    for k, p in enumerate(pts):
        name = names[k % len(names)]
        label = p.label().split(": ", 1)[1]
        envelope_runs.append(DesignRun(p.plant(base), refs[name], p.settings(duration, steady_window), p.seed, base,
                                       f"{name}: {label}"))
    desc = (f"{len(names)} references ({', '.join(names)}), each on the nominal plant (Ts = 0.5 ms, noise-free) "
            f"and on {n_envelope} envelope points (envelope.sample seed {seed}: plant factors, σ_y ≤ 1e-5 m, "
            f"Ts 0.1-1 ms, delay 0/1, offset ±5 cm); {duration:g} s runs, final {steady_window:g} s steady window")
    return DesignSet(tuple(nominal), tuple(envelope_runs), desc,
                     {"n_envelope": n_envelope, "seed": seed, "duration": duration, "steady_window": steady_window,
                      "references": names})
