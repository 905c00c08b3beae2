"""How the observers' speed moves to another cylinder: FOFA's Levant bound L and LOFC's ESO bandwidth
ω0, each chosen on generated cylinders by the same rule and judged on others (issue 12, items 2, 5
and 6).

``for_plant`` scales the rate gains by r_ω (the plant's ω_h over the paper plant's). Until
2026-12-24 it kept FOFA's L (eq. 16) at the class default, on the reasoning that x4 is sized by the
reference and d(t), not by the plant, and scaled LOFC's ω0 like the other rates. Run on references
the cylinders study never used (sines from rest at 2 Hz, moves of a quarter stroke), the published
cylinders showed otherwise for FOFA: it ended 15 of their 57 feasible family references above
1e-5 m, up to 78 mm off. x4 is what the model term leaves out of the third derivative, and with a
relative error in θ̂ that remainder grows as the model term, θ2·ẏ with θ2 = ω_h²: as r_ω² for the
same reference (:func:`hydroservo.controllers.interface.scaled_bound`). LOFC's observer got the
same question, and the same design effort: the power of r_ω in its ω0.

For each controller of :data:`RULES` the study chooses the power e of its observer field among the
candidates:

* **design set** (:func:`.generated_set.study_cases` of its ``DESIGN_SEED``): 20 generated
  cylinders (:func:`hydroservo.generated_cylinders`), each with the references of
  :func:`.generated_set.sized_references`, on the nominal plant and on a plant off it (the
  controller designed for the nominal one), and sine2 and p2p with position noise; references
  the true plant cannot follow (:meth:`hydroservo.Scenario.feasibility`) are left out;
* **rule** (:func:`choose`): fewest nominal runs that miss the issue's bar (not completed, or a
  final-window max |e| above 1e-5 m); then most off-nominal runs completed; then most noisy
  runs completed and the lowest 90th percentile of their errors; among equals the smaller power;
* **held-out set**: the same construction on the cylinders of ``HELD_OUT_SEED`` (other
  cylinders, another noise seed) and the reference family (:mod:`.family`) on each published
  cylinder of ``examples/cylinders/``, nominal, for the rule before and the choice.

Every run is 8 s, Ts = 0.5 ms, the paper's d(t), the final 3 s judged (the family's). The paper's
plant has r_ω = 1, so no run of the paper's studies changes. Stored in ``observer_scaling.json``
(package data) by ``python -m hydroservo.experiments.studies.observer_scaling examples/cylinders/*.toml``
(under a minute); the report reads it and ``tests/test_observer_scaling.py`` re-runs part of it.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path

from ..._version import __version__
from ...controllers.fofa import FOFA
from ...controllers.interface import plant_time_scales, scaled_bound, scaled_rate
from ...controllers.lofc import LOFC
from ...plants.cylinder import PlantParams
from ...signals.references import reference
from ..generated_cylinders import F_H_RANGE, RANGES
from .family import DURATION, WINDOW
from .generated_set import (BAR, DESIGN_SEED, HELD_OUT_SEED, MOVE_SHARES, N_CYLINDERS, NOISE, NOISE_SEEDS, OFF_NOMINAL,
                            SINE_HZ, SINE_SHARES, Case, case_columns, off_nominal, published_cases, run_cases,
                            run_columns, study_cases, summary)

__all__ = ["STUDY_PATH", "RULES", "Rule", "designed", "run_exponent", "rank_key", "choose", "paper_ratio",
           "run_study", "load_study", "main"]

STUDY_PATH = Path(__file__).with_name("observer_scaling.json")


@dataclass(frozen=True)
class Rule:
    """One controller's observer field, how for_plant moves it with a power e of r_ω, the
    candidate powers and the power of the rule before the study."""

    cls: type
    field: str
    exponents: tuple
    before: float
    capped: bool  # a rate gain: capped at the rate limit (interface.scaled_rate)

    def value(self, plant: PlantParams, exponent: float) -> float:
        """The field for ``plant``: the class default × r_ω^e (capped like a rate gain where ``capped``)."""
        r = plant_time_scales(plant)[0]
        base = getattr(self.cls(), self.field)
        return scaled_rate(base, r ** exponent) if self.capped else scaled_bound(base, r, exponent)


#: The observer fields, their candidate powers and the power before the study: FOFA's bound L (not a
#: rate: uncapped), LOFC's ESO bandwidth ω0 (a rate: capped at the rate limit, as before).
RULES = {"fofa": Rule(FOFA, "L", (0.0, 1.0, 1.25, 1.5, 1.75, 2.0, 2.25, 2.5, 3.0), 0.0, capped=False),
         "lofc": Rule(LOFC, "omega0", (0.0, 0.25, 0.5, 0.75, 1.0, 1.25), 1.0, capped=True)}


def designed(name: str, plant: PlantParams, exponent: float):
    """``for_plant(plant)`` of controller ``name`` with its observer field moved by r_ω^``exponent``."""
    rule = RULES[name]
    return rule.cls.for_plant(plant, **{rule.field: rule.value(plant, exponent)})


def run_exponent(name: str, cases: list[Case], exponent: float) -> list[dict]:
    """Each case under :func:`designed`: :func:`.generated_set.run_cases`' records."""
    return run_cases(cases, lambda plant: designed(name, plant, exponent))


