"""The prose of section 3's table of the project defaults that differ from the print (each with
its documented reason, :mod:`hydroservo.report.reasons`, and this run's evidence) and of the
table of the parameters the paper does not print at all."""

from __future__ import annotations

from ...experiments.studies.records import Studies
from ..findings import Findings
from ..reasons import reason_of
from .cells import fmt_e, fmt_m, fmt_param, msec, row, vec, with_unit

__all__ = ["defaults_table", "not_printed_rows", "not_printed_table"]


def _design(d) -> str:
    return "not run (quick study)" if d is None else f"{d.n_meeting_bar} of {d.n} ({d.n_ok} completed)"


def _robust_evidence(r, field: str) -> str | None:
    """The robustness study's evidence for a FOFA field it chose (None: not one of them)."""
    if r is None:
        return None
    apart = f", {r.n_infeasible} infeasible kept apart" if r.n_infeasible else ""
    head = f"Envelope ({r.n_points} points{apart}{', quick' if r.quick else ''}), meeting the bar {r.bar:.0e} m: "
    if field in ("adaptation", "gamma", "gamma_pe"):
        return (head + f"the default {_design(r.default)}; law A14 with Γ = printed × 1e-4 {_design(r.a14)}; "
                f"no adaptation (Γ = 0, θ0 nominal, same k) {_design(r.gamma0_robust_k)}.")
    if field == "theta0":
        return head + f"θ̂1(0) = 2θ1 (default) {_design(r.default)}; θ̂1(0) = θ1 {_design(r.theta0_nominal)}."
    if field in ("k1", "k2"):
        return (head + f"with Γ = 0 and θ0 nominal, k1/k2 = 60/300 {_design(r.gamma0_robust_k)}, printed 120/700 "
                f"{_design(r.gamma0_paper_k)}; the default {_design(r.default)}.")
    if field in ("theta_min", "theta_max"):
        return (f"θ over the envelope: {vec(r.theta_low)} … {vec(r.theta_high)}; the default Ω_θ "
                + ("contains it." if r.bounds_hold_envelope else "does not contain it all."))
    if field == "reach_time":
        return (f"5 cm initial offset, worst max |e| from t = {r.reach_by:g} s: {fmt_m(r.reach_with)} with "
                f"the blend, {fmt_m(r.reach_without)} without (reaching time 2√|s0|/β1 = "
                f"{r.reaching_estimate:.2g} s); bar {r.reach_bar:.0e} m.")
    return None


def _evidence(st: Studies, f: Findings, owner: str, field: str) -> str:
    """A generated sentence of this run's evidence for one differing default."""
    if owner == "FOFA":
        ev = _robust_evidence(f.robust, field)
        if ev is not None and field not in ("theta_min",):
            return ev
        if field == "theta_min" and ev is not None:
            return f"θ1 = {st.plant_theta[0]:.4g} > 0; the printed bound is {st.theta1_min_printed:g}. " + ev
    if field == "gamma":
        gd = st.gamma_default(owner.lower())
        b = f.theta1_bound
        return (f"Printed configuration: {b.n_printed_stops} adaptive runs stopped, {b.n_printed_theta1_stops} of them "
                f"on θ̂1 → 0. Default Γ = printed × " + ("%g" % gd.scale if gd.scale else "(no common factor)") + ".")
    if field in ("theta_min", "allow_nonpositive_theta1"):
        return f"θ1 = {st.plant_theta[0]:.4g} > 0; the printed bound is {st.theta1_min_printed:g}."
    if field == "discretisation":
        d = f.discretisation
        return (f"FOFA on sine1, exact θ: max |e| Euler ÷ Taylor = {d.sine1_fofa_ratio:.3g}; Taylor smaller in "
                f"{d.n_taylor_smaller} of {d.n_pairs} runs.")
    fair = _fair_evidence(st, owner)
    if owner == "PID":
        return (f"Spectral radius at {msec(st.pid.dt)}: printed {st.pid.rho_printed:.4g} ("
                + ("stable" if f.pid.printed_stable else "unstable") + f"), default {st.pid.rho_default:.6f} ("
                + ("stable" if f.pid.default_stable else "unstable") + ")." + ("" if fair is None else " " + fair))
    if (owner, field) == ("LOFC", "omega0"):
        return " ".join(x for x in (_eso_evidence(st, f), fair) if x) or "—"
    return "—" if fair is None else fair


