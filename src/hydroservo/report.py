"""The reproduction report: every number the paper quotes in Section 4 beside ours.

:func:`reproduce` runs the paper's three cases with the three controllers in two
configurations ("paper": exactly the printed values; "default": the project's), plus the
studies that justify each project default that differs from the print, and writes

* ``REPORT.md``: the table, the findings, the list of differing defaults with their
  evidence, figures per case, the Theorem 1 check and how to rerun;
* ``figures/*.png``;
* ``metrics.json``: all metrics of all runs.

Every simulation goes through :func:`hydroservo.scenarios.run_scenario`, the code path of the
command-line ``run`` command. Nothing here adjusts a result toward the paper: the numbers in
the report are the metrics of the runs as they came out.

The paper's quoted numbers live in one place, :data:`PAPER_QUOTES`.
"""

from __future__ import annotations

import datetime
import json
import math
import sys
from dataclasses import dataclass, field, fields
from pathlib import Path

import numpy as np

from . import __version__
from .analysis import pid_spectral_radius
from .controllers import FOFA, LOFC, PID
from .gains import check_gains
from .metrics import metrics, steady_mask
from .plant import PlantParams
from .references import reference
from .results import json_safe
from .scenarios import make_controller, run_scenario

__all__ = [
    "PaperQuote", "PAPER_QUOTES", "PAPER_PLANT", "QUANTITY_METRIC", "paper_values", "paper_quotes",
    "all_metrics", "format_value", "format_cell", "build_table",
    "differing_fields", "defaults_differences", "reproduce",
]

CASES = ("sine1", "sine2", "p2p")
CONTROLLERS = ("fofa", "lofc", "pid")
CONFIGURATIONS = ("paper", "default")
DISPLAY = {"fofa": "FOFA", "lofc": "LOFC", "pid": "PID"}
CASE_TITLES = {"sine1": "Case 1: sine, π rad/s", "sine2": "Case 2: sine, 0.5π rad/s", "p2p": "Point to point"}
CONFIG_TITLES = {"paper": "printed configuration", "default": "project default"}

#: Sampling period of every run [s] (Section 4: "simulation step size 0.5 ms").
DT = 5e-4
#: Final window of the "steady" metrics [s].
STEADY_WINDOW = 5.0
#: Measurement noise of the Γ-scaling study's second column [m].
SCAN_NOISE = 1e-6
#: Exponents k of the Γ-scaling study (printed Γ × 10^-k).
SCAN_EXPONENTS = tuple(range(7))
#: Position-noise levels [m] of the robustness study.
NOISE_LEVELS = (0.0, 1e-7, 1e-6, 1e-5)
#: Controllers of the robustness study: label -> (name, overrides of the default configuration).
NOISE_CONTROLLERS = {
    "FOFA": ("fofa", {}),
    "FOFA, Γ = 0 (no adaptation)": ("fofa", {"gamma": (0.0, 0.0, 0.0)}),
    "LOFC": ("lofc", {}),
    "PID": ("pid", {}),
}
#: ESO bandwidths [rad/s] of the LOFC study (the paper prints none).
OMEGA_SCAN = (100.0, 150.0, 300.0, 500.0, 1000.0)


# --------------------------------------------------------------------------- the paper's numbers


@dataclass(frozen=True)
class PaperQuote:
    """One number the paper quotes in Section 4.

    ``quantity`` is one of :data:`QUANTITY_METRIC`'s keys; ``value`` is as printed [m],
    sign included; ``text`` is the paper's wording.
    """

    case: str
    controller: str
    quantity: str
    value: float
    text: str

    @property
    def metric(self) -> str:
        return QUANTITY_METRIC[self.quantity]


#: How each kind of quoted number is measured on our runs.
QUANTITY_METRIC = {
    "max": "max_abs_error",
    "steady": "steady_max_abs_error",
    "final": "final_abs_error",
    "about": "steady_max_abs_error",
    "chattering": "chattering_amplitude",
}
QUANTITY_WORDS = {
    "max": "max |e| (whole run)",
    "steady": "max |e|, final 5 s",
    "final": "|e| at the end",
    "about": "max |e|, final 5 s",
    "chattering": "½ peak-to-peak of e, final 5 s",
}

#: Every number Section 4 quotes (text of Sections 4.1 and 4.2). The one place they are kept.
PAPER_QUOTES: tuple[PaperQuote, ...] = (
    PaperQuote("sine1", "fofa", "max", 3e-4, "about 3×10⁻⁴ m at the maximum at the beginning"),
    PaperQuote("sine1", "fofa", "steady", 2.1e-5, "quickly converges to about 2.1×10⁻⁵ m"),
    PaperQuote("sine1", "lofc", "steady", 3.5e-4, "steady-state error basically stable at about 3.5×10⁻⁴ m"),
    PaperQuote("sine1", "pid", "about", 4.9e-4, "maintained at about 4.9×10⁻⁴ m (slight chattering)"),
    PaperQuote("sine2", "fofa", "max", 1.4e-4, "about 1.4×10⁻⁴ m at the maximum at the beginning"),
    PaperQuote("sine2", "fofa", "steady", 3.1e-5, "quickly converges to about 3.1×10⁻⁵ m"),
    PaperQuote("sine2", "lofc", "max", 2.43e-4, "about 2.43×10⁻⁴ m at the maximum"),
    PaperQuote("sine2", "lofc", "steady", 1.02e-4, "steady-state error stable at about 1.02×10⁻⁴ m"),
    PaperQuote("sine2", "pid", "about", 5.28e-4, "maintained at about 5.28×10⁻⁴ m"),
    PaperQuote("p2p", "fofa", "max", -3.6e-5, "about −3.6×10⁻⁵ m at the maximum"),
    PaperQuote("p2p", "fofa", "final", 2.9e-6, "final tracking error stabilizes at 2.9×10⁻⁶ m"),
    PaperQuote("p2p", "lofc", "max", -3.9e-4, "about −3.9×10⁻⁴ m at the maximum"),
    PaperQuote("p2p", "lofc", "final", 6.7e-5, "final tracking error stabilizes at 6.7×10⁻⁵ m"),
    PaperQuote("p2p", "pid", "chattering", 4e-5, "slight chattering with an amplitude about 4×10⁻⁵ m"),
)

#: Plant values printed in Section 4 (B and u_max are not printed).
PAPER_PLANT = {"m": 40.0, "A": 2e-4, "Vt": 2e-3, "beta_e": 2e8, "Ct": 7e-12, "kt": 9.25e-8, "Ps": 7e6}


def paper_quotes(case: str | None = None, controller: str | None = None) -> list[PaperQuote]:
    """The quotes of :data:`PAPER_QUOTES`, optionally of one case and/or controller."""
    return [q for q in PAPER_QUOTES
            if (case is None or q.case == case) and (controller is None or q.controller == controller)]


def paper_values() -> dict:
    """The paper's numbers as ``{case: {controller: {quantity: value [m]}}}``."""
    out: dict = {}
    for q in PAPER_QUOTES:
        out.setdefault(q.case, {}).setdefault(q.controller, {})[q.quantity] = q.value
    return out


def _paper_lines(case: str) -> dict:
    """Paper values of one case in the form :func:`plotting.plot_error_comparison` takes."""
    out: dict = {}
    for q in paper_quotes(case):
        word = {"about": "≈", "chattering": "chattering ½-amplitude"}.get(q.quantity, q.quantity)
        out.setdefault(DISPLAY[q.controller], []).append((word, q.value))
    return out


# --------------------------------------------------------------------------- metrics


def all_metrics(result, steady_window: float = STEADY_WINDOW) -> dict:
    """:func:`hydroservo.metrics` over the report's steady window."""
    return metrics(result, steady_window=steady_window)


