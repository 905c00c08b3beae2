"""The README's headline block, generated from a report's ``metrics.json``.

:func:`readme_block` turns the data :func:`hydroservo.report.reproduce` wrote (the main runs'
metrics, the noise study, the robustness envelope study) into the table and sentences of the
README's "What the reproduction finds" block; ``scripts/update_readme_report.py`` writes it
between the README's ``<!-- report-summary:start -->`` and ``<!-- report-summary:end -->``
markers. Nothing in that block is typed by hand.
"""

from __future__ import annotations

import math

from .findings import ratio_to_paper
from .markdown import display, fmt_m, format_table
from .paper import PAPER_QUOTES

__all__ = ["readme_block", "START", "END"]

START, END = "<!-- report-summary:start -->", "<!-- report-summary:end -->"


def _range(values) -> str:
    lo, hi = min(values), max(values)
    return f"{lo:.3g}" if f"{lo:.3g}" == f"{hi:.3g}" else f"{lo:.3g} to {hi:.3g}"


def readme_block(data: dict, *, figure: str | None = None) -> str:
    """The README block from a report's ``metrics.json`` data (as loaded by ``json.load``)."""
    main = {(r["case"], r["controller"], r["configuration"]): r["metrics"] for r in data["runs"]
            if r["group"] == "main"}
    lines = [f"Generated from the report of hydroservo {data['hydroservo_version']} "
             f"(`hydroservo reproduce`; duration × {data['duration_scale']:g}; noise-free, d(t) = 2 sin t, "
             f"Ts = {data['dt'] * 1e3:g} ms). The report holds the evidence, the figures and every study.", ""]
    if data["duration_scale"] != 1.0:
        lines += ["**Shortened run: these numbers are not the reproduction.**", ""]
    lines += [format_table(main), ""]
    # ratios to the paper, per controller
    ratios: dict = {}
    for q in PAPER_QUOTES:
        r = ratio_to_paper(main.get((q.case, q.controller, "default")), q)
        if r is not None:
            ratios.setdefault(q.controller, []).append(r)
    stopped = [q for q in PAPER_QUOTES if not main[(q.case, q.controller, "paper")].get("completed")]
    why = sorted({main[(q.case, q.controller, "paper")]["status"] for q in stopped})
    lines.append(f"- **Printed values:** {len(stopped)} of the {len(PAPER_QUOTES)} quoted numbers belong to runs "
                 f"that stop early ({', '.join(f'`{w}`' for w in why)}); the report says when and why.")
    lines.append("- **Project defaults, default ÷ paper:** " + "; ".join(
        f"{display(c)} {_range(v)}" for c, v in ratios.items()) + ".")
    noise = [r for r in data["runs"] if r["group"] == "noise" and r.get("study_label") == "FOFA"]
    if noise:
        parts = []
        for sigma in sorted({r["noise_std"] for r in noise}):
            ms = [r["metrics"] for r in noise if r["noise_std"] == sigma]
            done = [m for m in ms if m.get("completed")]
            worst = max(m["steady_max_abs_error"] for m in done) if done else math.nan
            parts.append(f"σ = {sigma:g} m: ≤ {fmt_m(worst)}"
                         + ("" if len(done) == len(ms) else f" ({len(ms) - len(done)} of {len(ms)} cases stopped)"))
        lines.append("- **FOFA default under measurement noise** (steady max |e| over the three cases): "
                     + "; ".join(parts) + ".")
    rob = data.get("robustness")
    if rob:
        d = rob["designs"]
        best = max(d, key=lambda x: (x["meeting_bar"], x["completed"]))
        apart = f", {d[0]['infeasible']} infeasible kept apart" if d[0].get("infeasible") else ""
        lines.append(f"- **Robustness envelope** ({d[0]['n']} points{apart}{', quick' if rob['quick'] else ''}; bar: final-5 s "
                     f"max |e| ≤ {rob['steady_bar']:.0e} m): " + "; ".join(
                         f"{x['name']} meets it at {x['meeting_bar']} and completes {x['completed']}" for x in d[:2])
                     + f". Most points meeting it: {best['name']}; "
                     + ("no design tried meets it everywhere." if best["meeting_bar"] < best["n"]
                        else "it meets it everywhere."))
        nominal = rob["nominal"]
        lines.append("- **Default FOFA, nominal plant, noise-free:** " + ", ".join(
            f"{c} {fmt_m(v)}" for c, v in nominal.items()) + "; from a 5 cm offset, " + "; ".join(
            f"{r['name']}: worst max |e| after {rob['reach_by']:g} s {fmt_m(r['worst_after'])}" for r in rob["reach"]) + ".")
    fair = data.get("fairness")
    if fair:
        def median(r):  # the median point stops when more than half of them do
            return f"median {fmt_m(r['median'])}" if r["median"] is not None and \
                math.isfinite(r["median"]) else "median: stopped"

        ranking = "; ".join(f"{r['label']} completes {r['completed']}/{r['n_points']} ({median(r)}, worst "
                            f"completed {fmt_m(r['worst'])})" for r in fair["ranking"])
        lines.append(f"- **Fair baselines** (one tuner, one objective, budget {fair['budget']} each; ranked by the "
                     f"runs that stop early, then by the worst completed run, on the envelope sample): {ranking}.")
    if figure:
        lines += ["", f"![FOFA tracking error against the baselines, sine 2]({figure})"]
    return "\n".join(lines) + "\n"
