"""Sampling FOFA's super-twisting term: explicit, as printed, against implicit (issue 14, item 8).

With the explicit sampling, FOFA's control activity was about 1,500 V/s of u total variation on
sine2 with no noise, against LOFC's 0.4: the sampled super-twisting term ``−β1|s|^½ sign(s) + u_n``
of eq. (21) has an effective gain β1/|s|^½, which for |s| < (Ts·β1/2)² (0.05 m/s³ at β1 = 916,
Ts = 0.5 ms) exceeds the 2/Ts at which a sampled loop oscillates, and in tracking |s| is
0.004-0.02 m/s³. The implicit discretisation
(:func:`hydroservo.controllers.fofa.implicit_super_twisting`, ``FOFA.st_discretisation``) lands
on s = 0 without overshoot instead.

The study compares, on the selection study's design set and objective (:mod:`.selection`):

* ``default``: ``FOFA()``, the selection study's point (explicit sampling);
* ``default, sampled implicitly``: the same gains with ``st_discretisation="implicit"`` (the sampling alone);
* ``explicit, tuned further`` and ``implicit, tuned``: one CMA-ES run each of the selection study's
  budget and seed, from the default, with the explicit or the implicit sampling (:func:`tune_variant`):
  the same further effort for both samplings, so the two are compared like for like.

For each: its design score, its held-out ranking on both plant models, FOFA's weak spots of
issue 14 (p2p at σ_y = 10 µm over 8 seeds, spool lags of 0.5-2 ms, and the nominal runs of the
paper's three references: accuracy and activity), and the assumption of the stability argument
for the composite law along the nominal runs (:func:`hydroservo.analysis.composite.observer_input_rate`).
A scan of the observer gain L of eq. (16) without and with a 2 ms spool lag (:func:`run_lag_scan`,
``--lag-scan`` re-runs it alone) shows what sets the spool-lag sensitivity.
The class default stays the selection study's point: the baselines had one tuner run each, and a
second run for FOFA alone would be unequal effort.

Stored in ``super_twisting.json`` by ``python -m hydroservo.experiments.studies.super_twisting``
(a few minutes); the report reads it and
``tests/test_super_twisting.py`` re-runs part of it.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

from ..._version import __version__
from ...controllers.fofa import FOFA
from ...plants.cylinder import PlantParams
from ...plants.servo_valve import ServoValvePlantParams
from ...simulation.settings import RunSettings
from ..scenario import Scenario, run_scenarios
from . import selection as sel

__all__ = ["STUDY_PATH", "VARIANTS", "TUNED", "variants", "tune_variant", "design_scores", "weak_spot_cases",
           "run_weak_spots", "observer_rates", "lag_scan_cases", "run_lag_scan", "run_study", "load_study"]

STUDY_PATH = Path(__file__).with_name("super_twisting.json")
VARIANTS = ("default", "default, sampled implicitly", "explicit, tuned further", "implicit, tuned")
#: The tuned variants and their sampling.
TUNED = {"explicit, tuned further": "explicit", "implicit, tuned": "implicit"}
#: FOFA's weak spots of issue 14: p2p at 10 µm noise over these seeds, and these spool lags [s].
NOISY_P2P_STD, NOISY_P2P_SEEDS = 1e-5, tuple(range(8))
SPOOL_LAGS = (0.5e-3, 1e-3, 2e-3)
NOMINAL_CASES = ("sine1", "sine2", "p2p")


def variants(tuned_fields: dict | None = None) -> dict:
    """``{variant: FOFA}``; the tuned ones where ``tuned_fields`` (``{variant: fields}``) gives them."""
    out = {"default": FOFA(), "default, sampled implicitly": FOFA(st_discretisation="implicit")}
    for name, fields in (tuned_fields or {}).items():
        out[name] = FOFA(**{k: sel._tuplify(v) for k, v in fields.items()})
    return out


def tune_variant(sampling: str, budget: int = sel.BUDGET, seed: int = sel.SEED, progress: bool = False):
    """One CMA-ES run with the selection study's objective, budget, seed and FOFA search space,
    from the default with ``st_discretisation=sampling``."""
    from ..tuning import tune
    from ..tuning.space import fofa_composite_space

    space = fofa_composite_space()
    space = dataclasses.replace(space, base_overrides={**space.base_overrides, "st_discretisation": sampling})
    return tune("fofa", sel.design_objective(), budget=budget, seed=seed, space=space, progress=progress,
                constraints_on="nominal")


def design_scores(controllers: dict) -> dict:
    """``{variant: {"score", "fails", "p90"}}`` on the selection study's design set and objective."""
    from ..tuning.objective import evaluate_candidates

    objective = sel.design_objective()
    names = list(controllers)
    scores, values = evaluate_candidates([controllers[n] for n in names], objective)
    return {n: {"score": float(sc), "fails": int(np.sum(v >= objective.penalty)),
                "p90": float(np.percentile(v, 90))} for n, sc, v in zip(names, scores, values)}


