"""The report's studies: running the plan (:mod:`.plan`) through :func:`hydroservo.run_scenarios`
and computing the typed records (:mod:`.records`) from what comes out.

:func:`~.plan.plan` lists every run as a :class:`~.plan.RunSpec`; :func:`run_all` runs them as
scenarios, batched (one :func:`~hydroservo.simulate_batch` call per run duration and kind of
output: the series are kept only for the runs that figures need, the main table and the
discretisation study; every scan keeps metrics only); :func:`compute` turns the outcomes into a
:class:`~.records.Studies`, which holds one tuple of records per study plus the non-simulation
analyses (PID stability, Theorem 1, parameter convergence, excitation). The analyses that run
beside the simulations are in :mod:`.analyses`, the compiled loops the report needs in
:mod:`.loops`. Nothing here judges or formats text: :mod:`hydroservo.report` does.

Nothing adjusts a result toward the paper: the records hold the metrics of the runs as they
came out (run i of a batch is bit-identical to :func:`hydroservo.simulate` with its inputs).
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass, field, fields, replace

import numpy as np

from ... import registry
from ...analysis.regressor import regressor_excitation
from ...analysis.theorem1 import check_gains
from ...controllers import FOFA, LOFC, PID
from ...fields import field_specs
from ...outcomes.metrics import steady_mask
from ...outcomes.verdict import assess, metrics
from ...plants.cylinder import PlantParams
from ...signals.references import reference
from ..scenario import run_scenarios
from .plan import (CASES, CONFIGURATIONS, CONTROLLERS, CONVERGED_REL_ERROR, DELAYS, DT, EXCITATION_WINDOW,
                   GAMMA_SUBJECT, NO_ADAPTATION, NOISE_CONTROLLERS, NOISE_LEVELS, OMEGA_SCAN, PAPER_PLANT,
                   SCAN_EXPONENTS, SCAN_NOISE, STEADY_WINDOW, VALVE_TAUS, X4_SMOOTHING, RunSpec, adaptive_controllers,
                   display, duration_of, gamma_subject, omega_scan, plan)
from .analyses import beside_simulations, loop_margins_study, pid_stability, side_analyses
from .family import run_family
from .loops import FIRST_LOOPS, later_loops, report_loops
from .side import Started, announce, start_beside
from .records import (BatchCall, ConvergenceRecord, DefaultDifference, DelayRecord, DiscretisationRecord,
                      DisturbanceEstimateRecord, ExcitationRecord, GammaDefault, GammaScanRecord, LoopMarginsRecord,
                      LoopMarginsRow, MainRecord, NoiseRecord, NotPrintedValues, OmegaRecord, PidStabilityRecord, Studies, TheoremRecord,
                      ValveRecord)

__all__ = [
    # the plan (.plan)
    "CASES", "CONTROLLERS", "CONFIGURATIONS", "GAMMA_SUBJECT", "NO_ADAPTATION", "DT", "STEADY_WINDOW", "SCAN_NOISE",
    "SCAN_EXPONENTS", "NOISE_LEVELS", "NOISE_CONTROLLERS", "OMEGA_SCAN", "VALVE_TAUS", "DELAYS", "CONVERGED_REL_ERROR",
    "RunSpec", "display", "adaptive_controllers", "duration_of", "gamma_subject", "omega_scan", "plan",
    # the records (.records)
    "MainRecord", "GammaScanRecord", "NoiseRecord", "OmegaRecord", "DiscretisationRecord", "ValveRecord",
    "DelayRecord", "PidStabilityRecord", "LoopMarginsRow", "LoopMarginsRecord", "TheoremRecord", "ConvergenceRecord", "DisturbanceEstimateRecord",
    "ExcitationRecord", "GammaDefault", "DefaultDifference", "NotPrintedValues", "BatchCall", "Studies",
    # running and computing (here)
    "Outcome", "all_metrics", "run_all", "compute", "run_studies", "start_beside", "Started", "differing_fields", "differing_defaults",
    "not_printed", "pid_stability", "loop_margins_study", "side_analyses", "beside_simulations", "fairness_study",
    "pareto_study", "run_records", "runs_only", "report_loops", "later_loops", "FIRST_LOOPS",
]


def all_metrics(result, steady_window: float = STEADY_WINDOW) -> dict:
    """:func:`hydroservo.metrics` over the report's steady window."""
    return metrics(result, steady_window=steady_window)


