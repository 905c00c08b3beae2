"""Which figures the report writes, from the study records; the drawing is :mod:`hydroservo.plotting`'s.

:func:`write_figures` returns the file names in the order written; the robustness and fairness
studies' figures are :func:`write_robustness_figures` and :func:`write_fairness_figures`. Plot
functions are looked up on the :mod:`hydroservo.plotting` module at call time (so a
caller may wrap them).

Each figure is a job ``(name, plotting function name, args, kwargs)`` (:func:`figure_jobs`);
:mod:`.drawing` draws them, in this process and in forked ones (the figures are independent;
where a plotting function has been replaced, e.g. wrapped by a test, they are drawn here, so
the wrapper sees every one). Made from a Studies of the runs alone
(:func:`hydroservo.experiments.studies.reproduction.runs_only`), :func:`figure_jobs` gives the
figures of the runs, which the report draws while its other studies run.
"""

from __future__ import annotations

import math
from pathlib import Path

from ..experiments.studies.plan import CASES, CONFIGURATIONS, CONTROLLERS, GAMMA_SUBJECT, adaptive_controllers, display
from ..experiments.studies.records import Studies
from ..experiments.studies.robustness import STEADY_BAR
from .. import plotting, registry
from .drawing import DRAW_COST, Drawing, default_workers, draw_order, render
from .layout import CONFIG_TITLES, FAIRNESS_FIGURES, OWN_FIGURE, PARETO_FIGURES, PID_ZOOM, ROBUST_FIGURES
from .paper import PAPER_FIGURES, paper_quotes
from .sections.observer_scaling import OBSERVER_SCALING_FIGURE, observer_scaling_figure_data

__all__ = ["write_figures", "figure_jobs", "render", "draw_order", "DRAW_COST", "default_workers", "Drawing",
           "paper_lines", "robustness_figure_data", "write_robustness_figures",
           "write_fairness_figures", "pareto_figure_data", "pareto_jobs"]


def paper_lines(case: str) -> dict:
    """The paper's values of one case in the form :func:`plotting.plot_error_comparison` takes."""
    out: dict = {}
    for q in paper_quotes(case):
        word = {"about": "≈", "chattering": "chattering ½-amplitude"}.get(q.quantity, q.quantity)
        out.setdefault(display(q.controller), []).append((word, q.value))
    return out


def _gamma_rows(st: Studies, ctrl: str) -> list[dict]:
    return [dict(scale=r.scale, case=r.case, noise_std=r.noise_std, status=r.metrics["status"],
                 t_stop=r.metrics["t_stop"], steady_max_abs_error=r.metrics["steady_max_abs_error"],
                 at_floor=bool(r.metrics.get("theta1_hat_at_floor")),
                 base=("law-A14 preset" if r.base == "default" and r.controller in GAMMA_SUBJECT
                       else CONFIG_TITLES[r.base]) + " (other fields)")
            for r in st.gamma if r.controller == ctrl]


def _default_gamma_scale(ctrl: str) -> float | None:
    """The Γ of ``ctrl``'s default configuration as one factor of the printed Γ (0.0 for Γ = 0;
    None when its components differ by different factors): what the Γ-scan figure labels
    "project default"."""
    entry = registry.controller_entry(ctrl)
    ratios = [d / p for d, p in zip(entry.make("default").gamma, entry.make("paper").gamma) if p != 0]
    if ratios and all(math.isclose(r, ratios[0], rel_tol=1e-9) for r in ratios):
        return ratios[0]
    return None


def _gamma_marks(g) -> dict:
    """The preset the scan's "default" base puts Γ into, where that is not the default itself."""
    if g.controller in GAMMA_SUBJECT and g.scale is not None:
        return {"law-A14 preset (v0.1 default)": g.scale}
    return {}


def _noise_rows(st: Studies) -> list[dict]:
    return [dict(case=r.case, noise_std=r.noise_std, study_label=r.label, metrics=r.metrics) for r in st.noise]


def _valve_rows(st: Studies) -> list[dict]:
    return [dict(case=r.case, label=display(r.controller), tau_v=r.tau_v, metrics=r.metrics) for r in st.valve]


def write_figures(st: Studies, figdir: Path, *, workers: int | None = None, progress: bool = False) -> list[str]:
    """Write every figure of the report into ``figdir``; returns their names (``workers``,
    ``progress``: :func:`render`'s)."""
    return render(figure_jobs(st), figdir, workers=workers, progress=progress)


