"""Pareto fronts of FOFA, LOFC, PID and PIDFF (issue 14, item 5): nominal accuracy, envelope p90
and control activity, one search per controller with the same budget, seed policy and design set.

Two steps, because they cost very different amounts of time:

* :func:`run_search` (``python3 -m hydroservo.experiments.studies.pareto --search``, ~40 min on
  one core; or ``hydroservo pareto``) runs :func:`hydroservo.experiments.tuning.pareto.pareto_search`
  for every controller on the selection study's design set (:func:`shared_design_set`) and writes the fronts, with their provenance (budget, seed, design set,
  optimiser, library versions, date), to :data:`FRONTS_PATH` (committed as package data);
* :func:`study` (milliseconds; what ``hydroservo reproduce`` runs) reads that file into a
  :class:`ParetoRecords`. Nothing is re-run.

* :func:`run_held_out` (``--held-out``, about a minute) judges points of each stored front on the
  selection study's held-out set (:mod:`.selection`: cases no design run saw, on both plant
  models): the knee and the best point of each objective (:func:`judged_points`), written to
  :data:`HELD_OUT_PATH`; :func:`study` attaches them to the records.

The report words the records (:mod:`hydroservo.report.sections.pareto`) and draws them
(:func:`hydroservo.plotting.plot_pareto_fronts`).
"""

from __future__ import annotations

import datetime
import json
import math
from dataclasses import dataclass
from pathlib import Path

from ...errors import ParameterError, ParameterTypeError
from ...registry import controller_entry

__all__ = ["FRONTS_PATH", "HELD_OUT_PATH", "judged_points", "run_held_out", "HeldOutJudgement", "PARETO_BUDGET", "PARETO_SEED", "CONTROLLERS", "FrontPoint", "ControllerFront",
           "ParetoRecords", "shared_design_set", "run_search", "load_fronts", "records_from_data", "study", "main"]

#: Where the fronts live (committed data; :func:`run_search` rewrites it).
FRONTS_PATH = Path(__file__).with_name("pareto_fronts.json")
#: The front points judged on the held-out set (:func:`run_held_out`).
HELD_OUT_PATH = Path(__file__).with_name("pareto_held_out.json")
#: Candidate evaluations per controller (1 start + 7 weights × 16 generations × 8) and the seed.
PARETO_BUDGET = 897
PARETO_SEED = 0
#: The controllers, in the order of the report's table.
CONTROLLERS = ("fofa", "lofc", "pid", "pidff")


def _versions() -> dict:
    from importlib.metadata import PackageNotFoundError, version

    from ..._version import __version__

    out = {"hydroservo": __version__}
    for dist in ("cma", "numpy", "numba", "control"):
        try:
            out[dist] = version(dist)
        except PackageNotFoundError:  # pragma: no cover
            out[dist] = None
    return out


def shared_design_set():
    """The selection study's design set (:func:`hydroservo.experiments.studies.selection.design_set`,
    the one every default is tuned on) as a :class:`~hydroservo.experiments.tuning.DesignSet`: its
    nominal-plant runs (each design reference noise-free and at σ_y = 1 µm) are the nominal runs,
    its envelope sample the envelope runs, with its run length and window."""
    from ...controllers import LOFC
    from ..tuning.pareto_design import DesignSet
    from . import selection

    pts = selection.design_set()
    n_nominal = 2 * len(selection.design_references())
    placeholder = LOFC()  # replaced by every candidate

    def scenarios(points):
        return [p.scenario(placeholder, duration=selection.DURATION, steady_window=selection.WINDOW) for p in points]

    names = [getattr(r, "name", r) for r in selection.design_references()]
    desc = (f"the selection study's design set: {len(names)} references ({', '.join(names)}), each on the nominal "
            f"plant noise-free and at σ_y = {selection.NOISE_STD:g} m ({n_nominal} nominal runs) and on "
            f"{selection.N_DESIGN_ENVELOPE} envelope points ({len(pts) - n_nominal} envelope runs: plant factors, "
            f"noise, Ts, delay, offset); {selection.DURATION:g} s runs, final {selection.WINDOW:g} s window")
    return DesignSet.from_scenarios(scenarios(pts[:n_nominal]), scenarios(pts[n_nominal:]), desc)