# --------------------------------------------------------------------------- runs


@dataclass(frozen=True)
class Outcome:
    """A run's spec, its metrics (:func:`all_metrics`' dict) and, if kept, its result."""

    spec: RunSpec
    metrics: dict
    result: object = field(default=None, repr=False, compare=False)


def run_all(specs: list[RunSpec], *, duration_scale: float = 1.0, progress: bool = False,
            threads: int | None = None) -> tuple[list[Outcome], list[BatchCall]]:
    """Run ``specs`` as scenarios (:func:`~hydroservo.run_scenarios`): those whose figures need
    time series with ``keep="series"``, the rest with metrics only; one batch per duration,
    controllers of every kind mixed. Returns the outcomes in the order of ``specs`` and the
    calls made."""
    keeps = ["series" if s.series else "metrics" for s in specs]
    done = run_scenarios([s.scenario(duration_scale) for s in specs], keep=keeps, threads=threads,
                         progress=progress)
    outcomes = [Outcome(s, o.metrics, o.result) for s, o in zip(specs, done)]
    groups: dict[tuple, int] = {}
    for o, keep in zip(done, keeps):
        groups[(o.scenario.duration, keep)] = groups.get((o.scenario.duration, keep), 0) + 1
    calls = [BatchCall(n, float(duration), keep) for (duration, keep), n in sorted(groups.items())]
    return outcomes, calls  # type: ignore[return-value]


# --------------------------------------------------------------------------- defaults vs print


def _same(a, b) -> bool:
    if isinstance(a, (tuple, list)) and isinstance(b, (tuple, list)):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    if isinstance(a, float) and isinstance(b, float):
        return a == b or (math.isnan(a) and math.isnan(b))
    return a == b


def differing_fields(default, printed) -> list[tuple[str, object, object]]:
    """``(field, printed value, default value)`` for every dataclass field that differs."""
    return [(f.name, getattr(printed, f.name), getattr(default, f.name))
            for f in fields(default) if not _same(getattr(printed, f.name), getattr(default, f.name))]


def differing_defaults() -> list[DefaultDifference]:
    """Every field whose project default differs from the printed value: each paper
    controller's default (``cls()``) against its ``paper_literal()``, and ``PlantParams()``
    against :data:`~.plan.PAPER_PLANT`."""
    out = []
    for name in CONTROLLERS:
        entry = registry.controller_entry(name)
        default, printed = entry.make("default"), entry.make("paper")
        docs = field_specs(type(default))
        out += [DefaultDifference(entry.display, f, p, d, docs[f].doc if f in docs else "")
                for f, p, d in differing_fields(default, printed)]
    plant, docs = PlantParams(), field_specs(PlantParams)
    out += [DefaultDifference("PlantParams", f, p, getattr(plant, f), docs[f].doc if f in docs else "")
            for f, p in PAPER_PLANT.items() if not _same(float(p), float(getattr(plant, f)))]
    return out


def not_printed() -> NotPrintedValues:
    """The values chosen for the parameters Section 4 does not print."""
    f, plant = FOFA(), PlantParams()
    s1, p2p = reference("sine1"), reference("p2p")
    return NotPrintedValues(float(plant.B), float(plant.u_max), tuple(f.v), float(f.c1), float(f.c2), float(f.beta1),
                            float(f.beta2_effective), float(LOFC().omega0), float(PID().tau_d),
                            float(s1.default_duration), float(p2p.default_duration), tuple(p2p.waypoints),
                            float(p2p.move_time), float(STEADY_WINDOW))


# --------------------------------------------------------------------------- analyses


def _gamma_default(name: str) -> GammaDefault:
    """The Γ of the Γ study's law-(A14) configuration (:func:`gamma_subject`) against the print."""
    entry = registry.controller_entry(name)
    default, printed = gamma_subject(name), entry.make("paper")
    ratios = [d / p for d, p in zip(default.gamma, printed.gamma) if p != 0]
    scale = ratios[0] if ratios and all(math.isclose(r, ratios[0], rel_tol=1e-9) for r in ratios) else None
    k = None if scale is None or scale <= 0 else round(-math.log10(scale))
    if k is not None and not math.isclose(10.0 ** -k, scale, rel_tol=1e-9):
        k = None
    return GammaDefault(name, scale, k)


