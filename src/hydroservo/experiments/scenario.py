"""The one batching layer: a :class:`Scenario` says what one closed-loop run is, and
:func:`run_scenarios` runs any number of them.

Sweeps (:mod:`hydroservo.experiments.sweep.run`), the robustness envelope
(:mod:`hydroservo.experiments.envelope`), the tuner (:mod:`hydroservo.experiments.tuning`)
and the report's studies (:mod:`hydroservo.experiments.studies`) all describe their runs as
scenarios and run them here. :func:`run_scenarios` groups the scenarios that can share one
compiled call (same dt, duration, substeps, position limit and steady window) into one
:func:`hydroservo.simulate_batch` call each, mixing controller kinds and plant models, and
returns one :class:`ScenarioOutcome` per scenario, in order.

The paper's three cases by name (:func:`run_scenario`) are a shorthand for one scenario.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass, field

import numpy as np

from .. import registry
from ..errors import ParameterError, ParameterTypeError
from ..analysis.feasibility import Feasibility, run_feasibility, start_position
from ..outcomes.verdict import metrics as run_metrics
from ..plants.cylinder import PlantParams
from ..signals.references import REFERENCE_NAMES, reference as named_reference
from ..simulation.batch import SCALAR_METRICS, simulate_batch
from ..simulation.execute import as_reference
from ..simulation.settings import RunSettings
from ..simulation.single import simulate
from ..status import Status

__all__ = ["Scenario", "ScenarioOutcome", "run_scenarios", "run_scenario", "controller_names",
           "CONFIGURATIONS", "make_controller", "ERROR", "metric_arrays"]

CONFIGURATIONS = registry.CONFIGURATIONS
make_controller = registry.make_controller

#: Status of a scenario that raised instead of running (``on_error="record"``).
ERROR = "error"


def controller_names() -> tuple[str, ...]:
    """Names of the registered controllers (``"fofa"``, ``"lofc"``, ``"pid"``, and any added)."""
    return tuple(registry.controllers())


@dataclass(frozen=True, eq=False)
class Scenario:
    """One closed-loop run: what to simulate, and how.

    Parameters
    ----------
    plant : PlantParams or another registered plant model
        The true plant.
    controller : FOFA, LOFC, PID or another registered controller
        The controller, designed for ``nominal`` (it carries its own design Ps and u_max).
    reference : str, reference object or callable
        As for :func:`hydroservo.simulate`.
    settings : RunSettings
        dt, duration, substeps, delay, noise, initial offset, limits, steady window, disturbance.
    seed : int or None
        Seed of the measurement noise (None: a fresh one, recorded with the result).
    nominal : plant parameters, optional
        The plant the controller was designed for (recorded with the outcome; default: ``plant``).
    label : str
        A free description, carried to the outcome.
    tags : dict
        Free key → value pairs (a study's factors), carried to the outcome and its records.
    """

    plant: object
    controller: object
    reference: object = "sine2"
    settings: RunSettings = field(default_factory=RunSettings)
    seed: int | None = 0
    nominal: object = None
    label: str = ""
    tags: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not isinstance(self.settings, RunSettings):
            raise ParameterTypeError("Scenario.settings", self.settings, "a hydroservo.RunSettings")
        if not isinstance(self.tags, dict):
            raise ParameterTypeError("Scenario.tags", self.tags, "a dict")
        registry.entry_for_plant(self.plant)
        registry.entry_for_controller(self.controller)
        object.__setattr__(self, "reference", as_reference(self.reference))
        if self.nominal is None:
            object.__setattr__(self, "nominal", self.plant)

    @property
    def duration(self) -> float:
        """The simulated time [s]: the settings' or the reference's own."""
        s = self.settings
        return float(self.reference.default_duration if s.duration is None else s.duration)

    def x0(self) -> tuple[float, float, float]:
        """The initial state (y, ẏ, P_L): at rest, ``x0_offset`` away from the reference's start."""
        return (start_position(self.reference, self.settings.x0_offset), 0.0, 0.0)

    def feasibility(self) -> Feasibility:
        """Whether this scenario's reference is within what its true plant can give, and if not
        which limit it breaks (:func:`hydroservo.analysis.feasibility.run_feasibility`: the run's
        dt, duration and disturbance). The rule every study applies before it judges a
        controller: an infeasible scenario is kept apart, and no controller is blamed for it.

        Returns
        -------
        hydroservo.Feasibility
        """
        return run_feasibility(self.plant, self.reference, self.settings, self.duration)

    def simulate(self, decimate: int = 1):
        """This scenario as one :func:`hydroservo.simulate` call (its time series: every sample,
        or every ``decimate``-th)."""
        s = self.settings
        return simulate(self.plant, self.controller, self.reference, self.duration, s.dt, seed=self.seed,
                        disturbance=s.disturbance_arg, noise_std=s.noise_std,
                        pressure_noise_std=s.pressure_noise_std, substeps=s.substeps, x0=self.x0(),
                        position_limit=s.position_limit, delay_samples=s.delay_samples,
                        steady_window=s.steady_window, tracking_bound=s.tracking_bound, decimate=decimate,
                        arithmetic=s.arithmetic)

    def simulate_metrics(self, *, progress: bool = False):
        """This scenario as a metrics-only run: a :class:`~hydroservo.BatchResult` of one run
        (``metrics_of(0)``, ``info_of(0)``), which keeps no series, so that its length is limited
        by time, not memory, where the loop streams its inputs (the package's analytic references,
        noise-free: :mod:`hydroservo.simulation.streaming`). ``progress``: a progress bar (tqdm) on
        a terminal."""
        return _batch([self], "metrics", None, progress)


@dataclass(frozen=True, eq=False)
class ScenarioOutcome:
    """How one scenario ended: its status, when, its metrics and (when kept) its result."""

    scenario: Scenario
    status: str
    t_stop: float
    metrics: dict
    message: str = ""
    result: object = field(default=None, repr=False)

    @property
    def ok(self) -> bool:
        return self.status == Status.OK.value


def _group_key(sc: Scenario) -> tuple:
    """What one batch shares. Substeps are resolved per scenario (its own plant's fastest mode,
    where not given): a batch derives one count from its stiffest plant, so without this a run's
    result would depend on the runs it happened to be batched with."""
    s = sc.settings
    derive = getattr(sc.plant, "substeps_for", None)  # a registered plant model may not declare it
    substeps = s.substeps if s.substeps is not None or derive is None else derive(s.dt)
    return (s.dt, sc.duration, substeps, s.position_limit, s.steady_window, s.tracking_bound, s.arithmetic)


def _batch(scenarios: list[Scenario], keep: str, threads: int | None, progress: bool = False):
    first = scenarios[0].settings
    return simulate_batch(
        [sc.plant for sc in scenarios], [sc.controller for sc in scenarios], [sc.reference for sc in scenarios],
        scenarios[0].duration, first.dt, seeds=[sc.seed for sc in scenarios],
        noise_std=[sc.settings.noise_std for sc in scenarios],
        pressure_noise_std=[sc.settings.pressure_noise_std for sc in scenarios],
        delay_samples=[sc.settings.delay_samples for sc in scenarios], x0=[sc.x0() for sc in scenarios],
        disturbance=[sc.settings.disturbance_arg for sc in scenarios], substeps=_group_key(scenarios[0])[2],
        position_limit=first.position_limit, steady_window=first.steady_window,
        tracking_bound=first.tracking_bound, keep=keep, threads=threads, progress=progress,
        arithmetic=first.arithmetic)


def _outcomes_of(scenarios: list[Scenario], batch, keep: str) -> list[ScenarioOutcome]:
    out = []
    messages = batch.messages
    for j, sc in enumerate(scenarios):
        status = str(batch.status[j])
        message = "" if status == Status.OK.value else messages[j]
        if keep == "series":
            result = batch[j]
            out.append(ScenarioOutcome(sc, status, float(batch.t_stop[j]), run_metrics(result), message, result))
        else:
            mets = {**batch.metrics_of(j), "observer_rms_error": None}
            out.append(ScenarioOutcome(sc, status, float(batch.t_stop[j]), mets, message))
    return out


def _error_outcome(sc: Scenario, err: BaseException) -> ScenarioOutcome:
    mets = dict.fromkeys(SCALAR_METRICS)
    mets.update(status=ERROR, t_stop=None, completed=False)
    return ScenarioOutcome(sc, ERROR, float("nan"), mets, f"{type(err).__name__}: {err}")


def _run_group(scenarios, keep, on_error, threads=None):
    """One group of scenarios, one batch (what a backend runs, ``fn(*args, threads=...)``)."""
    try:
        return _outcomes_of(scenarios, _batch(scenarios, keep, threads), keep)
    except Exception:  # noqa: BLE001 - find the scenario(s) that raise, one at a time
        if on_error == "raise":
            raise
        out = []
        for sc in scenarios:
            try:
                out += _outcomes_of([sc], _batch([sc], keep, threads), keep)
            except Exception as err:  # noqa: BLE001 - recorded as the scenario's outcome
                out.append(_error_outcome(sc, err))
        return out


def run_scenarios(scenarios, *, keep: str = "metrics", backend=None, threads: int | None = None,
                  on_error: str = "raise", progress: bool = False) -> list[ScenarioOutcome]:
    """Run every scenario; one :func:`hydroservo.simulate_batch` call per group of scenarios
    that share dt, duration, substeps, position limit, steady window, tracking bound and arithmetic
    (:func:`_group_key`).

    Parameters
    ----------
    scenarios : iterable of Scenario
    keep : {"metrics", "series"} or a sequence of them
        ``"series"`` keeps each run's :class:`~hydroservo.SimulationResult` in its outcome; one
        value for all, or one per scenario.
    backend : None, InProcess, DaskBackend or str, optional
        Where the groups run: None (this process, all cores), a backend of
        :mod:`hydroservo.experiments.backends`, or its spec (``"local:N"``, ``"tcp://…"``).
    threads : int, optional
        Threads per call in this process (default: all cores, numba's thread count).
    on_error : {"raise", "record"}
        ``"record"``: a scenario that raises becomes an outcome with status ``"error"`` and the
        message (a sweep goes on); ``"raise"``: the error propagates.
    progress : bool
        One line per group on stderr.

    Returns
    -------
    list of ScenarioOutcome
        In the order of ``scenarios``.
    """
    scenarios = list(scenarios)
    for i, sc in enumerate(scenarios):
        if not isinstance(sc, Scenario):
            raise ParameterTypeError(f"scenarios[{i}]", sc, "a hydroservo.Scenario")
    keeps = [keep] * len(scenarios) if isinstance(keep, str) else list(keep)
    if len(keeps) != len(scenarios) or any(k not in ("metrics", "series") for k in keeps):
        raise ParameterError("keep", keep, "'metrics' or 'series', or one of them per scenario")
    if on_error not in ("raise", "record"):
        raise ParameterError("on_error", on_error, "'raise' or 'record'")
    groups: dict[tuple, list[int]] = {}
    for i, sc in enumerate(scenarios):
        groups.setdefault((_group_key(sc), keeps[i]), []).append(i)
    outcomes: list[ScenarioOutcome | None] = [None] * len(scenarios)
    parts = [(k, ([scenarios[i] for i in idx], group_keep, on_error))
             for k, ((_, group_keep), idx) in enumerate(sorted(groups.items(), key=lambda kv: (kv[0][0][1], kv[0][1])))]
    index = [idx for _, idx in sorted(groups.items(), key=lambda kv: (kv[0][0][1], kv[0][1]))]
    if backend is None:
        done = ((k, _run_group(*args, threads=threads)) for k, args in parts)
        close = None
    else:
        from .backends import DaskBackend, InProcess, make_backend

        be = backend if isinstance(backend, (InProcess, DaskBackend)) else make_backend(backend)
        done = be.map(_run_group, parts)
        close = None if be is backend else be.close
    try:
        for n, (k, outs) in enumerate(done, 1):
            for i, o in zip(index[k], outs):
                outcomes[i] = o
            if progress:
                ok = sum(o.ok for o in outs)
                print(f"[batch {n}/{len(parts)}] {len(outs)} runs of {outs[0].scenario.duration:g} s, "
                      f"keep={parts[k][1][1]} ... {ok} completed, {len(outs) - ok} stopped", file=sys.stderr,
                      flush=True)
    finally:
        if close is not None:
            close()
    return outcomes  # type: ignore[return-value]


def metric_arrays(outcomes) -> dict:
    """``{metric: array}`` over outcomes, for every scalar metric of a batch (NaN where undefined)."""
    return {name: np.array([np.nan if o.metrics.get(name) is None else o.metrics[name] for o in outcomes],
                           dtype=float) for name in SCALAR_METRICS}


def run_scenario(case: str, controller, configuration: str = registry.DEFAULT_CONFIGURATION, *,
                 plant: PlantParams | None = None, duration: float | None = None, dt: float = RunSettings.dt,
                 noise_std: float = 0.0, seed: int | None = 0, **simulate_kwargs):
    """Run one of the paper's cases with a controller given by name or as an object.

    Parameters
    ----------
    case : {"sine1", "sine2", "p2p"}
    controller : str or FOFA/LOFC/PID
        A name is built with :func:`hydroservo.registry.make_controller` in ``configuration``.
    configuration : {"default", "paper"}
    plant : PlantParams, optional
        Defaults to ``PlantParams()``.
    duration, dt, noise_std, seed, **simulate_kwargs
        Passed to :func:`hydroservo.simulate`.
    """
    if case not in REFERENCE_NAMES:
        raise ParameterError("case", case, f"one of {', '.join(REFERENCE_NAMES)}")
    ctrl = make_controller(controller, configuration) if isinstance(controller, str) else controller
    return simulate(PlantParams() if plant is None else plant, ctrl, named_reference(case), duration, dt,
                    noise_std=noise_std, seed=seed, **simulate_kwargs)
