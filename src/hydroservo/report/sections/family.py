"""The reference family of issue 12, item 5 (REPORT.md, section 3, "References beyond the
paper's"): every default controller on sines from rest, moves, a chirp, a multisine and a sampled
reference, nominal plant; a table and a sentence, both from the runs of
:func:`hydroservo.experiments.studies.family.run_family`."""

from __future__ import annotations

import math

from ...experiments.studies.family import BAR, DURATION, WINDOW
from ...experiments.studies.plan import display
from .cells import row, rule

__all__ = ["family_table", "family_sentence", "family_section"]


def _cell(r) -> str:
    if r.status != "ok":
        return f"{r.status} at {r.t_stop:.2f} s"
    return "–" if math.isnan(r.steady_max_abs_error) else f"{r.steady_max_abs_error:.2e}"


def family_table(runs) -> str:
    ctrls = list(dict.fromkeys(r.controller for r in runs))
    refs = list(dict.fromkeys(r.reference for r in runs))
    by = {(r.reference, r.controller): r for r in runs}
    head = ["reference", "feasible"] + [display(c) for c in ctrls]
    lines = [row(head), rule(len(head))]
    for ref in refs:
        first = by[(ref, ctrls[0])]
        lines.append(row([ref, "yes" if first.feasible else f"no ({first.limit})"] + [_cell(by[(ref, c)]) for c in ctrls]))
    return "\n".join(lines)


def family_sentence(runs) -> str:
    ctrls = list(dict.fromkeys(r.controller for r in runs))
    parts = []
    for c in ctrls:
        mine = [r for r in runs if r.controller == c and r.feasible]
        done = [r for r in mine if r.status == "ok"]
        within = [r for r in done if r.steady_max_abs_error <= BAR]
        parts.append(f"{display(c)} completes {len(done)} of {len(mine)} (within {BAR:g} m: {len(within)})")
    n_inf = len({r.reference for r in runs if not r.feasible})
    return ("Of the feasible references, " + "; ".join(parts) + f". {n_inf} reference(s) the plant cannot follow "
            "are run but blame no controller.")


def family_section(runs) -> str:
    return (f"Every default on the reference family of the any-cylinder issue (item 5), nominal plant, noise-free, "
            f"{DURATION:g} s, final-{WINDOW:g} s max |e| [m] (`hydroservo.experiments.studies.family`; "
            f"`tests/test_reference_family.py` asserts the same runs). Sines from rest start with ẋ_d(0) = A·ω "
            f"while the cylinder stands still. A reference beyond the plant (`hs.feasibility`) is marked and "
            f"kept apart.\n\n" + family_table(runs) + "\n\n" + family_sentence(runs) + " Which of the PID's and "
            f"PIDFF's losses no PID held to 6 dB / 30° avoids, and which a retuning would: docs/interpretation.md, "
            f"\"What a PID with accepted margins can track\" (`hs.pid_completions`, `hs.pid_tracking_limits`).\n")
