"""What the subcommands of the command line share: the program name and exit codes, the help
formatter, the configuration options and loading, flag-worded errors, formatting, and the
guard that keeps a default output path from overwriting a different run.

Every subcommand module (:mod:`.paper`, :mod:`.run`, :mod:`.tune`, :mod:`.sweep`) imports this module and
nothing else of :mod:`hydroservo.cli`; :mod:`.app` imports them all.
"""

from __future__ import annotations

import argparse
import json
import textwrap
from pathlib import Path

from .. import registry
from ..config import TABLES, allowed_keys
from ..errors import ParameterError, ParameterTypeError, UsageError

PROG = "hydroservo"
EXIT_OK, EXIT_FAILED, EXIT_USAGE = 0, 1, 2
#: A KeyboardInterrupt (Ctrl-C): 128 + SIGINT, as a shell reports it.
EXIT_INTERRUPTED = 130
#: stdout's reader went away (``| head``): 128 + SIGPIPE, as a shell reports a tool killed by it.
EXIT_BROKEN_PIPE = 141

# Flags that override [simulation] keys, for error messages about their values.
_FLAG_OF_KEY = {
    "simulation.duration": "--duration",
    "simulation.dt": "--dt",
    "simulation.noise_std": "--noise",
    "simulation.seed": "--seed",
    "simulation.configuration": "--configuration",
    "simulation.delay_samples": "--delay",
    "simulation.plant_model": "--plant-model",
    "simulation.arithmetic": "--arithmetic",
}


class Formatter(argparse.RawDescriptionHelpFormatter):
    """Keep the hand-written line breaks of descriptions and epilogs."""


# --------------------------------------------------------------------------- configuration


def add_config_options(p) -> None:
    """``--config FILE.toml`` and ``--configuration {default,paper}``."""
    p.add_argument("--config", metavar="FILE.toml", default=None,
                   help="TOML configuration file with [plant], [fofa], [lofc], [pid] and [simulation] "
                        "tables (all optional); command-line flags override its [simulation] values")
    p.add_argument("--configuration", choices=registry.CONFIGURATIONS, default=None,
                   help="base gain set of the controllers: 'default' = the project's working values, "
                        "'paper' = exactly the values printed in the paper (overrides "
                        "[simulation] configuration; the file's controller keys still apply; "
                        "default: the file's value, else 'default')")


def load(args):
    """The configuration: the file's (or the defaults), with the command-line overrides."""
    from ..config import Config, load_config

    model = getattr(args, "plant_model", None)  # decides what the [plant] table means: read the file with it
    if args.config:
        cfg = load_config(args.config, plant_model=model)
    else:
        cfg = Config.default() if model is None else Config.from_dict({"simulation": {"plant_model": model}},
                                                                     source="<defaults>")
    changes = {}
    if args.configuration is not None:
        changes["configuration"] = args.configuration
    for key in ("duration", "dt", "noise_std", "seed", "delay_samples", "arithmetic"):
        value = getattr(args, key, None)
        if value is not None:
            changes[key] = value
    if not changes:
        return cfg
    try:
        return cfg.with_simulation(**changes)
    except (ParameterError, ParameterTypeError) as err:
        raise flag_error(_FLAG_OF_KEY.get(str(err.field), str(err.field)), err) from None


def config_keys_text(width: int = 92) -> str:
    """The keys of every config table, from :func:`hydroservo.config.allowed_keys` (the
    declaration that validates them), one block per table, wrapped."""
    lines = []
    for table in TABLES:
        label = f"  [{table}]".ljust(15)
        body = textwrap.wrap(", ".join(allowed_keys(table)), width=width - len(label))
        lines.append(label + body[0])
        lines.extend(" " * len(label) + more for more in body[1:])
    return "\n".join(lines)


# --------------------------------------------------------------------------- errors, formatting


def flag_error(flag: str, err) -> UsageError:
    """A ParameterError about a value given on the command line, worded with the flag."""
    if isinstance(err, ParameterTypeError):
        return UsageError(f"{flag} {err.value!r} has the wrong type: expected {err.allowed}")
    return UsageError(f"{flag} {err.value!r} is not allowed: {err.allowed}")


def fmt(value, unit: str) -> str:
    return "n/a" if value is None else f"{value:.4g} {unit}"


def number_text(value) -> str:
    """A number as a path component: 1e-06 → 1e-06, 0.5 → 0.5, 3 → 3."""
    return f"{value:g}" if isinstance(value, float) else str(value)


# --------------------------------------------------------------------------- output folders


def settings_of(path: Path, read) -> dict | None:
    """The settings recorded in ``path`` by ``read(parsed json)``; None if there is no such file,
    ``{}`` if it cannot be read (an unknown or older run: treated as different)."""
    if not path.is_file():
        return None
    try:
        return read(json.loads(path.read_text(encoding="utf-8"))) or {}
    except (OSError, ValueError, TypeError, KeyError, AttributeError):
        return {}


def add_default_out_options(p, what: str) -> None:
    """``--out`` and ``--force`` of a verb whose default output folder :func:`guard_default_out`
    guards (``what``: "run", "tuning")."""
    p.add_argument("--out", metavar="DIR", default=None,
                   help=f"output directory, written as given (default: a folder under results/ named after "
                        f"the {what}'s settings, see 'output folder' below)")
    p.add_argument("--force", action="store_true",
                   help=f"let the default output folder be overwritten when it holds a different {what}")


def guard_default_out(out: Path, record: Path, settings: dict, read, *, force: bool, what: str) -> None:
    """Refuse to write a run into the default folder ``out`` when it already holds a different
    run: ``record`` (e.g. ``out/metrics.json``) is compared, through ``read``, with ``settings``.

    The default folder names encode the settings that usually distinguish runs; this guard
    catches the rest (two config files with the same stem, flags the name leaves out). An
    explicit ``--out`` is never guarded: the user chose it. ``--force`` overwrites.
    """
    if force or not out.exists():
        return
    settings = json.loads(json.dumps(settings, default=str))  # as it is read back
    old = settings_of(record, read)
    if old is None:
        if out.is_dir() and not any(out.iterdir()):
            return
        old = {}
    if old == settings:
        return  # the same command again: its files are replaced
    if old:
        diff = [k for k in sorted(set(old) | set(settings)) if old.get(k) != settings.get(k)]
        shown = ", ".join(f"{k} {old.get(k)!r} there, {settings.get(k)!r} now" for k in diff[:3])
        shown += f" (+{len(diff) - 3} more)" if len(diff) > 3 else ""
    else:
        shown = "not one written by this command"
    raise UsageError(f"{out} holds a different {what} ({shown}); --out DIR writes elsewhere, --force overwrites it")
