"""The records of the report's studies: frozen dataclasses of numbers and labels, one type per
kind of run or analysis, and :class:`Studies`, which holds them all.

Nothing here runs, judges or formats: :mod:`.reproduction` fills the records,
:mod:`hydroservo.report.findings` draws the conclusions and :mod:`hydroservo.report` words them.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from ...analysis.theorem1 import GainReport
from .plan import DT

__all__ = ["BatchCall", "MainRecord", "GammaScanRecord", "NoiseRecord", "OmegaRecord", "DiscretisationRecord",
           "ValveRecord", "DelayRecord", "PidStabilityRecord", "LoopMarginsRow", "LoopMarginsRecord", "TheoremRecord",
           "ConvergenceRecord",
           "DisturbanceEstimateRecord", "ExcitationRecord", "GammaDefault", "DefaultDifference", "NotPrintedValues",
           "Studies"]


@dataclass(frozen=True)
class BatchCall:
    """One :func:`~hydroservo.simulate_batch` call of :func:`~.reproduction.run_all`."""

    n_runs: int
    duration: float
    keep: str


@dataclass(frozen=True)
class MainRecord:
    """A run of the main table: a case, a controller, a configuration."""

    case: str
    controller: str
    configuration: str
    metrics: dict
    result: object = field(default=None, repr=False, compare=False)
    #: The run's verdict beside its status (:func:`hydroservo.assess`)
    warnings: tuple = ()


@dataclass(frozen=True)
class GammaScanRecord:
    """The printed Γ × ``scale`` (= 10^-exponent) put into configuration ``base``."""

    case: str
    controller: str
    base: str
    exponent: int
    scale: float
    noise_std: float
    metrics: dict


@dataclass(frozen=True)
class NoiseRecord:
    case: str
    label: str
    controller: str
    noise_std: float
    metrics: dict


@dataclass(frozen=True)
class OmegaRecord:
    case: str
    omega0: float
    noise_std: float
    metrics: dict


@dataclass(frozen=True)
class DiscretisationRecord:
    """Exact θ, no adaptation, one observer discretisation."""

    case: str
    controller: str
    discretisation: str
    metrics: dict
    x2_rms_error: float | None  # rms(x̂2 − ẏ) over the steady window [m/s]
    half_sample_lag: float  # dt/2 · rms(ÿ) over the steady window [m/s]
    result: object = field(default=None, repr=False, compare=False)


@dataclass(frozen=True)
class ValveRecord:
    """A default-gain run on the servo-valve plant with spool time constant ``tau_v`` [s]."""

    case: str
    controller: str
    tau_v: float
    metrics: dict


@dataclass(frozen=True)
class DelayRecord:
    """A default-gain run with ``delay_samples`` of computation delay."""

    case: str
    controller: str
    delay_samples: int
    metrics: dict


@dataclass(frozen=True)
class PidStabilityRecord:
    """Spectral radius of the linearised sampled PID loop (printed and default gains)."""

    dt: float
    printed_gains: tuple
    default_gains: tuple
    rho_printed: float
    rho_default: float
    dt_limit: float | None  # largest period below which the printed loop is stable
    dt_range: tuple  # where dt_limit was searched [s]
    dts: tuple
    rho_printed_sweep: tuple
    rho_default_sweep: tuple


@dataclass(frozen=True)
class LoopMarginsRow:
    """The margins of one default loop (:func:`hydroservo.loop_margins`), opened at the valve voltage."""

    controller: str
    delay_samples: int
    gain_margin: float  # python-control's single number (may be the lower margin, < 1)
    lower_gain_margin: float  # largest critical gain factor below 1; 0: none
    upper_gain_margin: float  # smallest critical gain factor above 1; inf: none
    upper_gain_margin_db: float
    phase_margin: float  # [deg] python-control's
    worst_phase_margin: float  # [deg] over every gain crossover
    sensitivity_peak: float
    spectral_radius: float
    stable: bool
    conditionally_stable: bool
    meets: bool  # the tuner's margin rule (hydroservo.experiments.tuning.constraints)


@dataclass(frozen=True)
class LoopMarginsRecord:
    """GM, PM and Ms of the default PID and PIDFF loops on the paper's plant, delay 0 and 1."""

    dt: float
    min_gain_margin_db: float
    min_phase_margin_deg: float
    rows: tuple  # LoopMarginsRow

    @property
    def controllers(self) -> tuple:
        return tuple(dict.fromkeys(r.controller for r in self.rows))

    def of(self, controller: str, delay_samples: int) -> LoopMarginsRow:
        return _one(self.rows, controller=controller, delay_samples=delay_samples)


