"""The prose of the studies behind the defaults (section 3 of REPORT.md): the Γ-scaling study,
the lower bound of θ1, the observer discretisation, the PID's sampled loop, measurement noise
(in section 2) and the ESO bandwidth."""

from __future__ import annotations

from ...experiments.studies.plan import (CASES, GAMMA_SUBJECT, NOISE_CONTROLLERS, NOISE_LEVELS, SCAN_EXPONENTS,
                                         SCAN_NOISE, adaptive_controllers, display)
from ...experiments.studies.records import Studies
from ..findings import DiscretisationFinding, Findings, GammaAboveDefault, GammaLine, NoiseFinding
from ..layout import CONFIG_TITLES, ROBUST_ANCHOR
from .cells import and_list, fmt_m, format_cell, format_value, msec, row, rule, scan_cell, status_short

__all__ = ["scan_table", "noise_table", "noise_text", "omega_table", "omega_text", "scan_base_title", "gamma_text",
           "gamma_reference_text", "disc_table", "disc_text", "theta1_text", "pid_text"]


def scan_table(st: Studies, ctrl: str, base: str) -> str:
    default_k = st.gamma_default(ctrl).exponent
    lines = [row(["printed Γ ×"] + [f"{c}, σ = {n:g} m" for n in (0.0, SCAN_NOISE) for c in CASES]),
             rule(1 + 2 * len(CASES))]
    for k in SCAN_EXPONENTS:
        tag = " (printed)" if k == 0 else (" (this configuration's Γ)" if k == default_k and base == "default" else "")
        cells = [scan_cell(st.gamma_of(ctrl, base, k, noise, case).metrics) for noise in (0.0, SCAN_NOISE)
                 for case in CASES]
        lines.append(row([("1" if k == 0 else f"1e-{k}") + tag] + cells))
    return "\n".join(lines)


def noise_table(st: Studies) -> str:
    lines = [row(["controller (project default)", "σ [m]"] + list(CASES)), rule(2 + len(CASES))]
    for label in NOISE_CONTROLLERS:
        for sigma in NOISE_LEVELS:
            lines.append(row([label, f"{sigma:g}"] + [scan_cell(st.noise_of(label, sigma, case).metrics)
                                                        for case in CASES]))
    return "\n".join(lines)


def noise_text(n: NoiseFinding) -> str:
    parts = []
    for lv in n.levels:
        a = (f"completes with steady max |e| ≤ {lv.adaptive_worst:.2g} m" if lv.adaptive_ok
             else "does not complete every case")
        z = f"completes with ≤ {lv.fixed_worst:.2g} m" if lv.fixed_ok else "does not complete every case"
        parts.append(f"at σ = {lv.noise_std:g} m {n.adaptive_label} {a}; without adaptation it {z}")
    text = "Reading the table: " + "; ".join(parts) + "."
    if n.adaptation_fails_first:
        text += (" The adaptation law is what fails first under noise: without it the same observer and "
                 "super-twisting loop keep tracking where the adaptive one stops.")
    return text


def omega_table(st: Studies) -> str:
    lines = [row(["ω0 [rad/s]"] + [f"{c}, σ = {n:g} m" for n in (0.0, SCAN_NOISE) for c in CASES]),
             rule(1 + 2 * len(CASES))]
    for w in st.omega_scan:
        tag = " (project default)" if w == st.omega0_default else ""
        lines.append(row([f"{w:g}{tag}"] + [scan_cell(st.omega_of(w, n, case).metrics)
                                              for n in (0.0, SCAN_NOISE) for case in CASES]))
    return "\n".join(lines)


def omega_text(st: Studies, f: Findings) -> str:
    parts = []
    for o in f.omega:
        if o.best_omega0 is None:
            parts.append(f"at σ = {o.noise_std:g} m no ω0 completes every case")
            continue
        s = (f"at σ = {o.noise_std:g} m the smallest worst-case steady max |e| over the cases is "
             f"{fmt_m(o.best_worst)}, at ω0 = {o.best_omega0:g} rad/s")
        if o.default_is_best:
            s += " (the default)"
        elif not o.default_scanned:
            s += f"; the default ω0 = {st.omega0_default:g} rad/s is not one of the scanned bandwidths"
        elif o.default_worst is None:
            s += f"; the default ω0 = {st.omega0_default:g} rad/s does not complete every case"
        else:
            s += f"; the default ω0 = {st.omega0_default:g} rad/s gives {fmt_m(o.default_worst)}"
        if o.stopped:
            s += "; stopped: " + ", ".join(f"ω0 = {w:g} on {case} ({status_short(stat)})" for w, case, stat in o.stopped)
        parts.append(s)
    return "Reading the table: " + "; ".join(parts) + "."


