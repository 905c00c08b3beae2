"""The paper's scenarios (Section 4) as named building blocks shared by the CLI and the report.

A *configuration* says which gain set each controller uses: ``"paper"`` is exactly the
printed values (:meth:`FOFA.paper_literal` and its siblings), ``"default"`` the project's
working defaults (docs/interpretation.md, "Project defaults").
"""

from __future__ import annotations

from .controllers import FOFA, LOFC, PID
from .errors import ParameterError
from .plant import PlantParams
from .references import REFERENCE_NAMES, reference
from .simulator import simulate

__all__ = ["CONTROLLER_NAMES", "CONFIGURATIONS", "make_controller", "run_scenario"]

CONTROLLER_NAMES = ("fofa", "lofc", "pid")
CONFIGURATIONS = ("default", "paper")
_CLASSES = {"fofa": FOFA, "lofc": LOFC, "pid": PID}


def make_controller(name: str, configuration: str = "default", **overrides):
    """Build a controller by name (``"fofa"``, ``"lofc"``, ``"pid"``) in a configuration
    (``"default"`` or ``"paper"``), with field overrides."""
    key = name.lower() if isinstance(name, str) else name
    if key not in _CLASSES:
        raise ParameterError("controller", name, f"one of {', '.join(CONTROLLER_NAMES)}")
    if configuration not in CONFIGURATIONS:
        raise ParameterError("configuration", configuration, f"one of {', '.join(CONFIGURATIONS)}")
    cls = _CLASSES[key]
    base = cls.paper_literal() if configuration == "paper" else cls()
    return base.replace(**overrides) if overrides else base


def run_scenario(
    case: str,
    controller,
    configuration: str = "default",
    *,
    plant: PlantParams | None = None,
    duration: float | None = None,
    dt: float = 5e-4,
    noise_std: float = 0.0,
    seed: int | None = 0,
    **simulate_kwargs,
):
    """Run one of the paper's cases with a controller given by name or as an object.

    Parameters
    ----------
    case : {"sine1", "sine2", "p2p"}
    controller : str or FOFA/LOFC/PID
        A name is built with :func:`make_controller` in ``configuration``.
    configuration : {"default", "paper"}
    plant : PlantParams, optional
        Defaults to ``PlantParams()``.
    duration, dt, noise_std, seed, **simulate_kwargs
        Passed to :func:`hydroservo.simulate`.
    """
    if case not in REFERENCE_NAMES:
        raise ParameterError("case", case, f"one of {', '.join(REFERENCE_NAMES)}")
    ctrl = make_controller(controller, configuration) if isinstance(controller, str) else controller
    return simulate(
        PlantParams() if plant is None else plant, ctrl, reference(case), duration, dt,
        noise_std=noise_std, seed=seed, **simulate_kwargs,
    )
