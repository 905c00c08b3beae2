"""The published cylinders (REPORT.md, section 3, "Other cylinders"): every controller designed by
``for_plant`` for each cylinder of ``examples/cylinders/``, a table and a sentence from the stored
runs (:mod:`hydroservo.experiments.studies.cylinders`, ``cylinders.json``)."""

from __future__ import annotations

from ...experiments.studies.plan import display
from .cells import row, rule

__all__ = ["cylinders_table", "cylinders_sentence", "cylinders_section"]


def _cell(r) -> str:
    if r["status"] != "ok" or r["steady_max_abs_error"] is None:
        return f"{r['status']} at {r['t_stop']:.2f} s"
    e = r["steady_max_abs_error"]
    return f"{e:.2e} ({100 * e / r['amplitude']:.2g} %)"


def cylinders_table(data: dict) -> str:
    runs = data["runs"]
    cyls = list(dict.fromkeys(r["cylinder"] for r in runs))
    ctrls = list(dict.fromkeys(r["controller"] for r in runs))
    cases = list(dict.fromkeys(r["case"] for r in runs))
    by = {(r["cylinder"], r["controller"], r["case"]): r for r in runs}
    head = ["cylinder", "m [kg], f_h [Hz]"] + [f"{display(c)} {case}" for c in ctrls for case in cases]
    lines = [row(head), rule(len(head))]
    for cyl in cyls:
        first = by[(cyl, ctrls[0], cases[0])]
        lines.append(row([cyl, f"{first['m']:g}, {first['f_h']:.3g}"]
                         + [_cell(by[(cyl, c, case)]) for c in ctrls for case in cases]))
    return "\n".join(lines)


def cylinders_sentence(data: dict) -> str:
    runs = data["runs"]
    parts = []
    for c in dict.fromkeys(r["controller"] for r in runs):
        mine = [r for r in runs if r["controller"] == c]
        done = [r for r in mine if r["status"] == "ok"]
        worst = max((r["steady_max_abs_error"] for r in done), default=None)
        parts.append(f"{display(c)} completes {len(done)} of {len(mine)}"
                     + ("" if worst is None else f" (worst {worst:.2g} m)"))
    return "; ".join(parts) + "."


def cylinders_section(data: dict) -> str:
    return ("Each published cylinder of `examples/cylinders/` (sources in docs/cylinders.md) and the paper's plant, "
            "with every controller designed for it by `for_plant` and sine2 and p2p sized to it "
            "(`hs.reference(name, plant=...)`), noise-free, the paper's d(t): final-5 s max |e| [m] and its share "
            "of the amplitude (stored by `python -m hydroservo.experiments.studies.cylinders examples/cylinders/*.toml`, "
            f"{data['provenance']['date']}; `tests/test_cylinders.py` re-runs it).\n\n"
            + cylinders_table(data) + "\n\n" + cylinders_sentence(data) + "\n")
