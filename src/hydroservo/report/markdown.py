"""REPORT.md from the study records (:mod:`hydroservo.experiments.studies`) and their conclusions
(:mod:`.findings`): :func:`render` assembles the document from the section renderers of
:mod:`.sections` (one module per part of the report).

Formatting only: this module runs nothing and computes nothing. Every number it prints is a
field of a record or a finding; every comparison it words ("smaller than", "stopped", "the
best") is a field a finding decided. Section renderers take records and findings, so they can
be given synthetic ones (the tests do).
"""

from __future__ import annotations

from .. import registry
from ..experiments.studies.plan import CASES, DT, SCAN_EXPONENTS, SCAN_NOISE, STEADY_WINDOW, display
from ..experiments.studies.records import Studies
from .findings import Findings
from .layout import CASE_TITLES, PID_ZOOM, ROBUST_ANCHOR, ROBUST_FIGURES
from .paper import PAPER_FIGURES
from .sections.cells import STATUS_SHORT, and_list, fig, fmt_m, format_cell, format_value, msec, status_short, with_unit
from .sections.defaults import defaults_table, not_printed_table
from .sections.dynamics import delay_section, delay_sentence, valve_section, valve_sentence
from .sections.fairness import render_markdown as fairness_markdown
from .sections.margins import margins_section
from .sections.cylinders import cylinders_section
from .sections.family import family_section
from .sections.own import own_section
from .sections.selection import selection_section
from .sections.observer_gain import observer_gain_section
from .sections.observer_scaling import observer_scaling_section
from .sections.on_generated import on_generated_section
from .sections.super_twisting import super_twisting_section
from .sections.pareto import render_markdown as pareto_markdown
from .sections.main_results import _SIDE, agreement_text, convergence_text, format_table, stops_text, warnings_text
from .sections.provenance import header, rerun_section, theorem_section
from .sections.robustness import robustness_section
from .sections.studies import (disc_table, disc_text, gamma_reference_text, gamma_text, noise_table, noise_text,
                               omega_table, omega_text, pid_text, scan_base_title, scan_table, theta1_text)

__all__ = ["STATUS_SHORT", "format_value", "format_cell", "format_table", "fmt_m", "with_unit", "render",
           "valve_section", "delay_section", "valve_sentence", "delay_sentence", "robustness_section",
           "agreement_text", "display", "_SIDE"]