def _convergence(rec: MainRecord) -> ConvergenceRecord:
    theta = np.asarray(rec.result.plant.theta)
    th0 = np.asarray(rec.result.controller.theta0)
    th = np.asarray(rec.metrics["theta_hat_final"])
    return ConvergenceRecord(rec.case, rec.controller, tuple(map(float, theta)), tuple(map(float, th0)),
                             tuple(map(float, th)), tuple(map(float, np.abs(th - theta) / np.abs(theta))),
                             tuple(map(float, np.abs(th - th0) / np.abs(th0))))


def _disturbance_estimate(rec: MainRecord) -> DisturbanceEstimateRecord | None:
    r = rec.result
    d_eff = r.effective_disturbance
    if d_eff is None or r.t.size <= 200:
        return None
    from scipy.ndimage import uniform_filter1d

    n = int(round(X4_SMOOTHING / r.dt))
    steady = steady_mask(r, STEADY_WINDOW)
    x4 = uniform_filter1d(r.x_hat[:, 3], n, mode="nearest")[steady]
    de = uniform_filter1d(d_eff, n, mode="nearest")[steady]
    dd = r.x_ob[steady, 3]
    return DisturbanceEstimateRecord(rec.case, rec.controller, X4_SMOOTHING, float(np.sqrt(np.mean((x4 - dd) ** 2))),
                                     float(np.sqrt(np.mean((x4 - de) ** 2))), float(np.sqrt(np.mean(de ** 2))))


def _excitation(rec: MainRecord) -> ExcitationRecord | None:
    r = rec.result
    if r.t.size < 20 or r.t[-1] < EXCITATION_WINDOW:
        return None
    ex = regressor_excitation(r, window=EXCITATION_WINDOW)
    return ExcitationRecord(rec.case, rec.controller, ex["condition_number"], ex["r2_phi1_on_phi23"],
                            tuple(ex["coefficients"]), tuple(ex["theta_ratios"]), tuple(ex["weakest_direction"]),
                            ex["cos_to_theta_scale"], ex["window"])


def _disc_record(o: Outcome) -> DiscretisationRecord:
    r, m = o.result, o.metrics
    obs = m.get("observer_rms_error")
    steady = steady_mask(r, STEADY_WINDOW)
    lag = 0.5 * r.dt * float(np.sqrt(np.mean(r.x_ob[steady, 2] ** 2))) if steady.any() else float("nan")
    return DiscretisationRecord(o.spec.case, o.spec.controller, o.spec.info["discretisation"], m,
                                None if not obs else float(obs[1]), lag, r)


def run_records(outcomes: list[Outcome]) -> dict:
    """The records made of the runs alone, by :class:`~.records.Studies` field: main, Γ, noise, ω,
    discretisation, valve and delay studies (and the Γ defaults they are read against)."""
    by = {}
    for o in outcomes:
        by.setdefault(o.spec.group, []).append(o)
    main = tuple(MainRecord(o.spec.case, o.spec.controller, o.spec.configuration, o.metrics, o.result,
                            assess(o.result, o.metrics) if o.result is not None else ())
                 for o in by.get("main", []))
    gamma = tuple(GammaScanRecord(o.spec.case, o.spec.controller, o.spec.info["base"], o.spec.info["exponent"],
                                  o.spec.info["scale"], o.spec.noise_std, o.metrics) for o in by.get("gamma_scan", []))
    noise = tuple(NoiseRecord(o.spec.case, o.spec.info["study_label"], o.spec.controller, o.spec.noise_std, o.metrics)
                  for o in by.get("noise", []))
    omega = tuple(OmegaRecord(o.spec.case, o.spec.info["omega0"], o.spec.noise_std, o.metrics)
                  for o in by.get("omega_scan", []))
    disc = tuple(_disc_record(o) for o in by.get("discretisation", []))
    valve = tuple(ValveRecord(o.spec.case, o.spec.controller, o.spec.tau_v, o.metrics) for o in by.get("valve", []))
    delay = tuple([DelayRecord(r.case, r.controller, 0, r.metrics) for r in main if r.configuration == "default"]
                  + [DelayRecord(o.spec.case, o.spec.controller, o.spec.delay_samples, o.metrics)
                     for o in by.get("delay", [])])
    return dict(main=main, gamma=gamma, noise=noise, omega=omega, discretisation=disc, valve=valve, delay=delay,
                gamma_defaults=tuple(_gamma_default(c) for c in adaptive_controllers()))


