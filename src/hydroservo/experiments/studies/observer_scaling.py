"""How FOFA's observer bound L moves to another cylinder, chosen on generated cylinders and judged
on others (issue 12, items 2, 5 and 6).

``FOFA.for_plant`` scales the rate gains k1, k2 by r_ω (the plant's ω_h over the paper plant's).
It used to keep the Levant observer's bound L (eq. 16) at the class default, on the reasoning that
x4 is sized by the reference and d(t), not by the plant. Run on references the cylinders study
never used (sines from rest at 2 Hz, moves of a quarter stroke), the published cylinders showed
otherwise: FOFA ended 15 of their 57 feasible family references above 1e-5 m, up to 78 mm off.
x4 is what the model term leaves out of the third derivative, and with a relative error in θ̂ that
remainder grows as the model term, θ2·ẏ with θ2 = ω_h²: as r_ω² for the same reference
(:func:`hydroservo.controllers.interface.scaled_bound`).

This study chooses the power e of L = L_default·r_ω^e among :data:`EXPONENTS`:

* **design set** (:func:`study_cases` of :data:`DESIGN_SEED`): :data:`N_CYLINDERS` generated
  cylinders (:func:`hydroservo.experiments.generated_cylinders.generated_cylinders`), each with the
  references of :func:`sized_references`, on the nominal plant and on a plant off it
  (:data:`OFF_NOMINAL`, the controller designed for the nominal one), and sine2 and p2p with
  :data:`NOISE` of position noise; references the true plant cannot follow
  (:meth:`hydroservo.Scenario.feasibility`) are left out;
* **rule** (:func:`choose`): fewest nominal runs that miss the issue's bar (not completed, or a
  final-window max |e| above :data:`BAR`); then most off-nominal runs completed; then most noisy
  runs completed and the lowest 90th percentile of their errors;
* **held-out set**: the same construction on the cylinders of :data:`HELD_OUT_SEED` (other
  cylinders, another noise seed) and the reference family (:mod:`.family`) on each published
  cylinder of ``examples/cylinders/``, nominal, for e = 0 (the rule before) and the choice.

Every run is 8 s, Ts = 0.5 ms, the paper's d(t), the final 3 s judged (the family's). The paper's
plant has r_ω = 1, so no run of the paper's studies changes. Stored in ``observer_scaling.json``
(package data) by ``python -m hydroservo.experiments.studies.observer_scaling`` (a few minutes);
the report reads it and ``tests/test_observer_scaling.py`` re-runs part of it.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
import time
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

from ..._version import __version__
from ...controllers.fofa import FOFA
from ...controllers.interface import plant_time_scales
from ...plants.cylinder import PlantParams
from ...signals.references import reference
from ...simulation.settings import RunSettings
from ..generated_cylinders import F_H_RANGE, RANGES, generated_cylinders
from ..scenario import Scenario, run_scenarios
from .family import BAR, DURATION, WINDOW, family, move, sine_from_rest

__all__ = ["STUDY_PATH", "EXPONENTS", "DESIGN_SEED", "HELD_OUT_SEED", "N_CYLINDERS", "OFF_NOMINAL", "NOISE", "BAR",
           "Case", "sized_references", "study_cases", "published_cases", "designed", "run_cases", "summary", "choose",
           "rows", "run_study", "load_study", "main"]

STUDY_PATH = Path(__file__).with_name("observer_scaling.json")
#: The candidate powers e of L = L_default·r_ω^e (0: the rule before this study).
EXPONENTS = (0.0, 1.0, 1.25, 1.5, 1.75, 2.0, 2.25, 2.5, 3.0)
DESIGN_SEED, HELD_OUT_SEED = 1, 2
N_CYLINDERS = 20
#: The off-nominal plant of each cylinder: these fields × these factors (θ1 × 0.576, θ2 × about 0.64).
OFF_NOMINAL = (("m", 1.25), ("beta_e", 0.8), ("kt", 0.9), ("B", 1.5))
#: Position noise of the noisy runs [m], and their seeds (design and held-out differ).
NOISE = 1e-6
NOISE_SEEDS = {DESIGN_SEED: 0, HELD_OUT_SEED: 1}
KINDS = ("nominal", "off-nominal", "noisy")


@dataclasses.dataclass(frozen=True)
class Case:
    """One run of the study: a reference on a true plant, the controller designed for ``nominal``."""

    cylinder: str  # "generated 1/7" or a published cylinder's file stem
    kind: str  # one of KINDS
    plant: PlantParams
    nominal: PlantParams
    reference: object
    noise_std: float = 0.0
    seed: int = 0

    def scenario(self, controller) -> Scenario:
        settings = RunSettings(duration=DURATION, steady_window=WINDOW, noise_std=self.noise_std)
        return Scenario(self.plant, controller, self.reference, settings, self.seed, nominal=self.nominal,
                        label=f"{self.cylinder}: {self.reference.name} ({self.kind})")


#: Sines from rest of these shares of a quarter stroke at these frequencies [Hz], and moves of these
#: shares of it (:func:`sized_references`).
SINE_SHARES, SINE_HZ, MOVE_SHARES = (0.01, 0.2, 1.0), (0.05, 0.5, 2.0), (0.3, 1.0)


def sized_references(plant: PlantParams) -> list:
    """sine2 and p2p sized to ``plant`` (``hs.reference(name, plant=...)``), sines from rest of 1 %,
    20 % and 100 % of a quarter stroke at 0.05, 0.5 and 2 Hz, and moves of 30 % and 100 % of it
    (:data:`SINE_SHARES`, :data:`SINE_HZ`, :data:`MOVE_SHARES`)."""
    q = plant.stroke / 4
    refs = [reference("sine2", plant=plant), reference("p2p", plant=plant)]
    refs += [sine_from_rest(a * q, hz) for a in SINE_SHARES for hz in SINE_HZ]
    return refs + [move(k * q) for k in MOVE_SHARES]


def _off_nominal(plant: PlantParams) -> PlantParams:
    return plant.replace(**{f: getattr(plant, f) * k for f, k in OFF_NOMINAL})


def _feasible(cases: list[Case]) -> list[Case]:
    return [c for c in cases if c.scenario(FOFA.for_plant(c.nominal)).feasibility().feasible]


def study_cases(seed: int, n: int = N_CYLINDERS) -> list[Case]:
    """The design (``seed`` = :data:`DESIGN_SEED`) or held-out set of generated cylinders (module
    docstring), feasible runs only."""
    cases = []
    for i, p in enumerate(generated_cylinders(seed, n)):
        name = f"generated {seed}/{i}"
        for ref in sized_references(p):
            cases.append(Case(name, "nominal", p, p, ref))
            cases.append(Case(name, "off-nominal", _off_nominal(p), p, ref))
        for case in ("sine2", "p2p"):
            cases.append(Case(name, "noisy", p, p, reference(case, plant=p), NOISE, NOISE_SEEDS.get(seed, seed)))
    return _feasible(cases)


def published_cases(paths) -> list[Case]:
    """The reference family (:func:`.family.family`) on each cylinder file of ``paths``, nominal,
    feasible runs only."""
    from ...config import load_config

    cases = []
    for path in sorted(Path(p) for p in paths):
        p = load_config(path).plant
        cases += [Case(path.stem, "nominal", p, p, ref) for ref in family().values()]
    return _feasible(cases)


def designed(plant: PlantParams, exponent: float) -> FOFA:
    """``FOFA.for_plant(plant)`` with L = the class default's L × r_ω^``exponent``."""
    return FOFA.for_plant(plant, L=FOFA().L * plant_time_scales(plant)[0] ** exponent)


