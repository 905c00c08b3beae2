"""Fair baselines: FOFA, LOFC and PID tuned by the same tuner, on the same objective and budget,
then ranked on the robustness envelope (issue 6, items 4-5).

Two steps, because they cost very different amounts of time:

* :func:`run_tuning` (``python3 -m hydroservo.experiments.studies.fairness --tune``, minutes) tunes every
  controller with :func:`hydroservo.experiments.tuning.tune` on :func:`fair_objective` with one budget and
  seed, and writes the results, with the objective, budget, seed and each search's history, to
  :data:`TUNED_PATH` (committed as data). It also simulates the printed PID at Ts = 1 µs on
  every case (the continuous-time PID study, ~1 min).
* :func:`study` (seconds; what the report runs) loads those results and re-evaluates them:
  every controller on the same envelope sample (:func:`ranking_points`) through
  :func:`hydroservo.experiments.envelope.evaluate`, a ranking by the worst case and per-point
  wins, as a :class:`FairnessRecords`.

Every model-based controller gets the same knowledge: θ̂(0) = the nominal plant's θ.

The report judges, words and draws the records (its findings, section 6 and figures of
REPORT.md); ~25 s on 2 cores, of which ~7 s the printed PID at 1 µs on sine2::

    from hydroservo.experiments.studies import fairness
    rec = fairness.study()                       # FairnessRecords
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ...errors import ParameterError
from ...plants.cylinder import PlantParams
from ...registry import controller_entry
from ...simulation.settings import PAPER_DT
from .. import envelope

__all__ = ["TUNED_PATH", "FAIR_BUDGET", "FAIR_SEED", "PAPER_PID", "fair_objective", "run_tuning", "load_tuned",
           "tuned_controllers", "ranking_points", "ControllerResult", "PIDContinuousRecord", "FairnessRecords",
           "study", "pid_continuous_study", "with_simulated", "simulate_printed_pid", "PID_SIMULATED_CASES",
           "main"]

#: Where the tuned gains live (committed data; :func:`run_tuning` rewrites it).
TUNED_PATH = Path(__file__).with_name("fairness_tuned.json")
#: Budget (candidate evaluations) and seed given to every controller.
FAIR_BUDGET = 1000
FAIR_SEED = 0
#: The paper's PID figures (final-5 s max |e| on the sines, chattering on p2p) [m].
PAPER_PID = {"sine1": 4.9e-4, "sine2": 5.28e-4, "p2p": 4e-5}
#: Order and labels of the controllers of the study.
CONTROLLERS = ("fofa", "lofc", "pid")


def fair_objective():
    """The one objective every controller is tuned on: the worst final-5 s max |e| over the three
    cases on the nominal plant at Ts = 0.5 ms, noise-free and with σ_y = 1e-5 m (the envelope's
    largest noise; seeds 0 and 1). The envelope itself is kept for the ranking (out of sample)."""
    from ..tuning import Objective

    return Objective.build(cases=("sine1", "sine2", "p2p"), noise_std=(0.0, 1e-5), seeds=(0, 1))


def run_tuning(budget: int = FAIR_BUDGET, seed: int = FAIR_SEED, path=TUNED_PATH, controllers=CONTROLLERS,
               continuous_cases=("sine1", "sine2", "p2p"), progress: bool = True) -> dict:
    """Tune every controller on :func:`fair_objective` with the same budget and seed; write and
    return the data (gains, objective, budget, seed, constraints, histories)."""
    from ..._version import __version__
    from ..tuning import tune

    objective = fair_objective()
    data = {"hydroservo_version": __version__, "budget": budget, "seed": seed, "objective": objective.to_dict(),
            "controllers": {}}
    for name in controllers:
        if progress:
            print(f"tuning {name} (budget {budget}, seed {seed})", flush=True)
        res = tune(name, objective, budget=budget, seed=seed)
        data["controllers"][name] = res.record()
    if continuous_cases:
        if progress:
            print("printed PID at Ts = 1 µs", flush=True)
        data["pid_continuous"] = {c: v for c, v in _simulate_printed_pid(tuple(continuous_cases)).items()}
    Path(path).write_text(json.dumps(data, indent=1) + "\n", encoding="utf-8")
    return data


def load_tuned(path=TUNED_PATH) -> dict:
    """The data written by :func:`run_tuning`."""
    p = Path(path)
    if not p.is_file():
        raise ParameterError("path", str(p), "a file written by run_tuning (python3 -m hydroservo.experiments.studies.fairness --tune)")
    return json.loads(p.read_text(encoding="utf-8"))


def _tuplify(x):
    return tuple(x) if isinstance(x, list) else x


def tuned_controllers(data: dict | None = None) -> dict:
    """{name: controller} built from the tuned fields: every field as it was when tuned
    (``all_fields``, written when the class defaults moved on to the selection study), or the
    class defaults + the written fields."""
    data = load_tuned() if data is None else data
    out = {}
    for name, rec in data["controllers"].items():
        if "all_fields" in rec:
            out[name] = controller_entry(name).cls(**{k: _tuplify(v) for k, v in rec["all_fields"].items()})
            continue
        fields = {k: _tuplify(v) for k, v in rec["fields"].items() if v is not None}
        out[name] = controller_entry(name).make("default", **fields)
    return out


def ranking_points(n: int = 12, seed: int = 1) -> list:
    """The envelope sample the controllers are ranked on: ``n`` random points per case
    (:func:`hydroservo.experiments.envelope.sample`), the four corners of (m, kt) per case, and the nominal
    point per case noise-free and at σ_y = 1e-5 m."""
    pts = envelope.sample(n, seed)
    pts += envelope.corners(("plant.m", "plant.kt"))
    for case in envelope.CASES:
        pts.append(envelope.nominal_point(case))
        pts.append(envelope.nominal_point(case, **{"simulation.noise_std": 1e-5}))
    return pts


@dataclass(frozen=True)
class ControllerResult:
    """One controller on the ranking points."""

    label: str
    name: str
    source: str  # "tuned" or "defaults"
    params: dict
    tuning_value: float | None
    constraints: str
    worst: float  # worst completed run (NaN if none completed)
    worst_point: str
    completed: int
    n_points: int
    median: float  # over all points, a stopped run counting as inf
    per_case_worst: dict  # case -> (worst completed, number stopped)
    stopped_points: tuple
    stop_reasons: dict  # status -> count, of the runs that stopped early
    nominal: dict  # case -> noise-free nominal final-5 s max |e|
    noisy: dict  # case -> σ_y = 1e-5 nominal
    values: np.ndarray = field(repr=False, compare=False)  # per point (inf: stopped)


@dataclass(frozen=True)
class PIDContinuousRecord:
    """Whether the paper's PID numbers come from a continuous-time PID: the printed gains
    analysed in continuous time and sampled (python-control), and simulated at Ts = 1 µs."""

    gains: tuple
    continuous_poles: tuple
    continuous_stable: bool
    sampled_radius_05ms: float
    max_stable_dt: float
    simulated: dict  # case -> {"dt", "steady_max_abs_error", "chattering_amplitude", "final_abs_error", "status"}
    paper: dict  # case -> the paper's PID figure [m] (:data:`PAPER_PID`)


@dataclass(frozen=True)
class FairnessRecords:
    """The fairness study: tuning record, ranking, per-point wins and who beats FOFA where."""

    budget: int
    seed: int
    objective: str
    envelope: str
    point_labels: tuple
    results: tuple  # ControllerResult, ranked (best first)
    wins: dict  # label -> number of points where it has the smallest error
    beats: tuple  # (baseline label, FOFA label, points where the baseline is better, example label)
    pid_continuous: PIDContinuousRecord | None
    histories: dict  # name -> [(evaluations, best so far, ...)]
    #: Points kept apart because their reference is infeasible for their plant: (label, limits).
    infeasible: tuple = ()


#: The cases whose printed PID at Ts = 1 µs the report simulates (the others are read from
#: :data:`TUNED_PATH`, written by :func:`run_tuning`).
PID_SIMULATED_CASES = ("sine2",)


def simulate_printed_pid(cases, dt: float = 1e-6) -> dict:
    """The printed PID simulated at Ts = ``dt`` on each of ``cases`` (its default duration; one
    streamed run each): case -> {"dt", "status", and its final-5 s, chattering, final, max |e|
    and max |u| metrics}."""
    from ...controllers import PID
    from ...signals.references import reference
    from ...simulation.batch import simulate_batch

    out = {}
    for case in cases:
        ref = reference(case)
        b = simulate_batch(PlantParams(), PID.paper_literal(), ref, duration=ref.default_duration, dt=dt)
        m = b.metrics
        out[case] = {"dt": dt, "status": str(b.status[0]),
                     **{k: float(m[k][0]) for k in ("steady_max_abs_error", "chattering_amplitude",
                                                    "final_abs_error", "max_abs_error", "max_abs_u")}}
    return out


_simulate_printed_pid = simulate_printed_pid


def pid_continuous_study(simulate_cases=PID_SIMULATED_CASES, stored: dict | None = None) -> PIDContinuousRecord:
    """The printed PID (4000, 2000, 4500): continuous-time poles, the sampled loop at 0.5 ms, the
    largest stable Ts (python-control), and runs at Ts = 1 µs (``simulate_cases`` now; the other
    cases from ``stored``, the data of :func:`run_tuning`)."""
    from ...linear.loop import (
        analyze_pid_continuous,
        analyze_pid_loop,
        max_stable_dt,
    )
    from ...controllers import PID

    pid, plant = PID.paper_literal(), PlantParams()
    cont = analyze_pid_continuous(plant, pid)
    sampled = analyze_pid_loop(plant, pid, PAPER_DT)
    ts_max = max_stable_dt(plant, pid, 1e-7, PAPER_DT)
    rec = PIDContinuousRecord((pid.kp, pid.ki, pid.kd), tuple(complex(p) for p in cont.poles), cont.stable,
                              sampled.spectral_radius, ts_max, dict(stored or {}), dict(PAPER_PID))
    return with_simulated(rec, _simulate_printed_pid(tuple(simulate_cases)) if simulate_cases else {})


def with_simulated(rec: PIDContinuousRecord, simulated: dict) -> PIDContinuousRecord:
    """``rec`` with the runs ``simulated`` (case -> :func:`_simulate_printed_pid`'s entry) in place
    of its stored ones (so that the analysis and the 1 µs runs may be computed apart)."""
    sim = dict(rec.simulated)
    sim.update(simulated)
    return replace(rec, simulated=sim)


def study(path=TUNED_PATH, n: int = 12, seed: int = 1, pid_continuous: bool = True,
          include_defaults: bool = True, threads: int | None = None, duration: float | None = None) -> FairnessRecords:
    """Re-evaluate the tuned controllers (and FOFA's current defaults) on the envelope sample
    (``duration``: each case's own, or shorter for quick checks)."""
    from ...controllers import FOFA

    data = load_tuned(path)
    ctrls = tuned_controllers(data)
    entries = []
    for name in CONTROLLERS:
        if name in ctrls:
            rec = data["controllers"][name]
            entries.append((f"{controller_entry(name).display} (tuned)", name, "tuned", ctrls[name], rec))
    if include_defaults:
        entries.append(("FOFA (defaults)", "fofa", "defaults", FOFA(), None))
    pts, infeasible = [], []
    for p in ranking_points(n, seed):  # an infeasible point is kept apart, no controller blamed (the shared rule)
        f = p.feasibility(None, duration)
        if f.feasible:
            pts.append(p)
        else:
            infeasible.append((_point_label(p), f.reason))
    labels = tuple(_point_label(p) for p in pts)
    results = []
    for label, name, source, ctrl, rec in entries:
        ev = envelope.evaluate(ctrl, pts, threads=threads, duration=duration)
        vals = np.where(ev.ok, np.abs(ev.metrics["steady_max_abs_error"]), np.inf)
        vals = np.where(np.isnan(vals), np.inf, vals)
        fin = np.isfinite(vals)
        worst_i = int(np.argmax(np.where(fin, vals, -1.0)))
        worst = float(vals[worst_i]) if fin.any() else math.nan
        per_case = {}
        for c in envelope.CASES:
            sel = np.array([p.case == c for p in pts])
            per_case[c] = (float(vals[sel & fin].max()) if (sel & fin).any() else math.nan, int((sel & ~fin).sum()))
        nominal, noisy = {}, {}
        for i, p in enumerate(pts):
            if all(p.values[k] == envelope.nominal_values()[k] for k in p.values if k != "simulation.noise_std"):
                (nominal if p.noise_std == 0 else noisy)[p.case] = float(vals[i])
        if rec is not None:
            params = {k: rec["fields"][k] for k in rec["best_params"]}
            tv, cons = rec["best_value"], rec["constraints"].get("text", "")
        else:
            params = {"k1": ctrl.k1, "k2": ctrl.k2, "beta1": ctrl.beta1, "gamma": ctrl.gamma, "theta0": ctrl.theta0}
            from ..tuning import constraint_report

            tv, cons = None, constraint_report(ctrl)["text"]
        if name == "fofa":  # the two FOFA rows differ in their adaptation law too: say which
            params["adaptation"] = ctrl.adaptation
        results.append(ControllerResult(label, name, source, params, tv, cons, worst, labels[worst_i],
                                        int(fin.sum()), len(pts), float(np.median(vals)), per_case,
                                        tuple(labels[i] for i in np.flatnonzero(~fin)), _reasons(ev, fin), nominal,
                                        noisy, vals))
    results.sort(key=lambda r: (r.n_points - r.completed, r.worst if math.isfinite(r.worst) else math.inf, r.median))
    table = np.array([r.values for r in results])
    best = np.argmin(table, axis=0)
    wins = {r.label: int((best == i).sum()) for i, r in enumerate(results)}
    beats = []
    fofas = [r for r in results if r.name == "fofa"]
    for b in (r for r in results if r.name != "fofa"):
        for f in fofas:
            better = np.flatnonzero(b.values < f.values)
            example = labels[int(better[np.argmax(f.values[better] / b.values[better])])] if better.size else ""
            beats.append((b.label, f.label, int(better.size), example))
    pc = None
    if pid_continuous:
        pc = pid_continuous_study(PID_SIMULATED_CASES, stored=data.get("pid_continuous"))
    env_desc = (f"{len(pts)} points: {n} random envelope points per case (seed {seed}), the (m, kt) corners "
                f"of each case, and the nominal point per case noise-free and at σ_y = 1e-5 m")
    if infeasible:
        env_desc += (f"; {len(infeasible)} more kept apart, infeasible for their plant: "
                     + ", ".join(f"{lab} ({lim})" for lab, lim in infeasible))
    hist = {name: rec.get("history", []) for name, rec in data["controllers"].items()}
    return FairnessRecords(int(data["budget"]), int(data["seed"]), data["objective"]["description"], env_desc, labels,
                           tuple(results), wins, tuple(beats), pc, hist, tuple(infeasible))


def _point_label(p) -> str:
    return p.label() + ("" if p.noise_std == 0 else f" (seed {p.seed})")


def _reasons(ev, finite) -> dict:
    out: dict[str, int] = {}
    for st, f in zip(ev.status, finite):
        if not f:
            key = str(st) if st != "ok" else "ok, metric undefined"
            out[key] = out.get(key, 0) + 1
    return out


def main(argv=None) -> int:
    """``--tune`` re-tunes (minutes) and rewrites the data; then the study is re-evaluated and its
    ranking printed (the report's section 6 words it: :func:`hydroservo.report.sections.fairness.render_markdown`)."""
    import argparse

    ap = argparse.ArgumentParser(prog="python3 -m hydroservo.experiments.studies.fairness",
                                 description="Fair baselines: --tune re-tunes (minutes) and rewrites the data; "
                                             "otherwise the study is re-evaluated and its ranking printed.")
    ap.add_argument("--tune", action="store_true", help="re-tune every controller and rewrite the data file")
    ap.add_argument("--budget", type=int, default=FAIR_BUDGET)
    ap.add_argument("--seed", type=int, default=FAIR_SEED)
    ap.add_argument("--data", default=str(TUNED_PATH), help="the tuned-gains file")
    args = ap.parse_args(argv)
    if args.tune:
        run_tuning(args.budget, args.seed, args.data)
    rec = study(args.data)
    for i, r in enumerate(rec.results, 1):
        worst = f"worst completed run {r.worst:.3g} m at {r.worst_point}" if math.isfinite(r.worst) else "none completed"
        print(f"{i}. {r.label}: {r.completed}/{r.n_points} completed, {worst}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
