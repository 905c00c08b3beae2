"""The Pareto-front command: ``hydroservo pareto``."""

from __future__ import annotations

import json
from pathlib import Path

from ..errors import ParameterError, ParameterTypeError, UsageError
from .common import EXIT_OK, Formatter, add_default_out_options, flag_error, guard_default_out

__all__ = ["add_parser", "cmd_pareto", "default_out"]

_FLAGS = {"budget": "--budget", "seed": "--seed", "n_envelope": "--envelope-runs", "duration": "--duration",
          "popsize": "--popsize"}


def _settings(args, controllers) -> dict:
    return {"controllers": list(controllers), "budget": args.budget, "seed": args.seed,
            "envelope_runs": args.envelope_runs, "design_seed": args.design_seed, "duration": args.duration}


def default_out(settings: dict) -> Path:
    """``results/pareto-CONTROLLERS-bBUDGET-seedSEED[-envN][-dseedN][-TS]``: CONTROLLERS joined by ``+``;
    the standalone design set's options where given."""
    parts = ["pareto", "+".join(settings["controllers"]), f"b{settings['budget']}", f"seed{settings['seed']}"]
    if settings["envelope_runs"] is not None:
        parts.append(f"env{settings['envelope_runs']}")
    if settings["design_seed"] is not None:
        parts.append(f"dseed{settings['design_seed']}")
    if settings["duration"] is not None:
        parts.append(f"T{settings['duration']:g}")
    return Path("results") / "-".join(parts)


def cmd_pareto(args) -> int:
    from ..experiments.studies import pareto as study
    from ..experiments.tuning.pareto_design import (DEFAULT_DESIGN_SEED, DEFAULT_DURATION, DEFAULT_ENVELOPE_RUNS,
                                                    default_design_set)
    from ..report.figures import pareto_jobs, render
    from ..report.sections.pareto import render_markdown

    controllers = tuple(dict.fromkeys(args.controller or study.CONTROLLERS))
    own = (args.envelope_runs, args.design_seed, args.duration) != (None, None, None)
    try:
        if own:  # the standalone design set (pareto_design.default_design_set) with these options
            design = default_design_set(DEFAULT_ENVELOPE_RUNS if args.envelope_runs is None else args.envelope_runs,
                                        DEFAULT_DESIGN_SEED if args.design_seed is None else args.design_seed,
                                        duration=DEFAULT_DURATION if args.duration is None else args.duration)
        else:  # the report's: the selection study's design set
            design = study.shared_design_set()
    except (ParameterError, ParameterTypeError) as err:
        raise flag_error({"n_envelope": "--envelope-runs", "seed": "--design-seed"}.get(str(err.field), "--duration"),
                         err) from None
    settings = _settings(args, controllers)
    if args.out is not None:
        out = Path(args.out)
    else:
        out = default_out(settings)
        guard_default_out(out, out / "pareto.json", settings, lambda rec: rec["command"], force=args.force,
                          what="Pareto search")
    try:
        data = study.run_search(args.budget, args.seed, None, controllers, design, threads=args.threads,
                                progress=not args.quiet)
    except (ParameterError, ParameterTypeError) as err:
        flag = _FLAGS.get(str(err.field))
        if flag is None:
            raise
        raise flag_error(flag, err) from None
    data["command"] = settings
    records = study.records_from_data(data)
    try:
        out.mkdir(parents=True, exist_ok=True)
        (out / "pareto.json").write_text(json.dumps(data, indent=1) + "\n", encoding="utf-8")
        (out / "PARETO.md").write_text(render_markdown(records, level=1).replace("](figures/", "](") + "\n",
                                       encoding="utf-8")
        render(pareto_jobs(records), out, workers=1)
    except OSError as err:
        where = f"--out {out}" if args.out is not None else str(out)
        raise UsageError(f"{where}: cannot write: {err.strerror or err}") from None
    for f in records.fronts:
        k = f.knee_point
        print(f"{f.display}: {len(f.points)} front points; knee: nominal {k.nominal_error:.3g} m, envelope "
              f"p{records.percentile:g} {k.envelope_p90:.3g} m ({k.envelope_failures}/{records.n_envelope} failed), "
              f"TV(u)/s {k.activity:.3g} V/s")
    print(f"wrote {out}: pareto.json, PARETO.md, pareto_fronts.png")
    return EXIT_OK


def add_parser(sub) -> None:
    """Add ``pareto`` to the ``hydroservo`` parser's subparsers."""
    from ..experiments.studies.pareto import CONTROLLERS, PARETO_BUDGET, PARETO_SEED
    from ..experiments.tuning import DEFAULT_SPACES
    from ..experiments.tuning.pareto_design import DEFAULT_DESIGN_SEED, DEFAULT_DURATION, DEFAULT_ENVELOPE_RUNS

    p = sub.add_parser(
        "pareto", formatter_class=Formatter,
        help="Pareto fronts of controllers' gains: nominal accuracy, envelope p90, control activity",
        description=(
            "Search each --controller's Pareto front on one design set (the report's: the selection\n"
            "study's design set; with --envelope-runs, --design-seed or --duration the standalone one:\n"
            "three references on the nominal plant and on envelope points) between three\n"
            "objectives: the nominal max |e| over the final window, the 90th percentile of that error\n"
            "over the envelope runs (a run that does not complete, lost tracking included, counts\n"
            "1 m × (2 − t_stop/T)), and the total variation of u per second. A scalarised CMA-ES\n"
            "sweep, the same --budget and --seed for every controller; PID and PIDFF candidates\n"
            "must meet GM ≥ 6 dB and PM ≥ 30° (delay 0 and 1). Writes into DIR: pareto.json\n"
            "(fronts, knees, provenance), PARETO.md (the knee table) and pareto_fronts.png.\n"
            "The report's fronts are package data: python3 -m hydroservo.experiments.studies.pareto --search."
        ),
        epilog=(
            "examples:\n"
            "  hydroservo pareto --controller lofc --controller pidff --budget 113 --out fronts\n"
            "  hydroservo pareto --budget 897 --seed 0      # the report's searches, about 40 min\n"
            "\n"
            "output folder (without --out):\n"
            "  results/pareto-CONTROLLERS-bBUDGET-seedSEED[-envN][-dseedN][-TS], CONTROLLERS joined by '+';\n"
            "  a folder that holds a different search is refused (--force overwrites)."
        ),
    )
    p.add_argument("--controller", action="append", choices=tuple(DEFAULT_SPACES), default=None,
                   help=f"controller to search (repeat for several; default {', '.join(CONTROLLERS)})")
    p.add_argument("--budget", type=int, metavar="N", default=PARETO_BUDGET,
                   help=f"candidate evaluations per controller (default {PARETO_BUDGET}; at least 57: one "
                        "generation of 8 per weight vector, plus the start)")
    p.add_argument("--seed", type=int, metavar="N", default=PARETO_SEED, help="seed of the search (default 0)")
    p.add_argument("--envelope-runs", type=int, metavar="N", default=None,
                   help=f"standalone design set: envelope points per reference (default {DEFAULT_ENVELOPE_RUNS})")
    p.add_argument("--design-seed", type=int, metavar="N", default=None,
                   help=f"standalone design set: seed of its envelope sample (default {DEFAULT_DESIGN_SEED})")
    p.add_argument("--duration", type=float, metavar="S", default=None,
                   help=f"standalone design set: length of every run [s] (default {DEFAULT_DURATION:g}; final "
                        "5 s scored)")
    p.add_argument("--threads", type=int, metavar="N", default=1, help="numba threads per batch (default 1)")
    add_default_out_options(p, "Pareto search")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_pareto)
