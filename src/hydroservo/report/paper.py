"""What the paper says: every number Section 4 quotes and how each kind of quoted number is
measured on our runs (the one place these are kept), beside the cases, controllers and plant
values it prints (kept with the plan of the runs that need them,
:mod:`hydroservo.experiments.studies.plan`)."""

from __future__ import annotations

from dataclasses import dataclass

from ..experiments.studies.plan import PAPER_CASES, PAPER_CONTROLLERS, PAPER_PLANT

__all__ = ["PaperQuote", "PAPER_QUOTES", "PAPER_PLANT", "PAPER_CASES", "PAPER_CONTROLLERS", "QUANTITY_METRIC",
           "QUANTITY_WORDS", "PAPER_FIGURES", "paper_quotes", "paper_values"]

#: The paper's tracking figure of each case (cf. in figure titles).
PAPER_FIGURES = {"sine1": 2, "sine2": 6, "p2p": 8}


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
    "final": "steady_max_abs_error",  # a band, not one sample (issue 14, item 4); the sample is shown beside it
    "about": "steady_max_abs_error",
    "chattering": "chattering_amplitude",
}
QUANTITY_WORDS = {
    "max": "max |e| (whole run)",
    "steady": "max |e|, final 5 s",
    "final": "max |e|, final 5 s (|e| at the last sample beside it)",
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