def run_search(budget: int = PARETO_BUDGET, seed: int = PARETO_SEED, path=FRONTS_PATH, controllers=CONTROLLERS,
               design=None, *, threads: int | None = 1, progress: bool = True) -> dict:
    """Search every controller's front on one design set (default :func:`shared_design_set`) with
    the same budget and seed; write (``path`` not None) and return the data."""
    from ..tuning.pareto import (ACTIVITY_PENALTY, DEFAULT_POPSIZE, DEFAULT_WEIGHTS, FAILURE_PENALTY,
                                 IDEAL_POINT, OBJECTIVE_LABELS, PERCENTILE, pareto_search)
    design = shared_design_set() if design is None else design
    names = tuple(controllers)
    if not names:
        raise ParameterError("controllers", names, "at least one controller")
    data = {"created": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
            "versions": _versions(), "budget": int(budget), "seed": int(seed), "popsize": DEFAULT_POPSIZE,
            "weights": [list(w) for w in DEFAULT_WEIGHTS], "ideal_point": list(IDEAL_POINT),
            "objectives": OBJECTIVE_LABELS, "failure_penalty": FAILURE_PENALTY, "activity_penalty": ACTIVITY_PENALTY,
            "percentile": PERCENTILE, "design": design.to_dict(), "controllers": {}}
    for name in names:
        res = pareto_search(name, design, budget=budget, seed=seed, threads=threads, progress=progress)
        data["optimiser"] = res.optimiser
        data["controllers"][res.controller] = res.record()
    if path is not None:
        Path(path).write_text(json.dumps(data, indent=1) + "\n", encoding="utf-8")
    return data


def load_fronts(path=FRONTS_PATH) -> dict:
    """The data written by :func:`run_search`."""
    p = Path(path)
    if not p.is_file():
        raise ParameterError("path", str(p), "a file written by run_search "
                             "(python3 -m hydroservo.experiments.studies.pareto --search, or hydroservo pareto)")
    return json.loads(p.read_text(encoding="utf-8"))


@dataclass(frozen=True)
class FrontPoint:
    """One non-dominated candidate: its three objectives, what is reported beside them, its gains."""

    nominal_error: float  # [m]
    envelope_p90: float  # [m]
    activity: float  # [V/s]
    chattering: float  # [m] (NaN: a nominal run failed)
    envelope_failures: int
    envelope_activity_median: float  # [V/s]
    params: dict

    @property
    def objectives(self) -> tuple:
        return (self.nominal_error, self.envelope_p90, self.activity)


@dataclass(frozen=True)
class ControllerFront:
    """One controller's front (ordered by nominal error) and its knee."""

    name: str
    display: str
    points: tuple
    knee: int
    evaluations: int
    feasible: int
    infeasible: int
    scaled: tuple = ()  # dimensions tuned as a factor of a printed vector (e.g. Γ)

    @property
    def knee_point(self) -> FrontPoint:
        return self.points[self.knee]


@dataclass(frozen=True)
class ParetoRecords:
    """The stored fronts of every controller, with their provenance."""

    budget: int
    seed: int
    popsize: int
    n_weights: int
    optimiser: str
    created: str
    versions: dict
    design: str
    n_nominal: int
    n_envelope: int
    failure_penalty: float
    activity_penalty: float
    percentile: float
    fronts: tuple
    steady_window: float = 5.0  # the final window every metric is taken over [s]
    nominal_noise: float = 0.0  # the largest σ_y of the nominal runs [m]
    held_out: tuple = ()  # HeldOutJudgement of judged front points (:func:`run_held_out`), if stored
    #: Design runs skipped as infeasible for their plant (:class:`~hydroservo.experiments.tuning.DesignSet`):
    #: (label, limits) each; no candidate was charged for them.
    skipped: tuple = ()

    def of(self, name: str) -> ControllerFront:
        for f in self.fronts:
            if f.name == name:
                return f
        raise KeyError(name)


