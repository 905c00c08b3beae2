"""Checking a sweep: every key and value of its tables, with errors that name the file, the
line and the key (the format is described in :mod:`hydroservo.experiments.sweep.spec`)."""

from __future__ import annotations

import hashlib
import math
import re
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from ... import _validate as v
from ... import registry
from ...errors import ConfigError, ParameterError, ParameterTypeError
from ...fields import field_specs
from ...signals.references import EXTRA_REFERENCE_NAMES, REFERENCE_NAMES, reference
from ...simulation.settings import RunSettings, check_run_value
from .distributions import Choice, LogUniform, Normal, Scale, Uniform

__all__ = ["SIMULATION_FACTORS", "SweepErrors", "check_sweep", "is_csv_case", "csv_path"]

#: ``simulation.*`` keys a sweep may vary, with what each allows. ``dt``, ``substeps`` and
#: ``disturbance`` split runs into separate batches; ``x0_offset`` is y(0) − x_d(0) [m] (the
#: plant starts at rest, at the reference's position plus this offset).
SIMULATION_FACTORS = {
    "dt": "a sampling period > 0 [s] that divides the duration",
    "noise_std": "a number >= 0 [m]",
    "pressure_noise_std": "a number >= 0 [Pa]",
    "delay_samples": "0 or 1",
    "x0_offset": "a real number [m], |offset| < 10 m",
    "disturbance": "'paper' or 'none'",
    "substeps": "an integer >= 1",
}
#: Factors that only lists (a grid, or ``{ values = [...] }``) may give.
_DISCRETE = ("dt", "delay_samples", "disturbance", "substeps")
_SWEEP_KEYS = ("name", "cases", "controllers", "duration", "dt", "seeds", "seed", "configuration", "plant_model", "chunk",
               "steady_window", "size_to_plant", "arithmetic")
_TABLES = ("sweep", "grid", "random")
_DIST_KEYS = ("uniform", "log_uniform", "normal", "scale", "values")


# --------------------------------------------------------------------------- validation


class SweepErrors:
    """Builds the ConfigError of a sweep: ``SOURCE:LINE: key: problem; allowed: ...``."""

    def __init__(self, text: str, source: str):
        self.lines = text.splitlines() if text else []
        self.source = source

    def line_of(self, table: str | None, key: str | None) -> int | None:
        """The line of ``key`` in ``[table]`` (the table header if the key is not found)."""
        current, header = None, None
        for i, raw in enumerate(self.lines, start=1):
            s = raw.strip()
            m = re.match(r"^\[\s*([^\]]+?)\s*\]", s)
            if m:
                current = m.group(1).strip("\"'")
                if current == table:
                    header = i
                continue
            if key is not None and current == table:
                m = re.match(r"""^(?:"([^"]*)"|'([^']*)'|([A-Za-z0-9_.-]+))\s*=""", s)
                if m and key in (m.group(1), m.group(2), m.group(3)):
                    return i
        if key is not None:  # anywhere in the file (e.g. a dotted key outside its table)
            for i, raw in enumerate(self.lines, start=1):
                if key in raw:
                    return i
        return header

    def __call__(self, table: str | None, key: str | None, problem: str, allowed: str | None = None) -> ConfigError:
        line = self.line_of(table, key)
        where = f"{self.source}:{line}" if line else self.source
        if key and ("." in key or table is None):
            name = key  # a factor's dotted key, or a top-level name
        else:
            name = f"{table}.{key}" if key else f"[{table}]" if table else ""
        msg = f"{where}: " + (f"{name}: " if name else "") + problem + (f"; allowed: {allowed}" if allowed else "")
        err = ConfigError(msg)
        err.source, err.key, err.line = self.source, name, line
        return err


def plant_class(model: str):
    """The parameter class of a registered plant model (the sweep's ``plant_model``)."""
    return registry.plant_entry(model).cls


def _factor_tables(plant_model: str = "ideal_valve") -> dict:
    """{table: {field: FieldSpec or None}} of the keys a sweep may vary (``plant.*``: the fields
    of its plant model, e.g. ``plant.tau_v`` of ``servo_valve``)."""
    out = {"plant": field_specs(plant_class(plant_model))}
    for name, entry in registry.controllers().items():
        out[name] = field_specs(entry.cls)
    out["simulation"] = dict.fromkeys(SIMULATION_FACTORS)
    return out


