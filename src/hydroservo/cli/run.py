"""The single-run command: ``hydroservo run`` (a case of the paper or a reference CSV)."""

from __future__ import annotations

import json
import math
import sys
import warnings
from pathlib import Path

from .. import registry
from .._version import __version__
from ..errors import HydroservoWarning, UsageError
from ..simulation.memory import SAFE_SHARE, MemoryBudgetError, check_memory, estimate_bytes, gigabytes
from ..simulation.settings import ARITHMETIC
from ..signals.references import EXTRA_REFERENCE_NAMES, REFERENCE_NAMES
from ..signals.sampled import CSV_MAX_DURATION, CSV_MAX_SAMPLE_SPACING, CSV_TIME_UNITS
from .common import (EXIT_FAILED, EXIT_OK, PROG, Formatter, add_config_options, add_default_out_options,
                     config_keys_text, guard_default_out, load)
from .run_naming import default_out, print_summary, run_record_settings

__all__ = ["add_parsers", "cmd_run", "default_out"]

#: The paper's three cases and the project's extra references (``multisine``).
CASES = REFERENCE_NAMES + EXTRA_REFERENCE_NAMES


# --------------------------------------------------------------------------- helpers


def _read_reference(args):
    """The --reference-csv reference; a library warning becomes one 'note:' line on stderr."""
    from ..signals.sampled import SampledReference

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", HydroservoWarning)
        try:
            ref = SampledReference.from_csv(args.reference_csv, args.smoothing, time_unit=args.time_unit,
                                            max_duration=args.max_duration)
        except OSError as err:
            raise UsageError(f"--reference-csv {args.reference_csv}: {err.strerror or err}") from None
    for w in caught:
        if issubclass(w.category, HydroservoWarning):
            print(f"{PROG} run: note: {w.message}", file=sys.stderr)
        else:  # not ours: pass it on unchanged
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    if ref.t_offset != 0.0:
        print(f"{PROG} run: note: {args.reference_csv} starts at t = {ref.t_offset:g} s; its times are "
              f"shifted to start at 0", file=sys.stderr)
    return ref


def _check_run_flags(args) -> None:
    if args.reference_csv is None and args.case is None:
        raise UsageError("run needs --case (sine1, sine2, p2p or multisine) or --reference-csv FILE")
    for flag, value in (("--smoothing", args.smoothing), ("--time-unit", args.time_unit),
                        ("--max-duration", args.max_duration)):
        if value is not None and args.reference_csv is None:
            raise UsageError(f"{flag} applies to --reference-csv only")
    if args.decimate < 1:
        raise UsageError(f"--decimate {args.decimate} is not allowed: an integer >= 1 (keep every N-th sample)")
    if args.metrics_only and args.decimate != 1:
        raise UsageError("--decimate applies to the series, which --metrics-only does not keep: give one of them")
    if args.time_unit is None:
        args.time_unit = "s"
    if args.max_duration is None:
        args.max_duration = CSV_MAX_DURATION
    elif not (math.isfinite(args.max_duration) and args.max_duration > 0):
        raise UsageError(f"--max-duration {args.max_duration!r} is not allowed: a number of seconds > 0")
    if args.reference_csv is not None and args.case is not None:
        print(f"{PROG} run: note: --case {args.case} is ignored: the reference is read from "
              f"{args.reference_csv}", file=sys.stderr)
    if args.reference_csv is not None and args.size_to_plant:
        print(f"{PROG} run: note: --size-to-plant is ignored: the samples of {args.reference_csv} are "
              f"run as they are (the feasibility check still compares them with the plant)", file=sys.stderr)


# --------------------------------------------------------------------------- commands


def _check_series_memory(scenario, decimate: int) -> None:
    """Refuse at once (MemoryBudgetError) a run whose series cannot fit whatever its plant and
    controller: the least the run will plan (its reference, and logs of the plant's state and the
    scalar series, one RK4 step per sample; :func:`hydroservo.simulation.memory.estimate_bytes`),
    before the reference's feasibility is checked over the whole duration. The run checks its
    full estimate itself."""
    s = scenario.settings
    n = int(round(scenario.duration / s.dt)) + 1
    rows = (n - 1) // decimate + 1
    check_memory(estimate_bytes(n, 1, n_refs=1, n_tables=0, runs_kept=1, rows=rows, width=3 + 4), n=n, dt=s.dt,
                 keep_series=True)


#: The warning code of a reference that needs more than the cylinder has.
INFEASIBLE = "infeasible_reference"


