"""Configuration files: a TOML file read into validated plant, controller and run settings.

Every table is optional; a missing key keeps its default::

    [plant]            # any PlantParams field: m, A, Vt, beta_e, Ct, kt, Ps, B, u_max
    B = 80.0

    [fofa]             # any FOFA field (k1, k2, c1, c2, gamma, L, beta1, beta2, eps, lam, v,
    gamma = [8e-4, 1e4, 1e3]   # theta0, theta_min, theta_max, allow_nonpositive_theta1,
                               # discretisation)
    [lofc]             # any LOFC field
    [pid]              # any PID field: kp, ki, kd, tau_d

    [nominal]          # the plant the controllers are designed for (keys of [plant]; missing
    m = 400.0          # keys keep [plant]'s); with [design], see hydroservo.design
    [design]           # tolerance (of Ω_θ, in (0, 1)), for_plant (implied by either table,
                       # and by [plant] in the default configuration)
    tolerance = 0.3

    [simulation]       # dt, duration, noise_std, pressure_noise_std, seed, substeps,
    configuration = "default"  # "default" | "paper": the controllers' base gain sets
    disturbance = "paper"      # "paper" (d = 2 sin t) | "none"

The allowed keys are the fields of the dataclasses, so they cannot drift from the code. An
unknown table or key, or a bad value, raises :class:`~hydroservo.errors.ConfigError` naming
the file, the ``table.key``, the value and what is allowed. TOML arrays become tuples.

Each controller is its configuration's base (``"paper"``: ``X.paper_literal()``,
``"default"``: ``X()``), or with a design ``X.for_plant(nominal, tolerance)``, with the file's
keys applied by ``.replace(**overrides)``. A file with a ``[plant]`` table designs the controllers
for it in the default configuration (``[design] for_plant = false`` keeps the class defaults);
``[nominal]`` names another plant to design for, ``[design] tolerance`` sets Ω_θ.
"""

from __future__ import annotations

import difflib
import inspect
import sys
from dataclasses import dataclass, field, fields, replace
from typing import Any, Mapping

from . import _validate as v
from . import registry
from .fields import field_specs, param, paramset
from .registry import CONFIGURATIONS, DEFAULT_CONFIGURATION
from .simulation.settings import DISTURBANCES, RunSettings
from .simulation.single import simulate
from .errors import ConfigError, ParameterError, ParameterTypeError
from .plants.cylinder import PlantParams
from .design import DesignSettings, build_controllers, design_by_plant, implied_for_plant

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on Python 3.10 only
    import tomli as tomllib

__all__ = ["Config", "SimulationSettings", "load_config", "TABLES", "DISTURBANCES"]


@paramset
class SimulationSettings(RunSettings):
    """The ``[simulation]`` table: the run settings of :class:`~hydroservo.RunSettings` (one
    declaration: dt, duration, substeps, delay_samples, noise_std, pressure_noise_std,
    x0_offset, position_limit, steady_window, disturbance, arithmetic), plus which gain set the
    controllers start from, the noise seed and the plant model the ``[plant]`` table builds."""

    configuration: str = param(DEFAULT_CONFIGURATION, "choice", choices=CONFIGURATIONS, packed=False,
                               doc="Base gain set of the controllers: 'default' (the project's) or 'paper' "
                                   "(the printed values).")
    seed: int = param(0, "integer", optional=True, packed=False,
                      doc="Seed of the measurement noise (None only from Python: TOML has no null).")
    plant_model: str = param("ideal_valve", "text", packed=False,
                             doc="The registered plant model of the [plant] table: 'ideal_valve' (the paper's) "
                                 "or another registered one, e.g. 'servo_valve' (adds tau_v).")

    def _check(self) -> None:
        super()._check()
        models = tuple(registry.plants())
        if self.plant_model not in models:  # the registry's models, not only the declared default
            raise ParameterError("SimulationSettings.plant_model", self.plant_model,
                                 f"one of {', '.join(repr(m) for m in models)}")

    def simulate_kwargs(self) -> dict:
        """Keyword arguments for :func:`hydroservo.simulate` (and ``run_scenario``): every field of
        :class:`~hydroservo.RunSettings` that ``simulate`` takes, read from the two declarations,
        and the seed. ``x0_offset`` is not one (``simulate`` takes the whole initial state ``x0``):
        a table that sets it is refused here, since its offset would be lost; an
        :class:`~hydroservo.Scenario` with :meth:`run_settings` applies it."""
        if self.x0_offset != 0.0:
            raise ConfigError(f"[simulation] x0_offset = {self.x0_offset!r} is not a keyword of hs.simulate, which "
                              "takes the initial state x0: run hs.Scenario(..., settings=cfg.simulation.run_settings()), "
                              "which starts the plant that far from the reference's start")
        taken = inspect.signature(simulate).parameters
        kwargs = {name: getattr(self, name) for name in field_specs(RunSettings) if name in taken}
        return {**kwargs, "disturbance": self.disturbance_arg, "seed": self.seed}

    def run_settings(self) -> RunSettings:
        """The :class:`~hydroservo.RunSettings` part of this table."""
        return RunSettings(**{name: getattr(self, name) for name in field_specs(RunSettings)})