def runs_only(outcomes: list[Outcome], calls=(), duration_scale: float = 1.0, records: dict | None = None) -> Studies:
    """A :class:`~.records.Studies` of the records made of the runs alone (:func:`run_records`,
    or ``records`` if given), every other field None or its default: what the figures of the runs
    need, ready before the other studies have run (:func:`run_studies`' ``on_runs``)."""
    from dataclasses import MISSING

    records = run_records(outcomes) if records is None else records
    rest = {f.name: None for f in fields(Studies)
            if f.name not in records and f.default is MISSING and f.default_factory is MISSING}
    rest.update(n_runs=len(outcomes), batch_calls=tuple(calls), duration_scale=float(duration_scale),
                outcomes=tuple(outcomes))
    return Studies(**records, **rest)


def compute(outcomes: list[Outcome], calls=(), duration_scale: float = 1.0, robustness=None,
            fairness=None, pareto=None, analyses: dict | None = None, records: dict | None = None) -> Studies:
    """The records of every study from the runs' outcomes (``records``: their
    :func:`run_records`, if already made) and the analyses that need no run (``analyses``'
    ``"pid"`` and ``"loop_margins"`` where given, see :func:`side_analyses`, else computed here)."""
    analyses = analyses or {}
    rec = run_records(outcomes) if records is None else records
    main = rec["main"]
    default_main = [r for r in main if r.configuration == "default" and r.controller in adaptive_controllers()]
    convergence = tuple(_convergence(r) for r in default_main)
    dist = tuple(x for x in (_disturbance_estimate(r) for r in default_main if r.case == "sine1"
                             and r.controller == "fofa") if x is not None)
    excitation = tuple(x for x in (_excitation(r) for r in default_main) if x is not None)
    printed, default = FOFA.paper_literal(), FOFA()
    theorem = TheoremRecord(check_gains(printed), check_gains(default), default.eps, default.lam, default.beta1)
    return Studies(
        **rec, pid=analyses["pid"] if "pid" in analyses else pid_stability(), theorem=theorem,
        convergence=convergence, disturbance_estimate=dist, excitation=excitation, defaults=tuple(differing_defaults()), not_printed=not_printed(),
        plant_theta=tuple(map(float, PlantParams().theta)),
        printed_theta_bounds=(tuple(printed.theta_min), tuple(printed.theta_max)),
        theta1_min_printed=float(printed.theta_min[0]),
        theta1_min_default=float(min(gamma_subject(c).theta_min[0] for c in adaptive_controllers())),
        u_max=float(PlantParams().u_max), omega0_default=float(LOFC().omega0),
        n_runs=len(outcomes), batch_calls=tuple(calls), duration_scale=float(duration_scale),
        outcomes=tuple(outcomes), robustness=robustness, fairness=fairness,
        theta1_min_fofa_default=float(default.theta_min[0]),
        loop_margins=analyses["loop_margins"] if "loop_margins" in analyses else loop_margins_study(),
        family=tuple(run_family()), pareto=pareto, **_stored_studies())


def _stored_studies() -> dict:
    """The studies the package stores as data, read and not re-run, each None where the package
    holds none: the selection (:mod:`.selection`), super-twisting (:mod:`.super_twisting`) and
    observer-gain (:mod:`.observer_gain`) studies, the published cylinders' runs (:mod:`.cylinders`)
    the observer bound across cylinders (:mod:`.observer_scaling`) and every controller on the
    generated cylinders (:mod:`.on_generated`)."""
    from . import cylinders, observer_gain, observer_scaling, on_generated, selection, super_twisting

    def read(path, load):
        return load() if path.exists() else None

    return {"selection": read(selection.SELECTION_PATH, selection.load_selection),
            "super_twisting": read(super_twisting.STUDY_PATH, super_twisting.load_study),
            "observer_gain": read(observer_gain.STUDY_PATH, observer_gain.load_study),
            "cylinders": read(cylinders.CYLINDERS_PATH, cylinders.load_cylinders),
            "observer_scaling": read(observer_scaling.STUDY_PATH, observer_scaling.load_study),
            "on_generated": read(on_generated.STUDY_PATH, on_generated.load_study)}