def _feasibility(cfg, ref, run_settings):
    """What the reference needs against what the plant has (the rule every study applies,
    :func:`~hydroservo.analysis.feasibility.run_feasibility`: the run's dt, duration, disturbance
    and start); an infeasible one is named on stderr before the run."""
    from ..analysis.feasibility import run_feasibility

    result = run_feasibility(cfg.plant, ref, run_settings)
    if not result.feasible:
        print(f"{PROG} run: warning: {INFEASIBLE}: {result.message}", file=sys.stderr)
    return result


def cmd_run(args) -> int:
    from ..experiments.scenario import Scenario
    from ..outcomes.verdict import assess, metrics
    from ..signals.references import reference

    _check_run_flags(args)
    cfg = load(args)
    ctrl = cfg.controller(args.controller)
    case = "csv" if args.reference_csv is not None else args.case
    settings = run_record_settings(args, cfg, case)
    if args.out is not None:
        out = Path(args.out)
    else:
        out = default_out(case, args.controller, cfg, args.config, args.reference_csv, args.smoothing,
                          args.time_unit, args.decimate, args.metrics_only, args.size_to_plant)
        guard_default_out(out, out / "metrics.json", settings, lambda rec: rec["run"]["settings"],
                          force=args.force, what="run")

    run_settings = cfg.simulation.run_settings()
    if args.reference_csv is not None:
        ref = _read_reference(args)
        if run_settings.duration is None:  # the samples' span, rounded down to whole samples
            dt = run_settings.dt
            duration = math.floor(ref.default_duration / dt + 1e-9) * dt
            if duration <= 0:
                raise UsageError(f"--reference-csv {args.reference_csv}: the samples span "
                                 f"{ref.default_duration} s, less than one sample period dt = {dt} s")
            run_settings = run_settings.replace(duration=duration)
    else:
        ref = reference(case, plant=cfg.plant if args.size_to_plant else None)
    # one Scenario, as every study runs it: the [simulation] settings, x0_offset included
    scenario = Scenario(cfg.plant, ctrl, ref, run_settings, cfg.simulation.seed,
                        nominal=cfg.nominal if cfg.design.for_plant else None)
    result = None
    try:
        if not args.metrics_only:  # refused at once where even the least the run keeps cannot fit
            _check_series_memory(scenario, args.decimate)
        feasible = _feasibility(cfg, ref, run_settings)
        if args.metrics_only:  # no series: streamed where the loop can, so time, not memory, bounds it
            batch = scenario.simulate_metrics(progress=True)
        else:
            result = scenario.simulate(decimate=args.decimate)
    except MemoryBudgetError as err:  # the ways out, as this command's flags
        ways = ("--metrics-only, --decimate N (keep every N-th sample) or a shorter --duration" if err.keep_series
                else "a shorter --duration (a noisy run, or a reference read from a file, is not streamed)")
        raise UsageError(f"a duration of {err.samples * err.dt:g} s is too long for this machine: {err.samples} "
                         f"samples at dt = {err.dt:g} s need about {gigabytes(err.estimate)} or more, more than "
                         f"{SAFE_SHARE:.0%} of the {gigabytes(err.available)} available; use {ways}") from None

    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        where = f"--out {out}" if args.out is not None else str(out)
        raise UsageError(f"{where}: cannot create the directory: {err.strerror or err}") from None

    if result is not None:
        summary, info, ok, message = metrics(result), result.info(), result.ok, result.message
        verdict = assess(result, summary)
    else:
        summary = {**batch.metrics_of(0), "observer_rms_error": None}
        info, ok, message = batch.info_of(0), bool(batch.ok[0]), batch.messages[0]
        verdict = None
    record = dict(summary)
    record["warnings"] = None if verdict is None else [w.to_dict() for w in verdict]
    record["feasibility"] = {"feasible": feasible.feasible, "limits": list(feasible.limits),
                             "message": feasible.message}
    record["info"] = info
    record["run"] = {
        "hydroservo_version": __version__,
        "case": case,
        "controller": args.controller,
        "configuration": cfg.configuration,
        "config_file": None if args.config is None else str(args.config),
        "reference_csv": None if args.reference_csv is None else str(args.reference_csv),
        "smoothing": args.smoothing,
        "time_unit": args.time_unit if args.reference_csv is not None else None,
        "strict": args.strict,
        "decimate": args.decimate,
        "metrics_only": args.metrics_only,
        "disturbance": cfg.simulation.disturbance,
        "plugins": list(getattr(args, "plugin", None) or []),
        "settings": settings,
    }
    from ..outcomes.results import json_safe

    written = [] if result is None else [result.to_csv(out / "timeseries.csv"), result.to_npz(out / "timeseries.npz")]
    metrics_path = out / "metrics.json"
    metrics_path.write_text(json.dumps(json_safe(record), indent=2, default=repr) + "\n", encoding="utf-8")
    written.append(metrics_path)

    print_summary(info, summary, verdict, ctrl, cfg, args, case, None if result is None else result.t.size)
    if not ok:
        print(f"{PROG} run: the run stopped early: {message}", file=sys.stderr)
    code = EXIT_OK if ok else EXIT_FAILED
    codes = [w.code for w in verdict or ()] + ([] if feasible.feasible else [INFEASIBLE])
    if codes and args.strict:
        print(f"{PROG} run: --strict: {len(codes)} warning{'s' if len(codes) > 1 else ''} "
              f"({', '.join(codes)})", file=sys.stderr)
        code = EXIT_FAILED

    if result is not None and not args.no_figures:
        try:
            from .. import plotting
        except ImportError as err:  # a broken installation, not a user error: say so plainly
            print(f"wrote {out}: {', '.join(Path(p).name for p in written)}")
            print(f"{PROG} run: error: cannot draw the figures ({err}); the data files are written, "
                  f"--no-figures skips the figures", file=sys.stderr)
            return EXIT_FAILED
        figures = [("tracking.png", plotting.plot_tracking)]
        if result.theta_hat is not None:  # FOFA and LOFC
            figures.append(("parameters.png", plotting.plot_parameters))
        if result.x_hat is not None:
            figures.append(("observer.png", plotting.plot_observer))
        for filename, plot in figures:
            plot(result, path=out / filename)
            written.append(out / filename)
    print(f"wrote {out}: {', '.join(Path(p).name for p in written)}")
    return code