def _num(x) -> float:
    return math.nan if x is None else float(x)


def records_from_data(data: dict) -> ParetoRecords:
    """The records of the data written by :func:`run_search` (a dict, as :func:`load_fronts` reads it)."""
    if not isinstance(data, dict):
        raise ParameterTypeError("data", data, "a dict as written by run_search")
    for key in ("budget", "seed", "controllers", "design"):
        if key not in data:
            raise ParameterError("data", f"a dict without {key!r}", "the data written by run_search")
    fronts = []
    for name, rec in data["controllers"].items():
        pts = tuple(FrontPoint(_num(p["nominal_error"]), _num(p["envelope_p90"]), _num(p["activity"]),
                               _num(p["chattering"]), int(p["envelope_failures"]), _num(p["envelope_activity_median"]),
                               dict(p["params"])) for p in rec["front"])
        if not pts:
            raise ParameterError(f"data.controllers.{name}.front", [], "at least one front point")
        knee = int(rec["knee"])
        if not 0 <= knee < len(pts):
            raise ParameterError(f"data.controllers.{name}.knee", knee, f"an index into its {len(pts)} front points")
        scaled = tuple(d["field"] for d in rec.get("space", []) if d.get("scale") is not None)
        fronts.append(ControllerFront(name, controller_entry(name).display, pts, knee, int(rec["evaluations"]),
                                      int(rec["feasible"]), int(rec["infeasible"]), scaled))
    d = data["design"]
    return ParetoRecords(int(data["budget"]), int(data["seed"]), int(data.get("popsize", 0)),
                         len(data.get("weights", [])), str(data.get("optimiser", "")), str(data.get("created", "")),
                         dict(data.get("versions", {})), str(d.get("description", "")), len(d.get("nominal", [])),
                         len(d.get("envelope", [])), float(data.get("failure_penalty", 1.0)),
                         float(data.get("activity_penalty", math.inf)), float(data.get("percentile", 90.0)),
                         tuple(fronts), float(d["nominal"][0].get("steady_window", 5.0)) if d.get("nominal") else 5.0,
                         max((float(r.get("noise_std", 0.0)) for r in d.get("nominal", [])), default=0.0),
                         skipped=tuple((str(x["label"]), ",".join(x["limits"])) for x in d.get("skipped", [])))


@dataclass(frozen=True)
class HeldOutJudgement:
    """One front point judged on the held-out set: which point, and its ranking row on each model
    (completed, runs, p90 of the final-window max |e| with failures at ∞, median u TV)."""

    controller: str
    label: str  # "knee", "best nominal", "best envelope", "least activity" (joined where one point is several)
    index: int
    rows: dict  # {model: {"completed", "runs", "p90_error", "median_u_tv", "failed"}}


def judged_points(front: ControllerFront) -> dict:
    """``{index: label}``: the knee and the point best in each objective (one point may be several)."""
    pts = front.points
    picks = [("knee", front.knee),
             ("best nominal", min(range(len(pts)), key=lambda i: pts[i].nominal_error)),
             ("best envelope", min(range(len(pts)), key=lambda i: pts[i].envelope_p90)),
             ("least activity", min(range(len(pts)), key=lambda i: pts[i].activity))]
    out: dict = {}
    for label, i in picks:
        out[i] = f"{out[i]}, {label}" if i in out else label
    return out


def front_controller(data: dict, name: str, index: int):
    """The controller of front point ``index`` of ``name`` in the stored data: the search's base
    (the class defaults with its base overrides) with the point's fields."""
    rec = data["controllers"][name]
    fields = {k: tuple(v) if isinstance(v, list) else v
              for k, v in {**rec.get("base_overrides", {}), **rec["front"][index]["fields"]}.items()}
    return controller_entry(name).make("default", **fields)


