"""FOFA's observer gain L chosen on the design set, and judged on the held-out set (issue 14, item 8).

The super-twisting study's scan (:func:`.super_twisting.run_lag_scan`) showed that FOFA's
sensitivity to an unmodelled spool lag is set by the gain L of the Levant observer (eq. 16):
with the default's other gains, a lower L halves or better the error under a 2 ms lag. L was not
in the selection study's search space. This study puts it there, with everything else as the
selection study's FOFA run (:mod:`.selection`): the same objective and design set, the same
budget and seed, and the same start (:data:`START`, the class default that run started from), so
that FOFA gets the same design effort as every baseline, with one more dimension (L, log-scaled
over :data:`L_BOUNDS`). The result is then run on the selection study's held-out set on both
plant models, beside the default (read from ``selection.json``), and, to see whether a
compromise exists, with its other gains kept and L set to each of :data:`L_SCAN` (each scored
on the design set too).

The class default is **not** changed by this study: by the selection rule the default is the
result of the selection study's run, and the held-out judgement below says why that rule is
kept (the report states the result whichever way it falls).

Stored in ``observer_gain.json`` by ``python -m hydroservo.experiments.studies.observer_gain``
(a minute or two); the report reads it and ``tests/test_observer_gain.py`` re-runs part of it.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from datetime import datetime, timezone
from pathlib import Path

from ..._version import __version__
from ...controllers.fofa import FOFA
from . import selection as sel
from .super_twisting import design_scores

__all__ = ["STUDY_PATH", "TUNED_LABEL", "scan_label", "START", "L_BOUNDS", "L_SCAN", "search_space", "tune_with_L", "observer_rates", "RATE_CASES", "run_study", "load_study",
           "controllers"]

STUDY_PATH = Path(__file__).with_name("observer_gain.json")
#: The stored label of the tuned point (its runs, design score and observer rates).
TUNED_LABEL = "L tuned"
#: Where the selection study's FOFA run started: the gains before it, with the reaching gate at
#: s_g = 20 m/s³ (docs/interpretation.md, "Sines from rest"); L at the printed 5000. ``tests/test_observer_gain.py`` checks that this
#: start scores the selection study's stored start value.
START = sel.START_POINTS["fofa"]
#: The search bounds of L [m/s⁵] (log-scaled): from well below the lag scan's best to its largest.
L_BOUNDS = (300.0, 1e5)
#: The values of L run with the tuned point's other gains, on the held-out set.
L_SCAN = (1000.0, 2000.0, 5000.0)


def search_space():
    """The selection study's FOFA space (:func:`~hydroservo.experiments.tuning.space.fofa_composite_space`)
    with L added, from :data:`START`."""
    from ..tuning.space import Dimension, fofa_composite_space

    space = fofa_composite_space()
    return dataclasses.replace(space, dimensions=space.dimensions + (Dimension("L", *L_BOUNDS),),
                               base_overrides={**space.base_overrides, **START},
                               doc=space.doc + ", and the observer gain L of eq. (16)")


def tune_with_L(budget: int = sel.BUDGET, seed: int = sel.SEED, progress: bool = False):
    """One CMA-ES run as the selection study's FOFA run, on :func:`search_space`."""
    from ..tuning import tune

    return tune("fofa", sel.design_objective(), budget=budget, seed=seed, space=search_space(), progress=progress,
                constraints_on="nominal")


def controllers(data: dict) -> dict:
    """``{label: FOFA}`` of the stored study: the tuned point, then its gains at each L of the scan."""
    fields = {k: sel._tuplify(v) for k, v in data["tuned"]["fields"].items()}
    out = {TUNED_LABEL: FOFA(**fields)}
    for lip in data["scan_L"]:
        out[scan_label(lip)] = FOFA(**{**fields, "L": float(lip)})
    return out


def scan_label(lip: float) -> str:
    """The stored label of the tuned point's gains with the observer gain ``lip`` of the scan."""
    return f"tuned gains, L = {lip:g}"


#: The nominal runs on which the observer's assumption |ẇ| ≤ L is measured: a slow reference of
#: the held-out set, and the one whose unknown input changes fastest.
RATE_CASES = ("sine1", "multisine")


def observer_rates(ctrls: dict) -> dict:
    """``{label: {case: rate record}}``: |ẇ| of the observer's unknown input against L on the
    nominal runs of :data:`RATE_CASES` after 1 s (:func:`hydroservo.analysis.composite.observer_input_rate`)."""
    from ...analysis.composite import observer_input_rate
    from ...plants.cylinder import PlantParams
    from ...simulation.single import simulate

    refs = dict(zip(sel.reference_names(sel.held_out_references()), sel.held_out_references()))
    out = {}
    for label, ctrl in ctrls.items():
        out[label] = {}
        for case in RATE_CASES:
            r = observer_input_rate(simulate(PlantParams(), ctrl, refs[case], duration=sel.DURATION), after=1.0)
            out[label][case] = {"median": r.median, "p99": r.p99, "share_within": r.share_within, "L": r.L}
    return out


def run_study(path=STUDY_PATH, budget: int = sel.BUDGET, seed: int = sel.SEED, progress: bool = True) -> dict:
    """Tune with L free, run the held-out set with the result and the L scan, and write the record."""
    from ...outcomes.results import json_safe

    t0 = time.perf_counter()
    if progress:
        print(f"observer-gain study: tuning FOFA with L free ({budget} evaluations)", file=sys.stderr, flush=True)
    res = tune_with_L(budget, seed, progress)
    rec = res.record()
    data = {"tuned": {"fields": rec["fields"], "best_value": res.best_value, "start_value": res.start_value,
                      "evaluations": res.evaluations, "space": rec["space"]},
            "scan_L": list(L_SCAN)}
    if progress:
        print("observer-gain study: held-out runs", file=sys.stderr, flush=True)
    ctrls = controllers(data)
    data["design"] = design_scores(ctrls)
    data["held_out"] = sel.run_held_out(ctrls)
    data["observer_rates"] = observer_rates({"default": FOFA(), TUNED_LABEL: ctrls[TUNED_LABEL]})
    data = json_safe({"provenance": {"hydroservo": __version__,
                                     "date": datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
                                     "budget": budget, "seed": seed, "optimiser": "CMA-ES (cma)",
                                     "objective": sel.design_objective().to_dict(), "L_bounds": list(L_BOUNDS),
                                     "start": START, "elapsed_s": time.perf_counter() - t0}, **data})
    Path(path).write_text(json.dumps(data, indent=1) + "\n", encoding="utf-8")
    return data


def load_study(path=STUDY_PATH) -> dict:
    """The stored study (:func:`run_study`)."""
    return json.loads(Path(path).read_text(encoding="utf-8"))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m hydroservo.experiments.studies.observer_gain",
                                 description=__doc__.splitlines()[0])
    ap.add_argument("--budget", type=int, default=sel.BUDGET)
    ap.add_argument("--seed", type=int, default=sel.SEED)
    ap.add_argument("--out", default=str(STUDY_PATH))
    args = ap.parse_args(argv)
    data = run_study(args.out, args.budget, args.seed)
    t = data["tuned"]
    print(f"tuned: score {t['best_value']:.4g} (start {t['start_value']:.4g}), L = {t['fields']['L']:.4g}")
    for model, recs in data["held_out"].items():
        for r in sel.ranking(recs):
            print(f"held-out {model:11s} {r['controller']:22s} {r['completed']}/{r['runs']}, p90 {r['p90_error']:.3g} m")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