# --------------------------------------------------------------------------- parsers


_RUN_DESCRIPTION = (
    "Run one closed-loop simulation of a case of the paper (the same code path as the\n"
    "report) or of a reference read from a CSV file, and write into DIR:\n"
    "  timeseries.csv, timeseries.npz   the time series (the .npz also holds the provenance)\n"
    "  metrics.json                     tracking/control metrics and the run's provenance\n"
    "  tracking.png (+ parameters.png, observer.png for fofa/lofc)\n"
    "A short summary is printed, then the warnings of hydroservo.assess: a run can\n"
    "complete and still not track (u_saturated, theta_at_bound, large_steady_error,\n"
    "not_settled, initial_offset; metrics.json lists them under \"warnings\"). With\n"
    "--strict any warning makes the exit code 1. If the run stops early (e.g. θ̂1\n"
    "reaches 0 or |P_L| reaches Ps), everything computed is still written, the reason\n"
    "goes to stderr and the exit code is 1."
)

_RUN_EPILOG = (
    "examples:\n"
    "  hydroservo run --case sine1 --controller fofa\n"
    "  hydroservo run --case p2p --controller lofc --noise 1e-6 --seed 3 --out out/p2p\n"
    "  hydroservo run --case sine1 --controller fofa --configuration paper\n"
    "  hydroservo run --case sine2 --controller pid --config my.toml --duration 10\n"
    "  hydroservo run --reference-csv path.csv --controller fofa --smoothing 0\n"
    "  hydroservo run --reference-csv log_ms.csv --time-unit ms --controller fofa --strict\n"
    "  hydroservo run --plugin examples/plugins/pvf.py --controller pvf --case sine2\n"
    "\n"
    "output folder (without --out):\n"
    "  results/run-CASE-CONTROLLER-CONFIGURATION[-CONFIGSTEM][-SETTINGS], with CASE = csv-STEM\n"
    "  for --reference-csv and SETTINGS the simulation values that differ from the defaults\n"
    "  (plant model, delayN, dtS, TS = duration, noiseS, ... and seedN with noise), e.g.\n"
    "  results/run-sine2-fofa-paper-noise1e-06-seed3. Runs that differ in these do not\n"
    "  share a folder; if the folder holds a different run anyway (e.g. another config file\n"
    "  with the same stem), the run is refused before it starts: --out DIR writes elsewhere,\n"
    "  --force overwrites. The same command again replaces its own files; an explicit --out\n"
    "  is always written as given.\n"
    "\n"
    "reference CSV (--reference-csv):\n"
    "  # comment lines and blank lines are skipped\n"
    "  t,x              a header is required: t or time, then x or position (any case)\n"
    "  0.000,0.0000     one row per sample: time [s, or ms with --time-unit ms], x [m]\n"
    "  0.001,0.0001     at least 6 rows, times strictly increasing, less than\n"
    f"  ...              {CSV_MAX_SAMPLE_SPACING:g} s apart, spanning at most --max-duration "
    f"({CSV_MAX_DURATION:g} s)\n"
    "  Any other column is refused, derivative columns (x_dot, velocity, ...) too: the\n"
    "  derivatives are those of the spline fitted to x. A first time other than 0 is\n"
    "  shifted to 0 (a note on stderr says so).\n"
    "\n"
    "config file (all tables optional; the keys of each table):\n"
)