def rank_key(s: dict) -> tuple:
    """The rule of the module docstring as a sort key of one summary (smaller ranks first)."""
    nominal, off, noisy = s["nominal"], s.get("off-nominal"), s.get("noisy")
    return (nominal["runs"] - nominal["within_bar"], -(off["completed"] if off else 0),
            -(noisy["completed"] if noisy else 0), noisy["p90_error"] if noisy and noisy["p90_error"] is not None
            else math.inf)


def choose(summaries: dict) -> float:
    """The exponent whose summary (:func:`.generated_set.summary`) ranks first by the rule of the
    module docstring (``summaries``: {exponent: summary}); among equals the smallest exponent."""
    return min(summaries, key=lambda e: (rank_key(summaries[e]), e))


def _study_one(name: str, design: list, held: dict, say) -> dict:
    rule = RULES[name]
    summaries = {}
    for e in rule.exponents:
        summaries[e] = summary(design, run_exponent(name, design, e))
        say(f"{name}, design set, e = {e:g}: {summaries[e]['nominal']}")
    chosen = choose(summaries)
    say(f"{name}: chosen e = {chosen:g}")
    keys = list(dict.fromkeys((rule.before, chosen)))
    held_runs = {set_name: {str(e): run_exponent(name, cases, e) for e in keys} for set_name, cases in held.items()}
    return {"field": rule.field, "exponents": list(rule.exponents), "before": rule.before, "chosen": chosen,
            "design": {"runs": len(design), "summaries": {str(e): s for e, s in summaries.items()}},
            "held_out": {set_name: {"runs": {e: run_columns(r) for e, r in held_runs[set_name].items()},
                                    "summaries": {e: summary(held[set_name], r) for e, r in held_runs[set_name].items()}}
                         for set_name in held}}


def run_study(published=(), progress: bool = True) -> dict:
    """The whole study (module docstring); ``published``: the cylinder files of the held-out family."""
    def say(msg):
        if progress:
            print(msg, file=sys.stderr, flush=True)

    t0 = time.perf_counter()
    design = study_cases(DESIGN_SEED)
    held = {"generated": study_cases(HELD_OUT_SEED), "published": published_cases(published)}
    per = {name: _study_one(name, design, held, say) for name in RULES}
    paper = PlantParams()  # what the class defaults reach at the same noise on the paper's plant
    paper_cases = [Case("paper", "noisy", paper, paper, reference(c), NOISE, NOISE_SEEDS[DESIGN_SEED])
                   for c in ("sine2", "p2p")]
    paper_noisy = {name: [r["error"] for r in run_exponent(name, paper_cases, RULES[name].before)] for name in RULES}
    return {
        "provenance": {"hydroservo": __version__, "date": datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
                       "seconds": round(time.perf_counter() - t0, 1), "published": sorted(Path(p).name for p in published)},
        "setup": {"design_seed": DESIGN_SEED, "held_out_seed": HELD_OUT_SEED, "cylinders": N_CYLINDERS,
                  "m": list(RANGES["m"]), "f_h": list(F_H_RANGE), "off_nominal": dict(OFF_NOMINAL),
                  "theta1_off_nominal": [paper_ratio(0, 1), paper_ratio(0, -1)],
                  "theta1_start": round(FOFA().theta0[0] / PlantParams().theta[0], 3),
                  "noise": NOISE, "duration": DURATION, "window": WINDOW, "bar": BAR,
                  "sine_shares": list(SINE_SHARES), "sine_hz": list(SINE_HZ), "move_shares": list(MOVE_SHARES)},
        "paper_noisy": {"references": ["sine2", "p2p"], "error": paper_noisy},
        "held_out_cases": {set_name: case_columns(cases) for set_name, cases in held.items()},
        "controllers": per,
    }


def paper_ratio(i: int, power: int = 1) -> float:
    """θ_i of an off-nominal plant (:func:`.generated_set.off_nominal` to ``power``) over θ_i of its
    nominal, on the paper's plant (for θ1 = 4βe·A·kt/(Vt·m), eq. 10, the same on every cylinder)."""
    p = PlantParams()
    return round(float(off_nominal(p, power).theta[i] / p.theta[i]), 3)


def load_study(path=STUDY_PATH) -> dict:
    return json.loads(Path(path).read_text(encoding="utf-8"))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m hydroservo.experiments.studies.observer_scaling",
                                 description="Choose the power of r_ω in for_plant's observer fields; store it.")
    ap.add_argument("files", nargs="*", help="published cylinder TOML files (examples/cylinders/*.toml) for the "
                                             "held-out family")
    ap.add_argument("--out", default=str(STUDY_PATH))
    args = ap.parse_args(argv)
    data = run_study(args.files)
    Path(args.out).write_text(json.dumps(data, indent=None, separators=(",", ":")) + "\n", encoding="utf-8")
    for name, rec in data["controllers"].items():
        for set_name, block in rec["held_out"].items():
            for e, s in block["summaries"].items():
                print(f"{name} held-out {set_name}, e = {e}: {s}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
