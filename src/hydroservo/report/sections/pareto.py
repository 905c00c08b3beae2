"""The prose of the Pareto fronts (after section 6 of REPORT.md): how they were searched, a table of
each controller's knee point, and sentences worded from the finding
(:func:`hydroservo.report.findings.pareto.pareto_finding`) of the stored records
(:class:`hydroservo.experiments.studies.pareto.ParetoRecords`)."""

from __future__ import annotations

import math

from ..findings.pareto import ParetoFinding, pareto_finding
from ..layout import PARETO_FIGURES
from .cells import and_list, fig, row, rule

__all__ = ["knee_table", "held_out_table", "held_out_sentence", "pareto_sentences", "render_markdown", "docs_block", "TITLE"]

#: The section's title (its anchor is :data:`hydroservo.report.layout.PARETO_ANCHOR`).
TITLE = "Pareto fronts: accuracy, robustness and control activity"

_NAMES = {"beta1": "β1", "gamma": "Γ", "omega0": "ω0", "tau_d": "τ_d", "kL": "kL", "gamma_pe": "Γpe",
          "pe_filter": "ω_f", "pe_reach_gate": "s_g"}


def _g(x: float, unit: str = "") -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "—"
    return f"{x:.3g}" + (f" {unit}" if unit else "")


def _gains(params: dict, scaled=()) -> str:
    parts = []
    for k, x in params.items():
        name = _NAMES.get(k, k)
        parts.append(f"{name} = {x:.3g} × printed" if k in scaled else f"{name} = {x:.3g}")
    return ", ".join(parts)


def knee_table(records, finding: ParetoFinding | None = None) -> str:
    """The knee point of every controller: its three objectives, what is reported beside them, its gains."""
    f = pareto_finding(records) if finding is None else finding
    p = f"{records.percentile:g}"
    head = ["controller", "front points", "nominal max |e| [m]", f"envelope p{p} [m]", "envelope runs failed",
            "TV(u)/s [V/s]", "chattering amplitude [m]", "envelope median TV(u)/s [V/s]", "gains at the knee"]
    lines = [row(head), rule(len(head))]
    for r in f.knees:
        lines.append(row([r.display, str(r.n_points),
                          _g(r.nominal_error) + (" (fails)" if r.nominal_error >= records.failure_penalty else ""),
                          _g(r.envelope_p90) + (" (failures)" if r.envelope_p90 >= records.failure_penalty else ""),
                          f"{r.envelope_failures}/{r.n_envelope}",
                          "—" if r.activity >= records.activity_penalty else _g(r.activity),
                          _g(r.chattering), _g(r.envelope_activity_median), _gains(r.params, r.scaled)]))
    return "\n".join(lines)


_MODELS = {"paper": "load-pressure model", "two_chamber": "two-chamber model"}


def _p(x: float) -> str:
    return "∞" if x == math.inf else f"{x:.3g}"


def held_out_table(records) -> str:
    """The judged front points (knee, best of each objective) on the held-out set, beside their design figures."""
    models = list(records.held_out[0].rows) if records.held_out else []
    head = ["controller", "front point", f"design: nominal [m], envelope p{records.percentile:g} [m], TV(u)/s [V/s]"]
    for m in models:
        head += [f"held-out, {_MODELS.get(m, m)}: completed, p90 [m], median TV(u)/s [V/s]"]
    lines = [row(head), rule(len(head))]
    for j in records.held_out:
        pt = records.of(j.controller).points[j.index]
        cells = [records.of(j.controller).display, j.label,
                 f"{_g(pt.nominal_error)}, {_g(pt.envelope_p90)}, {_g(pt.activity)}"]
        for m in models:
            r = j.rows[m]
            cells.append(f"{r['completed']}/{r['runs']}, {_p(r['p90_error'])}, "
                         f"{'—' if r['median_u_tv'] is None else _g(r['median_u_tv'])}")
        lines.append(row(cells))
    return "\n".join(lines)


def held_out_sentence(records) -> str:
    """Which knee ranks first on the held-out set (completion first, then p90), on each model."""
    parts = []
    for m in (records.held_out[0].rows if records.held_out else {}):
        knees = [j for j in records.held_out if j.label.startswith("knee")]
        ranked = sorted(knees, key=lambda j: (-j.rows[m]["completed"], j.rows[m]["p90_error"]))
        parts.append(f"on the {_MODELS.get(m, m)}, "
                     + ", ".join(f"{records.of(j.controller).display} ({j.rows[m]['completed']}/{j.rows[m]['runs']}, "
                                 f"p90 {_p(j.rows[m]['p90_error'])}" + ("" if j.rows[m]["p90_error"] == math.inf else " m") + ")"
                                 for j in ranked))
    return ("Judged on the selection study's held-out set, which no search saw, the knees rank " + "; ".join(parts)
            + " (completion first, then the p90).") if parts else ""