def add_parsers(sub) -> None:
    """Add ``run`` to the ``hydroservo`` parser's subparsers."""
    p = sub.add_parser("run", formatter_class=Formatter, description=_RUN_DESCRIPTION,
                       epilog=_RUN_EPILOG + config_keys_text(),
                       help="run one simulation and write its time series, metrics and figures")
    p.add_argument("--case", choices=CASES, default=None,
                   help="reference of the paper: sine1 (π rad/s), sine2 (0.5π rad/s) or p2p "
                        "(point-to-point), or the project's multisine (four tones 0.25-7 Hz); optional and "
                        "ignored with --reference-csv")
    controllers = registry.controllers()
    p.add_argument("--controller", choices=tuple(controllers), required=True,
                   help="controller: " + "; ".join(f"{n} = {e.description or e.display}" for n, e in controllers.items()))
    p.add_argument("--plant-model", dest="plant_model", choices=tuple(registry.plants()), default=None,
                   help="true plant model (default: the file's [simulation] plant_model, else ideal_valve, the "
                        "paper's); servo_valve adds first-order spool dynamics with [plant] tau_v")
    p.add_argument("--delay", dest="delay_samples", type=int, choices=(0, 1), default=None,
                   help="computation delay in samples: 0 = the paper's timing, 1 = u_k applied one sample "
                        "later (default: the file's value, else 0)")
    add_config_options(p)
    p.add_argument("--duration", type=float, metavar="S", default=None,
                   help="simulated time [s], a whole multiple of dt (default: the file's value, else the "
                        "reference's own: 20 s for the sines, 15 s for p2p, the samples' span for a CSV)")
    p.add_argument("--dt", type=float, metavar="S", default=None,
                   help="sampling period [s] (default: the file's value, else 5e-4)")
    p.add_argument("--noise", dest="noise_std", type=float, metavar="STD", default=None,
                   help="standard deviation of the position measurement noise [m] (default: the file's "
                        "value, else 0)")
    p.add_argument("--seed", type=int, metavar="N", default=None,
                   help="seed of the measurement noise (default: the file's value, else 0)")
    p.add_argument("--arithmetic", choices=ARITHMETIC, default=None,
                   help="'exact': the kernels' floating-point arithmetic as written, the same bits every "
                        "time; 'fast': compiled with fast-math flags and a faster |x|^(2/3), faster, results not bit-identical "
                        "(docs/performance.md, 'Fast arithmetic'; default: the file's value, else exact)")
    p.add_argument("--reference-csv", metavar="FILE", default=None,
                   help="track a reference read from a CSV with a header and columns t, x [m] (format "
                        "below), smoothed by a quintic spline; its times are shifted to start at 0; "
                        "--case is then ignored")
    p.add_argument("--time-unit", choices=tuple(CSV_TIME_UNITS), default=None,
                   help="unit of the time column of --reference-csv (default: s)")
    p.add_argument("--max-duration", type=float, metavar="S", default=None,
                   help=f"longest span of --reference-csv accepted [s] (default: {CSV_MAX_DURATION:g}); "
                        "a longer file is refused, as a time in ms read as seconds would be")
    p.add_argument("--smoothing", type=float, metavar="S", default=None,
                   help="smoothing factor of the spline fitted to --reference-csv (sum of squared "
                        "residuals allowed, m²; 0 interpolates; default: estimated from the data's noise)")
    add_default_out_options(p, "run")
    p.add_argument("--decimate", type=int, metavar="N", default=1,
                   help="keep every N-th sample of the time series written and drawn (default 1: every "
                        "sample); the run and its metrics still use every sample, except the observer's "
                        "rms error and the warnings, which read the kept samples")
    p.add_argument("--metrics-only", action="store_true",
                   help="keep no time series: write metrics.json only (no CSV, NPZ or figures, no warnings, "
                        "which read the series); a noise-free run of a --case reference is then streamed, so "
                        "it may be as long as you have time for, with a progress bar on a terminal")
    p.add_argument("--no-figures", action="store_true", help="write the data files only, no PNG figures")
    p.add_argument("--size-to-plant", action="store_true",
                   help="size the --case reference for the configuration's plant (its stroke, valve speed and "
                        "stall force: hydroservo.reference(case, plant=...)) instead of the paper's 0.5 m")
    p.add_argument("--strict", action="store_true",
                   help="exit with code 1 if any warning fires, an infeasible reference included (the files "
                        "are still written)")
    p.set_defaults(func=cmd_run)
