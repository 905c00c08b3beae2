"""Names the report's sections and figures share: the anchors of REPORT.md's sections that
other sections link to, the file names of the studies' figures, titles, and the zoom window of
the printed PID's control figure."""

from __future__ import annotations

__all__ = ["ROBUST_ANCHOR", "FAIR_ANCHOR", "GAMMA_ANCHOR", "THETA1_ANCHOR", "DISCRETISATION_ANCHOR", "PID_ANCHOR",
           "ESO_ANCHOR", "NOT_PRINTED_ANCHOR", "PARETO_ANCHOR", "ROBUST_FIGURES", "FAIRNESS_FIGURES", "PARETO_FIGURES", "OWN_FIGURE", "CASE_TITLES", "CONFIG_TITLES",
           "PID_ZOOM"]

#: Anchors of REPORT.md's sections (GitHub's: lower case, punctuation dropped, spaces to hyphens).
ROBUST_ANCHOR = "#5-robustness-envelope-fofa"
FAIR_ANCHOR = "#6-fair-baselines-one-tuner-one-objective-one-budget"
#: The selection study's section (7 in the full report, after the fair baselines).
SELECTION_ANCHOR = "#7-equal-design-effort-judged-on-held-out-cases"
GAMMA_ANCHOR = "#gamma-scaling-study"
THETA1_ANCHOR = "#lower-bound-of-theta1"
DISCRETISATION_ANCHOR = "#observer-discretisation"
PID_ANCHOR = "#pid-gains"
ESO_ANCHOR = "#eso-bandwidth"
NOT_PRINTED_ANCHOR = "#parameters-not-printed-at-all"
PARETO_ANCHOR = "#pareto-fronts-accuracy-robustness-and-control-activity"

#: The robustness study's figures (:func:`hydroservo.report.figures.write_robustness_figures`).
ROBUST_FIGURES = ("robust_factor_worst.png", "robust_status_map.png")
#: The fairness study's figures (:func:`hydroservo.report.figures.write_fairness_figures`).
FAIRNESS_FIGURES = ("fairness_envelope.png", "fairness_convergence.png")
#: The Pareto study's figure (:func:`hydroservo.report.figures.pareto_jobs`).
PARETO_FIGURES = ("pareto_fronts.png",)
#: The figure of "Your cylinder" (``reproduce --config``; :mod:`hydroservo.report.sections.own`).
OWN_FIGURE = "own_sine2_error_comparison.png"

CASE_TITLES = {"sine1": "Case 1: sine, π rad/s", "sine2": "Case 2: sine, 0.5π rad/s", "p2p": "Point to point"}
CONFIG_TITLES = {"paper": "printed configuration", "default": "project default"}

#: Zoom window of the printed PID's control figure [s].
PID_ZOOM = 0.05
