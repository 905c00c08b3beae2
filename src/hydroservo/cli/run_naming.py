"""What ``hydroservo run`` names and prints: its default folder, the settings its outputs
depend on, and its summary lines."""

from __future__ import annotations

import dataclasses
from pathlib import Path

from .common import fmt, number_text

__all__ = ["configuration_text", "simulation_changes", "default_out", "run_record_settings", "print_summary"]


def configuration_text(cfg, config_file) -> str:
    """How the run was configured, for the summary: the gain set, the file, if any, and whether
    the controllers were designed for its plant (``for_plant``) or another (its ``[nominal]``)."""
    if config_file is None:
        return f"{cfg.configuration} configuration"
    if not cfg.design.for_plant:
        return f"{cfg.configuration} configuration + {config_file}"
    target = "its plant" if cfg.nominal == cfg.plant else "its [nominal] plant"
    return f"{config_file}, the controllers designed for {target}"


def simulation_changes(sim) -> list[tuple[str, object]]:
    """The [simulation] settings of a run that differ from the defaults, as (field, value)."""
    try:
        base = type(sim)()
    except TypeError:  # pragma: no cover - a settings class without defaults
        return []
    return [(f.name, getattr(sim, f.name)) for f in dataclasses.fields(sim)
            if f.name != "configuration" and getattr(sim, f.name) != getattr(base, f.name)]


# How each changed [simulation] setting appears in a default folder name (in this order).
_NAME_PARTS = (("plant_model", "{}"), ("delay_samples", "delay{}"), ("disturbance", "dist-{}"),
               ("substeps", "sub{}"), ("dt", "dt{}"), ("duration", "T{}"), ("noise_std", "noise{}"),
               ("pressure_noise_std", "pnoise{}"), ("x0_offset", "x0{}"), ("position_limit", "lim{}"),
               ("steady_window", "win{}"), ("arithmetic", "{}"))


def default_out(case: str, controller: str, cfg, config_file, reference_csv=None, smoothing=None,
                time_unit="s", decimate: int = 1, metrics_only: bool = False, size_to_plant: bool = False) -> Path:
    """``results/run-CASE-CONTROLLER-CONFIGURATION[-CONFIGSTEM][-sized][-SETTINGS]``: runs that differ
    in what they simulate do not share a folder.

    CASE is ``csv-STEM`` for a reference CSV (then ``-smoothS`` and ``-ms`` if given); ``sized``
    for a named case sized to the plant (``--size-to-plant``); SETTINGS
    are the [simulation] values that differ from the defaults, from the file or the flags, in
    the order plant model, ``delayN``, ``dist-NAME``, ``subN``, ``dtS``, ``TS`` (duration),
    ``noiseS``, ``pnoiseS``, ``x0S``, ``limS``, ``winS``, ``fast`` (the arithmetic) and, with any
    noise, ``seedN``; ``everyN`` for ``--decimate N`` and
    ``metrics`` for ``--metrics-only``: e.g.
    ``results/run-sine2-fofa-paper-noise1e-06-seed3``, ``results/run-csv-log-pid-default-my``.
    """
    if reference_csv is not None:
        case = f"csv-{Path(reference_csv).stem}"
    parts = [f"run-{case}", controller, cfg.configuration]
    if config_file is not None:
        parts.append(Path(config_file).stem)
    if size_to_plant and reference_csv is None:
        parts.append("sized")
    if reference_csv is not None and smoothing is not None:
        parts.append(f"smooth{number_text(smoothing)}")
    if reference_csv is not None and time_unit not in (None, "s"):
        parts.append(time_unit)
    changed = dict(simulation_changes(cfg.simulation))
    parts += [pattern.format(number_text(changed[key])) for key, pattern in _NAME_PARTS if key in changed]
    if getattr(cfg.simulation, "noise_std", 0) or getattr(cfg.simulation, "pressure_noise_std", 0):
        parts.append(f"seed{getattr(cfg.simulation, 'seed', None)}")
    if decimate > 1:
        parts.append(f"every{decimate}")
    if metrics_only:
        parts.append("metrics")
    return Path("results") / "-".join(str(p) for p in parts)


def run_record_settings(args, cfg, case) -> dict:
    """What a run's outputs depend on: compared by the default-folder guard, kept in metrics.json."""
    def resolved(path):
        return None if path is None else str(Path(path).resolve())

    sim = dataclasses.asdict(cfg.simulation)
    if not (sim.get("noise_std") or sim.get("pressure_noise_std")):
        sim["seed"] = None  # without noise the seed changes nothing
    sized = bool(getattr(args, "size_to_plant", False)) and args.reference_csv is None
    return {"case": case, "controller": args.controller, "config_file": resolved(args.config), "size_to_plant": sized,
            "reference_csv": resolved(args.reference_csv), "smoothing": args.smoothing,
            "time_unit": args.time_unit if args.reference_csv is not None else None,
            "decimate": args.decimate, "metrics_only": args.metrics_only,
            **{f"simulation.{key}": value for key, value in sim.items()}}


def print_summary(info: dict, summary, verdict, ctrl, cfg, args, case, rows: int | None) -> None:
    """The run's summary lines; ``info`` its provenance (SimulationResult.info()), ``rows`` the
    rows of its series (None: a metrics-only run), ``verdict`` its warnings (None: not checked)."""
    name = getattr(ctrl, "name", args.controller)
    print(f"{name} on {case} ({configuration_text(cfg, args.config)}, noise {info['noise_std']:g} m, "
          f"seed {info['seed']}): {info['status']}, {info['t_stop']:g} of {info['duration']:g} s "
          f"at dt = {info['dt']:g} s")
    print(f"  max |e|         {fmt(summary.get('max_abs_error'), 'm')}")
    window = min(summary.get("steady_window", 5.0), info["t_stop"])
    print(f"  steady max |e|  {fmt(summary.get('steady_max_abs_error'), 'm')} (last {window:g} s)")
    print(f"  rms e           {fmt(summary.get('rms_error'), 'm')}")
    print(f"  max |u|         {fmt(summary.get('max_abs_u'), 'V')}")
    if rows is None:
        print("  series          none kept (--metrics-only)")
    elif info["log_every"] > 1:
        print(f"  series          every {info['log_every']}th sample kept ({rows} rows)")
    if verdict is None:
        print("  warnings        not checked: they read the series, which --metrics-only does not keep")
    elif verdict:
        print(f"  warnings        {len(verdict)}")
        for w in verdict:
            print(f"    {w}")
    else:
        print("  warnings        none")
