"""The reproduction report: every number the paper quotes in Section 4 beside ours.

:func:`reproduce` runs the paper's three cases with the three controllers in two
configurations ("paper": exactly the printed values; "default": the project's), the studies
that justify each project default that differs from the print (the Γ-scaling study of law
A14, the robustness envelope study of FOFA's defaults, :mod:`hydroservo.experiments.studies.robustness`),
and two studies of dynamics the paper leaves out (servo-valve spool lag, computation delay),
and writes

* ``REPORT.md``: the table, the findings, the list of differing defaults with their
  evidence, the studies, figures per case, the Theorem 1 check and how to rerun;
* ``figures/*.png``;
* ``metrics.json``: all metrics of all runs.

One responsibility per module:

* :mod:`.paper`: the paper's quoted numbers (:data:`PAPER_QUOTES`);
* :mod:`hydroservo.experiments.studies` (``.studies`` here is its :mod:`~.reproduction`): which
  runs (``plan``), run through :func:`hydroservo.run_scenarios`, as typed records (``records``);
  the robustness and fairness studies; it imports nothing from the report;
* :mod:`.findings`: the conclusions, computed from the records, one module per study;
* :mod:`.reasons`: why each differing default differs (documented reasons);
* :mod:`.sections` and :mod:`.markdown`: REPORT.md from records and findings (formatting only);
* :mod:`.figures`: which figures, drawn by :mod:`hydroservo.plotting`;
* :mod:`.layout`: the anchors and figure names the sections share.

Nothing here adjusts a result toward the paper: the numbers in the report are the metrics of
the runs as they came out.
"""

from __future__ import annotations

import datetime
import json
import sys
import time
from pathlib import Path

from .._version import __version__
from ..config import Config, load_config
from ..experiments.studies import reproduction as studies
from ..experiments.studies.reproduction import (CASES, CONFIGURATIONS, CONTROLLERS, DELAYS, DT, NOISE_CONTROLLERS,
                                                NOISE_LEVELS, OMEGA_SCAN, SCAN_EXPONENTS, SCAN_NOISE, STEADY_WINDOW,
                                                VALVE_TAUS, DelayRecord, DiscretisationRecord, GammaScanRecord,
                                                MainRecord, NoiseRecord, OmegaRecord, PidStabilityRecord, RunSpec,
                                                Studies, ValveRecord, all_metrics, differing_fields, run_studies,
                                                start_beside)
from ..outcomes.results import json_safe
from . import findings, markdown, paper
from .findings import Findings, find
from .layout import FAIR_ANCHOR, ROBUST_ANCHOR, ROBUST_FIGURES
from .markdown import STATUS_SHORT, format_cell, format_value
from .paper import (PAPER_CASES, PAPER_CONTROLLERS, PAPER_PLANT, PAPER_QUOTES, QUANTITY_METRIC, QUANTITY_WORDS,
                    PaperQuote, paper_quotes, paper_values)
from .reasons import defaults_differences, difference_entry
from .sections.fairness import pid_continuous_text
from .sections.fairness import sentence as fairness_sentence

__all__ = [
    "PaperQuote", "PAPER_QUOTES", "PAPER_PLANT", "QUANTITY_METRIC", "paper_values", "paper_quotes",
    "all_metrics", "format_value", "format_cell", "build_table",
    "differing_fields", "defaults_differences", "reproduce", "run_studies", "find",
    "Studies", "Findings", "MainRecord", "GammaScanRecord", "NoiseRecord", "OmegaRecord", "DiscretisationRecord",
    "ValveRecord", "DelayRecord", "PidStabilityRecord", "ROBUST_ANCHOR", "FAIR_ANCHOR", "ROBUST_FIGURES",
]


#: Display name of each paper controller, read from the registry.
DISPLAY = {c: studies.display(c) for c in CONTROLLERS}


def build_table(results: dict) -> str:
    """The Markdown table of every paper number beside ours.

    Parameters
    ----------
    results : dict
        ``(case, controller, configuration) -> SimulationResult`` or its :func:`all_metrics`
        dict, with configuration ``"paper"`` and/or ``"default"``; a missing run prints "—".
    """
    mets = {k: all_metrics(v) if hasattr(v, "t") and hasattr(v, "error") else v for k, v in results.items()}
    return markdown.format_table(mets)


