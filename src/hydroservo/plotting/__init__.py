"""Figures of closed-loop runs: the equivalents of the paper's Figs. 2-9, and the figures of
the studies in the reproduction report.

Every function returns a :class:`matplotlib.figure.Figure` and, given ``path``, also writes it
as a PNG. Figures are built with the object-oriented API and laid out by matplotlib's
constrained layout; the package never imports :mod:`matplotlib.pyplot` nor chooses a backend.
A figure written to ``path`` is a bare Figure on an Agg canvas (headless, freed with its last
reference). Without ``path``, a caller who has imported pyplot gets a figure made by
``pyplot.figure``, so that ``plt.savefig(...)``, ``plt.show()`` and a notebook see it
(and ``plt.close`` frees it); a caller who has not gets a bare Figure. Either way
``fig.savefig(...)`` works (see :func:`.style.new_figure`)::

    import matplotlib.pyplot as plt
    result.plot()            # or hydroservo.plotting.plot_tracking(result)
    plt.savefig("tracking.png")

A run that stopped early (``result.status != "ok"``) is marked with a vertical line at
``result.t_stop`` and its ``result.message``.

The modules: :mod:`.style` (figure factory, PNG writer, colours, shared helpers), :mod:`.runs`
(one run), :mod:`.comparisons` (runs of one case), :mod:`.studies` (the report's studies) and
:mod:`.experiments` (robustness, fair baselines, tuning) and :mod:`.pareto` (the Pareto fronts).
"""

from .comparisons import plot_control, plot_error_comparison
from .experiments import (plot_fairness_envelope, plot_robustness_factors, plot_robustness_status,
                          plot_tuning_convergence)
from .pareto import plot_pareto_fronts
from .runs import plot_observer, plot_parameters, plot_tracking
from .across_cylinders import plot_observer_scaling
from .studies import plot_discretisation, plot_gamma_scan, plot_noise_study, plot_pid_stability, plot_valve_study
from .style import CONTROLLER_COLORS

__all__ = [
    "CONTROLLER_COLORS",
    "plot_tracking",
    "plot_parameters",
    "plot_observer",
    "plot_error_comparison",
    "plot_control",
    "plot_gamma_scan",
    "plot_noise_study",
    "plot_valve_study",
    "plot_pid_stability",
    "plot_discretisation",
    "plot_observer_scaling",
    "plot_robustness_factors",
    "plot_robustness_status",
    "plot_fairness_envelope",
    "plot_tuning_convergence",
    "plot_pareto_fronts",
]
