"""The search space of a tuning problem: the tunable fields of a controller, with bounds and
scales, on a base controller that fixes everything else (:class:`SearchSpace`)."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from ... import _validate as v
from ...errors import ParameterError, ParameterTypeError
from ...plants.cylinder import PlantParams
from ...registry import controller_entry



@dataclass(frozen=True)
class Dimension:
    """One tunable quantity.

    Parameters
    ----------
    field : str
        A field of the controller's parameter class.
    low, high : float
        Bounds of the value (of the scale factor, if ``scale`` is given).
    log : bool
        Search log-uniformly (gains); needs ``low > 0``.
    scale : tuple or None
        For a vector field: the tuned value is one factor s and the field becomes s × scale
        (e.g. Γ = s × the printed Γ: one dimension for the whole vector).
    """

    field: str
    low: float
    high: float
    log: bool = True
    scale: tuple | None = None

    def __post_init__(self) -> None:
        low, high = v.real(f"{self.field}.low", self.low), v.real(f"{self.field}.high", self.high)
        if not low < high:
            raise ParameterError(f"bounds of {self.field}", (low, high), "low < high")
        if self.log and low <= 0:
            raise ParameterError(f"bounds of {self.field}", (low, high), "low > 0 for a log-scaled dimension")
        object.__setattr__(self, "low", low)
        object.__setattr__(self, "high", high)

    @property
    def label(self) -> str:
        return f"{self.field} (× {tuple(self.scale)})" if self.scale is not None else self.field

    def value(self, u: float) -> float:
        """The value at unit coordinate u ∈ [0, 1]."""
        u = min(max(float(u), 0.0), 1.0)
        if self.log:
            return float(self.low * (self.high / self.low) ** u)
        return float(self.low + (self.high - self.low) * u)

    def unit(self, value: float) -> float:
        """The unit coordinate of ``value`` (clipped to [0, 1])."""
        if self.log:
            u = math.log(max(value, 1e-300) / self.low) / math.log(self.high / self.low)
        else:
            u = (value - self.low) / (self.high - self.low)
        return min(max(u, 0.0), 1.0)

    def field_value(self, value: float):
        return tuple(value * s for s in self.scale) if self.scale is not None else value

    def read(self, ctrl) -> float:
        """This dimension's value in a controller (for a scaled vector: the mean ratio to scale)."""
        cur = getattr(ctrl, self.field)
        if self.scale is None:
            return float(cur)
        ratios = [c / s for c, s in zip(cur, self.scale) if s != 0]
        return float(np.exp(np.mean(np.log(np.maximum(ratios, 1e-300))))) if ratios else self.low


@dataclass(frozen=True)
class SearchSpace:
    """Tunable dimensions on a base controller (which fixes every other field)."""

    controller: str
    dimensions: tuple
    base_overrides: dict = field(default_factory=dict)
    doc: str = ""

    def __post_init__(self) -> None:
        entry = controller_entry(self.controller)
        names = {f.name for f in dataclasses.fields(entry.cls)}
        if not self.dimensions:
            raise ParameterError("space.dimensions", (), "at least one dimension")
        for d in self.dimensions:
            if not isinstance(d, Dimension):
                raise ParameterTypeError("space.dimensions", d, "hydroservo.experiments.tuning.Dimension objects")
            if d.field not in names:
                raise ParameterError("dimension", d.field, f"a field of {entry.cls.__name__}: {', '.join(sorted(names))}")
        object.__setattr__(self, "controller", entry.name)

    @property
    def names(self) -> tuple:
        return tuple(d.field for d in self.dimensions)

    def base(self):
        return controller_entry(self.controller).make("default", **self.base_overrides)

    def build(self, u) -> object:
        """The controller at unit coordinates ``u``."""
        changes = {d.field: d.field_value(d.value(ui)) for d, ui in zip(self.dimensions, u)}
        return self.base().replace(**changes)

    def values(self, u) -> dict:
        return {d.field: d.value(ui) for d, ui in zip(self.dimensions, u)}

    def start(self) -> np.ndarray:
        """Unit coordinates of the base controller's own values (clipped into the bounds)."""
        base = self.base()
        return np.array([min(max(d.unit(d.read(base)), 0.02), 0.98) for d in self.dimensions])

    def with_bounds(self, bounds: dict) -> "SearchSpace":
        """The space with some dimensions' bounds replaced: ``{field: (low, high)}``."""
        by_name = {d.field: d for d in self.dimensions}
        for key in bounds:
            if key not in by_name:
                raise ParameterError("bounds", key, f"a dimension of the {self.controller} space: {', '.join(by_name)}")
        dims = []
        for d in self.dimensions:
            if d.field in bounds:
                lo, hi = bounds[d.field]
                d = dataclasses.replace(d, low=lo, high=hi)
            dims.append(d)
        return dataclasses.replace(self, dimensions=tuple(dims))