STATUS_SHORT = {
    "ok": "completed",
    "theta1_nonpositive": "θ̂1 → 0",
    "pressure_limit": "|P_L| → Ps",
    "nonfinite": "non-finite",
    "position_limit": "diverged",
}


def _md(text) -> str:
    """Escape a table cell: a bare | would end the cell."""
    return str(text).replace("|", "\\|")


def _row(cells) -> str:
    return "| " + " | ".join(_md(c) for c in cells) + " |"


def format_value(value) -> str:
    """A length [m] or other metric as the report prints it (3 significant digits)."""
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "n/a"
    return f"{value:.2e}"


def _paper_number(value: float) -> str:
    return np.format_float_scientific(value, trim="-", exp_digits=2).replace("-", "−")


def format_cell(m: dict, metric: str) -> str:
    """A table cell: the metric of a completed run, or, for a run that stopped early, where
    and why it stopped with the value over what it computed in parentheses."""
    value = format_value(m.get(metric))
    if m.get("completed"):
        return value
    t_stop = m["t_stop"]
    return (f"**stopped** at {t_stop:.3g} s ({STATUS_SHORT.get(m['status'], m['status'])}) "
            f"({value} over 0–{t_stop:.3g} s)")


def _ratio(m: dict | None, q: PaperQuote) -> float | None:
    if m is None or not m.get("completed"):
        return None
    v = m.get(q.metric)
    return None if v is None else float(v) / abs(q.value)


def _as_metrics(value) -> dict:
    return all_metrics(value) if hasattr(value, "t") and hasattr(value, "error") else value


