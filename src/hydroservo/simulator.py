"""Sampled-data simulation: a discrete controller with zero-order hold on the continuous plant.

Order of operations in one sample ``k`` (t_k = k·dt), for k = 0 … N:

1. **Measure.** ``y_k = y(t_k) + n_y[k]`` and ``P_L,k = P_L(t_k) + n_p[k]`` (seeded noise).
2. **Log** the plant state x(t_k) and the controller's estimates x̂_k, θ̂_k *before* they are
   updated with this sample.
3. **Control.** The controller computes u_k from y_k, P_L,k, the reference at t_k and its
   state, saturates it to ±u_max, then advances its observer, adaptation and integrators by
   one explicit-Euler step of length dt (they use u_k, the voltage actually applied).
4. **Hold and integrate.** u_k is held on [t_k, t_{k+1}) while the plant (eqs. 1, 2, 5) is
   integrated by ``substeps`` classical RK4 steps; L(t) and Q_E(t) are evaluated at each
   RK4 stage time. The last sample (k = N) is measured and controlled but not integrated.

A run stops early, keeping every sample computed so far, when |P_L| reaches Ps (the valve law
has no real root, Assumption 4), when θ̂1 reaches 0 (the control law divides by it), when a
value becomes non-finite, or when |y| exceeds ``position_limit``; the result's ``status``,
``t_stop`` and ``message`` say which and when.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from . import _validate as v
from .controllers import FOFA, LOFC, PID
from .controllers._common import KIND_FOFA, KIND_LOFC, N_STATE, S_TH, S_XH
from .controllers.fofa import fofa_init, fofa_step
from .controllers.lofc import lofc_init, lofc_step
from .controllers.pid import pid_init, pid_step
from .disturbances import as_disturbance, evaluate_signal
from .errors import ParameterError, ParameterTypeError
from .plant import P_PS, P_UMAX, PlantParams, acceleration, hold_sample, lumped_disturbance
from .references import CallableReference, reference as named_reference
from .results import OpenLoopResult, SimulationResult, STATUS_NAMES

__all__ = ["simulate", "simulate_open_loop"]

ST_OK, ST_PRESSURE, ST_THETA1, ST_NONFINITE, ST_POSITION = 0, 1, 2, 3, 4


@njit(cache=True)
def _finite3(x):
    return math.isfinite(x[0]) and math.isfinite(x[1]) and math.isfinite(x[2])


@njit(cache=True)
def closed_loop_kernel(kind, cp, p, x0, ref, force_grid, flow_grid, noise_y, noise_p, dt, nsub, position_limit):
    """One closed-loop run on plain arrays (callable from a parallel loop).

    Returns (x, y_meas, x_hat, theta_hat, u, aux, R, n_valid, status). Rows past ``n_valid``
    are not filled.
    """
    n = ref.shape[0]
    x_log = np.empty((n, 3))
    y_log = np.empty(n)
    xh_log = np.empty((n, 4))
    th_log = np.empty((n, 3))
    u_log = np.empty(n)
    aux_log = np.empty(n)
    root_log = np.empty(n)
    st = np.zeros(N_STATE)
    x = x0.copy()
    p_supply, u_max = p[P_PS], p[P_UMAX]
    status = ST_OK
    n_valid = n
    for k in range(n):
        y_m = x[0] + noise_y[k]  # 1. measure
        p_m = x[2] + noise_p[k]
        if k == 0:
            if kind == KIND_FOFA:
                fofa_init(st, cp, y_m)
            elif kind == KIND_LOFC:
                lofc_init(st, cp, y_m)
            else:
                pid_init(st, cp, y_m)
        x_log[k, 0], x_log[k, 1], x_log[k, 2] = x[0], x[1], x[2]  # 2. log
        y_log[k] = y_m
        for i in range(4):
            xh_log[k, i] = st[S_XH + i]
        for i in range(3):
            th_log[k, i] = st[S_TH + i]
        xd, xd1, xd2, xd3 = ref[k, 0], ref[k, 1], ref[k, 2], ref[k, 3]
        if kind == KIND_FOFA:  # 3. control
            u, aux, root, cstat = fofa_step(st, cp, xd, xd1, xd2, xd3, y_m, p_m, p_supply, u_max, dt)
        elif kind == KIND_LOFC:
            u, aux, root, cstat = lofc_step(st, cp, xd, xd1, xd2, xd3, y_m, p_m, p_supply, u_max, dt)
        else:
            u, aux, root, cstat = pid_step(st, cp, xd, y_m, u_max, dt)
        if cstat != 0:
            status, n_valid = cstat, k
            break
        if not (math.isfinite(u) and math.isfinite(aux)):
            status, n_valid = ST_NONFINITE, k
            break
        u_log[k] = u
        aux_log[k] = aux
        root_log[k] = root
        if k == n - 1:
            break
        pstat = hold_sample(x, u, k, nsub, dt, force_grid, flow_grid, p)  # 4. hold and integrate
        if pstat != 0:
            status, n_valid = ST_PRESSURE, k + 1
            break
        if not _finite3(x):
            status, n_valid = ST_NONFINITE, k + 1
            break
        if abs(x[0]) > position_limit:
            status, n_valid = ST_POSITION, k + 1
            break
    return x_log, y_log, xh_log, th_log, u_log, aux_log, root_log, n_valid, status


@njit(cache=True)
def open_loop_kernel(p, x0, u, force_grid, flow_grid, dt, nsub, position_limit):
    """Integrate the plant with the held voltages ``u`` (saturated to ±u_max).

    Returns (x, n_valid, status); x[k] is the state at t_k, for k = 0 … len(u).
    """
    n = u.shape[0]
    x_log = np.empty((n + 1, 3))
    x = x0.copy()
    x_log[0, 0], x_log[0, 1], x_log[0, 2] = x[0], x[1], x[2]
    u_max = p[P_UMAX]
    for k in range(n):
        uk = min(max(u[k], -u_max), u_max)
        if hold_sample(x, uk, k, nsub, dt, force_grid, flow_grid, p) != 0:
            return x_log, k + 1, ST_PRESSURE
        if not _finite3(x):
            return x_log, k + 1, ST_NONFINITE
        if abs(x[0]) > position_limit:
            return x_log, k + 1, ST_POSITION
        x_log[k + 1, 0], x_log[k + 1, 1], x_log[k + 1, 2] = x[0], x[1], x[2]
    return x_log, n + 1, ST_OK


@njit(cache=True)
def paper_states_kernel(x, force, force_rate, flow, p):
    """The states x_ob = (y, ẏ, ÿ, d) of eq. (8) from the physical state and inputs."""
    n = x.shape[0]
    out = np.empty((n, 4))
    for k in range(n):
        out[k, 0] = x[k, 0]
        out[k, 1] = x[k, 1]
        out[k, 2] = acceleration(x[k, 1], x[k, 2], force[k], p)
        out[k, 3] = lumped_disturbance(force[k], force_rate[k], flow[k], p)
    return out


# --------------------------------------------------------------------------- Python layer


def _check_plant(plant) -> PlantParams:
    if not isinstance(plant, PlantParams):
        raise ParameterTypeError("plant", plant, "a hydroservo.PlantParams")
    return plant


def _initial_state(plant: PlantParams, x0) -> np.ndarray:
    if x0 is None:
        return np.zeros(3)
    x = np.array(v.vector("x0", x0, 3))
    if abs(x[2]) >= plant.Ps:
        raise ParameterError("x0[2] (P_L)", float(x[2]), f"|P_L| < Ps = {plant.Ps} Pa (Assumption 4)")
    return x


def _input_grids(plant: PlantParams, disturbance, n: int, dt: float, nsub: int):
    """L and Q_E on the half-sub-step grid, and L̇ at the sample times (for d of eq. 7)."""
    dist = as_disturbance(disturbance)
    t_grid = np.arange(2 * n * nsub + 1) * (dt / (2 * nsub))
    force, flow = dist.grids(plant, t_grid)
    stride = 2 * nsub
    force_rate = np.gradient(force, t_grid)[::stride] if dist.force is not None else np.zeros(n + 1)
    return dist, force, flow, force[::stride].copy(), force_rate, flow[::stride].copy()


def _as_reference(ref):
    if isinstance(ref, str):
        return named_reference(ref)
    if hasattr(ref, "evaluate"):
        return ref
    if callable(ref):
        return CallableReference(ref)
    raise ParameterTypeError("reference", ref, "a name ('sine1', 'sine2', 'p2p'), a reference object or a callable")


def simulate(
    plant: PlantParams,
    controller: FOFA | LOFC | PID,
    reference,
    duration: float | None = None,
    dt: float = 5e-4,
    *,
    seed: int | None = 0,
    disturbance="paper",
    noise_std: float = 0.0,
    pressure_noise_std: float = 0.0,
    substeps: int = 1,
    x0=None,
    position_limit: float = 10.0,
) -> SimulationResult:
    """Simulate one closed loop: a sampled controller on the continuous plant.

    Parameters
    ----------
    plant : PlantParams
        The true plant.
    controller : FOFA, LOFC or PID
        The controller and its gains.
    reference : str, reference object or callable
        ``"sine1"``, ``"sine2"``, ``"p2p"``, an object with ``evaluate(t) -> (n, 4)``, or a
        callable ``f(t) -> (x, ẋ, ẍ, x⃛)``.
    duration : float, optional
        Simulated time [s], a whole multiple of ``dt``; defaults to the reference's own.
    dt : float
        Controller sampling period Ts [s]. Paper: 0.5 ms.
    seed : int or None
        Seed of the measurement noise (one ``numpy.random.Generator`` per run).
    disturbance : "paper", None, callable or Disturbance
        ``"paper"`` (default) is d(t) = 2 sin t of Section 4; a callable is a lumped d(t).
    noise_std, pressure_noise_std : float
        Standard deviations of white noise on the measured y [m] and P_L [Pa].
    substeps : int
        RK4 steps of the plant per sample.
    x0 : 3 floats, optional
        Initial plant state (y, ẏ, P_L); rest by default.
    position_limit : float
        |y| beyond which the run is declared diverged [m].

    Returns
    -------
    SimulationResult
        Time series, status and provenance of the run (see its docstring).
    """
    plant = _check_plant(plant)
    if not isinstance(controller, (FOFA, LOFC, PID)):
        raise ParameterTypeError("controller", controller, "a hydroservo.FOFA, LOFC or PID")
    ref = _as_reference(reference)
    if duration is None:
        duration = ref.default_duration
    n = v.sample_count(duration, dt)
    nsub = v.integer("substeps", substeps, 1)
    noise_std = v.nonnegative("noise_std", noise_std)
    pressure_noise_std = v.nonnegative("pressure_noise_std", pressure_noise_std)
    position_limit = v.positive("position_limit", position_limit)
    if seed is not None:
        seed = v.integer("seed", seed, 0)
    x0 = _initial_state(plant, x0)

    t = np.arange(n + 1) * dt
    x_ref = np.ascontiguousarray(ref.evaluate(t), dtype=float)
    if x_ref.shape != (n + 1, 4):
        raise ParameterError("reference", f"evaluate() returned shape {x_ref.shape}", f"shape ({n + 1}, 4)")
    if not np.all(np.isfinite(x_ref)):
        bad = t[np.argmax(~np.all(np.isfinite(x_ref), axis=1))]
        raise ParameterError("reference", f"NaN/inf at t = {bad} s", "finite values (x, ẋ, ẍ, x⃛) at every sample")
    dist, force_grid, flow_grid, force_s, force_rate_s, flow_s = _input_grids(plant, disturbance, n, dt, nsub)

    rng = np.random.default_rng(seed)
    noise_y = noise_std * rng.standard_normal(n + 1)
    noise_p = pressure_noise_std * rng.standard_normal(n + 1)

    p = plant.to_array()
    x, y_meas, x_hat, theta_hat, u, aux, root, n_valid, status = closed_loop_kernel(
        controller.kind, controller.to_array(), p, x0, x_ref, force_grid, flow_grid,
        noise_y, noise_p, dt, nsub, position_limit,
    )
    m = int(n_valid)
    # Rows up to m hold plant samples; the controller's outputs exist for rows < m_u.
    x_ob = paper_states_kernel(x[:m], force_s[:m], force_rate_s[:m], flow_s[:m], p)
    model_based = not isinstance(controller, PID)
    return SimulationResult(
        t=t[:m],
        x_ref=x_ref[:m],
        x=x[:m],
        x_ob=x_ob,
        y_meas=y_meas[:m],
        u=u[:m],
        x_hat=x_hat[:m] if model_based else None,
        theta_hat=theta_hat[:m] if model_based else None,
        aux=aux[:m],
        valve_root=root[:m] if model_based else None,
        status=STATUS_NAMES[int(status)],
        t_stop=float(t[min(m, n)]) if status != 0 else float(t[-1]),
        plant=plant,
        controller=controller,
        reference=ref,
        dt=float(dt),
        duration=float(duration),
        seed=seed,
        noise_std=noise_std,
        pressure_noise_std=pressure_noise_std,
        substeps=nsub,
        disturbance=dist,
    )


def simulate_open_loop(
    plant: PlantParams,
    u,
    duration: float,
    dt: float = 5e-4,
    *,
    disturbance=None,
    substeps: int = 1,
    x0=None,
    position_limit: float = 10.0,
) -> OpenLoopResult:
    """Integrate the plant alone with a held (zero-order-hold) valve voltage.

    Parameters
    ----------
    plant : PlantParams
    u : array_like of shape (N,) or callable
        One voltage per sample, held on [t_k, t_{k+1}), N = duration/dt; or ``u(t)``,
        evaluated at the sample times. Saturated to ±u_max like the real valve.
    duration, dt : float
        Simulated time and sample period [s].
    disturbance : None, "paper", callable or Disturbance
        None by default.
    substeps : int
        RK4 steps per sample.
    x0 : 3 floats, optional
        Initial (y, ẏ, P_L); rest by default.
    position_limit : float
        |y| beyond which the run stops [m].

    Returns
    -------
    OpenLoopResult
        ``t`` (N+1,), ``x`` (N+1, 3) with x[k] the state at t[k], ``u``, ``status``.
    """
    plant = _check_plant(plant)
    n = v.sample_count(duration, dt)
    nsub = v.integer("substeps", substeps, 1)
    t = np.arange(n + 1) * dt
    if callable(u):
        u_arr = evaluate_signal("u", u, t[:-1])
    else:
        try:
            u_arr = np.asarray(u, dtype=float)
        except (TypeError, ValueError):
            raise ParameterTypeError("u", u, "an array of voltages or a callable u(t)") from None
        if u_arr.ndim == 0:
            u_arr = np.full(n, float(u_arr))
        if u_arr.shape != (n,):
            raise ParameterError("u", f"shape {u_arr.shape}", f"one value per sample: shape ({n},) for duration/dt")
        if not np.all(np.isfinite(u_arr)):
            raise ParameterError("u", "contains NaN/inf", "finite voltages")
    x0 = _initial_state(plant, x0)
    _, force_grid, flow_grid, *_ = _input_grids(plant, disturbance, n, dt, nsub)
    x, n_valid, status = open_loop_kernel(
        plant.to_array(), x0, np.ascontiguousarray(u_arr), force_grid, flow_grid, dt, nsub,
        v.positive("position_limit", position_limit),
    )
    m = int(n_valid)
    u_applied = np.clip(u_arr, -plant.u_max, plant.u_max)
    return OpenLoopResult(t=t[:m], x=x[:m], u=u_applied[: max(m - 1, 0)], status=STATUS_NAMES[int(status)],
                          t_stop=float(t[min(m, n)]) if status != 0 else float(t[-1]), plant=plant)
