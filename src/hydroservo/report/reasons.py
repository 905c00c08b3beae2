"""Why each project default differs from the print: the documented reason of every differing
field (from docs/interpretation.md, "Project defaults: what differs from the print, and why",
and the fields' own documentation), and the section of REPORT.md that holds its evidence.

The study lists the fields that differ
(:func:`hydroservo.experiments.studies.reproduction.differing_defaults`);
:func:`defaults_differences` joins them with their reasons. A field without an entry here gets
its own documentation and a pointer to docs/interpretation.md (the tests ask for an entry for
every field that differs today).
"""

from __future__ import annotations

from ..experiments.studies.records import DefaultDifference
from ..experiments.studies.reproduction import differing_defaults
from .layout import (DISCRETISATION_ANCHOR, ESO_ANCHOR, GAMMA_ANCHOR, PID_ANCHOR, ROBUST_ANCHOR,
                     SELECTION_ANCHOR, THETA1_ANCHOR)

__all__ = ["REASONS", "UNDOCUMENTED", "reason_of", "difference_entry", "defaults_differences"]

_FAIR_TUNING = ("the selection study (`hs.tune`, CMA-ES, with the same objective, budget, seed and design set as "
                "every other controller, judged on a held-out set)")
_PID_TUNING = ("PID gains: " + _FAIR_TUNING + ", held to 6 dB / 30° and stability with one sample of delay on the "
               "nominal plant at 0.5 ms; the printed set is unstable sampled at 0.5 ms")
_FOFA_TUNED = "tuned with the other composite-law gains in " + _FAIR_TUNING
_LOFC_GAINS = "backstepping gains k1, k2 of eq. (17) and the linear gain kL on e3: " + _FAIR_TUNING

_BLEND = ("the reference pre-filter removing an initial offset over 0.3 s, the same for every controller (the "
          "paper's runs start on the reference)")

#: (owner, field) -> (what the field is and why its default differs, anchor of the evidence in REPORT.md).
REASONS = {
    ("FOFA", "gamma"): ("rate Γ of the (A14) term: off (0) in the composite law; law A14's own Γ "
                        "(`FOFA.scaled_paper_law()`) was chosen by the Γ-scaling study", ROBUST_ANCHOR),
    ("FOFA", "adaptation"): ("adaptation law: composite (normalised prediction-error gradient) instead of (A14), "
                             "chosen on the robustness envelope", ROBUST_ANCHOR),
    ("FOFA", "gamma_pe"): ("rates of the composite law's prediction-error gradient (not in the paper; 0 there): "
                           + _FOFA_TUNED, SELECTION_ANCHOR),
    ("FOFA", "theta0"): ("initial estimate θ̂(0): the nominal plant's θ with θ̂1 doubled", ROBUST_ANCHOR),
    ("FOFA", "theta_max"): ("upper bounds of Ω_θ: the envelope's range of θ, widened", ROBUST_ANCHOR),
    ("FOFA", "k1"): ("backstepping gain k1 of eq. (17): " + _FOFA_TUNED, SELECTION_ANCHOR),
    ("FOFA", "k2"): ("backstepping gain k2 of eq. (17): " + _FOFA_TUNED, SELECTION_ANCHOR),
    ("FOFA", "beta1"): ("super-twisting gain β1 of eq. (21): " + _FOFA_TUNED + "; a short reaching phase, in which "
                        "the observer's x̂4 is not yet a prediction error", SELECTION_ANCHOR),
    ("FOFA", "reach_time"): (_BLEND, ROBUST_ANCHOR),
    ("LOFC", "reach_time"): (_BLEND, ROBUST_ANCHOR),
    ("PID", "reach_time"): (_BLEND, ROBUST_ANCHOR),
    ("LOFC", "gamma"): ("adaptation rate Γ: " + _FAIR_TUNING + ", which drove it to a tiny fraction of the printed "
                        "rates (adaptation off in effect); the printed Γ drives θ̂1 to 0 (Γ-scaling study)",
                        GAMMA_ANCHOR),
    ("LOFC", "theta0"): ("initial estimate θ̂(0): the nominal plant's θ, the same knowledge FOFA starts from "
                         "(the selection study starts LOFC there)", SELECTION_ANCHOR),
    ("LOFC", "k1"): (_LOFC_GAINS, SELECTION_ANCHOR),
    ("LOFC", "k2"): (_LOFC_GAINS, SELECTION_ANCHOR),
    ("LOFC", "kL"): (_LOFC_GAINS, SELECTION_ANCHOR),
    ("LOFC", "omega0"): ("ESO bandwidth (not printed; all four observer poles at −ω0): tuned with LOFC's gains in "
                         + _FAIR_TUNING + "; `LOFC.paper_literal()` keeps the earlier reading, 300 rad/s",
                         ESO_ANCHOR),
    ("FOFA", "theta_min"): ("lower bounds of Ω_θ: θ̂1 > 0 (the control law divides by θ̂1·R), the envelope's "
                            "range of θ, widened", THETA1_ANCHOR),
    ("LOFC", "theta_min"): ("lower bound of θ̂1: the control law divides by θ̂1·R", THETA1_ANCHOR),
    ("FOFA", "allow_nonpositive_theta1"): ("the flag that accepts the printed θ1 lower bound", THETA1_ANCHOR),
    ("LOFC", "allow_nonpositive_theta1"): ("the flag that accepts the printed θ1 lower bound", THETA1_ANCHOR),
    ("FOFA", "discretisation"): ("observer discretisation (not printed; explicit Euler is the plain reading)",
                                 DISCRETISATION_ANCHOR),
    ("LOFC", "discretisation"): ("observer discretisation (not printed; explicit Euler is the plain reading)",
                                 DISCRETISATION_ANCHOR),
    ("PID", "kp"): (_PID_TUNING, SELECTION_ANCHOR),
    ("PID", "ki"): (_PID_TUNING, SELECTION_ANCHOR),
    ("PID", "kd"): (_PID_TUNING, SELECTION_ANCHOR),
    ("PID", "tau_d"): ("derivative filter time constant (not printed; the plain reading is the unfiltered backward "
                       "difference, τ_d = 0, as in `PID.paper_literal()`): tuned with kp, ki, kd in " + _FAIR_TUNING,
                       PID_ANCHOR),
}

#: The reason of a field without an entry in :data:`REASONS` (after the field's own documentation).
UNDOCUMENTED = ("the report documents no reason for this default; the project's readings of the paper are in "
                "docs/interpretation.md, \"Project defaults: what differs from the print, and why\"")


def reason_of(d: DefaultDifference) -> tuple[str, str | None]:
    """``(reason, evidence anchor or None)`` of a differing field."""
    if (d.owner, d.field) in REASONS:
        return REASONS[(d.owner, d.field)]
    what = d.doc.rstrip(".") if d.doc else f"`{d.owner}.{d.field}`"
    return f"{what}; {UNDOCUMENTED}", None


def difference_entry(d: DefaultDifference) -> dict:
    """A differing field as a dict: ``owner``, ``field``, ``printed``, ``default``, ``reason``
    (what the field is about and why it differs) and ``evidence`` (an anchor in REPORT.md, or None)."""
    reason, evidence = reason_of(d)
    return dict(owner=d.owner, field=d.field, printed=d.printed, default=d.default, reason=reason, evidence=evidence)


def defaults_differences() -> list[dict]:
    """Every field whose project default differs from the printed value, with its reason
    (:func:`difference_entry` of each :func:`~hydroservo.experiments.studies.reproduction.differing_defaults`)."""
    return [difference_entry(d) for d in differing_defaults()]
