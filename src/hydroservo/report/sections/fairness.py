"""The prose of section 6, the fair baselines: one tuner, one objective, one budget, ranked on
the envelope sample, and whether the paper's PID numbers come from a continuous-time PID; from
the study's records (:class:`hydroservo.experiments.studies.fairness.FairnessRecords`) and their
finding (:class:`hydroservo.report.findings.FairnessFinding`).
"""

from __future__ import annotations

import math

from ..findings import FairnessFinding, PidContinuousFinding, fair_baselines, pid_continuous
from ..layout import FAIRNESS_FIGURES
from .cells import fmt_e, with_unit

__all__ = ["fairness_sentence", "sentence", "pid_continuous_text", "render_markdown"]


def _fmt_params(params: dict) -> str:
    parts = []
    for k, v in params.items():
        if isinstance(v, (list, tuple)):
            parts.append(f"{k} = ({', '.join(f'{x:.3g}' for x in v)})")
        elif isinstance(v, (int, float)) and not isinstance(v, bool):
            parts.append(f"{k} = {v:.4g}")
        elif isinstance(v, str):
            parts.append(f"{k} = {v}")
    return ", ".join(parts)


def fairness_sentence(f: FairnessFinding) -> str:
    """Who ranks first, who wins where, who beats FOFA where."""
    order = " < ".join(f"{label} ({stopped} stopped, worst completed {fmt_e(worst)})"
                       for label, stopped, worst in f.ranking)
    parts = [f"Ranked first by the runs that stop early, then by the worst final-5 s max |e| of the completed "
             f"runs, on the {f.n_points}-point envelope sample: {order}; {f.top} ranks first."]
    most, count = f.most_wins
    parts.append(f"Point by point, {most} has the smallest error on {count} of {f.n_points} points"
                 + "".join(f", {k} on {v}" for k, v in f.other_wins) + ".")
    for b, fofa, n, example in f.beats:
        if n:
            parts.append(f"{b} beats {fofa} on {n} of {f.n_points} points (most clearly at {example}).")
        else:
            parts.append(f"{b} beats {fofa} nowhere on the sample.")
    return " ".join(parts)


def sentence(records) -> str:
    """:func:`fairness_sentence` of the records' finding."""
    return fairness_sentence(fair_baselines(records))


def pid_continuous_text(pc) -> str:
    """The finding of the continuous-time PID study, worded (``pc``: its record or finding)."""
    f = pc if isinstance(pc, PidContinuousFinding) else pid_continuous(pc)
    if f.verdict == "no":
        verdict = (f"they do not: at Ts = 1 µs (stable; continuous-time within the plant's resolution) the "
                   f"printed gains track the sines {f.sines[0]:.1f}-{f.sines[1]:.1f}× better than the paper "
                   f"reports, and sampled at 0.5 ms they are unstable (spectral radius {f.sampled_radius:.3g}). "
                   f"Neither a continuous nor a 0.5 ms sampled PID with the printed gains on this plant gives the "
                   f"paper's PID numbers; their source stays unexplained")
    elif f.verdict == "yes":
        verdict = (f"they plausibly do: the printed gains at Ts = 1 µs give the paper's PID figures within "
                   f"{100 * (f.same_within - 1):g} %")
    else:
        verdict = "the evidence is mixed: " + ", ".join(f"{c}: paper/ours = {r:.2g}" for c, r in f.ratios.items())
    kp, ki, kd = f.gains
    return (f"Printed PID gains (kp, ki, kd) = ({kp:g}, {ki:g}, {kd:g}): the continuous-time loop on "
            f"the linearised plant is {'stable' if f.continuous_stable else 'unstable'} (slowest decay "
            f"{f.slowest_decay:.3g} 1/s, a lightly damped pair at {f.resonance:.0f} rad/s); the "
            f"sampled loop is stable only for Ts < {f.max_stable_dt * 1e6:.2f} µs. Do the paper's PID numbers come "
            f"from a continuous-time PID? {verdict}.")