@dataclass(frozen=True)
class TheoremRecord:
    printed: GainReport
    default: GainReport
    eps: float
    lam: float
    beta1: float


@dataclass(frozen=True)
class ConvergenceRecord:
    """θ̂ at the end of a default run against the true θ."""

    case: str
    controller: str
    theta: tuple
    theta0: tuple
    theta_final: tuple
    rel_error: tuple  # |θ̂ − θ| / |θ|
    rel_moved: tuple  # |θ̂ − θ̂0| / |θ̂0|


@dataclass(frozen=True)
class DisturbanceEstimateRecord:
    """What x̂4 estimates (moving averages over ``smoothing`` s, steady window)."""

    case: str
    controller: str
    smoothing: float
    rms_x4_minus_d: float
    rms_x4_minus_effective: float
    rms_effective: float


@dataclass(frozen=True)
class ExcitationRecord:
    """:func:`hydroservo.analysis.regressor.regressor_excitation` of a default run."""

    case: str
    controller: str
    condition_number: float
    r2_phi1_on_phi23: float
    coefficients: tuple
    theta_ratios: tuple
    weakest_direction: tuple
    cos_to_theta_scale: float
    window: float


@dataclass(frozen=True)
class GammaDefault:
    """The project default Γ of a controller as a factor of the printed one."""

    controller: str
    scale: float | None  # None: the components differ by different factors
    exponent: int | None  # k with scale = 10^-k, or None


@dataclass(frozen=True)
class DefaultDifference:
    """A field whose project default differs from the printed value (``owner``: the display
    name of a controller, or ``"PlantParams"``)."""

    owner: str
    field: str
    printed: object
    default: object
    doc: str = ""  # the field's own documentation (its ``param(doc=...)``)


@dataclass(frozen=True)
class NotPrintedValues:
    """The values the project chose for what Section 4 does not print."""

    plant_B: float  # viscous friction [N·s/m]
    u_max: float  # valve saturation [V]
    observer_v: tuple  # FOFA's observer gains v1..v4 (eq. 16)
    c1: float  # FOFA's sliding surface (eq. 20)
    c2: float
    beta1: float
    beta2_effective: float  # FOFA's β2 (None in the class: 2εβ1)
    omega0: float  # LOFC's ESO bandwidth [rad/s]
    pid_tau_d: float  # PID's derivative filter [s]
    sine_duration: float  # [s]
    p2p_duration: float  # [s]
    p2p_waypoints: tuple  # [m]
    p2p_move_time: float  # [s]
    steady_window: float  # [s]