def _check_key(key, where: str, err: SweepErrors, plant_model: str = "ideal_valve") -> tuple[str, str]:
    tables = _factor_tables(plant_model)
    if not isinstance(key, str) or "." not in key:
        raise err(where, str(key), "not a factor key",
                  "a dotted key TABLE.FIELD with TABLE one of " + ", ".join(tables))
    table, name = key.split(".", 1)
    if table not in tables:
        raise err(where, key, f"unknown table {table!r}", "one of " + ", ".join(tables))
    if name not in tables[table]:
        raise err(where, key, "unknown key", f"{table}.* keys: " + ", ".join(tables[table]))
    return table, name


def _check_value(sweep_like, key: str, value, where: str, err: SweepErrors, configuration: str, durations):
    """``value`` as the run would use it (validated as the library would), else a ConfigError."""
    table, name = key.split(".", 1)
    try:
        if table == "plant":
            return getattr(plant_class(sweep_like.plant_model)().replace(**{name: value}), name)
        if table == "simulation":
            return _check_sim(name, value, durations)
        return getattr(registry.controller_entry(table).make(configuration, **{name: value}), name)
    except (ParameterError, ParameterTypeError) as e:
        raise err(where, key, f"{_plain(value)!r} is not allowed", str(e.allowed)) from None
    except (TypeError, ValueError) as e:
        raise err(where, key, f"{_plain(value)!r} is not allowed", str(e)) from None


def _check_sim(name: str, value, durations):
    """A ``simulation.*`` factor value, checked by its RunSettings field, plus what a sweep adds:
    dt must divide every case's duration, and |x0_offset| must stay below the position limit."""
    out = check_run_value(name, value, f"simulation.{name}")
    if name == "dt":
        for d in sorted(durations):
            if round(d / out) < 1 or abs(round(d / out) * out - d) > 1e-9 * max(d, 1.0):
                raise ParameterError("simulation.dt", value, f"a sampling period that divides the duration {d:g} s "
                                     f"(the duration must be a whole multiple of dt)")
    if name == "x0_offset" and abs(out) >= RunSettings.position_limit:
        raise ParameterError("simulation.x0_offset", value, SIMULATION_FACTORS["x0_offset"])
    return out


def _plain(value):
    if isinstance(value, list):
        return tuple(_plain(x) for x in value)
    return value


def _pair(value, what: str, where: str, key: str, err: SweepErrors) -> tuple[float, float]:
    if not isinstance(value, (list, tuple)) or len(value) != 2 or not all(
            isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for x in value):
        raise err(where, key, f"{what} = {_plain(value)!r} is not allowed", f"{what} = [low, high], two finite numbers")
    return float(value[0]), float(value[1])


def _distribution(key: str, spec, err: SweepErrors):
    """A distribution object from its inline table, checking its own numbers."""
    if isinstance(spec, (Uniform, LogUniform, Normal, Scale, Choice)):
        return spec
    if not isinstance(spec, Mapping):
        raise err("random", key, f"{_plain(spec)!r} is not a distribution",
                  "an inline table { uniform = [lo, hi] }, { log_uniform = [lo, hi] }, "
                  "{ normal = [mean, std], bounds = [lo, hi] }, { scale = [lo, hi], log = false }, "
                  "or { values = [...] }")
    kinds = [k for k in spec if k in _DIST_KEYS]
    extra = [k for k in spec if k not in (*_DIST_KEYS, "log", "bounds")]
    if len(kinds) != 1 or extra:
        bad = extra[0] if extra else ", ".join(kinds) or "none"
        raise err("random", key, f"distribution keys {bad!r} not understood",
                  "exactly one of " + ", ".join(_DIST_KEYS) + " (plus log = true with uniform or scale, "
                  "bounds = [lo, hi] with normal)")
    kind = kinds[0]
    log = spec.get("log", False)
    if not isinstance(log, bool) or ("log" in spec and kind not in ("uniform", "scale")):
        raise err("random", key, f"log = {log!r} is not allowed", "log = true or false, with uniform or scale only")
    if "bounds" in spec and kind != "normal":
        raise err("random", key, "bounds apply to normal only", "bounds = [lo, hi] with normal = [mean, std]")
    if kind == "values":
        vals = spec["values"]
        if not isinstance(vals, (list, tuple)) or len(vals) == 0:
            raise err("random", key, f"values = {_plain(vals)!r} is not allowed", "a non-empty list")
        return Choice(tuple(_plain(x) for x in vals))
    if kind == "normal":
        mean, std = _pair(spec["normal"], "normal", "random", key, err)
        if std <= 0:
            raise err("random", key, f"normal std = {std!r} is not allowed", "a standard deviation > 0")
        if "bounds" not in spec:
            raise err("random", key, "a normal distribution needs bounds", "normal = [mean, std], bounds = [lo, hi]")
        lo, hi = _pair(spec["bounds"], "bounds", "random", key, err)
        if lo >= hi:
            raise err("random", key, f"bounds low {lo!r} >= high {hi!r}", "low < high")
        return Normal(mean, std, lo, hi)
    lo, hi = _pair(spec[kind], kind, "random", key, err)
    if lo > hi:
        raise err("random", key, f"low {lo!r} > high {hi!r}", "low <= high")
    if (kind == "log_uniform" or log) and lo <= 0:
        raise err("random", key, f"log-uniform low {lo!r} <= 0", "0 < low <= high")
    if kind == "scale" and lo < 0:
        raise err("random", key, f"scale low {lo!r} < 0", "factors >= 0")
    if kind == "uniform":
        return LogUniform(lo, hi) if log else Uniform(lo, hi)
    if kind == "log_uniform":
        return LogUniform(lo, hi)
    return Scale(lo, hi, bool(log))