def scan_base_title(ctrl: str, base: str) -> str:
    """What the Γ study's base configuration is, for one controller."""
    if base == "paper":
        return CONFIG_TITLES["paper"]
    if ctrl in GAMMA_SUBJECT:
        return "law-(A14) preset `FOFA.scaled_paper_law()` (the v0.1 default)"
    return CONFIG_TITLES["default"]


def _stop_list(items) -> str:
    return "; ".join(f"{case}: {status_short(status)} at {t:.3g} s" for case, status, t in items)


def gamma_text(f: Findings) -> list[str]:
    out = []
    for g in f.gamma:
        if isinstance(g, GammaLine):
            where = scan_base_title(g.controller, g.base)
            text = f"- **{display(g.controller)}, printed Γ, {where}, no noise:** "
            text += (f"{len(g.stopped)} of {g.n_cases} cases stopped ({_stop_list(g.stopped)})" if g.stopped
                     else f"all {g.n_cases} cases completed")
            if g.at_floor:
                text += (f"; θ̂1 sat at its lower bound in {', '.join(c for c, _ in g.at_floor)} (steady max |e| "
                         + ", ".join(fmt_m(e) for _, e in g.at_floor) + ")")
            out.append(text + ".")
        elif isinstance(g, GammaAboveDefault):
            bad = []
            for k, fails in g.per_factor:
                if not fails:
                    bad.append(f"1e-{k}: all completed")
                    continue
                bad.append(f"1e-{k}: " + ", ".join(
                    f"{case} " + (f"{status_short(status)} at {t:.3g} s" if status != "ok" else
                                  f"θ̂1 at its bound, steady max |e| {fmt_m(err)}")
                    for case, status, t, _floor, err in fails))
            out.append(
                f"- **{display(g.controller)}, factors above the default (1e-{g.default_exponent}), "
                f"σ = {g.noise_std:g} m, {scan_base_title(g.controller, 'default')}:** " + "; ".join(bad) + ". At the default factor: "
                + ("all cases completed with θ̂1 above its bound, steady max |e| "
                   + ", ".join(fmt_m(e) for _, e in g.default_errors) + "."
                   if g.default_clean else "not all cases completed cleanly (see the table)."))
    return out


def gamma_reference_text(f: Findings) -> str:
    g = f.gamma_reference
    if g is None:
        return ""
    c = display(g.controller)
    return (f"**For reference, from the Γ study** (not a configuration of the table): the printed configuration "
            f"with only Γ multiplied by 1e-{g.exponent} (so with the printed observer discretisation and θ1_min) "
            f"completes all {len(g.values)} cases; its {c} steady max |e| is "
            + ", ".join(f"{fmt_m(s)} ({case})" for case, s, _ in g.values) + " and its max |e| "
            + ", ".join(f"{fmt_m(m)} ({case})" for case, _, m in g.values) + ". "
            f"For {g.closer} of the {g.total} quoted {c} numbers this variant is closer (in ratio) to the paper than "
            f"the project default. It differs from the project default in "
            + and_list([f"`{x}`" for x in g.differs_in])
            + (f" (θ̂1 stayed above {g.theta1_min_default:g} in these runs, so the θ1 bound played no part)"
               if g.floor_untouched else "")
            + "; see section 3.\n")