def defaults_table(st: Studies, f: Findings) -> str:
    lines = ["| parameter | printed | project default | what it is | this run's evidence | section |",
             "|---|---|---|---|---|---|"]
    for d in st.defaults:
        reason, anchor = reason_of(d)
        lines.append(row([f"{d.owner}.{d.field}", fmt_param(d.printed), fmt_param(d.default), reason,
                          _evidence(st, f, d.owner, d.field), f"[below]({anchor})" if anchor else "—"]))
    return "\n".join(lines)


def _fair_evidence(st: Studies, owner: str) -> str | None:
    """The fair tuning's record of a tuned baseline (None: not one, or no fairness study)."""
    rec = st.fairness
    res = None if rec is None else next((r for r in rec.results if r.name == owner.lower() and r.source == "tuned"),
                                        None)
    if res is None:
        return None
    rank = [r.label for r in rec.results].index(res.label) + 1
    return (f"Fair tuning (budget {rec.budget}, seed {rec.seed}): tuning objective {with_unit(res.tuning_value, 'm')}; "
            f"on the {len(rec.point_labels)}-point envelope sample {res.label} completes {res.completed}/{res.n_points} "
            f"(worst completed run {fmt_e(res.worst)}), rank {rank} of {len(rec.results)}.")


def _eso_evidence(st: Studies, f: Findings) -> str | None:
    """The ESO bandwidth scan, noise-free, on the default ω0."""
    o = next((o for o in f.omega if o.noise_std == 0.0), None)
    if o is None or o.best_omega0 is None:
        return None
    default = ("is the best of the scan" if o.default_is_best else
               "is not scanned" if not o.default_scanned else
               "does not complete every case" if o.default_worst is None else
               f"gives worst steady max |e| {fmt_m(o.default_worst)}")
    return (f"ESO scan, noise-free: the default ω0 = {st.omega0_default:g} rad/s {default}; the best scanned "
            f"ω0 = {o.best_omega0:g} rad/s gives {fmt_m(o.best_worst)}.")


def not_printed_rows(st: Studies, f: Findings) -> list[tuple[str, str, str]]:
    """``(parameter, chosen value, note)`` of every parameter Section 4 does not print."""
    v = st.not_printed
    if v is None:
        return []
    th = st.plant_theta
    return [
        ("PlantParams.B (viscous friction)", f"{v.plant_B:g} N·s/m",
         f"gives θ = ({th[0]:.4g}, {th[1]:.4g}, {th[2]:.4g}), "
         + ("inside" if f.theta_in_printed_bounds else "outside") + " the printed bounds"),
        ("PlantParams.u_max (valve saturation)", f"±{v.u_max:g} V", "the usual servo-valve range"),
        ("FOFA.v (observer gains v1..v4 of eq. 16)", str(tuple(v.observer_v)), "Levant's recursive differentiator gains"),
        ("FOFA.c1, FOFA.c2 (sliding surface of eq. 20)", f"{v.c1:g}, {v.c2:g}",
         "s = e3; the paper says only 'Hurwitz and positive'"),
        ("FOFA.beta2", f"None → 2εβ1 = {v.beta2_effective:g}", f"Theorem 1, condition (2), with β1 = {v.beta1:g}"),
        ("LOFC.omega0 (ESO bandwidth)", f"{v.omega0:g} rad/s",
         "all four ESO poles at −ω0; tuned with LOFC's gains (fair tuning, section 3's first table)"),
        ("PID.tau_d (derivative filter)", f"{v.pid_tau_d:g} s", "unfiltered backward difference" if v.pid_tau_d == 0
         else "first-order filter on the derivative; tuned with kp, ki, kd (fair tuning, section 3's first table)"),
        ("Durations", f"sine {v.sine_duration:g} s, point-to-point {v.p2p_duration:g} s",
         f"the steady metrics use the final {v.steady_window:g} s"),
        ("Point-to-point curve", f"waypoints {tuple(v.p2p_waypoints)}, move time {v.p2p_move_time:g} s",
         "7th-order rest-to-rest blend (C³, Assumption 4)"),
    ]


def not_printed_table(st: Studies, f: Findings) -> str:
    lines = ["| parameter | chosen | note |", "|---|---|---|"]
    lines += [row(r) for r in not_printed_rows(st, f)]
    return "\n".join(lines)