class _Tables(Mapping):
    """The tables of a configuration file and the dataclass whose fields are each table's keys:
    ``[plant]`` and ``[nominal]`` (any registered plant model's fields), ``[design]``, one table per
    registered controller (read from the registry each time, so a newly registered controller has
    its table), and ``[simulation]``."""

    def _items(self) -> dict:
        plant = registry.plant_entry("ideal_valve").cls
        return {"plant": plant, "nominal": plant, "design": DesignSettings,
                **{name: e.cls for name, e in registry.controllers().items()},
                "simulation": SimulationSettings}

    def __getitem__(self, key):
        return self._items()[key]

    def __iter__(self):
        return iter(self._items())

    def __len__(self) -> int:
        return len(self._items())


#: The tables of a configuration file (a live view of the registry).
TABLES = _Tables()


def _error_prefixes() -> dict:
    """Prefix of the field names in the dataclasses' error messages → table name."""
    out = {cls.__name__: table for table, cls in TABLES.items() if table != "nominal"}
    out.update({e.cls.__name__: "plant" for e in registry.plants().values()})
    return out


def allowed_keys(table: str) -> tuple[str, ...]:
    """The keys allowed in ``[table]``: the fields of its dataclass, in declaration order
    (for ``[plant]``: the fields of every registered plant model, the paper's first)."""
    if table in ("plant", "nominal"):
        keys: list[str] = []
        for e in registry.plants().values():
            keys += [f.name for f in fields(e.cls) if f.name not in keys]
        return tuple(keys)
    return tuple(f.name for f in fields(TABLES[table]))


def _closest(word: str, candidates) -> str | None:
    """The candidate closest to ``word`` (case-insensitive, difflib), or None."""
    by_lower = {c.lower(): c for c in candidates}
    match = difflib.get_close_matches(word.lower(), list(by_lower), n=1, cutoff=0.6)
    return by_lower[match[0]] if match else None


def _suggest(word: str, candidates) -> str:
    """`` (did you mean 'x'?)`` for the closest candidate, or an empty string."""
    close = _closest(word, candidates)
    return f" (did you mean {close!r}?)" if close else ""


def _plain(value):
    """TOML arrays (lists) → tuples, recursively."""
    if isinstance(value, list):
        return tuple(_plain(x) for x in value)
    return value


def _config_error(source: str, key: str, message: str) -> ConfigError:
    err = ConfigError(f"{source}: {message}")
    err.source = source
    err.key = key
    return err


def _wrap(source: str, table: str, err: Exception) -> ConfigError:
    """A ParameterError/ParameterTypeError of a dataclass, re-worded with the config key path."""
    if isinstance(err, (ParameterError, ParameterTypeError)):
        name = str(err.field)
        head, dot, rest = name.partition(".")
        prefixes = _error_prefixes()
        if dot and head in prefixes:
            name = f"{table if table == 'nominal' else prefixes[head]}.{rest}"
        elif not name.startswith(f"{table}."):
            name = f"{table}.{name}"
        verb = "has the wrong type: expected" if isinstance(err, ParameterTypeError) else "is not allowed:"
        return _config_error(source, name, f"{name} = {err.value!r} {verb} {err.allowed}")
    return _config_error(source, table, f"[{table}]: {err}")


def _check_table(source: str, table: str, values) -> dict:
    """Check one table's keys and value kinds; returns its overrides with arrays as tuples."""
    if not isinstance(values, Mapping):
        raise _config_error(source, table, f"{table} = {values!r} must be a table [{table}]")
    keys = allowed_keys(table)
    out = {}
    for key, value in values.items():
        if key not in keys:
            raise _config_error(
                source, f"{table}.{key}",
                f"unknown key {table}.{key} = {_plain(value)!r}; allowed keys in [{table}]: "
                f"{', '.join(keys)}{_suggest(key, keys)}",
            )
        if isinstance(value, Mapping):
            raise _config_error(source, f"{table}.{key}",
                                f"{table}.{key} = {dict(value)!r} is not allowed: a value, not a table")
        out[key] = _plain(value)
    return out