def _nominal_theta() -> dict:
    return {"theta0": PlantParams().theta}


def _pid_space() -> SearchSpace:
    return SearchSpace("pid", (
        Dimension("kp", 1.0, 1e4), Dimension("ki", 1.0, 1e6), Dimension("kd", 1e-2, 1e3),
        Dimension("tau_d", 1e-6, 1e-2),
    ), doc="kp, ki, kd and the derivative filter τ_d, log-scaled")


def _pidff_space() -> SearchSpace:
    return SearchSpace("pidff", (
        Dimension("kp", 1.0, 1e4), Dimension("ki", 1.0, 1e6), Dimension("kd", 1e-2, 1e3),
        Dimension("tau_d", 1e-6, 1e-2),
    ), doc="kp, ki, kd and the derivative filter τ_d, log-scaled (as PID's); the feed-forward kv, ka "
           "and kp_L those of the base controller")


def _lofc_space() -> SearchSpace:
    from ...controllers.lofc import PAPER_LOFC_GAMMA

    return SearchSpace("lofc", (
        Dimension("k1", 1.0, 1e4), Dimension("k2", 1.0, 1e4), Dimension("kL", 1.0, 1e4),
        Dimension("omega0", 30.0, 3000.0), Dimension("gamma", 1e-10, 1e-2, scale=PAPER_LOFC_GAMMA),
    ), _nominal_theta(), doc="k1, k2, kL, ESO bandwidth ω0 and Γ as a factor of the printed Γ, log-scaled; "
                             "θ̂(0) = nominal θ")


def _fofa_space() -> SearchSpace:
    from ...controllers.fofa import PAPER_GAMMA

    return SearchSpace("fofa", (
        Dimension("k1", 10.0, 1e4), Dimension("k2", 10.0, 1e4), Dimension("beta1", 1.0, 1e4),
        Dimension("gamma", 1e-10, 1e-2, scale=PAPER_GAMMA),
    ), _nominal_theta(), doc="k1, k2, β1 (β2 = 2εβ1) and Γ as a factor of the printed Γ, log-scaled; "
                             "θ̂(0) = nominal θ")


def fofa_composite_space() -> SearchSpace:
    """FOFA's composite law (the default law) around the class defaults: k1, k2, β1 (β2 = 2εβ1),
    the prediction-error rate Γpe (one factor for all three), its filter ω_f and the reaching gate
    s_g, log-scaled. θ̂(0), Ω_θ and the pre-filter stay at the defaults."""
    return SearchSpace("fofa", (
        Dimension("k1", 10.0, 1e3), Dimension("k2", 10.0, 3e3), Dimension("beta1", 1.0, 1e3),
        Dimension("gamma_pe", 1.0, 300.0, scale=(1.0, 1.0, 1.0)), Dimension("pe_filter", 20.0, 1e3),
        Dimension("pe_reach_gate", 0.3, 1e3),
    ), doc="composite law: k1, k2, β1, Γpe (one factor), ω_f and the reaching gate s_g, log-scaled")


#: The default search space of each built-in controller (a factory: the space is built on use).
DEFAULT_SPACES: dict[str, Callable[[], SearchSpace]] = {"pid": _pid_space, "pidff": _pidff_space, "lofc": _lofc_space, "fofa": _fofa_space}


def register_search_space(name: str, factory: Callable[[], SearchSpace]) -> None:
    """Declare the default search space of a registered controller ``name``."""
    controller_entry(name)
    if not callable(factory):
        raise ParameterTypeError("factory", factory, "a callable returning a SearchSpace")
    DEFAULT_SPACES[name] = factory


def search_space(controller: str, bounds: dict | None = None, base_overrides: dict | None = None) -> SearchSpace:
    """The default space of ``controller``, with ``bounds`` ({field: (low, high)}) and base fields replaced."""
    entry = controller_entry(controller)
    if entry.name not in DEFAULT_SPACES:
        raise ParameterError("controller", controller,
                             f"a controller with a declared search space ({', '.join(DEFAULT_SPACES)}); "
                             "declare one with hydroservo.experiments.tuning.register_search_space or pass space=")
    space = DEFAULT_SPACES[entry.name]()
    if bounds:
        space = space.with_bounds(bounds)
    if base_overrides is not None:
        space = dataclasses.replace(space, base_overrides={**space.base_overrides, **base_overrides})
    return space