def weak_spot_cases() -> list[tuple]:
    """(label, plant, reference, settings, seed) of the weak-spot runs."""
    base = RunSettings(duration=sel.DURATION, steady_window=sel.WINDOW)
    cases = [(f"{ref}: nominal", PlantParams(), ref, base, 0) for ref in NOMINAL_CASES]
    cases += [(f"p2p: σ_y = 10 µm, seed {s}", PlantParams(), "p2p", dataclasses.replace(base, noise_std=NOISY_P2P_STD), s)
              for s in NOISY_P2P_SEEDS]
    cases += [(f"{ref}: spool lag {tau * 1e3:g} ms", ServoValvePlantParams(tau_v=tau), ref, base, 0)
              for ref in ("sine2", "p2p") for tau in SPOOL_LAGS]
    return cases


def run_weak_spots(controllers: dict, cases=None) -> dict:
    """``{variant: [record, ...]}`` over ``cases`` (default :func:`weak_spot_cases`; records as the
    selection study's)."""
    cases = weak_spot_cases() if cases is None else cases
    scenarios = [Scenario(plant, ctrl, ref, settings, seed, nominal=PlantParams(), label=label,
                          tags={"variant": name})
                 for name, ctrl in controllers.items() for label, plant, ref, settings, seed in cases]
    out = {name: [] for name in controllers}
    for o in run_scenarios(scenarios, on_error="record"):
        out[o.scenario.tags["variant"]].append(sel._record(o))
    return out


def observer_rates(controllers: dict) -> dict:
    """``{variant: {case: rate record}}``: |ẇ| of the observer's unknown input against L on the
    nominal runs of :data:`NOMINAL_CASES`, after 1 s."""
    from ...analysis.composite import observer_input_rate
    from ...simulation.single import simulate

    out = {}
    for name, ctrl in controllers.items():
        out[name] = {}
        for case in NOMINAL_CASES:
            r = observer_input_rate(simulate(PlantParams(), ctrl, case, duration=sel.DURATION), after=1.0)
            out[name][case] = {"median": r.median, "p99": r.p99, "max": r.max, "share_within": r.share_within,
                               "L": r.L}
    return out


#: The observer gains L [m/s⁵] of the spool-lag scan (the default's is 5000), and its lags [s].
LAG_SCAN_L = (2000.0, 5000.0, 20000.0, 1e5)
LAG_SCAN_TAUS = (0.0, 2e-3)


def lag_scan_cases() -> list[tuple]:
    """(label, L, spool lag) of the spool-lag scan: the default on sine2, nominal plant, noise-free."""
    return [(f"L = {lip:g}, spool lag {tau * 1e3:g} ms", lip, tau) for lip in LAG_SCAN_L for tau in LAG_SCAN_TAUS]