def is_csv_case(case) -> bool:
    """Whether a sweep case names a CSV file of (t, x) samples rather than a named reference."""
    return isinstance(case, str) and case.lower().endswith(".csv")


def csv_path(case: str, source: str) -> Path:
    """The file of a CSV case: as written if absolute, else relative to the sweep file's folder
    (to the working directory for a sweep given as text or built in Python)."""
    path = Path(case)
    if path.is_absolute():
        return path
    where = Path(source)
    return (where.parent if where.suffix.lower() == ".toml" else Path.cwd()) / path


def _csv_references(cases, source: str, err: SweepErrors) -> dict:
    """Each CSV case read (``SampledReference.from_csv``, its defaults), with the SHA-256 of its
    bytes: case -> (reference, digest)."""
    from ...signals.sampled import SampledReference

    out = {}
    for case in cases:
        if not is_csv_case(case):
            continue
        path = csv_path(case, source)
        try:
            data = path.read_bytes()
            out[case] = (SampledReference.from_csv(path), hashlib.sha256(data).hexdigest())
        except OSError as e:
            raise err("sweep", "cases", f"cannot read the reference file {case!r} ({path}): {e.strerror or e}",
                      "a named reference or a readable CSV file with a t, x header") from None
        except (ParameterError, ParameterTypeError) as e:
            raise err("sweep", "cases", f"reference file {case!r}: {e}",
                      "a CSV file with a t, x header (docs: README, \"Reference CSV files\")") from None
    return out


