"""The prose of the loop margins of the default PID and PIDFF (section 3 of REPORT.md, after the
PID gains): a table of GM, PM and Ms without and with one sample of delay, and a sentence per
controller worded from the record (:class:`~hydroservo.experiments.studies.records.LoopMarginsRecord`)."""

from __future__ import annotations

import math

from ...experiments.studies.plan import display
from ...experiments.studies.records import LoopMarginsRecord, LoopMarginsRow
from .cells import msec, row, rule

__all__ = ["margins_table", "margins_sentence", "margins_section"]


def _g(x: float, digits: int = 3) -> str:
    if math.isinf(x):
        return "∞"
    if math.isnan(x):
        return "–"
    return f"{x:.{digits}g}"


def margins_table(rec: LoopMarginsRecord) -> str:
    head = ["controller (default)", "delay [samples]", "GM (as control.margin picks it)", "GM below 1 (conditional)",
            "GM above 1 [dB]", "PM [°]", "worst PM over crossovers [°]", "Ms", "spectral radius",
            f"meets {rec.min_gain_margin_db:g} dB / {rec.min_phase_margin_deg:g}°"]
    lines = [row(head), rule(len(head))]
    for r in rec.rows:
        lines.append(row([display(r.controller), str(r.delay_samples), _g(r.gain_margin),
                          _g(r.lower_gain_margin) if r.conditionally_stable else "none",
                          _g(r.upper_gain_margin_db), _g(r.phase_margin), _g(r.worst_phase_margin),
                          _g(r.sensitivity_peak), f"{r.spectral_radius:.6f}" + ("" if r.stable else " (unstable)"),
                          "yes" if r.meets else "no"]))
    return "\n".join(lines)


def _loop_words(r: LoopMarginsRow) -> str:
    if not r.stable:
        return f"unstable (spectral radius {r.spectral_radius:.6f})"
    rest = f"PM {_g(r.phase_margin, 2)}° and Ms {_g(r.sensitivity_peak, 3)}"
    if r.conditionally_stable:
        return (f"conditionally stable (GM {_g(r.lower_gain_margin, 2)} < 1: the loop goes unstable if its gain "
                f"shrinks by that factor; upward it may grow {_g(r.upper_gain_margin_db, 2)} dB) with {rest}")
    return f"stable with GM {_g(r.upper_gain_margin_db, 2)} dB, {rest}"


def margins_sentence(rec: LoopMarginsRecord, controller: str) -> str:
    """One sentence per controller: its margins without and with delay, and whether it meets the rule."""
    r0, r1 = rec.of(controller, 0), rec.of(controller, 1)
    both = r0.meets and r1.meets
    return (f"The default {display(controller)} is {_loop_words(r0)}; with one sample of delay it is "
            f"{_loop_words(r1)}: it {'meets' if both else 'does not meet'} {rec.min_gain_margin_db:g} dB / "
            f"{rec.min_phase_margin_deg:g}°" + ("" if both else
                                               " (the margins `hydroservo tune` now holds a PID or PIDFF to)")
            + ".")


def margins_section(rec: LoopMarginsRecord) -> str:
    intro = (f"`hydroservo.loop_margins` (the loop linearised at rest, zero-order hold at {msec(rec.dt)} "
             f"(python-control), opened at the valve voltage; a PIDFF's feed-forward is outside the loop; every "
             f"crossing its frequency response brackets on a 4,000-point grid up to Nyquist, refined) on the "
             f"paper's plant. A critical gain factor below 1 means the loop is conditionally stable; the tuner "
             f"requires GM ≥ {rec.min_gain_margin_db:g} dB both ways and PM ≥ {rec.min_phase_margin_deg:g}° at every "
             f"crossover, without and with one sample of delay.\n")
    sentences = "\n\n".join(margins_sentence(rec, c) for c in rec.controllers)
    return intro + "\n" + margins_table(rec) + "\n\n" + sentences + "\n"