def run_lag_scan(cases=None) -> list[dict]:
    """The default FOFA with each observer gain L of :data:`LAG_SCAN_L`, without and with a 2 ms
    spool lag (records as the selection study's, plus L and the lag)."""
    cases = lag_scan_cases() if cases is None else cases
    base = RunSettings(duration=sel.DURATION, steady_window=sel.WINDOW)
    scenarios = [Scenario(ServoValvePlantParams(tau_v=tau) if tau > 0.0 else PlantParams(), FOFA(L=lip), "sine2",
                          base, 0, nominal=PlantParams(), label=label) for label, lip, tau in cases]
    return [{**sel._record(o), "L": lip, "tau_v": tau}
            for o, (_, lip, tau) in zip(run_scenarios(scenarios, on_error="record"), cases)]


def run_study(path=STUDY_PATH, budget: int = sel.BUDGET, seed: int = sel.SEED, progress: bool = True) -> dict:
    """Tune the two further variants, score every variant on the design set, run the held-out
    set, the weak spots and the observer-rate check, and write the record to ``path``."""
    from ...outcomes.results import json_safe

    t0 = time.perf_counter()
    tuned = {}
    for name, sampling in TUNED.items():
        if progress:
            print(f"super-twisting study: tuning '{name}' ({budget} evaluations)", file=sys.stderr, flush=True)
        res = tune_variant(sampling, budget, seed, progress)
        tuned[name] = {"fields": res.record()["fields"], "best_value": res.best_value, "start_value": res.start_value,
                       "evaluations": res.evaluations}
    ctrls = variants({n: t["fields"] for n, t in tuned.items()})
    if progress:
        print("super-twisting study: design scores, held-out, weak-spot and observer-rate runs", file=sys.stderr,
              flush=True)
    data = json_safe({
        "provenance": {"hydroservo": __version__, "date": datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
                       "budget": budget, "seed": seed, "optimiser": "CMA-ES (cma)",
                       "objective": sel.design_objective().to_dict(), "elapsed_s": None},
        "tuned": tuned, "design": design_scores(ctrls),
        "held_out": sel.run_held_out(ctrls), "weak_spots": run_weak_spots(ctrls),
        "observer_rates": observer_rates(ctrls), "lag_scan": run_lag_scan(),
    })
    data["provenance"]["elapsed_s"] = time.perf_counter() - t0
    Path(path).write_text(json.dumps(data, indent=1) + "\n", encoding="utf-8")
    return data


def load_study(path=STUDY_PATH) -> dict:
    """The stored study (:func:`run_study`)."""
    return json.loads(Path(path).read_text(encoding="utf-8"))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m hydroservo.experiments.studies.super_twisting",
                                 description=__doc__.splitlines()[0])
    ap.add_argument("--budget", type=int, default=sel.BUDGET)
    ap.add_argument("--seed", type=int, default=sel.SEED)
    ap.add_argument("--out", default=str(STUDY_PATH))
    ap.add_argument("--lag-scan", action="store_true",
                    help="re-run only the spool-lag scan and write it into the stored study (seconds)")
    args = ap.parse_args(argv)
    if args.lag_scan:
        data = load_study(args.out)
        data["lag_scan"] = run_lag_scan()
        Path(args.out).write_text(json.dumps(data, indent=1) + "\n", encoding="utf-8")
        for r in data["lag_scan"]:
            print(f"{r['label']:32s} {r['status']:14s} {r['steady_max_abs_error']}")
        return 0
    data = run_study(args.out, args.budget, args.seed)
    for name, d in data["design"].items():
        print(f"design   {name:28s} score {d['score']:.4g} (fails {d['fails']}, p90 {d['p90']:.3g} m)")
    for model, recs in data["held_out"].items():
        for r in sel.ranking(recs):
            print(f"held-out {model:11s} {r['controller']:28s} {r['completed']}/{r['runs']}, p90 {r['p90_error']:.3g} m, "
                  f"u TV {r['median_u_tv']:.3g} V/s")
    for name, recs in data["observer_rates"].items():
        print(name, {c: f"median {v['median']:.3g}, p99 {v['p99']:.3g}" for c, v in recs.items()})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