def pareto_sentences(records, finding: ParetoFinding | None = None) -> list[str]:
    """What the fronts say, each sentence from a field of the finding."""
    f = pareto_finding(records) if finding is None else finding
    out = []
    words = {"nominal_error": ("the smallest nominal error", "m"),
             "envelope_p90": (f"the smallest envelope p{records.percentile:g}", "m"),
             "activity": ("the lowest control activity", "V/s")}
    if f.best:
        parts = [f"{what} is {f.best[k][0]}'s ({_g(f.best[k][1], unit)})" for k, (what, unit) in words.items()
                 if k in f.best]
        out.append(f"Among the knees that complete every nominal run and at least {records.percentile:g} % of the "
                   "envelope runs, "
                   + and_list(parts) + ".")
    for r in f.knees:
        if not r.any_completes:
            if r.nominal_error >= records.failure_penalty:
                out.append(f"No {r.display} candidate on its front completes every nominal design run: within the "
                           f"constraints the search found no gains that track the design references.")
            else:
                out.append(f"Every {r.display} front point fails on more than {100 - records.percentile:g} % of the "
                           f"envelope runs (the knee: "
                           f"{r.envelope_failures} of {r.n_envelope}).")
    if len(f.noisy_activity) > 1:
        noise = ("noise-free" if records.nominal_noise == 0 else f"σ_y ≤ {records.nominal_noise:g} m")
        out.append(f"The activity objective is taken on the nominal runs ({noise}); over the envelope runs, with "
                   "their measurement noise, the knees' median TV(u)/s orders them " + " < ".join(f"{d} ({_g(x, 'V/s')})" for d, x in f.noisy_activity)
                   + ".")
    for other, rel in f.fofa_vs:
        out.append(f"FOFA's knee {rel} {other}'s.")
    strong = [(a, b, c) for a, b, c in f.coverage if c >= 0.5]
    if strong:
        out.append("Set coverage (the share of one front's points that a point of another front dominates): "
                   + "; ".join(f"{a}'s front dominates {100 * c:.0f} % of {b}'s" for a, b, c in strong) + ".")
    else:
        out.append("No front dominates half of another's points.")
    return out


def render_markdown(records, figdir: str = "figures", level: int = 3) -> str:
    """The section: method, knee table, sentences, figure (``level``: the heading's level)."""
    f = pareto_finding(records)
    r = records
    lines = ["#" * level + f" {TITLE}", "",
             f"For each controller, the trade-off between three objectives, all on one design set ({r.design}): "
             f"(1) the nominal accuracy, the largest max |e| over the final {r.steady_window:g} s of the {r.n_nominal} "
             "nominal runs; "
             f"(2) the {r.percentile:g}th percentile (nearest rank) of that error over the {r.n_envelope} envelope runs; "
             f"(3) the control activity, the largest total variation of u per second over the final {r.steady_window:g} s "
             "of the "
             f"nominal runs, with the chattering amplitude (half the peak-to-peak of e) beside it. A run that does "
             f"not complete (any status but completed, lost tracking included) counts as a failure, "
             f"{r.failure_penalty:g} m × (2 − t_stop/T); so an envelope p{r.percentile:g} of {r.failure_penalty:g} m or "
             "more means that "
             f"over {100 - r.percentile:g} % of the envelope runs failed."
             + (f" {len(r.skipped)} design run{'s' if len(r.skipped) != 1 else ''} whose reference its plant cannot "
                "follow (`hs.feasibility`) were skipped, and no candidate was charged for them: "
                + ", ".join(f"{lab} ({lim})" for lab, lim in r.skipped) + "." if r.skipped else ""), "",
             f"Search: {r.optimiser}, {r.n_weights} weight vectors, population {r.popsize}, the same budget "
             f"({r.budget} candidate evaluations) and seed ({r.seed}; run k of the sweep seeds CMA-ES with seed + 1 + k) "
             "for every controller (why not NSGA-II: docs/robustness.md, \"Pareto fronts\"). A PID or PIDFF "
             "candidate that misses GM ≥ 6 dB or PM ≥ 30° on the nominal plant at 0.5 ms, with or without one sample "
             "of delay, is not simulated and is not on its front ("
             + ", ".join(f"{x.display}: {x.infeasible} of {x.evaluations} candidates"
                         for x in r.fronts if x.name in ("pid", "pidff")) + "). "
             "The knee is the front point nearest the ideal corner once each log objective is scaled by its range over "
             "the front (at least one decade), among the points that fail on at most "
             f"{100 - r.percentile:g} % of the envelope. The fronts were searched on "
             f"{r.created[:10]} (hydroservo {r.versions.get('hydroservo', '?')}, cma {r.versions.get('cma', '?')}) and "
             "are read from the package data (`python3 -m hydroservo.experiments.studies.pareto --search` or "
             "`hydroservo pareto` searches them again).", "",
             knee_table(r, f), ""]
    lines += [" ".join(pareto_sentences(r, f)), ""]
    if r.held_out:
        lines += ["The knee and the best point of each objective of every front, run on the selection study's held-out "
                  "cases (other references, plants, seeds, spool lags, delay and offsets, on both plant models; "
                  "`python3 -m hydroservo.experiments.studies.pareto --held-out`):", "", held_out_table(r), "",
                  held_out_sentence(r), ""]
    lines.append(fig(PARETO_FIGURES[0], "Pareto fronts: nominal accuracy (left) and control activity (right) against "
                     "the envelope percentile, every controller on the same axes; stars: knee points; grey: failures."))
    return "\n".join(lines)


def docs_block(records, figure: str = "figures/pareto_fronts.png") -> str:
    """The block of docs/robustness.md: provenance, the knee table, the sentences and the figure."""
    r = records
    return "\n".join([
        f"Searched {r.created[:10]} (hydroservo {r.versions.get('hydroservo', '?')}, cma {r.versions.get('cma', '?')}): "
        f"{r.optimiser}, budget {r.budget} per controller, seed {r.seed}; {r.n_nominal} nominal and {r.n_envelope} "
        "envelope runs.", "", knee_table(r), "", " ".join(pareto_sentences(r)), "",
        *([held_out_table(r), "", held_out_sentence(r), ""] if r.held_out else []), f"![Pareto fronts]({figure})"])
