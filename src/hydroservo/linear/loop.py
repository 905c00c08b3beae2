"""Linear analysis of the plant and of the sampled PID loop (small-signal, around rest).

The loop analysis (:func:`pid_loop`, :func:`analyze_pid_loop`, :func:`analyze_pid_continuous`,
:func:`max_stable_dt`) is python-control's: the linearised plant as a :class:`control.StateSpace`,
``c2d`` with a zero-order hold, the PID exactly as :func:`hydroservo.controllers.pid.pid_step`
computes it, an optional one-sample computation delay, ``feedback``, ``poles`` and
``stability_margins``. The project's own :func:`pid_loop_matrix` is kept only because a test
checks it against python-control's closed loop.

The analysis reads a controller through its :class:`LinearFeedback` (the method
``linear_feedback()`` of :class:`~hydroservo.PID` and :class:`~hydroservo.PIDFF`, or of any
controller that offers one), not through its class: so this module stands below the controllers,
and the PID design of ``PID.for_plant`` can use it.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from dataclasses import dataclass
from typing import Protocol, Union

import numpy as np

from .. import _validate as v
from ..errors import ParameterError, ParameterTypeError
from ..plants.cylinder import PlantParams, valve_root

__all__ = ["LinearFeedback", "HasLinearFeedback", "FeedbackLike", "feedback_of", "linearize", "discretize_zoh",
           "pid_loop_matrix", "pid_spectral_radius", "plant_ss", "sampled_plant", "pid_controller_ss", "pid_loop", "LoopAnalysis",
           "analyze_pid_loop", "analyze_pid_continuous", "max_stable_dt", "sampled_spectral_radius"]


@dataclass(frozen=True)
class LinearFeedback:
    """The sampled linear feedback of a PID-type controller, as the loop analysis reads it.

    u = C(z)·e − kp_L·P_L, with C the PID exactly as :func:`hydroservo.controllers.pid.pid_step`
    computes it (:func:`pid_controller_ss`): gains ``kp`` [V/m], ``ki`` [V/(m·s)], ``kd``
    [V·s/m], derivative filter ``tau_d`` [s], and the load-pressure feedback ``kp_L`` [V/Pa] of a
    PIDFF (0 for a PID). A feed-forward acts outside the loop and has no place here.
    """

    kp: float
    ki: float
    kd: float
    tau_d: float
    kp_L: float = 0.0

    def __post_init__(self):
        for name in ("kp", "ki", "kd", "kp_L"):
            object.__setattr__(self, name, v.real(f"LinearFeedback.{name}", getattr(self, name)))
        object.__setattr__(self, "tau_d", v.nonnegative("LinearFeedback.tau_d", self.tau_d))

    def pid_part(self) -> "LinearFeedback":
        """The PID alone: this feedback without its load-pressure term (kp_L = 0)."""
        return dataclasses.replace(self, kp_L=0.0)


class HasLinearFeedback(Protocol):
    """A controller the loop analysis can read: :class:`~hydroservo.PID`, :class:`~hydroservo.PIDFF`."""

    def linear_feedback(self) -> LinearFeedback: ...


#: What the loop analysis takes for a controller.
FeedbackLike = Union[LinearFeedback, HasLinearFeedback]


def feedback_of(controller: FeedbackLike, name: str = "controller", *, pressure: bool = True) -> LinearFeedback:
    """``controller``'s :class:`LinearFeedback`: itself if it is one, else what its method
    ``linear_feedback()`` returns. A loop that models no pressure feedback (``pressure=False``)
    refuses a kp_L ≠ 0."""
    if isinstance(controller, LinearFeedback):
        fb = controller
    else:
        method = getattr(controller, "linear_feedback", None)
        if not callable(method):
            raise ParameterTypeError(name, controller, "a hydroservo.PID or hydroservo.PIDFF (a controller with a "
                                     "linear_feedback() method)")
        fb = method()
        if not isinstance(fb, LinearFeedback):
            raise ParameterTypeError(f"{type(controller).__name__}.linear_feedback()", fb,
                                     "a hydroservo.linear.loop.LinearFeedback")
    if not pressure and fb.kp_L != 0.0:
        raise ParameterError(name, controller, "a loop without load-pressure feedback (kp_L = 0); "
                             "hs.loop_margins takes a PIDFF's kp_L")
    return fb


def linearize(plant: PlantParams, u0: float = 0.0, p_load0: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Jacobians (A, B) of eqs. (1), (2), (5) in the state (y, ẏ, P_L) at (u0, P_L0).

    At u0 = 0 the valve term ∂Q_L/∂P_L vanishes and the pressure gain is k_t·√(Ps − sign·P_L0).
    """
    if not isinstance(plant, PlantParams):
        raise ParameterTypeError("plant", plant, "a hydroservo.PlantParams")
    u0, p0 = v.real("u0", u0), v.real("p_load0", p_load0)
    s = np.sign(u0) if u0 != 0 else 1.0  # the side of sign(u) at u0 = 0
    root, ok = valve_root(s, p0, plant.Ps)  # eq. (5)
    if not ok or root == 0.0:
        raise ParameterError("p_load0", p0, f"|P_L0| < Ps = {plant.Ps}")
    c = plant.pressure_gain  # 4β_e/V_t of eq. (2)
    dq_dp = -plant.kt * u0 * s / (2.0 * root)
    a = np.array([
        [0.0, 1.0, 0.0],
        [0.0, -plant.B / plant.m, plant.A / plant.m],
        [0.0, -c * plant.A, c * (-plant.Ct + dq_dp)],
    ])
    b = np.array([0.0, 0.0, c * plant.kt * root])
    return a, b