def render_markdown(records, figdir: str = "figures") -> str:
    """The study as a Markdown section (figures referenced as ``figdir/fairness_*.png``)."""
    r = records
    f = fair_baselines(r)
    cases = list(r.results[0].per_case_worst) if r.results else []
    lines = ["## Fair baselines: one tuner, one objective, one budget", "",
             f"Every controller was tuned by `hs.tune` (CMA-ES, seed {r.seed}, budget {r.budget} evaluations "
             f"each) on the same objective: {r.objective}. Model-based controllers start from θ̂(0) = nominal θ. "
             "The PID is held to a stable linearised sampled loop (nominal plant, Ts = 0.5 ms, with and without "
             "a one-sample delay). FOFA's current defaults are ranked too, for the record. FOFA was tuned with law "
             "(A14) (`adaptation = paper`), the only law it had then, and without the offset pre-filter, not yet "
             "written; every controller is ranked here with the same 0.3 s pre-filter, and the tuning objective "
             "is the value the tuner recorded. The gains are data "
             "(`src/hydroservo/experiments/studies/fairness_tuned.json`, rewritten by "
             "`python3 -m hydroservo.experiments.studies.fairness --tune`); this section re-evaluates them.", "",
             f"Ranked on the envelope sample ({r.envelope}):", "",
             "| rank | controller | gains | tuning objective | completed | worst completed run | at | median | "
             "sine2 nominal | sine2 σ_y = 1e-5 |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for i, c in enumerate(r.results, 1):
        tv = "—" if c.tuning_value is None else with_unit(c.tuning_value, "m")
        lines.append(f"| {i} | {c.label} | {_fmt_params(c.params)} | {tv} | {c.completed}/{c.n_points} | "
                     f"{fmt_e(c.worst)} | {c.worst_point} | {fmt_e(c.median)} | "
                     f"{fmt_e(c.nominal.get('sine2', math.nan))} | {fmt_e(c.noisy.get('sine2', math.nan))} |")
    lines += ["", "Worst completed run per case (runs stopped early in brackets):", "",
              "| controller | " + " | ".join(cases) + " |", "|---|" + "---|" * len(cases)]
    for c in r.results:
        lines.append(f"| {c.label} | " + " | ".join(
            f"{fmt_e(c.per_case_worst[k][0])}" + (f" ({c.per_case_worst[k][1]} stopped)" if c.per_case_worst[k][1] else "")
            for k in cases) + " |")
    lines += ["", fairness_sentence(f), ""]
    for c in r.results:
        if c.stopped_points:
            shown = "; ".join(c.stopped_points[:3])
            more = f"; and {len(c.stopped_points) - 3} more" if len(c.stopped_points) > 3 else ""
            why = ", ".join(f"{k} {v}" for k, v in c.stop_reasons.items())
            lines.append(f"- {c.label} stops early at {len(c.stopped_points)} points ({why}): {shown}{more}.")
    lines += ["", "Constraints of the tuned gains:", ""]
    for c in r.results:
        lines.append(f"- {c.label}: {c.constraints}.")
    lines += ["", f"![envelope]({figdir}/{FAIRNESS_FIGURES[0]})", "", f"![convergence]({figdir}/{FAIRNESS_FIGURES[1]})",
              ""]
    if r.pid_continuous is not None:
        pc = r.pid_continuous
        lines += ["### The paper's PID numbers: a continuous-time PID?", "", pid_continuous_text(f.pid), "",
                  "| case | paper | printed gains at Ts = 1 µs | |", "|---|---|---|---|"]
        for case, rec in pc.simulated.items():
            key = "chattering_amplitude" if case == "p2p" else "steady_max_abs_error"
            what = "½ peak-to-peak, final 5 s" if case == "p2p" else "max |e|, final 5 s"
            lines.append(f"| {case} | {with_unit(pc.paper[case], 'm', '.3g')} | "
                         f"{with_unit(rec[key], 'm', '.3g')} ({rec['status']}) | {what} |")
        lines.append("")
    return "\n".join(lines)