def run_cases(cases: list[Case], exponent: float) -> list[dict]:
    """Each case under :func:`designed` (``exponent``): {status, t_stop, error} (error None when
    the run did not complete)."""
    outs = run_scenarios([c.scenario(designed(c.nominal, exponent)) for c in cases], on_error="record")
    return [{"status": str(o.status), "t_stop": float(o.t_stop),
             "error": float(o.metrics["steady_max_abs_error"]) if o.ok else None} for o in outs]


def summary(cases: list[Case], runs: list[dict]) -> dict:
    """Counts of :func:`choose`'s rule over one exponent's runs, per kind."""
    out = {}
    for kind in KINDS:
        mine = [r for c, r in zip(cases, runs) if c.kind == kind]
        if not mine:
            continue
        done = [r for r in mine if r["status"] == "ok"]
        errors = np.array([r["error"] for r in done], dtype=float)
        out[kind] = {"runs": len(mine), "completed": len(done),
                     "within_bar": int(np.sum(errors <= BAR)),
                     "median_error": float(np.median(errors)) if done else None,
                     "p90_error": float(np.percentile(errors, 90)) if done else None}
    return out


def _key(s: dict) -> tuple:
    nominal, off, noisy = s["nominal"], s.get("off-nominal"), s.get("noisy")
    return (nominal["runs"] - nominal["within_bar"], -(off["completed"] if off else 0),
            -(noisy["completed"] if noisy else 0), noisy["p90_error"] if noisy and noisy["p90_error"] is not None
            else math.inf)