def discretize_zoh(a: np.ndarray, b: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order-hold discretisation of ẋ = Ax + Bu over one period dt."""
    from scipy.linalg import expm  # here, not at import: scipy.linalg is a fifth of `import hydroservo`

    n = a.shape[0]
    m = np.zeros((n + 1, n + 1))
    m[:n, :n] = a * dt
    m[:n, n] = b * dt
    e = expm(m)
    return e[:n, :n], e[:n, n]


def pid_loop_matrix(plant: PlantParams, pid: FeedbackLike, dt: float) -> np.ndarray:
    """State matrix of the linearised sampled loop PID + ZOH + plant (regulation, e = −y).

    The loop state is (y, ẏ, P_L, ∫e, e_prev, D) with the PID exactly as implemented in
    :func:`hydroservo.controllers.pid.pid_step` (backward-difference derivative, filter τ_d).
    """
    pid = feedback_of(pid, "pid", pressure=False)
    dt = v.positive("dt", dt)
    ad, bd = discretize_zoh(*linearize(plant), dt)
    tau = pid.tau_d
    c = np.array([-1.0, 0.0, 0.0])
    d_row = np.zeros(6)
    d_row[:3] = c / (tau + dt)
    d_row[4] = -1.0 / (tau + dt)
    d_row[5] = tau / (tau + dt)
    u_row = np.zeros(6)
    u_row[:3] = pid.kp * c
    u_row[3] = pid.ki
    u_row += pid.kd * d_row
    z = np.zeros((6, 6))
    z[:3, :] = np.outer(bd, u_row)
    z[:3, :3] += ad
    z[3, :3] = dt * c
    z[3, 3] = 1.0
    z[4, :3] = c
    z[5, :] = d_row
    return z


def pid_spectral_radius(plant: PlantParams, pid: FeedbackLike, dt: float) -> float:
    """Largest |eigenvalue| of :func:`pid_loop_matrix`: the sampled loop is stable iff < 1."""
    return float(np.max(np.abs(np.linalg.eigvals(pid_loop_matrix(plant, pid, dt)))))


@dataclass(frozen=True)
class LoopAnalysis:
    """Stability and margins of a linearised PID loop (python-control).

    Attributes
    ----------
    dt : float or None
        Sampling period [s]; None for the continuous-time loop.
    delay_samples : int
        Computation delay of the sampled loop [samples].
    poles : numpy.ndarray
        Closed-loop poles (z-plane if sampled, s-plane if continuous).
    spectral_radius : float
        max |pole| (sampled loop; stable iff < 1). For the continuous loop, exp(max Re(s)·1 s)
        is not used: see ``max_real_part``.
    max_real_part : float
        max Re(pole) [1/s] of the continuous loop, or the equivalent ln(spectral radius)/dt of
        the sampled one.
    gain_margin : float
        Gain margin of the open loop C·P (a factor; inf if the phase never crosses −180°).
    phase_margin : float
        Phase margin [deg].
    crossover : float
        Gain-crossover frequency [rad/s] (NaN if none).
    """

    dt: float | None
    delay_samples: int
    poles: np.ndarray
    spectral_radius: float
    max_real_part: float
    gain_margin: float
    phase_margin: float
    crossover: float

    @property
    def stable(self) -> bool:
        return self.max_real_part < 0.0


def plant_ss(plant: PlantParams, u0: float = 0.0, p_load0: float = 0.0):
    """The linearised plant of :func:`linearize` as a continuous python-control state space, u → y."""
    import control

    a, b = linearize(plant, u0, p_load0)
    return control.ss(a, b.reshape(3, 1), np.array([[1.0, 0.0, 0.0]]), np.zeros((1, 1)))


def pid_controller_ss(pid: FeedbackLike, dt: float | None):
    """The PID as a python-control state space from e to u.

    Sampled (``dt`` > 0): exactly :func:`hydroservo.controllers.pid.pid_step` — state
    (∫e, e_{k−1}, D_{k−1}), rectangular integral of past errors, backward-difference derivative
    through the backward-Euler filter 1/(τ_d·s + 1). Continuous (``dt`` None):
    kp + ki/s + kd·s/(τ_d·s + 1), which needs τ_d > 0 to be proper, so τ_d = 0 is realised as
    the ideal PID's transfer function (improper) for pole computation only.
    """
    import control

    pid = feedback_of(pid, "pid", pressure=False)
    if dt is None:
        s = control.tf("s")
        deriv = pid.kd * s if pid.tau_d == 0.0 else pid.kd * s / (pid.tau_d * s + 1)
        return pid.kp + pid.ki / s + deriv
    dt = v.positive("dt", dt)
    g = 1.0 / (pid.tau_d + dt)
    a = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, -g, pid.tau_d * g]])
    b = np.array([[dt], [1.0], [g]])
    c = np.array([[pid.ki, -pid.kd * g, pid.kd * pid.tau_d * g]])
    d = np.array([[pid.kp + pid.kd * g]])
    return control.ss(a, b, c, d, dt)


def sampled_plant(plant: PlantParams, dt: float, delay_samples: int = 0):
    """z^−delay·P_zoh: :func:`plant_ss` discretised with a zero-order hold (``c2d``), behind
    ``delay_samples`` samples of computation delay, as a python-control state space."""
    import control

    pd = control.c2d(plant_ss(plant), dt, "zoh")
    if delay_samples:
        pd = control.ss(control.tf([1.0], [1.0] + [0.0] * delay_samples, dt)) * pd
    return pd


def pid_loop(plant: PlantParams, pid: FeedbackLike, dt: float, delay_samples: int = 0):
    """Open loop L = C·(z^−delay)·P_zoh and closed loop T = L/(1 + L) of the sampled PID, as
    python-control systems (:func:`sampled_plant`; ``feedback``)."""
    import control

    dt = v.positive("dt", dt)
    delay = v.integer("delay_samples", delay_samples, 0)
    pd = sampled_plant(plant, dt, delay)
    open_loop = control.series(pd, pid_controller_ss(pid, dt))
    return open_loop, control.feedback(open_loop, 1)


def _margins(open_loop) -> tuple[float, float, float]:
    import control

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        gm, pm, _sm, _wpc, wgc, _wms = control.stability_margins(open_loop)
    return float(gm), float(pm), float(wgc)


def analyze_pid_loop(plant: PlantParams, pid: FeedbackLike, dt: float, delay_samples: int = 0) -> LoopAnalysis:
    """Poles, spectral radius and margins of the linearised sampled PID loop (python-control)."""
    open_loop, closed = pid_loop(plant, pid, dt, delay_samples)
    import control

    poles = np.asarray(control.poles(closed))
    rho = float(np.max(np.abs(poles)))
    gm, pm, wgc = _margins(open_loop)
    return LoopAnalysis(float(dt), int(delay_samples), poles, rho, math.log(rho) / dt if rho > 0 else -math.inf,
                        gm, pm, wgc)


def analyze_pid_continuous(plant: PlantParams, pid: FeedbackLike) -> LoopAnalysis:
    """Poles and margins of the continuous-time PID loop kp + ki/s + kd·s on the linearised plant."""
    import control

    open_loop = control.series(control.tf(plant_ss(plant)), pid_controller_ss(pid, None))
    closed = control.feedback(open_loop, 1)
    poles = np.asarray(control.poles(closed))
    gm, pm, wgc = _margins(open_loop)
    return LoopAnalysis(None, 0, poles, math.nan, float(np.max(poles.real)), gm, pm, wgc)


def sampled_spectral_radius(plant: PlantParams, pid: FeedbackLike, dt: float, delay_samples: int = 0) -> float:
    """max |pole| of python-control's closed sampled loop (:func:`pid_loop`), without the margins."""
    import control

    _, closed = pid_loop(plant, pid, dt, delay_samples)
    return float(np.max(np.abs(control.poles(closed))))


def max_stable_dt(plant: PlantParams, pid: FeedbackLike, lo: float = 1e-7, hi: float = 1e-2, delay_samples: int = 0,
                  rel_tol: float = 1e-3) -> float:
    """Largest sampling period in [lo, hi] at which the sampled PID loop is stable (bisection on
    log dt; assumes one stability boundary). Returns ``hi`` if stable there, NaN if unstable at ``lo``."""
    def stable(dt):
        return sampled_spectral_radius(plant, pid, dt, delay_samples) < 1.0

    if stable(hi):
        return float(hi)
    if not stable(lo):
        return math.nan
    while hi / lo > 1.0 + rel_tol:
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if stable(mid) else (lo, mid)
    return float(lo)