def check_sweep(s, err: SweepErrors) -> dict:
    """Every field of a Sweep checked; returns the normalised values (and ``csv_references``,
    each CSV case read: case -> (reference, SHA-256)). Raises ConfigError."""
    out: dict[str, Any] = {}
    if not isinstance(s.name, str) or not s.name.strip():
        raise err("sweep", "name", f"{s.name!r} is not allowed", "a non-empty string")
    cases = REFERENCE_NAMES + EXTRA_REFERENCE_NAMES  # the paper's three and the project's multisine
    for key, allowed_names in (("cases", cases), ("controllers", tuple(registry.controllers()))):
        vals = getattr(s, key)
        allowed = ", ".join(allowed_names) + (" or a CSV file of (t, x) samples, 'path.csv'" if key == "cases" else "")
        if isinstance(vals, str) or not isinstance(vals, (list, tuple)) or not vals:
            raise err("sweep", key, f"{_plain(vals)!r} is not allowed", "a non-empty list of " + allowed)
        for x in vals:
            if x not in allowed_names and not (key == "cases" and is_csv_case(x)):
                what = "case" if key == "cases" else "controller"
                raise err("sweep", key, f"unknown {what} {x!r}", allowed)
        if len(set(vals)) != len(vals):
            raise err("sweep", key, f"{_plain(vals)!r} names one twice", "each name once")
        out[key] = tuple(vals)
    if not isinstance(s.size_to_plant, bool):
        raise err("sweep", "size_to_plant", f"{s.size_to_plant!r} is not allowed", "true or false")
    try:
        out["arithmetic"] = check_run_value("arithmetic", s.arithmetic)
    except (ParameterError, ParameterTypeError) as e:
        raise err("sweep", "arithmetic", f"{s.arithmetic!r} is not allowed", e.allowed) from None
    out["csv_references"] = _csv_references(out["cases"], s.source, err)
    if s.configuration not in registry.CONFIGURATIONS:
        raise err("sweep", "configuration", f"{s.configuration!r} is not allowed", "'default' or 'paper'")
    if not isinstance(s.plant_model, str) or s.plant_model not in registry.plants():
        raise err("sweep", "plant_model", f"{s.plant_model!r} is not allowed",
                  "a registered plant model: " + ", ".join(registry.plants()))
    try:
        dt = v.positive("dt", s.dt)
    except (ParameterError, ParameterTypeError) as e:
        raise err("sweep", "dt", f"{s.dt!r} is not allowed", e.allowed) from None
    out["dt"] = dt
    if s.duration is not None:
        try:
            out["duration"] = float(v.positive("duration", s.duration))
        except (ParameterError, ParameterTypeError) as e:
            raise err("sweep", "duration", f"{s.duration!r} is not allowed", e.allowed) from None
    durations = {out.get("duration") or float(out["csv_references"][c][0].default_duration if is_csv_case(c)
                                              else reference(c).default_duration) for c in out["cases"]}
    if "simulation.dt" not in s.grid and "simulation.dt" not in s.random:
        for d in durations:
            if round(d / dt) < 1 or abs(round(d / dt) * dt - d) > 1e-9 * max(d, 1.0):
                raise err("sweep", "dt", f"{dt!r} does not divide the duration {d!r} s",
                          "a dt with duration a whole multiple of it")
    for key, lo in (("seeds", 1), ("seed", 0), ("n", 1)):
        value = getattr(s, key)
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < lo:
            table = "random" if key == "n" else "sweep"
            raise err(table, key, f"{key} = {value!r} is not allowed", f"an integer >= {lo}")
        out[key] = int(value)
    if s.chunk is not None:
        if isinstance(s.chunk, bool) or not isinstance(s.chunk, (int, np.integer)) or s.chunk < 1:
            raise err("sweep", "chunk", f"{s.chunk!r} is not allowed", "an integer >= 1 (runs per unit of work)")
        out["chunk"] = int(s.chunk)
    try:
        out["steady_window"] = v.positive("steady_window", s.steady_window)
    except (ParameterError, ParameterTypeError) as e:
        raise err("sweep", "steady_window", f"{s.steady_window!r} is not allowed", e.allowed) from None

    grid = {}
    for key, vals in dict(s.grid).items():
        _check_key(key, "grid", err, s.plant_model)
        if isinstance(vals, (str, Mapping)) or not isinstance(vals, (list, tuple, np.ndarray)) or len(vals) == 0:
            raise err("grid", key, f"{_plain(vals)!r} is not allowed", "a non-empty list of values")
        grid[key] = tuple(_check_value(s, key, x, "grid", err, s.configuration, durations) for x in vals)
    random = {}
    for key, spec in dict(s.random).items():
        table, name = _check_key(key, "random", err, s.plant_model)
        if key in grid:
            raise err("random", key, "is both a grid key and a random key", "each factor in one table")
        dist = _distribution(key, spec, err)
        if table == "simulation" and name in _DISCRETE and not isinstance(dist, Choice):
            raise err("random", key, "needs a list", "{ values = [...] } (this setting splits runs into batches)")
        nominal = s.nominal(key) if table != "simulation" else None
        if isinstance(nominal, tuple) and not isinstance(dist, (Scale, Choice)):
            raise err("random", key, f"{type(dist).__name__.lower()} draws one number but the field holds "
                      f"{len(nominal)}", "scale = [lo, hi] (each element times one factor) or values = [...]")
        if isinstance(dist, Scale) and table == "simulation":
            raise err("random", key, "scale needs a nominal value", "uniform, log_uniform, normal or values")
        for x in dist.bounds(nominal):
            _check_value(s, key, x, "random", err, s.configuration, durations)
        random[key] = dist
    out["grid"], out["random"] = grid, random
    if not random:
        out["n"] = 1
    return out