def disc_table(st: Studies) -> str:
    lines = [row(["controller", "case", "Euler: max |e| [m]", "Euler: steady max |e| [m]",
                  "Euler: rms(x̂2 − ẏ) [m/s]", "Taylor: max |e| [m]", "Taylor: steady max |e| [m]",
                  "Taylor: rms(x̂2 − ẏ) [m/s]", "dt/2 · rms(ÿ) [m/s]"]), rule(9)]
    for ctrl in adaptive_controllers():
        for e, t in ((st.disc_of(case, ctrl, "euler"), st.disc_of(case, ctrl, "taylor")) for case in CASES):
            cells = []
            for r in (e, t):
                cells += [format_cell(r.metrics, "max_abs_error"), format_cell(r.metrics, "steady_max_abs_error"),
                          format_value(r.x2_rms_error)]
            lines.append(row([display(ctrl), e.case] + cells + [format_value(t.half_sample_lag)]))
    return "\n".join(lines)


def disc_text(d: DiscretisationFinding) -> str:
    return (f"On sine1, FOFA's max |e| is {fmt_m(d.sine1_fofa_euler)} with Euler and "
            f"{fmt_m(d.sine1_fofa_taylor)} with the Taylor step (ratio {d.sine1_fofa_ratio:.3g}). The "
            f"Taylor step has the smaller max |e| in {d.n_taylor_smaller} of the {d.n_pairs} runs. Euler's "
            f"rms(x̂2 − ẏ) is {d.euler_lag_ratio[0]:.3g} to {d.euler_lag_ratio[1]:.3g} times dt/2 · rms(ÿ), the "
            f"Taylor step's {d.taylor_lag_ratio[0]:.3g} to {d.taylor_lag_ratio[1]:.3g} times.\n")


def theta1_text(st: Studies, f: Findings) -> str:
    b = f.theta1_bound
    every = ("every one of them" if b.n_printed_theta1_stops == b.n_printed_stops
             else f"{b.n_printed_theta1_stops} of them")
    after = (f"With it and the printed Γ ({b.n_default_bound_runs} noise-free runs of the Γ study), "
             f"{b.n_default_bound_theta1_stops} stop on θ̂1, {b.n_default_bound_other_stops} stop otherwise"
             + (f" ({', '.join(status_short(s) for s in b.other_statuses)})" if b.other_statuses else "")
             + f", {b.n_default_bound_at_floor} complete with θ̂1 pinned at the bound and "
             f"{b.n_default_bound_clean} complete cleanly.")
    return (f"θ1 = 4Aβe·kt/(m·Vt) = {st.plant_theta[0]:.4g} > 0 for any physical parameter set, and eq. (21) "
            f"divides by θ̂1·R. The printed lower bound θ1_min = {st.theta1_min_printed:g} lets the projection "
            f"carry θ̂1 through 0: of the {b.n_printed_stops} adaptive runs of the printed configuration that stopped, "
            f"{every} stopped on θ̂1 → 0. The bound of the law-(A14) configurations of the Γ study "
            f"(`FOFA.scaled_paper_law()`, `LOFC()`) is {st.theta1_min_default:g}"
            + ("" if st.theta1_min_fofa_default is None else
               f"; the project default FOFA's Ω_θ is the envelope's range of θ, widened (θ̂1 ≥ "
               f"{st.theta1_min_fofa_default:g}, [Robustness envelope]({ROBUST_ANCHOR}))")
            + f". {after}\n")


def pid_text(st: Studies, f: Findings) -> str:
    p = st.pid
    dtl = (f"not found in [{p.dt_range[0]:g}, {p.dt_range[1]:g}] s" if p.dt_limit is None
           else f"{p.dt_limit * 1e6:.3g} µs")
    kp, ki, kd = p.printed_gains
    dk = p.default_gains
    return (f"`hydroservo.linear.loop.pid_spectral_radius` (the PID loop exactly as implemented, linearised at rest, "
            f"zero-order hold): with the printed gains ({kp:g}, {ki:g}, {kd:g}) the spectral radius at "
            f"{msec(p.dt)} is **{p.rho_printed:.4g}** (" + ("stable" if f.pid.printed_stable else "unstable")
            + f"); it is below 1 only for sampling periods below about **{dtl}**. The project default "
            f"({dk[0]:g}, {dk[1]:g}, {dk[2]:g}) has spectral radius **{p.rho_default:.6f}** at {msec(p.dt)} ("
            + ("stable" if f.pid.default_stable else "unstable") + "). In the simulations the printed PID has u at "
            f"±{st.u_max:g} V in " + ", ".join(f"{100 * s:.1f} % ({c})" for c, s in f.pid.saturation)
            + " of the samples.\n")
