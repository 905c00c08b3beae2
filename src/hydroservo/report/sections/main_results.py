"""The prose of the main results: the table of the paper's numbers beside ours, the agreement,
the runs that stopped or only completed in a limit cycle, the warnings, the parameter
estimates and the excitation of the regressor (sections 1 and 2 of REPORT.md)."""

from __future__ import annotations

from ...experiments.studies.plan import CONFIGURATIONS, STEADY_WINDOW, display
from ...experiments.studies.records import Studies
from ..findings import AgreementFinding, Findings, StopFinding, ratio_to_paper
from ..layout import CONFIG_TITLES
from ..paper import PAPER_QUOTES, QUANTITY_WORDS
from .cells import fmt_m, format_cell, md, msec, paper_number, row, rule, status_short, vec

__all__ = ["format_table", "agreement_text", "stops_text", "convergence_text", "excitation_text", "warnings_text"]


def format_table(metrics_by_run: dict) -> str:
    """The Markdown table of every paper number beside ours.

    ``metrics_by_run`` maps ``(case, controller, configuration)`` to a metrics dict, with
    configuration ``"paper"`` and/or ``"default"``; a missing run prints "—".
    """
    lines = [
        "| case | controller | the paper says | paper [m] | our metric | ours, printed configuration [m] "
        "| ours, project default [m] | default ÷ paper |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for q in PAPER_QUOTES:
        cells = []
        for conf in CONFIGURATIONS:
            m = metrics_by_run.get((q.case, q.controller, conf))
            cell = "—" if m is None else format_cell(m, q.metric)
            if m is not None and q.quantity == "final":  # the paper's single sample, beside the band
                cell += f" (last sample: {format_cell(m, 'final_abs_error')})"
            cells.append(cell)
        r = ratio_to_paper(metrics_by_run.get((q.case, q.controller, "default")), q)
        lines.append(row([q.case, display(q.controller), q.text, paper_number(q.value),
                          f"{QUANTITY_WORDS[q.quantity]} (`{q.metric}`)", cells[0], cells[1],
                          "—" if r is None else f"{r:.3g}"]))
    return "\n".join(lines)


_SIDE = {"below": "smaller than", "above": "larger than", "both": "on both sides of"}


def agreement_text(a: AgreementFinding) -> str:
    lines = [f"**Agreement.** With the project defaults, {a.n_within} of the {a.n_total} quoted numbers are "
             f"within a factor of {a.factor:g} of ours. By controller (default ÷ paper):"]
    for c, lo, hi, side in a.by_controller:
        lines.append(f"- {display(c)}: {lo:.3g} to {hi:.3g}: ours are {_SIDE[side]} the paper's numbers.")
    lines.append(f"\nWith the printed configuration, {a.n_paper_stopped} of the {a.n_total} quoted numbers "
                 f"belong to runs that stopped early, so they have no counterpart.\n")
    return "\n".join(lines)


def stops_text(s: StopFinding, u_max: float) -> str:
    head = f"**{CONFIG_TITLES[s.configuration].capitalize()}.** " + (
        f"{len(s.stopped)} of {s.n_runs} runs stopped early:" if s.stopped else f"All {s.n_runs} runs completed.")
    lines = [head]
    for case, c, t_stop, status, th in s.stopped:
        lines.append(f"- {display(c)} on {case}: stopped at t = {t_stop:.4g} s, {status_short(status)} (`{status}`)"
                     + ("" if th is None else f"; smallest θ̂1 logged before the stop {th:.3g}") + ".")
    for case, c, share, emax in s.saturated:
        lines.append(f"- {display(c)} on {case} completed, but u sat at ±{u_max:g} V in {100 * share:.1f} % of the "
                     f"samples (max |e| {fmt_m(emax)}, more than {100 * s.saturation_limit:g} %): a saturated "
                     f"limit cycle, not tracking.")
    return "\n".join(lines) + "\n"


def convergence_text(st: Studies, f: Findings) -> str:
    th = st.plant_theta
    lines = [f"**Parameter estimates, project default.** True θ = {vec(th)}; θ̂ at the end of each run, and its "
             f"relative error:"]
    for r in st.convergence:
        lines.append(f"- {display(r.controller)}, {r.case}: θ̂ = {vec(r.theta_final)}, relative error "
                     f"{vec(r.rel_error, '.2g')}")
    c = f.convergence
    verdict = (f"end within {c.worst_rel_error:.2g} (relative) of θ" if c.converged else
               f"do not converge to θ within the runs (largest relative error of {display(c.controller)}'s "
               f"estimates {c.worst_rel_error:.2g}, above {c.threshold:g}); the paper (Fig. 3) says they converge "
               f"effectively")
    lines.append(f"\nThe estimates {verdict}. With the default Γ, {display(c.controller)}'s θ̂ ends within "
                 f"{100 * c.moved:.2g} % (relative, largest component) of its initial value θ̂0 = "
                 f"{vec(c.theta0, 'g')}.")
    for d in st.disturbance_estimate:
        lines.append(
            f"On {d.case} ({display(d.controller)}, default, final {STEADY_WINDOW:g} s, {msec(d.smoothing)} moving "
            f"averages) the observer's x̂4 differs from the disturbance d(t) = 2 sin t by {d.rms_x4_minus_d:.3g} m/s³ "
            f"rms, and from d + (θ − θ̂)ᵀΦ by {d.rms_x4_minus_effective:.3g} m/s³ rms (that signal's rms: "
            f"{d.rms_effective:.3g} m/s³): x̂4 is "
            + ("closer to d + (θ − θ̂)ᵀΦ than to d, so it estimates the disturbance together with the parameter "
               "mismatch" if d.rms_x4_minus_effective < d.rms_x4_minus_d else
               "not closer to d + (θ − θ̂)ᵀΦ than to d")
            + " (observer figures in section 6).")
    lines.append("")
    lines.append(excitation_text(st, f))
    return "\n".join(lines) + "\n"


def excitation_text(st: Studies, f: Findings) -> str:
    rows = [row(["controller", "case", "cond. number of Gram(θᵢΦᵢ)", "R² of Φ1 on (Φ2, Φ3)",
                 "fitted coefficients", "weakest direction (scaled)", "|cos| to (1,1,1)/√3"]), rule(7)]
    for r in st.excitation:
        rows.append(row([display(r.controller), r.case, f"{r.condition_number:.3g}", f"{r.r2_phi1_on_phi23:.4f}",
                         vec(r.coefficients), vec(r.weakest_direction, ".2f"), f"{r.cos_to_theta_scale:.3f}"]))
    window = st.excitation[0].window if st.excitation else 0.0
    ratios = st.excitation[0].theta_ratios if st.excitation else (float("nan"), float("nan"))
    out = [
        "**Excitation of the regressor.** Along any trajectory the plant enforces θᵀΦ = ẋ3 − d (eq. 9). Where "
        "ẋ3 − d is small against the separate terms θᵢΦᵢ, Φ1 = R·u is nearly the combination "
        f"−(θ2/θ1)Φ2 − (θ3/θ1)Φ3 = ({ratios[0]:.4g})·Φ2 + ({ratios[1]:.4g})·Φ3, and then only ratios of θ "
        "are identifiable, not their common scale. The table takes Φ as each controller logged it over the final "
        f"{window:g} s of the default runs (`hydroservo.analysis.regressor.regressor_excitation`):\n",
        "\n".join(rows), ""]
    for e in f.excitation:
        out.append(
            f"- {display(e.controller)}: R² of Φ1 on (Φ2, Φ3) from {e.r2_range[0]:.4f} to {e.r2_range[1]:.4f}; the "
            f"fitted coefficients are within {100 * e.coefficient_deviation:.3g} % of the plant's ratios; condition "
            f"numbers {e.condition_range[0]:.3g} to {e.condition_range[1]:.3g}; the weakest direction is "
            + (f"the common scale of θ (|cos| to (1,1,1)/√3 from {e.cos_range[0]:.3f} to {e.cos_range[1]:.3f})"
               if e.weakest_is_scale else
               f"mostly θ{e.weakest_component + 1} (|cos| to the common scale {e.cos_range[0]:.3f} to "
               f"{e.cos_range[1]:.3f})") + ".")
    if len(f.excitation) == 2:
        a, b = f.excitation
        lower = a if a.r2_range[1] < b.r2_range[0] else b if b.r2_range[1] < a.r2_range[0] else None
        if lower is not None:
            other = b if lower is a else a
            out.append(f"\n{display(lower.controller)}'s Φ1 is less collinear with (Φ2, Φ3) than "
                       f"{display(other.controller)}'s in every case (lower R²).")
    return "\n".join(out)


def warnings_text(st: Studies) -> str:
    """The main runs' warnings (``hydroservo.assess``): a run that completes is not always a run
    that tracks."""
    rows = [r for r in st.main if r.warnings]
    if not rows:
        return "No run of the main table gets a warning (`hydroservo.assess`).\n"
    lines = [f"**Warnings** (`hydroservo.assess`, beside each run's status): {len(rows)} of the {len(st.main)} "
             "runs of the main table get one.", "", "| case | controller | configuration | warning |", "|---|---|---|---|"]
    for r in rows:
        for w in r.warnings:
            lines.append(f"| {r.case} | {display(r.controller)} | {r.configuration} | `{w.code}`: {md(w.message)} |")
    return "\n".join(lines) + "\n"