def figure_jobs(st: Studies) -> list:
    """The report's figures as :func:`render` jobs, in the order written; those of the studies
    ``st`` holds (a study that is None has none)."""
    jobs: list = []

    def save(name: str, func_name: str, *args, **kwargs) -> None:
        jobs.append((name, func_name, args, kwargs))

    for case in CASES:
        for conf in CONFIGURATIONS:
            res = {display(c): st.main_of(case, c, conf).result for c in CONTROLLERS}
            save(f"{conf}_{case}_error_comparison.png", "plot_error_comparison", res, paper_lines(case),
                 title=f"{case}, {CONFIG_TITLES[conf]}: tracking errors (cf. paper Figs. 5, 7, 9)")
            save(f"{conf}_{case}_control.png", "plot_control", res,
                 title=f"{case}, {CONFIG_TITLES[conf]}: control input u(t)")
        f = st.main_of(case, "fofa", "default").result
        save(f"default_{case}_fofa_tracking.png", "plot_tracking", f,
             title=f"FOFA on {case}, project default: tracking (cf. paper Fig. {PAPER_FIGURES[case]})")
        save(f"default_{case}_fofa_parameters.png", "plot_parameters", f,
             title=f"FOFA on {case}, project default: parameter adaptation (cf. paper Fig. 3)")
        save(f"default_{case}_fofa_observer.png", "plot_observer", f,
             title=f"FOFA on {case}, project default: finite-time observer (cf. paper Fig. 4)")
    for ctrl in adaptive_controllers():
        r = st.main_of("sine1", ctrl, "paper").result
        save(f"paper_sine1_{ctrl}_tracking.png", "plot_tracking", r,
             title=f"{display(ctrl)} on sine1, printed configuration: tracking")
        save(f"paper_sine1_{ctrl}_parameters.png", "plot_parameters", r,
             title=f"{display(ctrl)} on sine1, printed configuration: parameter adaptation")

    save("noise_study.png", "plot_noise_study", _noise_rows(st))

    for g in st.gamma_defaults:
        save(f"gamma_scan_{g.controller}.png", "plot_gamma_scan", _gamma_rows(st, g.controller),
             default_scale=_default_gamma_scale(g.controller), marks=_gamma_marks(g),
             title=f"{display(g.controller)}: printed Γ scaled by $10^{{-k}}$, three cases")

    for case in CASES:
        res = {f"{display(c)} {d}": st.disc_of(case, c, d).result for c in adaptive_controllers()
               for d in ("euler", "taylor")}
        save(f"discretisation_{case}.png", "plot_discretisation", res,
             title=f"{case}: observer discretisation, exact θ and no adaptation")

    p = st.pid
    if p is not None:
        save("pid_stability.png", "plot_pid_stability", p.dts,
             {f"printed PID (kp, ki, kd) = ({p.printed_gains[0]:g}, {p.printed_gains[1]:g}, {p.printed_gains[2]:g})":
              p.rho_printed_sweep,
              f"project default ({p.default_gains[0]:g}, {p.default_gains[1]:g}, {p.default_gains[2]:g})":
              p.rho_default_sweep},
             mark_dt=p.dt, marks=None if p.dt_limit is None else
             {f"printed PID stable below {p.dt_limit * 1e6:.3g} µs": p.dt_limit})
    r_pid = st.main_of("sine1", "pid", "paper").result
    z0 = 0.5 * r_pid.duration
    save("pid_printed_control.png", "plot_control", {"PID (printed gains)": r_pid}, zoom=(z0, z0 + PID_ZOOM),
         title="printed PID on sine1: valve input u(t)")

    if st.robustness is not None:
        jobs.extend(robustness_jobs(st.robustness))
    if st.fairness is not None:
        jobs.extend(fairness_jobs(st.fairness))
    if getattr(st, "pareto", None) is not None:
        jobs.extend(pareto_jobs(st.pareto))
    if st.valve:
        save("valve_study.png", "plot_valve_study", _valve_rows(st),
             title=r"servo-valve study: default gains against the spool time constant $\tau_v$")
    if st.observer_scaling is not None:
        save(OBSERVER_SCALING_FIGURE, "plot_observer_scaling", observer_scaling_figure_data(st.observer_scaling),
             bar=st.observer_scaling["setup"]["bar"],
             title="held-out cylinders: each observer's rule for another cylinder, before and chosen")
    if st.own is not None:
        save(OWN_FIGURE, "plot_error_comparison", st.own.series,
             title=f"{st.own.source}: the file's controllers on sine2 sized to its cylinder, tracking errors")
    return jobs