def _run_entries(st: Studies) -> list[dict]:
    """metrics.json's record of every run: what it was and all its metrics."""
    out = []
    for o in st.outcomes:
        s = o.spec
        out.append({
            "group": s.group, "case": s.case, "controller": s.controller, "configuration": s.configuration,
            "label": s.label, "noise_std": s.noise_std, "seed": 0,
            "plant_model": "ideal_valve" if s.tau_v is None else "servo_valve", "tau_v": s.tau_v,
            "delay_samples": s.delay_samples, "duration": studies.duration_of(s.case, st.duration_scale), "dt": DT,
            "series_kept": s.series, "overrides": {k: json_safe(v) for k, v in s.overrides.items()}, **s.info,
            "metrics": o.metrics,
        })
    return out


def reproduce(out_dir="results", progress: bool = True, *, duration_scale: float = 1.0,
              date: str | None = None, workers: int | None = None, config=None) -> Path:
    """Run everything and write ``out_dir/REPORT.md``, ``out_dir/figures/*.png`` and
    ``out_dir/metrics.json``; returns the path of REPORT.md.

    Parameters
    ----------
    out_dir : str or Path
    progress : bool
        Print a line per batch of simulations, per study and per figure, on stderr.
    duration_scale : float
        Shortens every run (for quick checks and tests only); 1 is the full report. A report
        made with another value says so at its top.
    date : str, optional
        The date printed in the header (default: today). Everything else is deterministic.
    workers : int, optional
        Processes drawing the figures (a :class:`.drawing.Drawing`: this one and ``workers − 1``
        forked ones, which begin with the figures of the runs while the robustness and fairness
        studies run); None: 2, or 1 where a ``plotting.plot_*`` function has been replaced (so a
        wrapper sees every figure).
    config : str, Path or hydroservo.config.Config, optional
        A configuration file (or a loaded one) whose cylinder the report adds: "Your cylinder",
        its controllers on its plant in the published-cylinder runs and on the reference family
        (:mod:`hydroservo.experiments.studies.own`). Every other section stays on the paper's plant.
    """
    if not (isinstance(duration_scale, (int, float)) and 0 < duration_scale <= 1):
        raise ValueError(f"duration_scale = {duration_scale!r} is not allowed: a number in (0, 1]")
    if workers is not None and not (isinstance(workers, int) and not isinstance(workers, bool) and workers >= 1):
        raise ValueError(f"workers = {workers!r} is not allowed: an integer ≥ 1, or None")
    if config is not None and not isinstance(config, Config):
        config = load_config(config)  # a ConfigError naming the file, before any run
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    # the analyses beside the simulations start before matplotlib is imported here (about 0.8 s)
    started = start_beside(duration_scale=float(duration_scale), progress=progress)
    from .figures import Drawing, figure_jobs

    with Drawing(out / "figures", workers=workers, progress=progress) as drawing:

        def runs_done(runs) -> None:  # the runs' figures are drawn beside the other studies
            jobs = figure_jobs(runs)
            if progress and drawing.workers > 1:
                print(f"drawing the runs' {len(jobs)} figures beside the other studies "
                      f"({drawing.workers - 1} process{'es' if drawing.workers > 2 else ''}) ...",
                      file=sys.stderr, flush=True)
            drawing.start(jobs)

        st = run_studies(duration_scale=float(duration_scale), progress=progress, on_runs=runs_done, config=config,
                         started=started)
        fs = find(st)
        t1 = time.perf_counter()
        if progress:
            beside = f" ({drawing.done} figures drawn beside them)" if drawing.workers > 1 else ""
            print(f"studies done in {t1 - t0:.1f} s{beside}; writing figures ...", file=sys.stderr, flush=True)
        figs = drawing.finish(figure_jobs(st))
    if progress:
        print(f"figures done in {time.perf_counter() - t1:.1f} s after the studies", file=sys.stderr, flush=True)
    text = markdown.render(st, fs, version=__version__, date=date or datetime.date.today().isoformat())
    report = out / "REPORT.md"
    report.write_text(text, encoding="utf-8")

    mm = st.main_metrics()
    p = st.pid
    data = {
        "hydroservo_version": __version__,
        "dt": DT, "steady_window": STEADY_WINDOW, "duration_scale": float(duration_scale),
        "batch_calls": [dict(n_runs=c.n_runs, duration=c.duration, keep=c.keep) for c in st.batch_calls],
        "paper_quotes": [dict(case=q.case, controller=q.controller, quantity=q.quantity, value=q.value,
                              metric=q.metric, text=q.text) for q in PAPER_QUOTES],
        "table": [dict(case=q.case, controller=q.controller, quantity=q.quantity, metric=q.metric, paper_value=q.value,
                       **{f"ours_{conf}": mm[(q.case, q.controller, conf)].get(q.metric) for conf in CONFIGURATIONS},
                       **{f"{conf}_status": mm[(q.case, q.controller, conf)]["status"] for conf in CONFIGURATIONS})
                  for q in PAPER_QUOTES],
        "defaults_differences": [difference_entry(d) for d in st.defaults],
        "pid_stability": {"dt": p.dt, "rho_printed": p.rho_printed, "rho_default": p.rho_default,
                          "dt_limit_printed": p.dt_limit, "dt_sweep": list(p.dts),
                          "rho_printed_sweep": list(p.rho_printed_sweep), "rho_default_sweep": list(p.rho_default_sweep)},
        "theorem1": {"printed": str(st.theorem.printed), "default": str(st.theorem.default),
                     "rho_max_printed": st.theorem.printed.rho_max, "printed_ok": st.theorem.printed.ok,
                     "default_ok": st.theorem.default.ok},
        "valve_study": [dict(case=r.case, controller=r.controller, tau_v=r.tau_v,
                             status=r.metrics["status"], steady_max_abs_error=r.metrics.get("steady_max_abs_error"),
                             steady_u_total_variation_per_s=r.metrics.get("steady_u_total_variation_per_s"))
                        for r in st.valve],
        "delay_study": [dict(case=r.case, controller=r.controller, delay_samples=r.delay_samples,
                             status=r.metrics["status"], steady_max_abs_error=r.metrics.get("steady_max_abs_error"),
                             steady_u_total_variation_per_s=r.metrics.get("steady_u_total_variation_per_s"))
                        for r in st.delay],
        "robustness": None if st.robustness is None else {
            "quick": st.robustness.quick, "steady_bar": fs.robust.bar, "reach_bar": fs.robust.reach_bar,
            "reach_by": fs.robust.reach_by,
            "designs": [dict(name=r.name, n=r.n_judged, infeasible=r.n_infeasible, completed=r.n_ok,
                             meeting_bar=r.n_meeting_bar,
                             points=[dict(label=lab, case=c, status=s, steady_max_abs_error=e,
                                          infeasible=r.infeasible[k] if r.infeasible else "")
                                     for k, (lab, c, s, e) in enumerate(zip(r.labels, r.cases, r.status, r.steady))])
                        for r in st.robustness.envelope],
            "nominal": st.robustness.nominal,
            "reach": [dict(name=r.name, worst_after=r.worst, blend=r.blend) for r in st.robustness.reach]},
        "fairness": None if st.fairness is None else {
            "budget": st.fairness.budget, "seed": st.fairness.seed, "objective": st.fairness.objective,
            "envelope": st.fairness.envelope, "sentence": fairness_sentence(st.fairness),
            "ranking": [dict(label=c.label, controller=c.name, completed=c.completed, n_points=c.n_points,
                             worst=c.worst, median=c.median) for c in st.fairness.results],
            "pid_continuous": None if st.fairness.pid_continuous is None else
            pid_continuous_text(st.fairness.pid_continuous)},
        "pareto": None if st.pareto is None else {
            "budget": st.pareto.budget, "seed": st.pareto.seed, "optimiser": st.pareto.optimiser,
            "design": st.pareto.design, "created": st.pareto.created,
            "knees": [dict(controller=f.name, front_points=len(f.points), nominal_error=f.knee_point.nominal_error,
                           envelope_p90=f.knee_point.envelope_p90, envelope_failures=f.knee_point.envelope_failures,
                           activity=f.knee_point.activity, chattering=f.knee_point.chattering,
                           params=f.knee_point.params) for f in st.pareto.fronts]},
        "own_cylinder": None if st.own is None else {
            "source": st.own.source, "designed": st.own.designed, "tolerance": st.own.tolerance,
            "runs": list(st.own.cylinder),
            **{key: [dict(reference=r.reference, controller=r.controller, feasible=r.feasible, limit=r.limit,
                          status=r.status, t_stop=r.t_stop, steady_max_abs_error=r.steady_max_abs_error)
                     for r in runs] for key, runs in (("family", st.own.family), ("sized", st.own.sized))}},
        "figures": figs,
        "runs": _run_entries(st),
    }
    (out / "metrics.json").write_text(json.dumps(json_safe(data), indent=1, allow_nan=False) + "\n", encoding="utf-8")
    if progress:
        print(f"wrote {report}", file=sys.stderr, flush=True)
    return report


def _main(argv=None) -> int:
    import argparse

    parser = argparse.ArgumentParser(prog="python -m hydroservo.report", description=__doc__.splitlines()[0])
    parser.add_argument("out_dir", nargs="?", default="results", help="output folder (default: results)")
    parser.add_argument("-q", "--quiet", action="store_true", help="no progress on stderr")
    args = parser.parse_args(argv)
    path = reproduce(args.out_dir, progress=not args.quiet)
    print(path)
    return 0
