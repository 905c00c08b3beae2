"""Sweep files: a study of many seeded runs, read and validated into Python objects, and the
run points it generates.

A sweep is a TOML file (or the same structure built in Python with :class:`Sweep`)::

    [sweep]
    name = "robustness"
    cases = ["sine2", "p2p"]          # references of Section 4, or CSV files of (t, x): "path.csv"
    controllers = ["fofa", "lofc", "pid"]   # names of hydroservo.registry.controllers()
    duration = 20.0                   # optional: default each case's own duration
    dt = 5e-4                         # sampling period unless simulation.dt is a factor
    seeds = 4                         # noise seeds per point
    seed = 1                          # master seed of the whole sweep
    configuration = "default"         # base gain set of the controllers ("default" | "paper")
    plant_model = "ideal_valve"       # the registered plant model the plant.* keys belong to
    chunk = 64                        # optional: runs per unit of work
    size_to_plant = false             # optional: size the named cases for the base plant
    arithmetic = "exact"              # optional: "fast": the fast loop (fast-math flags)

    [grid]                            # every combination of these values
    "simulation.noise_std" = [0.0, 1e-6, 1e-5]

    [random]                          # plus n points drawn per grid point
    n = 100
    "plant.beta_e" = { scale = [0.7, 1.3] }            # factor on the nominal value, uniform
    "plant.Ct"     = { scale = [0.5, 5.0], log = true } # ... log-uniform
    "plant.m"      = { uniform = [28.0, 52.0] }
    "plant.kt"     = { log_uniform = [5e-8, 2e-7] }
    "plant.B"      = { normal = [100.0, 30.0], bounds = [0.0, 300.0] }  # truncated normal
    "simulation.dt" = { values = [1e-4, 5e-4, 1e-3] }  # one of a list, equally likely

Keys are the dotted names of the configuration file (:mod:`hydroservo.config`):
``plant.<PlantParams field>``, ``<controller>.<field>`` for every registered controller (it
applies to that controller's runs only) and the run settings of :data:`SIMULATION_FACTORS`.
``plant.Ps`` changes the true plant only: the controllers keep their own nominal ``Ps``.

**Cases.** A case is a named reference (``hs.reference(name)``), or a CSV file of (t, x)
samples (``SampledReference.from_csv``, with its defaults; the path relative to the sweep file's
folder), stored under the name as written. ``size_to_plant = true`` sizes the named cases for the
base plant (``hs.reference(name, plant=...)``, as ``hydroservo run --size-to-plant``) instead of
the paper's 0.5 m; a CSV reference is used as it is. Each CSV file's SHA-256 is appended to the
sweep's text, so that ``--resume`` refuses a store made with other samples.

**Points and runs.** Point ``p = g·n + r`` combines grid combination ``g`` (mixed radix over
the grid keys in file order) with random draw ``r``. Each point × case × controller × noise
seed is one run, with id ``((p·n_cases + case)·n_controllers + controller)·seeds + seed_index``.

**Randomness.** Everything random comes from ``numpy.random.SeedSequence(seed)`` through
children with fixed spawn keys (what ``SeedSequence.spawn`` produces): factor ``key`` of random
draw ``r`` is drawn from the child ``(0, r, crc32(key))``, the noise seed of seed index ``s`` of
draw ``r`` from the child ``(1, r, s)``. A run's values therefore depend only on its id, never on
the backend, the order, the chunking or the machine; adding a factor leaves the others' draws
unchanged; and every controller, case and grid combination of one draw sees the same plant and
the same noise (common random numbers, so that controllers are compared on equal terms).
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass, field

import numpy as np

from ... import registry
from ...errors import ParameterError
from ...signals.references import reference
from ...simulation.settings import PAPER_DT, RunSettings
from ..scenario import Scenario
from .checks import SweepErrors, check_sweep, plant_class
from .distributions import _num, _toml_value

__all__ = ["Sweep", "RunSpec"]



# --------------------------------------------------------------------------- runs


@dataclass(frozen=True)
class RunSpec:
    """What one run of a sweep is: its id, where it sits, and its factor values."""

    id: int
    point: int
    case: str
    controller: str
    seed_index: int
    noise_seed: int
    factors: dict


@dataclass(frozen=True)
class Sweep:
    """A validated sweep: cases × controllers × points × noise seeds.

    Build one from a file with :func:`load_sweep_file`, from TOML text with :func:`parse_sweep`,
    or directly (every argument is validated, and errors name the key).

    Parameters
    ----------
    name : str
    cases : sequence of str
        Named references (``"sine1"``, ``"sine2"``, ``"p2p"``, ``"multisine"``) or CSV files of
        (t, x) samples (``"path.csv"``, relative to the sweep file's folder).
    controllers : sequence of str
        Names of :func:`hydroservo.registry.controllers`.
    duration : float, optional
        Simulated time [s]; None: each case's own default (sine 20 s, p2p 15 s).
    dt : float
        Sampling period [s] unless ``simulation.dt`` is a factor.
    seeds : int
        Noise seeds per point (>= 1).
    seed : int
        Master seed (>= 0).
    grid : dict of key -> sequence
        Every combination of these values.
    random : dict of key -> distribution
        :class:`Uniform`, :class:`LogUniform`, :class:`Normal`, :class:`Scale` or :class:`Choice`.
    n : int
        Points drawn per grid combination (1 and no draws without ``random``).
    plant_model : str
        The registered plant model of every run (``"ideal_valve"``, ``"servo_valve"``, …); the
        ``plant.*`` keys are its fields (``plant.tau_v`` needs ``"servo_valve"``).
    configuration : {"default", "paper"}
        Base gain set of the controllers.
    chunk : int, optional
        Runs per unit of work (default: the backend's choice).
    size_to_plant : bool
        Size the named cases for :attr:`base_plant` (stroke, valve, force) instead of the
        paper's 0.5 m; CSV references are used as they are.
    steady_window : float
        Final window of the steady-error figures [s].
    arithmetic : {"exact", "fast"}
        The loop's arithmetic for every run (:class:`~hydroservo.RunSettings`): "fast" is faster,
        its results not bit-identical to "exact" (docs/performance.md, "Fast arithmetic"); part of
        the sweep's text, so a store is resumed with the arithmetic it began with.
    text : str
        The sweep file's text (provenance); generated from the fields if not given.
    source : str
        Where the sweep came from (a path or ``"<python>"``).
    config : hydroservo.config.Config, optional
        The base of every run (``hydroservo sweep --config``): its ``plant`` is the plant the
        ``plant.*`` factors change (``scale`` factors are relative to it) and its controllers
        (with ``[nominal]``/``[design]``: the for_plant designs) the ones the controller factors
        change. None: ``PlantParams()`` and the ``configuration``'s controllers.
    """

    name: str
    cases: tuple
    controllers: tuple
    duration: float | None = None
    dt: float = PAPER_DT
    seeds: int = 1
    seed: int = 0
    grid: dict = field(default_factory=dict)
    random: dict = field(default_factory=dict)
    n: int = 1
    configuration: str = "default"
    plant_model: str = "ideal_valve"
    chunk: int | None = None
    steady_window: float = 5.0
    text: str = ""
    source: str = "<python>"
    config: object = None
    size_to_plant: bool = False
    arithmetic: str = "exact"
    #: Each CSV case read when the sweep is checked: case -> (SampledReference, SHA-256 of the file).
    csv_references: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        errors = SweepErrors(self.text, self.source)
        checked = check_sweep(self, errors)
        for k, value in checked.items():
            object.__setattr__(self, k, value)
        if not self.text:
            object.__setattr__(self, "text", self.to_toml())
        stamps = [f"# reference {case} sha256 {digest}" for case, (_ref, digest) in self.csv_references.items()]
        missing = [line for line in stamps if line not in self.text.splitlines()]
        if missing:  # the samples' provenance: --resume refuses a store made with other files
            object.__setattr__(self, "text", self.text.rstrip("\n") + "\n" + "\n".join(missing) + "\n")
        object.__setattr__(self, "_references", {})

    # ----------------------------------------------------------------- sizes and layout
    @property
    def factor_keys(self) -> tuple:
        """Every factor, grid keys first, in file order."""
        return tuple(self.grid) + tuple(k for k in self.random if k not in self.grid)

    @property
    def grid_size(self) -> int:
        return int(np.prod([len(vals) for vals in self.grid.values()], dtype=np.int64)) if self.grid else 1

    @property
    def n_points(self) -> int:
        return self.grid_size * self.n

    @property
    def runs_per_point(self) -> int:
        return len(self.cases) * len(self.controllers) * self.seeds

    @property
    def n_runs(self) -> int:
        return self.n_points * self.runs_per_point

    def locate(self, run_id: int) -> tuple[int, int, int, int]:
        """(point, case index, controller index, seed index) of a run id."""
        if not 0 <= run_id < self.n_runs:
            raise ParameterError("run id", run_id, f"0 <= id < {self.n_runs}")
        rest, s = divmod(int(run_id), self.seeds)
        rest, k = divmod(rest, len(self.controllers))
        p, c = divmod(rest, len(self.cases))
        return p, c, k, s

    # ----------------------------------------------------------------- values
    def nominal(self, key: str):
        """The nominal value of a factor: the default plant's, the configured controller's,
        or the run setting's."""
        table, name = key.split(".", 1)
        if table == "plant":
            return getattr(self.base_plant, name)
        if table == "simulation":
            return getattr(RunSettings(dt=self.dt), name)
        return getattr(self.base_controller(table), name)

    @property
    def base_plant(self):
        """The plant the ``plant.*`` factors change: the config's, else the default plant of the
        sweep's ``plant_model``."""
        return plant_class(self.plant_model)() if self.config is None else self.config.plant

    def base_controller(self, name: str):
        """The controller the ``<name>.*`` factors change: the config's, else the configuration's."""
        if self.config is None:
            return registry.controller_entry(name).make(self.configuration)
        return self.config.controller(name)

    def base_fields(self) -> dict:
        """{controller name: its base controller's fields} and ``"plant"``: the base plant's: what
        a store records of the configuration it ran (``SweepStore.create``, meta ``base``)."""
        import dataclasses

        def fields(obj) -> dict:
            return {f.name: getattr(obj, f.name) for f in dataclasses.fields(obj)}

        return {"plant": fields(self.base_plant), **{c: fields(self.base_controller(c)) for c in self.controllers}}

    def point_factors(self, point: int) -> dict:
        """The factor values of a point (see the module docstring for where they come from)."""
        g, r = divmod(int(point), self.n)
        values = {}
        for key, vals in reversed(list(self.grid.items())):  # mixed radix, last key fastest
            g, i = divmod(g, len(vals))
            values[key] = vals[i]
        values = {k: values[k] for k in self.grid}
        for key, dist in self.random.items():
            rng = np.random.default_rng(np.random.SeedSequence(self.seed, spawn_key=(0, r, _key_id(key))))
            values[key] = dist.draw(rng, self.nominal(key))
        return values

    def noise_seed(self, point: int, seed_index: int) -> int:
        """The noise seed of seed index ``s`` at a point: from the child (1, r, s)."""
        r = int(point) % self.n
        state = np.random.SeedSequence(self.seed, spawn_key=(1, r, int(seed_index))).generate_state(1, np.uint64)
        return int(state[0] >> np.uint64(1))  # 63 bits: fits SQLite's INTEGER

    def run(self, run_id: int) -> RunSpec:
        p, c, k, s = self.locate(run_id)
        return RunSpec(int(run_id), p, self.cases[c], self.controllers[k], s, self.noise_seed(p, s),
                       self.point_factors(p))

    def runs(self, ids) -> list[RunSpec]:
        """The runs with these ids (point values computed once per point)."""
        out, cache = [], {}
        for run_id in ids:
            p, c, k, s = self.locate(int(run_id))
            if p not in cache:
                cache = {p: self.point_factors(p)}
            out.append(RunSpec(int(run_id), p, self.cases[c], self.controllers[k], s, self.noise_seed(p, s),
                               cache[p]))
        return out

    def case_reference(self, case: str):
        """The reference of a case: its CSV file's, or the named one (sized for
        :attr:`base_plant` with ``size_to_plant``); made once per sweep."""
        if case in self.csv_references:
            return self.csv_references[case][0]
        if case not in self._references:
            self._references[case] = reference(case, plant=self.base_plant if self.size_to_plant else None)
        return self._references[case]

    def case_duration(self, case: str) -> float:
        return self.duration if self.duration is not None else float(self.case_reference(case).default_duration)

    def scenario(self, spec: RunSpec) -> Scenario:
        """The :class:`~hydroservo.Scenario` of a run: its plant, controller, reference, run
        settings and noise seed. Raises the library's ParameterError for a combination of
        values it rejects."""
        plant_changes, ctrl_changes, sim = {}, {}, {}
        for key, value in spec.factors.items():
            table, name = key.split(".", 1)
            if table == "plant":
                plant_changes[name] = value
            elif table == "simulation":
                sim[name] = value
            elif table == spec.controller:
                ctrl_changes[name] = value
        base = self.base_plant
        plant = base.replace(**plant_changes) if plant_changes else base
        ctrl = self.base_controller(spec.controller)
        ctrl = ctrl.replace(**ctrl_changes) if ctrl_changes else ctrl
        settings = RunSettings(**{"dt": self.dt, "duration": self.case_duration(spec.case),
                                  "steady_window": self.steady_window, "arithmetic": self.arithmetic, **sim})
        designed = self.config is not None and self.config.design.for_plant
        return Scenario(plant, ctrl, self.case_reference(spec.case), settings, spec.noise_seed,
                        nominal=self.config.nominal if designed else None, tags={"id": spec.id, "point": spec.point})

    # ----------------------------------------------------------------- text
    def to_toml(self) -> str:
        """The sweep as a TOML file (what :func:`parse_sweep` reads back)."""
        lines = ["[sweep]", f"name = {_toml_value(self.name)}", f"cases = {_toml_value(list(self.cases))}",
                 f"controllers = {_toml_value(list(self.controllers))}"]
        if self.duration is not None:
            lines.append(f"duration = {_num(self.duration)}")
        lines += [f"dt = {_num(self.dt)}", f"seeds = {self.seeds}", f"seed = {self.seed}",
                  f"configuration = {_toml_value(self.configuration)}", f"steady_window = {_num(self.steady_window)}"]
        if self.plant_model != "ideal_valve":
            lines.append(f"plant_model = {_toml_value(self.plant_model)}")
        if self.chunk is not None:
            lines.append(f"chunk = {self.chunk}")
        if self.size_to_plant:
            lines.append("size_to_plant = true")
        if self.arithmetic != "exact":
            lines.append(f"arithmetic = {_toml_value(self.arithmetic)}")
        if self.grid:
            lines += ["", "[grid]"] + [f"{_toml_value(k)} = {_toml_value(list(vals))}" for k, vals in self.grid.items()]
        if self.random:
            lines += ["", "[random]", f"n = {self.n}"]
            lines += [f"{_toml_value(k)} = {dist.to_toml()}" for k, dist in self.random.items()]
        return "\n".join(lines) + "\n"

    def describe(self) -> str:
        """One line: how many points and runs."""
        return (f"sweep {self.name!r}: {self.n_points} point{'s' if self.n_points != 1 else ''} × "
                f"{len(self.cases)} case(s) × {len(self.controllers)} controller(s) × {self.seeds} seed(s) "
                f"= {self.n_runs} runs")


def _key_id(key: str) -> int:
    return zlib.crc32(key.encode("utf-8"))