def _build(source: str, table: str, make):
    """Call ``make()``; a dataclass's validation error becomes a ConfigError for ``[table]``."""
    try:
        return make()
    except (ParameterError, ParameterTypeError, TypeError, ValueError) as err:
        # TypeError/ValueError: e.g. an unhashable value given to a string field.
        raise _wrap(source, table, err) from None


def _controllers(configuration: str, overrides: Mapping, source: str, design=None, nominal=None) -> dict:
    """Every registered controller: its base (configuration, or for_plant with a design) with its
    table's overrides applied (:func:`hydroservo.design.build_controllers`)."""
    return build_controllers(configuration, overrides, lambda table, make: _build(source, table, make), design,
                             nominal)


def _plant(model: str, values: Mapping, source: str, table: str = "plant", base=None):
    """The ``[plant]`` table (or ``[nominal]``, applied on ``base``) built as the plant model ``model``."""
    cls = registry.plant_entry(model).cls
    own = {f.name for f in fields(cls)}
    for key in values:
        if key not in own:
            homes = [name for name, e in registry.plants().items() if key in {f.name for f in fields(e.cls)}]
            raise _config_error(source, f"{table}.{key}",
                                f"{table}.{key} is a parameter of the plant model {homes[0]!r}, not of {model!r}: "
                                f"set [simulation] plant_model = {homes[0]!r}")
    return _build(source, table, lambda: cls(**values) if base is None else base.replace(**values))


def _overrides(tables: Mapping) -> dict:
    """Every registered controller's table of ``tables`` (empty where the file has none)."""
    return {name: tables.get(name, {}) for name in registry.controllers()}