def robustness_figure_data(study) -> tuple[dict, dict]:
    """What the robustness study's two figures draw: (design -> {factor: worst steady error over
    the feasible points that change only that factor, inf where one stopped, NaN where none is
    feasible}, design -> outcome per point (0 stopped, 1 above the bar, 2 meets it, 3 infeasible
    for its plant: kept apart, no design blamed))."""
    keys = list(study.envelope[0].one_at_a_time)
    factors, status = {}, {}
    for r in study.envelope:
        apart = set(r.infeasible_points)
        factors[r.name] = {k: max((math.inf if r.status[i] != "ok" else r.steady[i]
                                   for i in r.one_at_a_time[k] if i not in apart), default=math.nan)
                           for k in keys}
        status[r.name] = [3 if i in apart else (0 if s != "ok" else (1 if e > STEADY_BAR else 2))
                          for i, (s, e) in enumerate(zip(r.status, r.steady))]
    return factors, status


def write_robustness_figures(study, figdir) -> list[str]:
    """Worst final-5 s error per one-at-a-time factor for each design, and the status map of a
    :class:`hydroservo.experiments.studies.robustness.RobustnessStudy` (:data:`.layout.ROBUST_FIGURES`,
    drawn by :func:`hydroservo.plotting.plot_robustness_factors` and
    :func:`~hydroservo.plotting.plot_robustness_status`); returns the paths written."""
    names = render(robustness_jobs(study), figdir, workers=1)
    return [str(Path(figdir) / n) for n in names]


def robustness_jobs(study) -> list:
    """The robustness study's figures as :func:`render` jobs."""
    factors, status = robustness_figure_data(study)
    return [(ROBUST_FIGURES[0], "plot_robustness_factors", (factors,), {"bar": STEADY_BAR}),
            (ROBUST_FIGURES[1], "plot_robustness_status", (status, study.envelope[0].cases), {})]


def write_fairness_figures(records, figdir) -> list[Path]:
    """Every controller's error at every ranking point, and the tuning histories, of a
    :class:`hydroservo.experiments.studies.fairness.FairnessRecords` (:data:`.layout.FAIRNESS_FIGURES`,
    drawn by :func:`hydroservo.plotting.plot_fairness_envelope` and
    :func:`~hydroservo.plotting.plot_tuning_convergence`); returns the paths written."""
    names = render(fairness_jobs(records), figdir, workers=1)
    return [Path(figdir) / n for n in names]


def fairness_jobs(records) -> list:
    """The fairness study's figures as :func:`render` jobs."""
    return [(FAIRNESS_FIGURES[0], "plot_fairness_envelope", (records.results, len(records.point_labels)), {}),
            (FAIRNESS_FIGURES[1], "plot_tuning_convergence",
             ({display(name): h for name, h in records.histories.items()},),
             {"title": f"tuning: CMA-ES, seed {records.seed}, budget {records.budget}"})]


def pareto_figure_data(records) -> dict:
    """What the Pareto figure draws, from a :class:`hydroservo.experiments.studies.pareto.ParetoRecords`:
    display name -> {"nominal_error", "envelope_p90", "activity": one value per front point, "knee"}."""
    return {f.display: {"nominal_error": [p.nominal_error for p in f.points],
                        "envelope_p90": [p.envelope_p90 for p in f.points],
                        "activity": [p.activity for p in f.points], "knee": f.knee} for f in records.fronts}


def pareto_jobs(records) -> list:
    """The Pareto study's figure as a :func:`render` job (:data:`.layout.PARETO_FIGURES`)."""
    return [(PARETO_FIGURES[0], "plot_pareto_fronts", (pareto_figure_data(records),),
             {"failure_level": records.failure_penalty, "activity_failure": records.activity_penalty,
              "window": records.steady_window,
              "title": f"Pareto fronts of the gains: {records.optimiser.split(' (')[0]}, budget {records.budget} "
                       f"per controller, seed {records.seed}, {records.n_nominal} nominal + {records.n_envelope} "
                       f"envelope runs"})]
