"""hydroservo: finite-time output-feedback control with parameter adaptation (FOFA) for
electro-hydraulic servo systems, with its LOFC and PID baselines (Machines 2021, 9(10), 214)."""

from .controllers import FOFA, LOFC, PID
from .disturbances import Disturbance, paper_disturbance
from .errors import ConfigError, HydroservoError, HydroservoWarning, ParameterError, ParameterTypeError
from .metrics import metrics
from .observers import levant_differentiator
from .plant import PlantParams
from .projection import project_rate, projected_update
from .references import CallableReference, PointToPoint, ReferenceWarning, SampledReference, Sine, reference
from .results import OpenLoopResult, SimulationResult
from .simulator import simulate, simulate_open_loop
from .verdict import RunWarning, assess

__version__ = "0.1.0"

__all__ = [
    "FOFA", "LOFC", "PID", "PlantParams", "Disturbance", "paper_disturbance",
    "reference", "Sine", "PointToPoint", "CallableReference", "SampledReference",
    "ReferenceWarning",
    "simulate", "simulate_open_loop", "SimulationResult", "OpenLoopResult", "metrics",
    "assess", "RunWarning",
    "levant_differentiator", "project_rate", "projected_update",
    "HydroservoError", "ParameterError", "ParameterTypeError", "ConfigError",
    "HydroservoWarning",
]