@dataclass(frozen=True)
class Config:
    """A validated configuration: the plant, the three controllers and the run settings.

    Build one with :func:`load_config` or :meth:`Config.default`, or :meth:`Config.from_dict`.

    Attributes
    ----------
    plant : PlantParams
    controllers : Mapping
        Every registered controller by name (``cfg.fofa``, ``cfg.controllers["pid"]``): the base
        of ``simulation.configuration`` with ``overrides`` applied. With a design, each is
        designed when first asked for (:class:`~hydroservo.design.DesignedControllers`).
    simulation : SimulationSettings
    nominal : PlantParams
        The plant the controllers are designed for: ``[nominal]`` applied on ``[plant]`` (the
        plant itself without a ``[nominal]`` table). Used only when ``design.for_plant``.
    design : DesignSettings
        The ``[design]`` table; ``design.for_plant``: the controllers were built by ``for_plant(nominal,
        design.tolerance)`` (which tables imply it: :func:`~hydroservo.design.implied_for_plant`).
    tables : Mapping
        The file's tables as given, validated (TOML arrays as tuples), against the defaults above.
    source : str
        Where the configuration came from (a file path, or ``"<defaults>"``).
    """

    plant: PlantParams = field(default_factory=PlantParams)
    controllers: Mapping = field(default_factory=lambda: _controllers("default", {}, "<defaults>"))
    simulation: SimulationSettings = field(default_factory=SimulationSettings)
    source: str = "<defaults>"
    nominal: PlantParams = field(default_factory=PlantParams)
    design: DesignSettings = field(default_factory=DesignSettings)
    tables: Mapping = field(default_factory=dict)

    def __getattr__(self, name: str):
        # cfg.fofa, cfg.lofc, cfg.pid, ...: the registered controllers by name
        controllers = self.__dict__.get("controllers", {})
        if name in controllers:
            return controllers[name]
        raise AttributeError(f"{type(self).__name__!s} has no attribute {name!r}")

    @classmethod
    def default(cls) -> "Config":
        """The project defaults: ``PlantParams()``, ``FOFA()``, ``LOFC()``, ``PID()``."""
        return cls.from_dict({}, source="<defaults>")

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], source: str = "<config>") -> "Config":
        """Validate a parsed TOML document (a dict of tables); errors name ``source``."""
        source = str(source)
        if not isinstance(data, Mapping):
            raise _config_error(source, "", f"expected a table of tables, got {data!r}")
        tables = {}
        for name, values in data.items():
            if name not in TABLES:
                if not isinstance(values, Mapping):
                    homes = [t for t in TABLES if name in allowed_keys(t)]
                    hint = f" (did you mean to put it under [{homes[0]}]?)" if homes else ""
                    raise _config_error(
                        source, name,
                        f"top-level key {name} = {_plain(values)!r} is not allowed: keys belong in one of "
                        f"the tables {', '.join(f'[{t}]' for t in TABLES)}{hint}",
                    )
                close = _closest(name, TABLES)
                raise _config_error(
                    source, name,
                    f"unknown table [{name}]; allowed tables: {', '.join(f'[{t}]' for t in TABLES)}"
                    + (f" (did you mean [{close}]?)" if close else ""),
                )
            tables[name] = _check_table(source, name, values)

        simulation = _build(source, "simulation", lambda: SimulationSettings(**tables.get("simulation", {})))
        plant = _plant(simulation.plant_model, tables.get("plant", {}), source)
        nominal = _plant(simulation.plant_model, tables.get("nominal", {}), source, "nominal", plant)
        implied = {"for_plant": implied_for_plant(tables, simulation.configuration)}
        design = _build(source, "design", lambda: DesignSettings(**{**implied, **tables.get("design", {})}))
        controllers = _controllers(simulation.configuration, _overrides(tables), source, design, nominal)
        return cls(plant=plant, controllers=controllers, simulation=simulation, source=source, nominal=nominal,
                   design=design, tables=tables)

    @property
    def overrides(self) -> dict:
        """The controller tables as given (``{"fofa": {...}, "lofc": {...}, "pid": {...}}``), which
        :meth:`with_simulation` applies again on another base."""
        return _overrides(self.tables)

    @property
    def configuration(self) -> str:
        """The controllers' base gain set, ``"default"`` or ``"paper"``."""
        return self.simulation.configuration

    def controller(self, name: str):
        """The controller called ``name`` (``"fofa"``, ``"lofc"``, ``"pid"``, ..., any case)."""
        key = name.lower() if isinstance(name, str) else name
        if key not in self.controllers:
            raise ParameterError("controller", name, f"one of {', '.join(self.controllers)}")
        return self.controllers[key]

    def with_simulation(self, **changes) -> "Config":
        """A copy with some ``[simulation]`` settings changed (validated again).

        Changing ``configuration`` rebuilds the controllers on the new base, with the same
        overrides. Changing ``plant_model`` makes the plant (and the nominal plant) that model, with
        the values of the fields the two models share and the new model's defaults for the rest
        (refused where the plant sets a field the new model lacks); a design is redone for it.
        Raises :class:`~hydroservo.errors.ParameterError` naming ``simulation.<key>`` for a bad
        value, or :class:`ConfigError` if an override does not fit the new base (e.g. θ0 outside
        the paper's bounds).
        """
        unknown = set(changes) - set(allowed_keys("simulation"))
        if unknown:
            key = sorted(unknown)[0]
            raise ParameterError(f"simulation.{key}", changes[key],
                                 f"a key among {', '.join(allowed_keys('simulation'))}")
        try:
            simulation = replace(self.simulation, **changes)
        except (ParameterError, ParameterTypeError) as err:  # name the key as in the file: simulation.dt
            head, dot, rest = str(err.field).partition(".")
            raise type(err)(f"simulation.{rest}" if dot else err.field, err.value, err.allowed) from None
        plant, nominal, design = self.plant, self.nominal, self.design
        if simulation.plant_model != self.simulation.plant_model:  # [plant] and [nominal] as the other model
            plant, nominal = (registry.as_plant_model(p, simulation.plant_model) for p in (plant, nominal))
        if design_by_plant(self.tables):  # a [plant] table alone: designed in the default configuration only
            design = replace(design, for_plant=implied_for_plant(self.tables, simulation.configuration))
        redesign = design.for_plant and nominal != self.nominal
        if simulation.configuration == self.simulation.configuration and not redesign:
            return replace(self, simulation=simulation, plant=plant, nominal=nominal)
        controllers = _controllers(simulation.configuration, self.overrides, self.source, design, nominal)
        return replace(self, simulation=simulation, plant=plant, nominal=nominal, design=design,
                       controllers=controllers)


def load_config(path, *, plant_model: str | None = None) -> Config:
    """Read and validate a TOML configuration file.

    ``plant_model`` (the command line's ``--plant-model``) replaces the file's ``[simulation]
    plant_model`` before anything is built, so that ``[plant]`` and ``[nominal]`` are read as that
    model's (a ``tau_v`` key needs ``"servo_valve"``).

    Raises
    ------
    ConfigError
        If the file cannot be read, is not valid TOML, or has an unknown table or key or a
        bad value; the message names the file and the ``table.key``.
    """
    source = str(path)
    try:
        with open(path, "rb") as fh:
            data = tomllib.load(fh)
    except OSError as err:
        raise _config_error(source, "", f"cannot read the configuration file: {err.strerror or err}") from None
    except tomllib.TOMLDecodeError as err:
        raise _config_error(source, "", f"not valid TOML: {err}") from None
    except UnicodeDecodeError as err:
        raise _config_error(source, "", f"not valid TOML: the file is not UTF-8 ({err.reason})") from None
    if plant_model is not None and isinstance(data.get("simulation", {}), Mapping):
        data = {**data, "simulation": {**data.get("simulation", {}), "plant_model": plant_model}}
    return Config.from_dict(data, source=source)