@dataclass(frozen=True)
class Studies:
    """Everything the report says, as records. Lookups by key; no formatting."""

    main: tuple
    gamma: tuple
    noise: tuple
    omega: tuple
    discretisation: tuple
    valve: tuple
    delay: tuple
    pid: PidStabilityRecord
    theorem: TheoremRecord
    convergence: tuple
    disturbance_estimate: tuple
    excitation: tuple
    gamma_defaults: tuple
    defaults: tuple  # DefaultDifference
    not_printed: NotPrintedValues | None
    plant_theta: tuple
    printed_theta_bounds: tuple  # (theta_min, theta_max) printed
    theta1_min_printed: float
    theta1_min_default: float  # of the Γ study's law-(A14) configurations (gamma_subject)
    u_max: float
    omega0_default: float
    n_runs: int
    batch_calls: tuple
    duration_scale: float
    outcomes: tuple = field(default=(), repr=False, compare=False)
    #: :class:`hydroservo.experiments.studies.robustness.RobustnessStudy` (quick mode in a shortened report)
    robustness: object = field(default=None, repr=False, compare=False)
    #: :class:`hydroservo.experiments.studies.fairness.FairnessRecords` (a small sample in a shortened report)
    fairness: object = field(default=None, repr=False, compare=False)
    theta1_min_fofa_default: float | None = None  # FOFA()'s Ω_θ lower bound of θ1
    loop_margins: LoopMarginsRecord | None = None  # GM, PM, Ms of the default PID and PIDFF loops
    #: the stored selection study (:mod:`hydroservo.experiments.studies.selection`): design and held-out runs
    selection: dict | None = field(default=None, repr=False, compare=False)
    #: the reference family (:func:`hydroservo.experiments.studies.family.run_family`)
    family: tuple = field(default=(), repr=False, compare=False)
    #: the stored runs of the published cylinders (:mod:`hydroservo.experiments.studies.cylinders`)
    cylinders: dict | None = field(default=None, repr=False, compare=False)
    #: a configuration file's cylinder (``reproduce --config``; :mod:`hydroservo.experiments.studies.own`)
    own: object = field(default=None, repr=False, compare=False)
    #: :class:`hydroservo.experiments.studies.pareto.ParetoRecords` (the stored fronts, read, not re-run)
    pareto: object = field(default=None, repr=False, compare=False)
    #: the stored super-twisting study (:mod:`hydroservo.experiments.studies.super_twisting`)
    super_twisting: dict | None = field(default=None, repr=False, compare=False)
    #: the stored observer-gain study (:mod:`hydroservo.experiments.studies.observer_gain`)
    observer_gain: dict | None = field(default=None, repr=False, compare=False)
    #: the stored observer-bound study across cylinders (:mod:`hydroservo.experiments.studies.observer_scaling`)
    observer_scaling: dict | None = field(default=None, repr=False, compare=False)
    #: the stored runs of every controller on the generated cylinders (:mod:`hydroservo.experiments.studies.on_generated`)
    on_generated: dict | None = field(default=None, repr=False, compare=False)

    @property
    def valve_taus(self) -> tuple:
        """The spool time constants of the valve study, increasing."""
        return tuple(sorted({r.tau_v for r in self.valve}))

    @property
    def delays(self) -> tuple:
        """The computation delays of the delay study, increasing."""
        return tuple(sorted({r.delay_samples for r in self.delay}))

    @property
    def omega_scan(self) -> tuple:
        """The ESO bandwidths of the LOFC study, increasing."""
        return tuple(sorted({r.omega0 for r in self.omega}))

    @property
    def omega0_ts(self) -> float:
        """ω0·Ts of the default ESO."""
        return self.omega0_default * DT

    def main_of(self, case: str, controller: str, configuration: str) -> MainRecord:
        return _one(self.main, case=case, controller=controller, configuration=configuration)

    def main_metrics(self) -> dict:
        """``(case, controller, configuration) -> metrics`` of the main table."""
        return {(r.case, r.controller, r.configuration): r.metrics for r in self.main}

    def gamma_of(self, controller: str, base: str, exponent: int, noise_std: float, case: str | None = None):
        sel = [r for r in self.gamma if r.controller == controller and r.base == base and r.exponent == exponent
               and r.noise_std == noise_std and (case is None or r.case == case)]
        return sel[0] if case is not None else sel

    def noise_of(self, label: str, noise_std: float, case: str) -> NoiseRecord:
        return _one(self.noise, label=label, noise_std=noise_std, case=case)

    def omega_of(self, omega0: float, noise_std: float, case: str) -> OmegaRecord:
        return _one(self.omega, omega0=omega0, noise_std=noise_std, case=case)

    def disc_of(self, case: str, controller: str, discretisation: str) -> DiscretisationRecord:
        return _one(self.discretisation, case=case, controller=controller, discretisation=discretisation)

    def valve_of(self, case: str, controller: str, tau_v: float) -> ValveRecord:
        return _one(self.valve, case=case, controller=controller, tau_v=tau_v)

    def delay_of(self, case: str, controller: str, delay_samples: int) -> DelayRecord:
        return _one(self.delay, case=case, controller=controller, delay_samples=delay_samples)

    def gamma_default(self, controller: str) -> GammaDefault:
        return _one(self.gamma_defaults, controller=controller)


def _one(records, **key):
    for r in records:
        if all(getattr(r, k) == v for k, v in key.items()):
            return r
    raise KeyError(key)