def render(st: Studies, f: Findings, *, version: str, date: str) -> str:
    """REPORT.md from the records and the findings."""
    mm = st.main_metrics()
    L: list[str] = [header(st, version=version, date=date)]
    add = L.append

    # --- 1. table
    add("## 1. The paper's numbers beside ours\n")
    add(format_table(mm))
    add("")
    add("How each quoted number is measured: *max* → `max_abs_error` (whole run); *steady* and PID's "
        f"\"maintained at about\" → `steady_max_abs_error` (max |e| over the final {STEADY_WINDOW:g} s); *final* → "
        "`steady_max_abs_error` too, a band rather than one sample, with `final_abs_error` (|e| at the last sample, what "
        "the paper's word means) beside it; PID's point-to-point \"chattering amplitude\" → half the "
        f"peak-to-peak of e over the final {STEADY_WINDOW:g} s. A run that stopped early is marked **stopped**, with "
        "the value over what it computed in parentheses; that value is not a result. \"default ÷ paper\" is our "
        "default-configuration value divided by the paper's magnitude.\n")
    add(agreement_text(f.agreement))

    # --- 2. findings
    add("## 2. Findings, plainly\n")
    add(warnings_text(st))
    for s in f.stops:
        add(stops_text(s, st.u_max))
    add(f"The printed PID loop, linearised and sampled at {msec(DT)}, has spectral radius {st.pid.rho_printed:.3g} ("
        + ("< 1: stable" if f.pid.printed_stable else "> 1: unstable") + "); see [PID gains](#pid-gains).\n")
    for ctrl in ("fofa", "lofc"):
        for what in ("tracking", "parameters"):
            m = st.main_of("sine1", ctrl, "paper").metrics
            how = (f"stopped at t = {m['t_stop']:.3g} s ({status_short(m['status'])})" if not m["completed"]
                   else "completed")
            add(fig(f"paper_sine1_{ctrl}_{what}.png",
                    f"{display(ctrl)}, printed configuration, sine1, {what}: {how}."))
    add(convergence_text(st, f))
    add(gamma_reference_text(f))
    add("**Measurement noise** (not studied in the paper, whose premise is noise attenuation): steady max |e| "
        f"[m] over the final {STEADY_WINDOW:g} s of each controller in the project default configuration, with "
        "white Gaussian noise of standard deviation σ on the measured position (seed 0), and FOFA once more with "
        "its adaptation switched off (Γ = 0, θ̂ = θ̂0 throughout). ✗ marks a run that stopped.\n")
    add(noise_table(st))
    add("")
    add(noise_text(f.noise))
    add("")
    add(fig("noise_study.png", "Steady max |e| against the measurement noise σ (σ = 0 at the left; open markers: "
                                "stopped, or θ̂1 at its bound)."))

    # --- 3. defaults
    add("## 3. Project defaults that differ from the print\n")
    add("Found by comparing the fields of each controller's default with its `paper_literal()` and "
        "`PlantParams()` with the printed plant values (this list is generated, not written by hand); the evidence "
        "column is generated from this run:\n")
    add(defaults_table(st, f))
    add("")

    add("### Gamma scaling study\n")
    scales = [f"× {'%g' % g.scale if g.scale else 'not a common factor'} ({display(g.controller)}, "
              f"{scan_base_title(g.controller, 'default')})" for g in st.gamma_defaults]
    add("The printed Γ of " + and_list([display(g.controller) for g in st.gamma_defaults])
        + f" multiplied by 10⁻ᵏ, k = 0…{SCAN_EXPONENTS[-1]}, put into each configuration (all other fields "
        f"unchanged), three cases, measurement noise σ = 0 and {SCAN_NOISE:g} m (seed 0). Cells: steady max |e| [m] "
        f"over the final {STEADY_WINDOW:g} s of a completed run, or ✗ and where it stopped. The scan is of law (A14): "
        f"FOFA's project default adapts by the composite law with Γ = 0 ([Robustness envelope]({ROBUST_ANCHOR})), "
        f"so its project-side scan uses the law-(A14) preset. The Γ of the law-(A14) configurations is the printed "
        f"one " + and_list(scales) + ".\n")
    add("What the scan shows (generated from the statuses):\n")
    L.extend(gamma_text(f))
    add("")
    for g in st.gamma_defaults:
        ctrl = g.controller
        for base in registry.CONFIGURATIONS:
            add(f"**{display(ctrl)}, Γ put into the {scan_base_title(ctrl, base)}:**\n")
            add(scan_table(st, ctrl, base))
            add("")
        add(fig(f"gamma_scan_{ctrl}.png", f"{display(ctrl)}: Γ-scaling study (top: steady error of completed "
                f"runs; bottom: when the others stopped)."))

    add("### Lower bound of theta1\n")
    add(theta1_text(st, f))

    add("### Observer discretisation\n")
    add("Runs with the exact θ and no adaptation (Γ = 0, θ̂0 = θ), project defaults otherwise, so that only the "
        "observer's discretisation differs. Explicit Euler integrates x̂1 with the rate x̂2 of the start of the "
        "sample, which would leave x̂2 lagging by dt·ẍ/2; the last column is that lag's rms, and the Taylor step "
        "adds the missing terms.\n")
    add(disc_table(st))
    add("")
    add(disc_text(f.discretisation))
    for case in CASES:
        add(fig(f"discretisation_{case}.png",
                f"{case}, exact θ, no adaptation: Euler (solid) against Taylor (dashed)."))

    add("### PID gains\n")
    add(pid_text(st, f))
    add(fig("pid_stability.png", "Linearised sampled PID loop against the sampling period: distance of the "
                                  "spectral radius from 1 (top), equivalent growth rate (bottom)."))
    add(fig("pid_printed_control.png", f"Printed PID on sine1: u(t), at ±{st.u_max:g} V in "
            f"{100 * f.pid.saturation[0][1]:.0f} % of the samples (right: {msec(PID_ZOOM)} zoom)."))

    if st.loop_margins is not None:
        add("### PID loop margins\n")
        add(margins_section(st.loop_margins))

    if st.family:
        add("### References beyond the paper's\n")
        add(family_section(st.family))

    if st.cylinders is not None:
        add("### Other cylinders\n")
        add(cylinders_section(st.cylinders))

    if st.observer_scaling is not None:
        add("### The observers on other cylinders\n")
        add(observer_scaling_section(st.observer_scaling))

    if st.on_generated is not None:
        add("### Every controller on generated cylinders\n")
        add(on_generated_section(st.on_generated))

    if st.own is not None:
        add(f"### Your cylinder: {st.own.source}\n")
        add(own_section(st.own))

    add("### ESO bandwidth\n")
    add(f"The LOFC's ESO gains are not printed; all four poles are put at −ω0. Steady max |e| [m] of LOFC "
        f"(project default otherwise) over the final {STEADY_WINDOW:g} s against ω0, noise-free and with "
        f"σ = {SCAN_NOISE:g} m position noise (seed 0). The default is ω0 = {st.omega0_default:g} rad/s "
        f"(ω0·Ts = {st.omega0_ts:g}).\n")
    add(omega_table(st))
    add("")
    add(omega_text(st, f))
    add("")

    add("### Parameters not printed at all\n")
    add("These are not given in the paper; the project's choices (reasoning in `docs/interpretation.md`):\n")
    add(not_printed_table(st, f))
    add("")

    # --- 4. unmodelled dynamics
    add("## 4. Dynamics the paper leaves out: spool lag and computation delay\n")
    add(valve_section(st, f.valve))
    add(delay_section(st, f.delay))

    # --- 5. per case
    if st.robustness is not None and f.robust is not None:
        add(robustness_section(st.robustness, f.robust, figure_names=ROBUST_FIGURES,
                               title="## 5. Robustness envelope (FOFA)"))
        add("")

    per_case = 6
    if st.fairness is not None:
        add(fairness_markdown(st.fairness).replace("## Fair baselines:", "## 6. Fair baselines:", 1))
        add("")
        per_case = 7
    if st.pareto is not None:
        add(pareto_markdown(st.pareto, level=3 if st.fairness is not None else 2))
        add("")
    if st.selection is not None:
        add(selection_section(st.selection, per_case))
        if st.super_twisting is not None:
            add(super_twisting_section(st.super_twisting))
            add("")
        if st.observer_gain is not None:
            add(observer_gain_section(st.observer_gain, st.selection))
            add("")
        per_case += 1
    add(f"## {per_case}. Per case\n")
    for case in CASES:
        add(f"### {CASE_TITLES[case]} ({case})\n")
        add(fig(f"default_{case}_fofa_tracking.png", f"FOFA, project default, {case}: tracking "
                f"(cf. paper Fig. {PAPER_FIGURES[case]})."))
        add(fig(f"default_{case}_fofa_parameters.png", f"FOFA, project default, {case}: parameter estimates."))
        add(fig(f"default_{case}_fofa_observer.png", f"FOFA, project default, {case}: observer."))
        add(fig(f"default_{case}_error_comparison.png",
                f"{case}, project default: tracking errors of the three controllers, paper values dashed."))
        add(fig(f"default_{case}_control.png", f"{case}, project default: control inputs."))
        add(fig(f"paper_{case}_error_comparison.png",
                f"{case}, printed configuration: tracking errors of the three controllers, paper values dashed."))
        add(fig(f"paper_{case}_control.png", f"{case}, printed configuration: control inputs."))

    add(theorem_section(st, per_case + 1))
    add(rerun_section(per_case + 2))
    return "\n".join(L)