def build_table(results: dict) -> str:
    """The Markdown table of every paper number beside ours.

    Parameters
    ----------
    results : dict
        ``(case, controller, configuration) -> SimulationResult`` or its :func:`all_metrics`
        dict, with configuration ``"paper"`` and/or ``"default"``; a missing run prints "—".
    """
    mets = {k: _as_metrics(v) for k, v in results.items()}
    lines = [
        "| case | controller | the paper says | paper [m] | our metric | ours, printed configuration [m] "
        "| ours, project default [m] | default ÷ paper |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for q in PAPER_QUOTES:
        cells = []
        for conf in CONFIGURATIONS:
            m = mets.get((q.case, q.controller, conf))
            cells.append("—" if m is None else format_cell(m, q.metric))
        r = _ratio(mets.get((q.case, q.controller, "default")), q)
        lines.append(_row([q.case, DISPLAY[q.controller], q.text, _paper_number(q.value),
                           f"{QUANTITY_WORDS[q.quantity]} (`{q.metric}`)", cells[0], cells[1],
                           "—" if r is None else f"{r:.3g}"]))
    return "\n".join(lines)


# --------------------------------------------------------------------------- defaults vs print


def _same(a, b) -> bool:
    if isinstance(a, (tuple, list)) and isinstance(b, (tuple, list)):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    if isinstance(a, float) and isinstance(b, float):
        return a == b or (math.isnan(a) and math.isnan(b))
    return a == b


def differing_fields(default, printed) -> list[tuple[str, object, object]]:
    """``(field, printed value, default value)`` for every dataclass field that differs."""
    return [(f.name, getattr(printed, f.name), getattr(default, f.name))
            for f in fields(default) if not _same(getattr(printed, f.name), getattr(default, f.name))]


_GAMMA_REASON = ("With the printed Γ the adaptation drives θ̂1 to 0 (the law divides by θ̂1) and the runs "
                 "stop; the default is the printed Γ times one common factor, chosen from the Γ-scaling "
                 "study (all three cases, with and without 1 µm measurement noise).")
_THETA_MIN_REASON = ("θ1 = 4Aβe·kt/(mVt) is positive, and the control law divides by θ̂1·R; the printed "
                     "lower bound −1 admits θ̂1 = 0.")
_ALLOW_REASON = ("Consequence of the θ1 lower bound: the printed bound −1 is only accepted with this flag "
                 "(the run then stops when θ̂1 reaches 0).")
_DISC_REASON = ("Not printed; explicit Euler (the plain reading) puts a half-sample lag dt·ẍ/2 on x̂2 that "
                "dominates the tracking error. The Taylor (Livne-Levant) step removes it.")
_PID_REASON = ("The printed gains make the sampled loop unstable at 0.5 ms (spectral radius > 1); the run "
               "is a ±10 V limit cycle held only by the valve saturation. The defaults are a stable set.")

#: Why each known default differs from the print, and where the report shows the evidence.
REASONS = {
    ("FOFA", "gamma"): (_GAMMA_REASON, "#gamma-scaling-study"),
    ("LOFC", "gamma"): (_GAMMA_REASON, "#gamma-scaling-study"),
    ("FOFA", "theta_min"): (_THETA_MIN_REASON, "#lower-bound-of-theta1"),
    ("LOFC", "theta_min"): (_THETA_MIN_REASON, "#lower-bound-of-theta1"),
    ("FOFA", "allow_nonpositive_theta1"): (_ALLOW_REASON, "#lower-bound-of-theta1"),
    ("LOFC", "allow_nonpositive_theta1"): (_ALLOW_REASON, "#lower-bound-of-theta1"),
    ("FOFA", "discretisation"): (_DISC_REASON, "#observer-discretisation"),
    ("LOFC", "discretisation"): (_DISC_REASON, "#observer-discretisation"),
    ("PID", "kp"): (_PID_REASON, "#pid-gains"),
    ("PID", "ki"): (_PID_REASON, "#pid-gains"),
    ("PID", "kd"): (_PID_REASON, "#pid-gains"),
}


def defaults_differences() -> list[dict]:
    """Every field whose project default differs from the printed value.

    Compares ``FOFA()`` with ``FOFA.paper_literal()`` (same for LOFC and PID) and
    ``PlantParams()`` with :data:`PAPER_PLANT`; each entry has ``owner``, ``field``,
    ``printed``, ``default``, ``reason`` and ``evidence`` (an anchor in REPORT.md, or None).
    """
    pairs = [("FOFA", FOFA(), FOFA.paper_literal()), ("LOFC", LOFC(), LOFC.paper_literal()),
             ("PID", PID(), PID.paper_literal())]
    out = []
    for owner, default, printed in pairs:
        for name, p, d in differing_fields(default, printed):
            reason, evidence = REASONS.get((owner, name), (
                "No reason recorded in the report; see docs/interpretation.md.", None))
            out.append(dict(owner=owner, field=name, printed=p, default=d, reason=reason, evidence=evidence))
    plant = PlantParams()
    for name, p in PAPER_PLANT.items():
        d = getattr(plant, name)
        if not _same(float(p), float(d)):
            out.append(dict(owner="PlantParams", field=name, printed=p, default=d,
                            reason="No reason recorded in the report; see docs/interpretation.md.", evidence=None))
    return out


def _not_printed() -> list[tuple[str, str, str]]:
    """(field, value chosen, note) for the parameters Section 4 does not print."""
    f, lo, pid, plant = FOFA(), LOFC(), PID(), PlantParams()
    th = plant.theta
    s1, p2p = reference("sine1"), reference("p2p")
    return [
        ("PlantParams.B (viscous friction)", f"{plant.B:g} N·s/m",
         f"gives θ = ({th[0]:.4g}, {th[1]:.4g}, {th[2]:.4g}), inside the printed bounds"),
        ("PlantParams.u_max (valve saturation)", f"±{plant.u_max:g} V", "the usual servo-valve range"),
        ("FOFA.v (observer gains v1..v4 of eq. 16)", str(tuple(f.v)), "Levant's recursive differentiator gains"),
        ("FOFA.c1, FOFA.c2 (sliding surface of eq. 20)", f"{f.c1:g}, {f.c2:g}",
         "s = e3; the paper says only 'Hurwitz and positive'"),
        ("FOFA.beta2", f"None → 2εβ1 = {f.beta2_effective:g}", "Theorem 1, condition (2), with β1 = 10"),
        ("LOFC.omega0 (ESO bandwidth)", f"{lo.omega0:g} rad/s", "all four ESO poles at −ω0"),
        ("PID.tau_d (derivative filter)", f"{pid.tau_d:g} s", "unfiltered backward difference"),
        ("Durations", f"sine {s1.default_duration:g} s, point-to-point {p2p.default_duration:g} s",
         "the steady metrics use the final 5 s"),
        ("Point-to-point curve", f"waypoints {p2p.waypoints}, move time {p2p.move_time:g} s",
         "7th-order rest-to-rest blend (C³, Assumption 4)"),
    ]


# --------------------------------------------------------------------------- running


@dataclass
class _Job:
    group: str
    case: str
    controller: str
    configuration: str
    label: str
    overrides: dict = field(default_factory=dict)
    noise_std: float = 0.0
    keep: bool = False
    info: dict = field(default_factory=dict)


class _Runner:
    """Runs jobs through :func:`run_scenario`, shows a counter on stderr, keeps the records."""

    def __init__(self, total: int, progress: bool, duration_scale: float):
        self.total, self.progress, self.scale = total, progress, duration_scale
        self.count = 0
        self.records: list[dict] = []

    def duration(self, case: str) -> float | None:
        if self.scale == 1.0:
            return None  # the reference's own duration, as the CLI uses
        return max(1, round(reference(case).default_duration * self.scale / DT)) * DT

    def run(self, job: _Job):
        self.count += 1
        if self.progress:
            print(f"[{self.count:3d}/{self.total}] {job.controller} {job.case} ({job.label}) ...",
                  end="", file=sys.stderr, flush=True)
        if job.overrides:
            ctrl = make_controller(job.controller, job.configuration, **job.overrides)
        else:
            ctrl = job.controller  # by name: exactly the CLI's `run --controller NAME`
        result = run_scenario(job.case, ctrl, job.configuration, duration=self.duration(job.case), dt=DT,
                              noise_std=job.noise_std, seed=0)
        m = all_metrics(result)
        if self.progress:
            print(f" {result.status}", file=sys.stderr, flush=True)
        self.records.append({
            "group": job.group, "case": job.case, "controller": job.controller,
            "configuration": job.configuration, "label": job.label, "noise_std": job.noise_std,
            "seed": 0, "duration": result.duration, "dt": result.dt,
            "overrides": {k: json_safe(v) for k, v in job.overrides.items()}, **job.info, "metrics": m,
        })
        return result, m


def _gamma_scale(default, printed) -> float | None:
    """The common factor default Γ / printed Γ, or None if the components differ."""
    ratios = [d / p for d, p in zip(default.gamma, printed.gamma) if p != 0]
    if ratios and all(math.isclose(r, ratios[0], rel_tol=1e-9) for r in ratios):
        return ratios[0]
    return None


def _plan() -> list[_Job]:
    jobs = []
    for conf in ("default", "paper"):
        for case in CASES:
            for ctrl in CONTROLLERS:
                jobs.append(_Job("main", case, ctrl, conf, conf, keep=True))
    printed = {"fofa": FOFA.paper_literal().gamma, "lofc": LOFC.paper_literal().gamma}
    for ctrl in ("fofa", "lofc"):
        for base in ("default", "paper"):
            for k in SCAN_EXPONENTS:
                scale = 10.0 ** (-k)
                gamma = tuple(g * scale for g in printed[ctrl])
                for noise in (0.0, SCAN_NOISE):
                    for case in CASES:
                        jobs.append(_Job("gamma_scan", case, ctrl, base,
                                         f"Γ scan: printed Γ × 1e-{k} in {base}, noise {noise:g} m",
                                         {"gamma": gamma}, noise, info={"scale": scale, "exponent": k,
                                                                       "base": base}))
    for label, (ctrl, overrides) in NOISE_CONTROLLERS.items():
        for noise in NOISE_LEVELS:
            for case in CASES:
                jobs.append(_Job("noise", case, ctrl, "default", f"{label}, noise {noise:g} m", dict(overrides),
                                 noise, info={"study_label": label}))
    for omega0 in OMEGA_SCAN:
        for noise in (0.0, SCAN_NOISE):
            for case in CASES:
                jobs.append(_Job("omega_scan", case, "lofc", "default", f"ESO ω0 = {omega0:g} rad/s, noise {noise:g} m",
                                 {"omega0": omega0}, noise, info={"omega0": omega0}))
    theta = PlantParams().theta
    for ctrl in ("fofa", "lofc"):
        for disc in ("euler", "taylor"):
            for case in CASES:
                jobs.append(_Job("discretisation", case, ctrl, "default", f"exact θ, no adaptation, {disc}",
                                 {"gamma": (0.0, 0.0, 0.0), "theta0": theta, "discretisation": disc},
                                 keep=True, info={"discretisation": disc}))
    return jobs


# --------------------------------------------------------------------------- Markdown pieces


def _fig(name: str, caption: str) -> str:
    return f"![{caption}](figures/{name})\n\n*{caption}*\n"


def _fmt_param(value) -> str:
    if isinstance(value, tuple):
        return "(" + ", ".join(f"{x:g}" if isinstance(x, float) else str(x) for x in value) + ")"
    if isinstance(value, float):
        return f"{value:g}"
    return f"`{value}`" if isinstance(value, str) else str(value)


def _scan_cell(m: dict) -> str:
    if not m["completed"]:
        return f"✗ {STATUS_SHORT.get(m['status'], m['status'])} at {m['t_stop']:.3g} s"
    cell = format_value(m["steady_max_abs_error"])
    if m.get("theta1_hat_at_floor"):
        cell += " (θ̂1 at its bound)"
    return cell


def _scan_table(rows: list[dict], ctrl: str, base: str, default_k: int | None) -> str:
    head = _row(["printed Γ ×"] + [f"{c}, σ = {n:g} m" for n in (0.0, SCAN_NOISE) for c in CASES])
    lines = [head, "|---" * (1 + 2 * len(CASES)) + "|"]
    for k in SCAN_EXPONENTS:
        tag = " (printed)" if k == 0 else (" (project default)" if k == default_k and base == "default" else "")
        cells = []
        for noise in (0.0, SCAN_NOISE):
            for case in CASES:
                r = next(r for r in rows if r["controller"] == ctrl and r["base"] == base and r["exponent"] == k
                         and r["noise_std"] == noise and r["case"] == case)
                cells.append(_scan_cell(r["metrics"]))
        lines.append(_row([("1" if k == 0 else f"1e-{k}") + tag] + cells))
    return "\n".join(lines)


def _noise_table(rows: list[dict]) -> str:
    """Steady error of each controller of the robustness study against the noise level."""
    head = _row(["controller (project default)", "σ [m]"] + list(CASES))
    lines = [head, "|---" * (2 + len(CASES)) + "|"]
    for label in NOISE_CONTROLLERS:
        for noise in NOISE_LEVELS:
            cells = [_scan_cell(next(r for r in rows if r["study_label"] == label and r["noise_std"] == noise
                                     and r["case"] == case)["metrics"]) for case in CASES]
            lines.append(_row([label, f"{noise:g}"] + cells))
    return "\n".join(lines)


def _noise_findings(rows: list[dict]) -> str:
    """One generated sentence on where FOFA with and without adaptation stop coping with noise."""
    def worst(label, noise):
        ms = [r["metrics"] for r in rows if r["study_label"] == label and r["noise_std"] == noise]
        done = all(m["completed"] for m in ms)
        return done, max(m["steady_max_abs_error"] for m in ms) if done else None

    parts = []
    adaptation_fails_first = False
    for noise in NOISE_LEVELS[1:]:
        ok_a, e_a = worst("FOFA", noise)
        ok_0, e_0 = worst("FOFA, Γ = 0 (no adaptation)", noise)
        adaptation_fails_first |= ok_0 and not ok_a
        a = f"completes with steady max |e| ≤ {e_a:.2g} m" if ok_a else "does not complete every case"
        z = f"completes with ≤ {e_0:.2g} m" if ok_0 else "does not complete every case"
        parts.append(f"at σ = {noise:g} m FOFA {a}; without adaptation it {z}")
    text = "Reading the table: " + "; ".join(parts) + "."
    if adaptation_fails_first:
        text += (" The adaptation law is what fails first under noise: without it the same observer and "
                 "super-twisting loop keep tracking where the adaptive one stops.")
    return text


def _omega_table(rows: list[dict]) -> str:
    """LOFC steady error against the ESO bandwidth, noise-free and with measurement noise."""
    head = _row(["ω0 [rad/s]"] + [f"{c}, σ = {n:g} m" for n in (0.0, SCAN_NOISE) for c in CASES])
    lines = [head, "|---" * (1 + 2 * len(CASES)) + "|"]
    for omega0 in OMEGA_SCAN:
        tag = " (project default)" if omega0 == LOFC().omega0 else ""
        cells = [_scan_cell(next(r for r in rows if r["omega0"] == omega0 and r["noise_std"] == noise
                                 and r["case"] == case)["metrics"])
                 for noise in (0.0, SCAN_NOISE) for case in CASES]
        lines.append(_row([f"{omega0:g}{tag}"] + cells))
    return "\n".join(lines)


def _stop_list(items: list[tuple[str, dict]]) -> str:
    return "; ".join(f"{label}: {STATUS_SHORT[m['status']]} at {m['t_stop']:.3g} s" for label, m in items)


def _gamma_findings(rows: list[dict], default_ks: dict) -> list[str]:
    """Plain sentences about the scan, generated from its statuses."""
    out = []

    def sel(ctrl, base, k, noise):
        return [r for r in rows if r["controller"] == ctrl and r["base"] == base and r["exponent"] == k
                and r["noise_std"] == noise]

    for ctrl in ("fofa", "lofc"):
        name = DISPLAY[ctrl]
        default_k = default_ks.get(ctrl)
        for base in ("paper", "default"):
            r0 = sel(ctrl, base, 0, 0.0)
            stopped = [(r["case"], r["metrics"]) for r in r0 if not r["metrics"]["completed"]]
            floor = [r["case"] for r in r0 if r["metrics"]["completed"] and r["metrics"].get("theta1_hat_at_floor")]
            where = "printed configuration" if base == "paper" else "project configuration (θ1_min = 0.01)"
            text = f"- **{name}, printed Γ, {where}, no noise:** "
            if stopped:
                text += f"{len(stopped)} of {len(r0)} cases stopped ({_stop_list(stopped)})"
            else:
                text += f"all {len(r0)} cases completed"
            if floor:
                text += f"; θ̂1 sat at its lower bound in {', '.join(floor)} (steady max |e| " + ", ".join(
                    format_value(r["metrics"]["steady_max_abs_error"]) for r in r0 if r["case"] in floor) + " m)"
            out.append(text + ".")
        if default_k is not None:
            bad = []
            for k in SCAN_EXPONENTS:
                if k >= default_k:
                    continue
                rk = sel(ctrl, "default", k, SCAN_NOISE)
                fails = [r for r in rk if not r["metrics"]["completed"] or r["metrics"].get("theta1_hat_at_floor")]
                if fails:
                    bad.append(f"1e-{k}: " + ", ".join(
                        f"{r['case']} " + (f"{STATUS_SHORT[r['metrics']['status']]} at {r['metrics']['t_stop']:.3g} s"
                                           if not r["metrics"]["completed"] else
                                           f"θ̂1 at its bound, steady max |e| "
                                           f"{format_value(r['metrics']['steady_max_abs_error'])} m")
                        for r in fails))
                else:
                    bad.append(f"1e-{k}: all completed")
            rd = sel(ctrl, "default", default_k, SCAN_NOISE)
            ok = all(r["metrics"]["completed"] and not r["metrics"].get("theta1_hat_at_floor") for r in rd)
            out.append(
                f"- **{name}, factors above the default (1e-{default_k}), σ = {SCAN_NOISE:g} m, project "
                f"configuration:** " + "; ".join(bad) + ". At the default factor: "
                + ("all cases completed with θ̂1 above its bound, steady max |e| "
                   + ", ".join(format_value(r["metrics"]["steady_max_abs_error"]) for r in rd) + " m."
                   if ok else "not all cases completed cleanly (see the table)."))
    return out


# --------------------------------------------------------------------------- the report


def reproduce(out_dir="results", progress: bool = True, *, duration_scale: float = 1.0,
              date: str | None = None) -> Path:
    """Run everything and write ``out_dir/REPORT.md``, ``out_dir/figures/*.png`` and
    ``out_dir/metrics.json``; returns the path of REPORT.md.

    Parameters
    ----------
    out_dir : str or Path
    progress : bool
        Print a counter line per simulation on stderr.
    duration_scale : float
        Shortens every run (for quick checks and tests only); 1 is the full report. A report
        made with another value says so at its top.
    date : str, optional
        The date printed in the header (default: today). Everything else is deterministic.
    """
    from . import plotting as P

    if not (isinstance(duration_scale, (int, float)) and 0 < duration_scale <= 1):
        raise ValueError(f"duration_scale = {duration_scale!r} is not allowed: a number in (0, 1]")
    out = Path(out_dir)
    figdir = out / "figures"
    figdir.mkdir(parents=True, exist_ok=True)
    plant = PlantParams()
    jobs = _plan()
    runner = _Runner(len(jobs), progress, float(duration_scale))

    main: dict = {}
    main_m: dict = {}
    disc: dict = {}
    scan_rows: list[dict] = []
    omega_rows: list[dict] = []
    noise_rows: list[dict] = []
    for job in jobs:
        result, m = runner.run(job)
        if job.group == "main":
            main[(job.case, job.controller, job.configuration)] = result
            main_m[(job.case, job.controller, job.configuration)] = m
        elif job.group == "discretisation":
            disc[(job.case, job.controller, job.info["discretisation"])] = result
        elif job.group == "omega_scan":
            omega_rows.append(runner.records[-1])
        elif job.group == "noise":
            noise_rows.append(runner.records[-1])
        else:
            scan_rows.append(runner.records[-1])

    if progress:
        print("writing figures ...", file=sys.stderr, flush=True)
    figs: list[str] = []

    def save(name: str, fig_func, *args, **kwargs) -> str:
        fig_func(*args, path=figdir / name, **kwargs)
        figs.append(name)
        return name

    # --- per case figures
    for case in CASES:
        for conf in CONFIGURATIONS:
            res = {DISPLAY[c]: main[(case, c, conf)] for c in CONTROLLERS}
            save(f"{conf}_{case}_error_comparison.png", P.plot_error_comparison, res, _paper_lines(case),
                 title=f"{case}, {CONFIG_TITLES[conf]}: tracking errors (cf. paper Figs. 5, 7, 9)")
            save(f"{conf}_{case}_control.png", P.plot_control, res,
                 title=f"{case}, {CONFIG_TITLES[conf]}: control input u(t)")
        f = main[(case, "fofa", "default")]
        save(f"default_{case}_fofa_tracking.png", P.plot_tracking, f,
             title=f"FOFA on {case}, project default: tracking (cf. paper Fig. {dict(sine1=2, sine2=6, p2p=8)[case]})")
        save(f"default_{case}_fofa_parameters.png", P.plot_parameters, f,
             title=f"FOFA on {case}, project default: parameter adaptation (cf. paper Fig. 3)")
        save(f"default_{case}_fofa_observer.png", P.plot_observer, f,
             title=f"FOFA on {case}, project default: finite-time observer (cf. paper Fig. 4)")
    for ctrl in ("fofa", "lofc"):
        r = main[("sine1", ctrl, "paper")]
        save(f"paper_sine1_{ctrl}_tracking.png", P.plot_tracking, r,
             title=f"{DISPLAY[ctrl]} on sine1, printed configuration: tracking")
        save(f"paper_sine1_{ctrl}_parameters.png", P.plot_parameters, r,
             title=f"{DISPLAY[ctrl]} on sine1, printed configuration: parameter adaptation")

    save("noise_study.png", P.plot_noise_study, noise_rows)

    # --- Γ scan
    f_scale = _gamma_scale(FOFA(), FOFA.paper_literal())
    l_scale = _gamma_scale(LOFC(), LOFC.paper_literal())
    default_k = {}
    for ctrl, sc in (("fofa", f_scale), ("lofc", l_scale)):
        k = None if sc is None else round(-math.log10(sc))
        default_k[ctrl] = k if k is not None and math.isclose(10.0 ** -k, sc, rel_tol=1e-9) else None
        rows = [dict(scale=r["scale"], case=r["case"], noise_std=r["noise_std"], status=r["metrics"]["status"],
                     t_stop=r["metrics"]["t_stop"], steady_max_abs_error=r["metrics"]["steady_max_abs_error"],
                     at_floor=bool(r["metrics"].get("theta1_hat_at_floor")), base=CONFIG_TITLES[r["base"]] + " (other fields)")
                for r in scan_rows if r["controller"] == ctrl]
        save(f"gamma_scan_{ctrl}.png", P.plot_gamma_scan, rows, default_scale=sc,
             title=f"{DISPLAY[ctrl]}: printed Γ scaled by $10^{{-k}}$, three cases")

    # --- discretisation
    for case in CASES:
        res = {f"{DISPLAY[c]} {d}": disc[(case, c, d)] for c in ("fofa", "lofc") for d in ("euler", "taylor")}
        save(f"discretisation_{case}.png", P.plot_discretisation, res,
             title=f"{case}: observer discretisation, exact θ and no adaptation")

    # --- PID
    pid_paper, pid_default = PID.paper_literal(), PID()
    rho_paper = pid_spectral_radius(plant, pid_paper, DT)
    rho_default = pid_spectral_radius(plant, pid_default, DT)
    dts = np.logspace(-7, -3, 41)
    rho_p = [pid_spectral_radius(plant, pid_paper, d) for d in dts]
    rho_d = [pid_spectral_radius(plant, pid_default, d) for d in dts]
    dt_limit = _pid_dt_limit(plant, pid_paper)
    save("pid_stability.png", P.plot_pid_stability, dts,
         {f"printed PID (kp, ki, kd) = ({pid_paper.kp:g}, {pid_paper.ki:g}, {pid_paper.kd:g})": rho_p,
          f"project default ({pid_default.kp:g}, {pid_default.ki:g}, {pid_default.kd:g})": rho_d},
         mark_dt=DT, marks=None if dt_limit is None else {f"printed PID stable below {dt_limit * 1e6:.3g} µs": dt_limit})
    r_pid = main[("sine1", "pid", "paper")]
    z0 = 0.5 * r_pid.duration
    save("pid_printed_control.png", P.plot_control, {"PID (printed gains)": r_pid}, zoom=(z0, z0 + 0.05),
         title="printed PID on sine1: valve input u(t)")

    # --- Theorem 1
    gr_paper, gr_default = check_gains(FOFA.paper_literal()), check_gains(FOFA())

    md = _markdown(
        main=main, main_m=main_m, scan_rows=scan_rows, omega_rows=omega_rows, noise_rows=noise_rows, disc=disc, default_k=default_k, f_scale=f_scale, l_scale=l_scale,
        rho_paper=rho_paper, rho_default=rho_default, dt_limit=dt_limit, r_pid=r_pid, gr_paper=gr_paper,
        gr_default=gr_default, n_runs=len(jobs), duration_scale=float(duration_scale),
        date=date or datetime.date.today().isoformat(),
    )
    report = out / "REPORT.md"
    report.write_text(md, encoding="utf-8")

    data = {
        "hydroservo_version": __version__,
        "dt": DT, "steady_window": STEADY_WINDOW, "duration_scale": float(duration_scale),
        "paper_quotes": [dict(case=q.case, controller=q.controller, quantity=q.quantity, value=q.value,
                              metric=q.metric, text=q.text) for q in PAPER_QUOTES],
        "table": [dict(case=q.case, controller=q.controller, quantity=q.quantity, metric=q.metric, paper_value=q.value,
                       **{f"ours_{conf}": main_m[(q.case, q.controller, conf)].get(q.metric) for conf in CONFIGURATIONS},
                       **{f"{conf}_status": main_m[(q.case, q.controller, conf)]["status"]
                          for conf in CONFIGURATIONS})
                  for q in PAPER_QUOTES],
        "defaults_differences": [{k: v for k, v in d.items()} for d in defaults_differences()],
        "pid_stability": {"dt": DT, "rho_printed": rho_paper, "rho_default": rho_default,
                          "dt_limit_printed": dt_limit, "dt_sweep": dts, "rho_printed_sweep": rho_p,
                          "rho_default_sweep": rho_d},
        "theorem1": {"printed": str(gr_paper), "default": str(gr_default), "rho_max_printed": gr_paper.rho_max,
                     "printed_ok": gr_paper.ok, "default_ok": gr_default.ok},
        "figures": figs,
        "runs": runner.records,
    }
    (out / "metrics.json").write_text(json.dumps(json_safe(data), indent=1, allow_nan=False) + "\n", encoding="utf-8")
    if progress:
        print(f"wrote {report}", file=sys.stderr, flush=True)
    return report


def _convergence_findings(main: dict, main_m: dict) -> str:
    """Do the parameter estimates converge (paper, Fig. 3), and what does x̂4 estimate (Fig. 4)?"""
    from .analysis import effective_disturbance

    theta = np.asarray(PlantParams().theta)
    lines = [f"**Parameter estimates, project default.** True θ = ({theta[0]:.4g}, {theta[1]:.4g}, "
             f"{theta[2]:.4g}); θ̂ at the end of each run, and its relative error:"]
    for ctrl in ("fofa", "lofc"):
        for case in CASES:
            m = main_m[(case, ctrl, "default")]
            th = np.asarray(m["theta_hat_final"])
            rel = np.abs(th - theta) / np.abs(theta)
            lines.append(f"- {DISPLAY[ctrl]}, {case}: θ̂ = ({th[0]:.4g}, {th[1]:.4g}, {th[2]:.4g}), relative error "
                         f"({rel[0]:.2g}, {rel[1]:.2g}, {rel[2]:.2g})")
    worst = max(float(np.max(np.abs(np.asarray(main_m[(c, "fofa", "default")]["theta_hat_final"]) - theta)
                             / np.abs(theta))) for c in CASES)
    verdict = ("do not converge to θ within the runs (largest relative error of FOFA's estimates "
               f"{worst:.2g}); the paper (Fig. 3) says they converge effectively" if worst > 0.1 else
               f"end within {worst:.2g} (relative) of θ")
    th0 = np.asarray(FOFA().theta0)
    moved = max(float(np.max(np.abs(np.asarray(main_m[(c, "fofa", "default")]["theta_hat_final"]) - th0)
                             / np.abs(th0))) for c in CASES)
    lines.append(f"\nThe estimates {verdict}. With the default Γ, FOFA's θ̂ ends within {100 * moved:.2g} % "
                 f"(relative, largest component) of its initial value θ̂0 = ({th0[0]:g}, {th0[1]:g}, {th0[2]:g}).")
    r = main[("sine1", "fofa", "default")]
    d_eff = effective_disturbance(r)
    if d_eff is not None and r.t.size > 200:
        from scipy.ndimage import uniform_filter1d

        n = int(round(0.05 / r.dt))
        steady = steady_mask(r, STEADY_WINDOW)
        x4 = uniform_filter1d(r.x_hat[:, 3], n, mode="nearest")[steady]
        de = uniform_filter1d(d_eff, n, mode="nearest")[steady]
        dd = r.x_ob[steady, 3]
        lines.append(
            f"On sine1 (FOFA, default, final {STEADY_WINDOW:g} s, 50 ms moving averages) the observer's x̂4 differs "
            f"from the disturbance d(t) = 2 sin t by {np.sqrt(np.mean((x4 - dd) ** 2)):.3g} m/s³ rms, and from "
            f"d + (θ − θ̂)ᵀΦ by {np.sqrt(np.mean((x4 - de) ** 2)):.3g} m/s³ rms (that signal's rms: "
            f"{np.sqrt(np.mean(de ** 2)):.3g} m/s³): x̂4 estimates the disturbance together with the parameter "
            f"mismatch, which is how the tracking stays accurate while θ̂ ≠ θ (observer figures in section 4).")
    lines.append("")
    lines.append(_excitation_findings(main))
    return "\n".join(lines) + "\n"


def _excitation_findings(main: dict) -> str:
    """Persistency of excitation of the regressor Φ along the default runs (analysis.regressor_excitation)."""
    from .analysis import regressor_excitation

    theta = PlantParams().theta
    rows = [_row(["controller", "case", "cond. number of Gram(θᵢΦᵢ)", "R² of Φ1 on (Φ2, Φ3)",
                  "fitted coefficients", "weakest direction (scaled)", "|cos| to (1,1,1)/√3"]),
            "|---|---|---|---|---|---|---|"]
    for ctrl in ("fofa", "lofc"):
        for case in CASES:
            r = main[(case, ctrl, "default")]
            if r.t.size < 20 or r.t[-1] < 10.0:
                continue
            ex = regressor_excitation(r, window=10.0)
            rows.append(_row([DISPLAY[ctrl], case, f"{ex['condition_number']:.3g}", f"{ex['r2_phi1_on_phi23']:.4f}",
                              "(" + ", ".join(f"{c:.4g}" for c in ex["coefficients"]) + ")",
                              "(" + ", ".join(f"{c:.2f}" for c in ex["weakest_direction"]) + ")",
                              f"{ex['cos_to_theta_scale']:.3f}"]))
    return (
        "**Why the estimates hardly move toward θ: excitation.** Along any trajectory the plant "
        "enforces θᵀΦ = ẋ3 − d (eq. 9), and with a smooth reference the jerk ẋ3 and d are small against the "
        "separate terms θᵢΦᵢ, so Φ1 = R·u is nearly the combination −(θ2/θ1)Φ2 − (θ3/θ1)Φ3 = "
        f"({-theta[1] / theta[0]:.4g})·Φ2 + ({-theta[2] / theta[0]:.4g})·Φ3. Then only ratios of θ are "
        "identifiable, not their common scale. The table takes Φ as each controller logged it over the final "
        "10 s of the default runs (`hydroservo.analysis.regressor_excitation`):\n\n" + "\n".join(rows) + "\n\n"
        "For LOFC, whose u is smooth, Φ1 is explained by Φ2 and Φ3 almost exactly, with the plant's ratios, and "
        "the weakest direction is the common scale of θ. For FOFA the sample-to-sample chattering of u breaks "
        "the collinearity (lower R²), and the weakest direction is then θ3, whose term θ3·ÿ is small against "
        "θ2·ẏ. Either way the regressor is poorly conditioned (condition numbers in the table) for a gradient "
        "law to identify θ from these references, and the observer's x̂4 absorbs the mismatch meanwhile.")


def _pid_dt_limit(plant: PlantParams, pid: PID) -> float | None:
    """Largest sampling period below which the linearised sampled PID loop is stable."""
    from scipy.optimize import brentq

    def g(dt):
        return math.log(pid_spectral_radius(plant, pid, dt)) / dt

    lo, hi = 1e-7, 1e-3
    if g(lo) >= 0 or g(hi) < 0:
        return None
    return float(brentq(g, lo, hi, xtol=1e-10, rtol=1e-6))


def _markdown(*, main, main_m, scan_rows, omega_rows, noise_rows, disc, default_k, f_scale, l_scale, rho_paper, rho_default, dt_limit, r_pid,
              gr_paper, gr_default, n_runs, duration_scale, date) -> str:
    L: list[str] = []
    add = L.append
    add("# Reproduction of the FOFA paper's Section 4 with hydroservo\n")
    add("This report sets every number that the paper *Finite-time output feedback control with parameter "
        "adaptation for electro-hydraulic servo systems* (Machines 2021, 9(10), 214) quotes in its Section 4 "
        "beside what this implementation produces, for two configurations: **printed** (exactly the values "
        "printed in the paper, `FOFA.paper_literal()` and its siblings) and **default** (the project's working "
        "defaults). It then lists every project default that differs from the print, with the evidence for "
        "it, produced in this same run. No number here was adjusted toward the paper.\n")
    add(f"- hydroservo version: {__version__}; date: {date}")
    add(f"- produced by `hydroservo reproduce` (equivalently `python -m hydroservo.report`), {n_runs} "
        f"simulations, every one through `hydroservo.scenarios.run_scenario` (the code path of "
        f"`hydroservo run`); all metrics of all runs are in [`metrics.json`](metrics.json)")
    add(f"- sampling period {DT * 1e3:g} ms, disturbance d(t) = 2 sin t, no measurement noise unless stated, "
        f"seed 0; \"steady\" metrics are taken over the final {STEADY_WINDOW:g} s")
    if duration_scale != 1.0:
        add(f"- **Shortened run: every duration × {duration_scale:g}. These numbers are not the reproduction; "
            f"run `reproduce()` with the default duration_scale = 1.**")
    add("")

    # --- table
    add("## 1. The paper's numbers beside ours\n")
    add(build_table(main_m))
    add("")
    add("How each quoted number is measured: *max* → `max_abs_error` (whole run); *steady* and PID's "
        "\"maintained at about\" → `steady_max_abs_error` (max |e| over the final 5 s); *final* → "
        "`final_abs_error` (|e| at the last sample); PID's point-to-point \"chattering amplitude\" → half the "
        "peak-to-peak of e over the final 5 s. A run that stopped early is marked **stopped**, with the value "
        "over what it computed in parentheses; that value is not a result. \"default ÷ paper\" is our "
        "default-configuration value divided by the paper's magnitude.\n")
    ratios = [(q, _ratio(main_m[(q.case, q.controller, "default")], q)) for q in PAPER_QUOTES]
    within = [q for q, r in ratios if r is not None and 0.5 <= r <= 2.0]
    add(f"**Agreement.** With the project defaults, {len(within)} of the {len(PAPER_QUOTES)} quoted numbers are "
        f"within a factor of 2 of ours. By controller (default ÷ paper):")
    for ctrl in CONTROLLERS:
        rs = [r for q, r in ratios if q.controller == ctrl and r is not None]
        if rs:
            lo_, hi_ = min(rs), max(rs)
            word = ("smaller than" if hi_ < 1 else "larger than" if lo_ > 1 else "on both sides of")
            add(f"- {DISPLAY[ctrl]}: {lo_:.3g} to {hi_:.3g}: ours are {word} the paper's numbers.")
    n_paper_stopped = sum(1 for q in PAPER_QUOTES if not main_m[(q.case, q.controller, "paper")]["completed"])
    add(f"\nWith the printed configuration, {n_paper_stopped} of the {len(PAPER_QUOTES)} quoted numbers "
        f"belong to runs that stopped early, so they have no counterpart.\n")

    # --- findings
    add("## 2. Findings, plainly\n")
    for conf in ("paper", "default"):
        items = [(case, c, main_m[(case, c, conf)]) for case in CASES for c in CONTROLLERS]
        stopped = [(case, c, m) for case, c, m in items if not m["completed"]]
        add(f"**{CONFIG_TITLES[conf].capitalize()}.** " + (
            f"{len(stopped)} of {len(items)} runs stopped early:" if stopped else
            f"All {len(items)} runs completed."))
        for case, c, m in stopped:
            th = m.get("theta1_hat_min")
            add(f"- {DISPLAY[c]} on {case}: stopped at t = {m['t_stop']:.4g} s, {STATUS_SHORT[m['status']]} "
                f"(`{m['status']}`)" + ("" if th is None else f"; smallest θ̂1 logged before the stop {th:.3g}")
                + ".")
        for case, c, m in items:
            if m["completed"] and m["u_saturated_fraction"] > 0.5:
                add(f"- {DISPLAY[c]} on {case} completed, but u sat at ±{PlantParams().u_max:g} V in "
                    f"{100 * m['u_saturated_fraction']:.1f} % of the samples (max |e| "
                    f"{format_value(m['max_abs_error'])} m): a saturated limit cycle, not tracking.")
        add("")
    add(f"The printed PID loop, linearised and sampled at {DT * 1e3:g} ms, has spectral radius "
        f"{rho_paper:.3g} (> 1: unstable); see [PID gains](#pid-gains).\n")
    for ctrl, what in (("fofa", "tracking"), ("fofa", "parameters"), ("lofc", "tracking"), ("lofc", "parameters")):
        m = main_m[("sine1", ctrl, "paper")]
        how = (f"stopped at t = {m['t_stop']:.3g} s ({STATUS_SHORT[m['status']]})" if not m["completed"]
               else "completed")
        add(_fig(f"paper_sine1_{ctrl}_{what}.png", f"{DISPLAY[ctrl]}, printed configuration, sine1, {what}: {how}."))
    add(_convergence_findings(main, main_m))
    k = default_k.get("fofa")
    if k is not None:
        rows = [r for r in scan_rows if r["controller"] == "fofa" and r["base"] == "paper" and r["exponent"] == k
                and r["noise_std"] == 0.0]
        if rows and all(r["metrics"]["completed"] for r in rows):
            add(f"**For reference, from the Γ study** (not a configuration of the table): the printed configuration "
                f"with only Γ multiplied by 1e-{k} (so with explicit Euler and θ1_min = −1) completes all three "
                f"cases; its FOFA steady max |e| is "
                + ", ".join(f"{format_value(r['metrics']['steady_max_abs_error'])} m ({r['case']})" for r in rows)
                + " and its max |e| "
                + ", ".join(f"{format_value(r['metrics']['max_abs_error'])} m ({r['case']})" for r in rows)
                + ".")
            by_case = {r["case"]: r["metrics"] for r in rows}
            closer = total = 0
            for q in paper_quotes(controller="fofa"):
                a, b = by_case[q.case].get(q.metric), main_m[(q.case, "fofa", "default")].get(q.metric)
                if a and b:
                    total += 1
                    closer += abs(math.log(a / abs(q.value))) < abs(math.log(b / abs(q.value)))
            floor_ok = all(r["metrics"]["theta1_hat_min"] > FOFA().theta_min[0] for r in rows)
            add(f"For {closer} of the {total} quoted FOFA numbers this variant is closer (in ratio) to the paper "
                f"than the project default. It differs from the project default in the observer discretisation "
                f"and in θ1_min" + (f" (θ̂1 stayed above {FOFA().theta_min[0]:g} in these runs, so the bound "
                                    f"played no part)" if floor_ok else "")
                + "; see [Observer discretisation](#observer-discretisation).\n")

    # --- defaults
    add("**Measurement noise** (not studied in the paper, whose premise is noise attenuation): steady max |e| "
        f"[m] over the final {STEADY_WINDOW:g} s of each controller in the project default configuration, with "
        "white Gaussian noise of standard deviation σ on the measured position (seed 0), and FOFA once more with "
        "its adaptation switched off (Γ = 0, θ̂ = θ̂0 throughout). ✗ marks a run that stopped.\n")
    add(_noise_table(noise_rows))
    add("")
    add(_noise_findings(noise_rows))
    add("")
    add(_fig("noise_study.png", "Steady max |e| against the measurement noise σ (σ = 0 at the left; open markers: "
                                "stopped, or θ̂1 at its bound)."))

    add("## 3. Project defaults that differ from the print\n")
    add("Found by comparing the fields of `FOFA()` with `FOFA.paper_literal()`, the same for `LOFC` and `PID`, "
        "and `PlantParams()` with the printed plant values (this list is generated, not written by hand):\n")
    add("| parameter | printed | project default | reason | evidence |")
    add("|---|---|---|---|---|")
    for d in defaults_differences():
        ev = f"[below]({d['evidence']})" if d["evidence"] else "—"
        add(_row([f"{d['owner']}.{d['field']}", _fmt_param(d["printed"]), _fmt_param(d["default"]),
                  d["reason"], ev]))
    add("")

    add("### Gamma scaling study\n")
    add(f"The printed Γ of FOFA and LOFC multiplied by 10⁻ᵏ, k = 0…{SCAN_EXPONENTS[-1]}, put into each "
        f"configuration (all other fields unchanged), three cases, measurement noise σ = 0 and {SCAN_NOISE:g} m "
        f"(seed 0). Cells: steady max |e| [m] over the final 5 s of a completed run, or ✗ and where it stopped. "
        f"The project default Γ is the printed one × "
        f"{'%g' % f_scale if f_scale else 'not a common factor'} (FOFA) and "
        f"× {'%g' % l_scale if l_scale else 'not a common factor'} (LOFC).\n")
    add("What the scan shows (generated from the statuses):\n")
    L.extend(_gamma_findings(scan_rows, default_k))
    add("")
    for ctrl in ("fofa", "lofc"):
        for base in ("default", "paper"):
            add(f"**{DISPLAY[ctrl]}, Γ put into the {CONFIG_TITLES[base]}:**\n")
            add(_scan_table(scan_rows, ctrl, base, default_k.get(ctrl)))
            add("")
        add(_fig(f"gamma_scan_{ctrl}.png", f"{DISPLAY[ctrl]}: Γ-scaling study (top: steady error of completed "
                 f"runs; bottom: when the others stopped)."))

    add("### Lower bound of theta1\n")
    f = FOFA()
    add(f"θ1 = 4Aβe·kt/(m·Vt) = {PlantParams().theta[0]:.4g} > 0 for any physical parameter set, and eq. (21) "
        f"divides by θ̂1·R. The printed lower bound θ1_min = {FOFA.paper_literal().theta_min[0]:g} lets the "
        f"projection carry θ̂1 through 0; every stop of the printed configuration above is that event. The "
        f"default bound is {f.theta_min[0]:g}. With it the printed Γ no longer stops on θ̂1 but is still "
        f"unusable (see the first table of the Γ study: θ̂1 pinned at the bound, or |P_L| reaching Ps).\n")

    add("### Observer discretisation\n")
    add("Runs with the exact θ and no adaptation (Γ = 0, θ̂0 = θ), project defaults otherwise, so that only the "
        "observer's discretisation differs. Explicit Euler integrates x̂1 with the rate x̂2 of the start of the "
        "sample, which leaves x̂2 lagging by about dt·ẍ/2; the Taylor step adds the missing terms.\n")
    add(_row(["controller", "case", "Euler: max |e| [m]", "Euler: steady max |e| [m]", "Euler: rms(x̂2 − ẏ) [m/s]",
              "Taylor: max |e| [m]", "Taylor: steady max |e| [m]", "Taylor: rms(x̂2 − ẏ) [m/s]",
              "dt/2 · rms(ÿ) [m/s]"]))
    add("|---|---|---|---|---|---|---|---|---|")
    for ctrl in ("fofa", "lofc"):
        for case in CASES:
            cells = []
            for d in ("euler", "taylor"):
                r = disc[(case, ctrl, d)]
                m = all_metrics(r)
                obs = m["observer_rms_error"]
                cells += [format_cell(m, "max_abs_error"), format_cell(m, "steady_max_abs_error"),
                          format_value(obs[1] if obs else None)]
            r = disc[(case, ctrl, "taylor")]
            steady = steady_mask(r, STEADY_WINDOW)
            lag = 0.5 * r.dt * float(np.sqrt(np.mean(r.x_ob[steady, 2] ** 2)))
            add(_row([DISPLAY[ctrl], case] + cells + [format_value(lag)]))
    add("")
    fe, ft = all_metrics(disc[("sine1", "fofa", "euler")]), all_metrics(disc[("sine1", "fofa", "taylor")])
    add(f"On sine1, FOFA's max |e| is {format_value(fe['max_abs_error'])} m with Euler and "
        f"{format_value(ft['max_abs_error'])} m with the Taylor step (ratio "
        f"{fe['max_abs_error'] / ft['max_abs_error']:.3g}).\n")
    for case in CASES:
        add(_fig(f"discretisation_{case}.png",
                 f"{case}, exact θ, no adaptation: Euler (solid) against Taylor (dashed)."))

    add("### PID gains\n")
    dtl = "not found in [1e-7, 1e-3] s" if dt_limit is None else f"{dt_limit * 1e6:.3g} µs"
    m_pid = {case: main_m[(case, "pid", "paper")] for case in CASES}
    add(f"`hydroservo.analysis.pid_spectral_radius` (the PID loop exactly as implemented, linearised at rest, "
        f"zero-order hold): with the printed gains ({PID.paper_literal().kp:g}, "
        f"{PID.paper_literal().ki:g}, {PID.paper_literal().kd:g}) the spectral radius at {DT * 1e3:g} ms is "
        f"**{rho_paper:.4g}** (unstable); it drops below 1 only for sampling periods below about **{dtl}**. "
        f"The project default ({PID().kp:g}, {PID().ki:g}, {PID().kd:g}) has spectral radius "
        f"**{rho_default:.6f}** at {DT * 1e3:g} ms (stable). In the simulations the printed PID completes "
        f"because the valve saturates: u sits at ±{r_pid.plant.u_max:g} V in "
        + ", ".join(f"{100 * m['u_saturated_fraction']:.1f} % ({c})" for c, m in m_pid.items())
        + " of the samples.\n")
    add(_fig("pid_stability.png", "Linearised sampled PID loop against the sampling period: distance of the "
                                  "spectral radius from 1 (top), equivalent growth rate (bottom)."))
    add(_fig("pid_printed_control.png", "Printed PID on sine1: u(t) is a ±10 V limit cycle (right: 50 ms zoom)."))

    add("### ESO bandwidth\n")
    add(f"The LOFC's ESO gains are not printed; all four poles are put at −ω0. Steady max |e| [m] of LOFC "
        f"(project default otherwise) over the final {STEADY_WINDOW:g} s against ω0, noise-free and with "
        f"σ = {SCAN_NOISE:g} m position noise (seed 0). The default ω0 = {LOFC().omega0:g} rad/s is fast "
        f"against the loop (k1 = {LOFC().k1:g}, k2 = {LOFC().k2:g}, kL = {LOFC().kL:g}) and slow against "
        f"the sampling (ω0·Ts = {LOFC().omega0 * DT:g}); the table shows how faster and slower observers do.\n")
    add(_omega_table(omega_rows))
    add("")

    add("### Parameters not printed at all\n")
    add("These are not given in the paper; the project's choices (reasoning in `docs/interpretation.md`):\n")
    add("| parameter | chosen | note |")
    add("|---|---|---|")
    for name, value, note in _not_printed():
        add(_row([name, value, note]))
    add("")

    # --- per case
    add("## 4. Per case\n")
    for case in CASES:
        add(f"### {CASE_TITLES[case]} ({case})\n")
        add(_fig(f"default_{case}_fofa_tracking.png", f"FOFA, project default, {case}: tracking."))
        add(_fig(f"default_{case}_fofa_parameters.png", f"FOFA, project default, {case}: parameter estimates."))
        add(_fig(f"default_{case}_fofa_observer.png", f"FOFA, project default, {case}: observer."))
        add(_fig(f"default_{case}_error_comparison.png",
                 f"{case}, project default: tracking errors of the three controllers, paper values dashed."))
        add(_fig(f"default_{case}_control.png", f"{case}, project default: control inputs."))
        add(_fig(f"paper_{case}_error_comparison.png",
                 f"{case}, printed configuration: tracking errors of the three controllers, paper values dashed."))
        add(_fig(f"paper_{case}_control.png", f"{case}, printed configuration: control inputs."))

    # --- Theorem 1
    add("## 5. Theorem 1 check\n")
    add("`str(hydroservo.gains.check_gains(FOFA.paper_literal()))`, i.e. the printed gains, with the bound ρ of "
        "the lumped observer-error term set to 0 (the paper gives no value):\n")
    add("```\n" + str(gr_paper) + "\n```\n")
    add(f"With ε = {FOFA().eps:g} and λ = {FOFA().lam:g}, β1 = {FOFA().beta1:g} satisfies condition (1) for "
        f"ρ up to **{gr_paper.rho_max:.4g}**. The project default:\n")
    add("```\n" + str(gr_default) + "\n```\n")

    # --- rerun
    add("## 6. How to rerun or change\n")
    add("Rerun the whole report with `hydroservo reproduce` or `python -m hydroservo.report [OUT_DIR]`, or "
        "from Python `hydroservo.report.reproduce(\"results\")`. One case: "
        "`hydroservo run --case sine2 --controller fofa` (add `--configuration paper` for the printed values, "
        "`--noise 1e-6 --seed 0` for measurement noise). From Python:\n")
    add("```python\nfrom hydroservo import metrics\nfrom hydroservo.scenarios import make_controller, run_scenario\n\n"
        "r = run_scenario(\"sine2\", \"fofa\", \"default\")            # as in the table\n"
        "print(r.status, metrics(r)[\"steady_max_abs_error\"])\n"
        "c = make_controller(\"fofa\", \"paper\", gamma=(8e-4, 1e4, 1e3))  # change any field\n"
        "r2 = run_scenario(\"sine2\", c, noise_std=1e-6, seed=0)\n```\n")
    add("The paper's numbers are the constant `hydroservo.report.PAPER_QUOTES`; figures are made by "
        "`hydroservo.plotting`.\n")
    return "\n".join(L)


def _main(argv=None) -> int:
    import argparse

    parser = argparse.ArgumentParser(prog="python -m hydroservo.report", description=__doc__.splitlines()[0])
    parser.add_argument("out_dir", nargs="?", default="results", help="output folder (default: results)")
    parser.add_argument("-q", "--quiet", action="store_true", help="no progress on stderr")
    args = parser.parse_args(argv)
    path = reproduce(args.out_dir, progress=not args.quiet)
    print(path)
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(_main())