def run_studies(*, duration_scale: float = 1.0, progress: bool = False, threads: int | None = None,
                concurrent: bool | None = None, on_runs=None, config=None, started: Started | None = None) -> Studies:
    """Plan, run (in batches) and compute every study.

    ``config``: a :class:`~hydroservo.config.Config` whose cylinder gets the report's
    own-cylinder studies too (:mod:`.own`: its controllers on its plant, the published-cylinder
    runs and the reference family); None: none.

    ``concurrent``: compute :func:`beside_simulations` (the analyses that run no simulation and,
    with a warm cache, the printed PID's runs at Ts = 1 µs) in a second process while the other
    simulations run here (None: where there are 2 or more CPUs); the records are the same either
    way.
    ``on_runs``: called with :func:`runs_only`'s Studies as soon as the plan's runs are done,
    before the robustness and fairness studies (the report starts drawing their figures then).
    ``started``: what :func:`start_beside` started for this call (None: it is called here, with
    ``duration_scale``, ``progress`` and ``concurrent``)."""
    from . import fairness
    from . import robustness as rb

    quick = duration_scale < 1.0
    if started is None:
        started = start_beside(duration_scale=duration_scale, progress=progress, concurrent=concurrent)
    warm, side, pid_here, side_what = started.warm, started.side, started.pid_here, started.side_what
    specs = plan()

    def begin(text: str) -> float:
        return announce(text, quick, progress)

    def end(text: str, t0: float) -> None:
        if progress:
            print(f"{text} done in {time.perf_counter() - t0:.1f} s", file=sys.stderr, flush=True)

    pid_runs = {}
    if pid_here:
        t0 = begin(f"printed PID at Ts = 1 µs on {', '.join(fairness.PID_SIMULATED_CASES)} (one streamed run each)")
        pid_runs = fairness.simulate_printed_pid(fairness.PID_SIMULATED_CASES)
        end("printed PID at Ts = 1 µs", t0)
    t0 = begin(f"main, Γ, noise, ω, discretisation, valve and delay studies: {len(specs)} runs")
    outcomes, calls = run_all(specs, duration_scale=duration_scale, progress=progress, threads=threads)
    end("main studies", t0)
    records = run_records(outcomes)
    if on_runs is not None:
        on_runs(runs_only(outcomes, calls, duration_scale, records))
    t0 = begin("robustness envelope study")
    study = rb.run_study(quick=quick)
    end(f"robustness envelope study: {sum(r.n for r in study.envelope)} runs,", t0)
    t0 = begin("fair-baselines study")
    fair = fairness_study(quick)
    end(f"fair-baselines study: {len(fair.point_labels) * len(fair.results)} runs,", t0)
    t0 = time.perf_counter()
    analyses = side.result()
    if progress:
        print(f"{side_what} done in {analyses['seconds']:.1f} s"
              + (f" (beside the simulations; waited {time.perf_counter() - t0:.1f} s)" if side.elsewhere else ""),
              file=sys.stderr, flush=True)
    if "pid_continuous" in analyses:
        fair = replace(fair, pid_continuous=fairness.with_simulated(analyses["pid_continuous"],
                                                                    {**pid_runs, **analyses["pid_runs"]}))
    pareto = pareto_study()
    out = compute(outcomes, calls, duration_scale, robustness=study, fairness=fair, pareto=pareto,
                  analyses=analyses, records=records)
    if config is not None:
        from .own import own_cylinder_study

        t0 = begin(f"your cylinder ({config.source}): the published-cylinder runs and the reference family")
        out = replace(out, own=own_cylinder_study(config))
        end("your cylinder's studies", t0)
    if warm is not None:
        warm.result()  # long done: the loops it compiled were loaded from the cache
    return out


def pareto_study():
    """The stored Pareto fronts (:func:`hydroservo.experiments.studies.pareto.study`: read from the
    package data, not re-run; the same in a quick report)."""
    from . import pareto

    return pareto.study()


def fairness_study(quick: bool):
    """The fair-baselines ranking (:mod:`hydroservo.experiments.studies.fairness`): the committed tuned gains
    re-evaluated on the envelope sample; a quick report ranks on one random point per case, 3 s runs.
    Without the printed PID's continuous-time record, which :func:`run_studies` computes apart
    (:func:`side_analyses` and :func:`.fairness.simulate_printed_pid`)."""
    from . import fairness

    if quick:
        return fairness.study(n=1, pid_continuous=False, duration=3.0)
    return fairness.study(pid_continuous=False)
