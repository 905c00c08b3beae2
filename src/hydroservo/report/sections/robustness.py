"""The prose of section 5, the robustness envelope of FOFA's defaults, from the study's records
(:class:`hydroservo.experiments.studies.robustness.RobustnessStudy`) and its finding
(:class:`hydroservo.report.findings.RobustFinding`)."""

from __future__ import annotations

import math

from ..findings import robust_finding
from ..layout import ROBUST_FIGURES
from .cells import fmt_len

__all__ = ["robustness_section", "render_markdown"]


def robustness_section(study, r, figure_names=ROBUST_FIGURES,
                       figdir: str = "figures", title: str = "## Robustness envelope (FOFA)") -> str:
    """The robustness study's section from its records (``study``, a
    :class:`hydroservo.experiments.studies.robustness.RobustnessStudy`) and its finding ``r``
    (:class:`~.findings.RobustFinding`)."""
    tr = study.theta_range
    d = study.envelope[0]
    lines = [title, "", f"The project default `FOFA()` is the first design (\"{d.name}\"); the second is law (A14) "
             "with Γ = printed × 1e-4 (`FOFA.scaled_paper_law()`, the v0.1 default). The study is "
             "`hydroservo.experiments.studies.robustness.run_study()`.", ""]
    n_cases = len(set(d.cases))
    lines.append(f"{d.n} points ({n_cases} case{'s' if n_cases > 1 else ''}): the thinned envelope (nominal, each "
                 "factor alone at each extreme, the all-low and all-high corners, random points) and the corners "
                 "along the scale of θ1, each noise-free, with 10 µm noise, with 10 µm noise at Ts = 1 ms and one "
                 "sample of delay, and from a 5 cm offset. Bar: final-5 s max |e| ≤ "
                 f"{r.bar:.0e} m." + (" (Quick run: sines 10 s.)" if study.quick else ""))
    lines += ["", _feasibility_sentence(d)]
    lines += ["", f"θ over the envelope: θ1 {tr.low[0]:.3g}…{tr.high[0]:.3g} (nominal {tr.nominal[0]:.3g}), "
              f"θ2 {tr.low[1]:.3g}…{tr.high[1]:.3g} ({tr.nominal[1]:.3g}), θ3 {tr.low[2]:.3g}…{tr.high[2]:.3g} "
              f"({tr.nominal[2]:.3g}): θ1 spans a factor {tr.high[0] / tr.low[0]:.0f}.", ""]
    lines += ["| design | completed | meets the bar | above the bar | stopped | worst completed | worst point |",
              "|---|---|---|---|---|---|---|"]
    for e in study.envelope:
        wc, wcl = e.worst_completed()
        w, wl = e.worst()
        lines.append(f"| {e.name} | {e.n_ok}/{e.n_judged} | {e.n_meeting_bar} | {len(e.over_bar)} | {len(e.stopped)} | "
                     f"{fmt_len(wc)} ({wcl}) | {fmt_len(w)}: {wl} |")
    best = next(e for e in study.envelope if e.name == r.best)
    lines += ["", f"Most points meeting the bar: **{best.name}** ({best.n_meeting_bar} of {best.n_judged}). "
              + ("No design tried meets the bar on every point." if best.n_meeting_bar < best.n_judged
                 else f"It meets the bar on every {'feasible ' if best.n_infeasible else ''}point.")]
    if d.stopped or d.over_bar:
        lines += ["", "Where the robust set misses the bar:", ""]
        for i in d.stopped:
            lines.append(f"- {d.labels[i]}: **{d.status[i]}** at {d.t_stop[i]:.3g} s")
        for i in d.over_bar:
            lines.append(f"- {d.labels[i]}: {d.steady[i]:.2g} m")
    lines += ["", "### Nominal plant, noise-free (robust set)", ""]
    lines += [f"- {case}: {fmt_len(val)} " + (f"({'≤' if val <= r.nominal_bar else '>'} {r.nominal_bar:.0e} m)"
                                              if math.isfinite(val) else "(no steady value)")
              for case, val in study.nominal.items()]
    lines += ["", "### Reaching from a 5 cm offset", ""]
    for rr in study.reach:
        worst = rr.worst
        lines.append(f"- {rr.name}: worst max |e| over t ≥ {r.reach_by:g} s = {fmt_len(worst)} "
                     f"({'meets' if math.isfinite(worst) and worst <= r.reach_bar else 'misses'} {r.reach_bar:.0e} m)"
                     + ("" if rr.blend else f"; without the blend, s0 ≈ k1·k2·|e1(0)| gives a reaching time "
                                            f"2√|s0|/β1 = {rr.reaching_estimate:.2g} s"))
    lines += ["", "### Theorem 1 for the robust gains (ρ = 1)", "", "```", study.gain_report, "```"]
    if not study.gain_ok:
        lines.append(f"Failing: {', '.join(study.gain_failed)}: the robust set's adaptation is the composite "
                     "prediction-error gradient, which Theorem 1 does not cover.")
    lines += ["", "### Convergence of θ̂ (noise-free, 20 s, robust set)", "",
              f"| plant | reference | θ̂/θ − 1 | within {100 * r.convergence_tol:g} % | cond(Gram Ψ) |", "|---|---|---|---|---|"]
    for c in study.convergence:
        rel = ", ".join(f"{100 * x:+.1f} %" for x in c.relative_error)
        lines.append(f"| {c.plant_label} | {c.reference} | {rel} | {'yes' if c.converged else 'no'} | "
                     f"{c.condition_number:.3g} |")
    ms = [c for c in study.convergence if c.reference == "multisine"]
    other = [c for c in study.convergence if c.reference != "multisine"]
    if ms:
        text = (f"θ̂ converges to within {100 * r.convergence_tol:g} % on the multisine for every plant run"
                if all(c.converged for c in ms) else
                f"θ̂ does not converge to within {100 * r.convergence_tol:g} % on the multisine for every plant")
        if other:
            text += (f"; on {', '.join(sorted({c.reference for c in other}))} it converges for "
                     f"{sum(c.converged for c in other)} of {len(other)}, with the Gram matrix's condition number "
                     f"{min(c.condition_number for c in other):.3g}…{max(c.condition_number for c in other):.3g} "
                     f"against {max(c.condition_number for c in ms):.3g} at most on the multisine")
        lines += ["", text + "."]
    lines += ["", *[f"![{n}]({figdir}/{n})" for n in figure_names], ""]
    return "\n".join(lines)


def _feasibility_sentence(d) -> str:
    """How many of the study's points are infeasible for their plant, from the record ``d``."""
    if not d.n_infeasible:
        return (f"Every one of the {d.n} points' references is within what its plant can give (`hs.feasibility`: "
                "velocity, force, travel, start), so every point judges the designs.")
    listed = "; ".join(f"{d.labels[i]} ({d.infeasible[i]})" for i in d.infeasible_points)
    return (f"{d.n_infeasible} of the {d.n} points ask more than their plant can give (`hs.feasibility`): {listed}. "
            f"They are run but kept apart: the counts below are over the other {d.n_judged}, and no design is "
            "blamed for them.")


def render_markdown(study, figure_names=ROBUST_FIGURES, figdir: str = "figures",
                    title: str = "## Robustness envelope (FOFA)") -> str:
    """The study's section on its own finding (every number from the records)."""
    return robustness_section(study, robust_finding(study), figure_names=figure_names, figdir=figdir, title=title)
