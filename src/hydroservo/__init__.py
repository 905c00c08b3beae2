"""hydroservo: finite-time output-feedback control with parameter adaptation (FOFA) for
electro-hydraulic servo systems, with its LOFC and PID baselines (Machines 2021, 9(10), 214)."""

import os as _os

from . import _kernel_cache

if _os.environ.get("HYDROSERVO_KEEP_KERNEL_CACHE") != "1":  # cached kernels compiled from other sources go
    _kernel_cache.ensure_consistent()

from . import registry
from . import plants, controllers  # noqa: F401  (each module registers its plant model / controller)
from .simulation.contract import ContractReport, ControllerContractError, check_controller
from .registry import ControllerState
from .simulation.batch import BatchResult, simulate_batch
from .controllers import FOFA, LOFC, PID, PIDFF
from .signals.disturbances import Disturbance, SineDisturbance, paper_disturbance
from .errors import ConfigError, HydroservoError, HydroservoWarning, ParameterError, ParameterTypeError
from .outcomes.verdict import metrics
from .controllers.observers import levant_differentiator
from .plants.cylinder import PlantParams
from .controllers.projection import project_rate, projected_update
from .signals.references import CallableReference, PointToPoint, Sine, reference
from .signals.sampled import ReferenceWarning, SampledReference
from .registry import register_controller, register_plant
from .outcomes.results import OpenLoopResult, SimulationResult
from .simulation.single import simulate, simulate_open_loop
from .simulation.digital import DigitalController
from .status import Status
from .experiments.scenario import Scenario, ScenarioOutcome, run_scenarios
from .experiments.store import load_sweep
from .simulation.settings import RunSettings
from .experiments.sweep import Sweep, load_sweep_file
from .experiments.sweep.run import run_sweep
from .experiments.tuning import tune
from .plants.servo_valve import ServoValvePlantParams
from .plants.two_chamber import TwoChamberPlantParams
from .outcomes.verdict import RunWarning, assess
from .analysis.identification import IdentificationResult, identify
from .experiments.excitation import excitation
from .analysis.feasibility import Feasibility, feasibility
from .experiments.generated_cylinders import generated_cylinders
from .linear.margins import LoopMargins, loop_margins
from .analysis.pid_limits import PidCompletions, PidLimit, pid_completions, pid_tracking_limits
from .controllers.pid_design import DesignWarning

from ._version import __version__

__all__ = [
    "FOFA", "LOFC", "PID", "PIDFF", "PlantParams", "ServoValvePlantParams", "TwoChamberPlantParams", "generated_cylinders",
    "Disturbance", "SineDisturbance",
    "paper_disturbance", "Status", "registry", "register_controller", "register_plant",
    "ControllerState", "check_controller", "ContractReport", "ControllerContractError",
    "reference", "Sine", "PointToPoint", "CallableReference", "SampledReference", "ReferenceWarning",
    "simulate", "simulate_open_loop", "DigitalController", "Scenario", "ScenarioOutcome", "run_scenarios", "RunSettings", "simulate_batch", "BatchResult", "SimulationResult", "OpenLoopResult",
    "metrics", "assess", "RunWarning", "Sweep", "load_sweep_file", "run_sweep", "load_sweep", "tune",
    "levant_differentiator", "project_rate", "projected_update", "feasibility", "Feasibility", "loop_margins", "LoopMargins",
    "pid_tracking_limits", "PidLimit", "pid_completions", "PidCompletions",
    "HydroservoError", "ParameterError", "ParameterTypeError", "ConfigError", "HydroservoWarning", "DesignWarning",
    "identify", "IdentificationResult", "excitation",
]