def choose(summaries: dict) -> float:
    """The exponent whose summary (:func:`summary`) ranks first by the rule of the module docstring
    (``summaries``: {exponent: summary}); among equals the smallest exponent."""
    return min(summaries, key=lambda e: (_key(summaries[e]), e))


def _labels(cases: list[Case]) -> dict:
    """The cases as columns (the stored form)."""
    return {"cylinder": [c.cylinder for c in cases], "kind": [c.kind for c in cases],
            "reference": [c.reference.name for c in cases],
            "f_h": [round(float(c.nominal.hydraulic_natural_frequency / (2 * math.pi)), 4) for c in cases],
            "m": [round(float(c.nominal.m), 2) for c in cases]}


def _columns(runs: list[dict]) -> dict:
    return {k: [r[k] for r in runs] for k in ("status", "t_stop", "error")}


def rows(columns: dict) -> list[dict]:
    """The stored columns (of cases or of runs) back as one dict per run."""
    keys = list(columns)
    return [dict(zip(keys, values)) for values in zip(*(columns[k] for k in keys))]


def run_study(published=(), progress: bool = True) -> dict:
    """The whole study (module docstring); ``published``: the cylinder files of the held-out family."""
    def say(msg):
        if progress:
            print(msg, file=sys.stderr, flush=True)

    t0 = time.perf_counter()
    design = study_cases(DESIGN_SEED)
    design_runs = {}
    for e in EXPONENTS:
        design_runs[e] = run_cases(design, e)
        say(f"design set, e = {e:g}: {summary(design, design_runs[e])['nominal']}")
    summaries = {e: summary(design, r) for e, r in design_runs.items()}
    chosen = choose(summaries)
    say(f"chosen: e = {chosen:g}")
    held = {"generated": study_cases(HELD_OUT_SEED), "published": published_cases(published)}
    held_runs = {name: {str(e): run_cases(cases, e) for e in (0.0, chosen)} for name, cases in held.items()}
    paper = PlantParams()  # what the class default reaches at the same noise on the paper's plant
    paper_noisy = run_cases([Case("paper", "noisy", paper, paper, reference(c), NOISE, NOISE_SEEDS[DESIGN_SEED])
                             for c in ("sine2", "p2p")], 0.0)
    return {
        "provenance": {"hydroservo": __version__, "date": datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
                       "seconds": round(time.perf_counter() - t0, 1), "published": sorted(Path(p).name for p in published)},
        "exponents": list(EXPONENTS), "chosen": chosen,
        "setup": {"design_seed": DESIGN_SEED, "held_out_seed": HELD_OUT_SEED, "cylinders": N_CYLINDERS,
                  "m": list(RANGES["m"]), "f_h": list(F_H_RANGE), "off_nominal": dict(OFF_NOMINAL),
                  "theta1_off_nominal": paper_ratio(0),
                  "noise": NOISE, "duration": DURATION, "window": WINDOW, "bar": BAR,
                  "sine_shares": list(SINE_SHARES), "sine_hz": list(SINE_HZ), "move_shares": list(MOVE_SHARES)},
        "paper_noisy": {"references": ["sine2", "p2p"], "error": [r["error"] for r in paper_noisy]},
        "design": {"runs": len(design), "summaries": {str(e): s for e, s in summaries.items()}},
        "held_out": {name: {"cases": _labels(held[name]), "runs": {e: _columns(r) for e, r in held_runs[name].items()},
                            "summaries": {e: summary(held[name], r) for e, r in held_runs[name].items()}}
                     for name in held},
    }


def paper_ratio(i: int) -> float:
    """θ_i of the off-nominal plant over θ_i of its nominal, on the paper's plant (for θ1 =
    4βe·A·kt/(Vt·m), eq. 10, the same on every cylinder)."""
    p = PlantParams()
    return round(float(_off_nominal(p).theta[i] / p.theta[i]), 3)


def load_study(path=STUDY_PATH) -> dict:
    return json.loads(Path(path).read_text(encoding="utf-8"))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m hydroservo.experiments.studies.observer_scaling",
                                 description="Choose the power of r_ω in FOFA.for_plant's observer bound; store it.")
    ap.add_argument("files", nargs="*", help="published cylinder TOML files (examples/cylinders/*.toml) for the "
                                             "held-out family")
    ap.add_argument("--out", default=str(STUDY_PATH))
    args = ap.parse_args(argv)
    data = run_study(args.files)
    Path(args.out).write_text(json.dumps(data, indent=None, separators=(",", ":")) + "\n", encoding="utf-8")
    for name, block in data["held_out"].items():
        for e, s in block["summaries"].items():
            print(f"held-out {name}, e = {e}: {s}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