def run_held_out(fronts_path=FRONTS_PATH, path=HELD_OUT_PATH, progress: bool = True) -> dict:
    """Run :func:`judged_points` of every stored front on the selection study's held-out set, on
    both plant models, and write (``path`` not None) and return the data."""
    from ...outcomes.results import json_safe
    from . import selection as sel

    data = load_fronts(fronts_path)
    rec = records_from_data(data)
    ctrls, meta = {}, {}
    for f in rec.fronts:
        for i, label in judged_points(f).items():
            key = f"{f.name}#{i}"
            ctrls[key] = front_controller(data, f.name, i)
            meta[key] = {"controller": f.name, "label": label, "index": i}
    if progress:
        print(f"pareto: {len(ctrls)} front points on the held-out set", flush=True)
    held = sel.run_held_out(ctrls, progress=progress)
    points = []
    for key, m in meta.items():
        rows = {}
        for model, records in held.items():
            r = sel.ranking({key: records[key]})[0]
            rows[model] = {k: r[k] for k in ("completed", "runs", "p90_error", "median_u_tv", "failed")}
        points.append({**m, "held_out": rows})
    out = json_safe({"created": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
                     "versions": _versions(), "fronts_created": data.get("created"),
                     "held_out_cases": len(sel.held_out_cases()), "points": points})
    if path is not None:
        Path(path).write_text(json.dumps(out, indent=1) + "\n", encoding="utf-8")
    return out


def held_out_from_data(data: dict) -> tuple:
    """The :class:`HeldOutJudgement` records of the data written by :func:`run_held_out`."""
    out = []
    for p in data["points"]:
        rows = {m: {**r, "p90_error": math.inf if r["p90_error"] is None else float(r["p90_error"])}
                for m, r in p["held_out"].items()}
        out.append(HeldOutJudgement(str(p["controller"]), str(p["label"]), int(p["index"]), rows))
    return tuple(out)


def study(path=FRONTS_PATH, held_out_path=HELD_OUT_PATH) -> ParetoRecords:
    """The stored fronts as records (no run), with the held-out judgement of their points where
    it is stored."""
    import dataclasses

    rec = records_from_data(load_fronts(path))
    hp = Path(held_out_path) if held_out_path is not None else None
    if hp is not None and hp.is_file():
        rec = dataclasses.replace(rec, held_out=held_out_from_data(json.loads(hp.read_text(encoding="utf-8"))))
    return rec


def main(argv=None) -> int:
    """``--search`` re-runs the searches (about 40 min on one core) and rewrites the data; then the
    knee points are printed."""
    import argparse

    ap = argparse.ArgumentParser(prog="python3 -m hydroservo.experiments.studies.pareto",
                                 description="Pareto fronts: --search re-runs them and rewrites the data file; "
                                             "otherwise the stored knee points are printed.")
    ap.add_argument("--search", action="store_true", help="re-run every controller's search and rewrite the data")
    ap.add_argument("--budget", type=int, default=PARETO_BUDGET)
    ap.add_argument("--seed", type=int, default=PARETO_SEED)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--data", default=str(FRONTS_PATH), help="the fronts file")
    ap.add_argument("--held-out", action="store_true",
                    help="judge the knee and each objective's best point of every front on the held-out set")
    args = ap.parse_args(argv)
    if args.search:
        run_search(args.budget, args.seed, args.data, threads=args.threads)
    if args.held_out:
        run_held_out(args.data)
    rec = study(args.data)
    for f in rec.fronts:
        k = f.knee_point
        print(f"{f.display}: {len(f.points)} front points; knee nominal {k.nominal_error:.3g} m, envelope "
              f"p{rec.percentile:g} {k.envelope_p90:.3g} m ({k.envelope_failures}/{rec.n_envelope} fail), "
              f"TV(u)/s {k.activity:.3g} V/s, chattering {k.chattering:.3g} m; "
              + ", ".join(f"{p} = {x:.4g}" for p, x in k.params.items()))
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
