"""Sampled-data simulation: a discrete controller with zero-order hold on the continuous plant.

:func:`simulate` runs one closed loop, :func:`hydroservo.simulate_batch` many; both go through
the same compiled loop (:mod:`hydroservo.simulation.kernel`, whose docstring gives the order of operations
inside a sample). :func:`simulate_open_loop` integrates the plant alone.

A run stops early, keeping every sample computed so far, when |P_L| reaches Ps (the valve law
has no real root, Assumption 4), when θ̂1 reaches 0 (the control law divides by it), when a
value becomes non-finite, when |y| exceeds ``position_limit``, or when |e| = |x_d − y| exceeds
``tracking_bound`` (status ``lost_tracking``); the result's ``status``,
``t_stop`` and ``message`` say which and when.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .. import _validate as v
from .. import status as st
from .dispatch import plant_check, plant_sample
from ..signals.disturbances import as_disturbance, evaluate_signal
from .execute import Run, as_reference, check_seed, execute, initial_state
from .inputs import readonly, tables
from ..errors import ParameterError, ParameterTypeError
from ..plants.cylinder import PlantParams, acceleration, lumped_disturbance
from ..registry import entry_for_controller, entry_for_plant
from ..outcomes.results import OpenLoopResult, SimulationResult
from ..status import Status
from .settings import RunSettings, check_run_value, resolve_substeps

__all__ = ["simulate", "simulate_open_loop"]


@njit(cache=True)
def open_loop_kernel(ptag, p, x0, u, force_tab, force_scale, flow_tab, flow_scale, dt, nsub, position_limit):
    """Integrate the plant with the held voltages ``u``; x[k] is the state at t_k."""
    n = u.shape[0]
    x_log = np.empty((n + 1, x0.shape[0]))
    x = x0.copy()
    x_log[0] = x
    for k in range(n):
        code = plant_sample(ptag, x, u[k], k, nsub, dt, force_tab, force_scale, flow_tab, flow_scale, p)
        if code != st.OK:
            return x_log, k + 1, code
        code = plant_check(ptag, x, position_limit)
        if code != st.OK:
            return x_log, k + 1, code
        x_log[k + 1] = x
    return x_log, n + 1, st.OK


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


def check_plant(plant, field_name: str = "plant"):
    """``plant`` if it is a registered plant model's parameters, else a clear error."""
    if not isinstance(plant, PlantParams):
        raise ParameterTypeError(field_name, plant, "a hydroservo.PlantParams (or a registered plant model)")
    entry_for_plant(plant)
    return plant


def check_controller(controller, field_name: str = "controller"):
    entry_for_controller(controller)
    return controller


def run_options(*, duration, dt, substeps, position_limit, steady_window, plants):
    """Validate the settings every run of a call shares (each checked by its
    :class:`~hydroservo.simulation.settings.RunSettings` field; substeps resolved for
    ``plants``); returns (n_intervals, nsub, position_limit, steady_window)."""
    n = v.sample_count(duration, dt)
    nsub = resolve_substeps(plants, dt, substeps)
    position_limit = check_run_value("position_limit", position_limit)
    steady_window = check_run_value("steady_window", steady_window)
    if not math.isfinite(steady_window / dt):
        raise ParameterError("steady_window", steady_window, f"a window of a finite number of samples of dt = {dt} s")
    return n, nsub, position_limit, steady_window


def check_delay(field_name: str, delay) -> int:
    return check_run_value("delay_samples", delay, field_name)


def build_result(run: Run, raw, i: int, n: int, dt: float, nsub: int, steady_window: float,
                 arithmetic: str = "exact") -> SimulationResult:
    """The :class:`SimulationResult` of run ``i`` of an :func:`~hydroservo.simulation.execute.execute` call."""
    every = raw.log_every
    m_valid = int(raw.n_valid[i])
    code = int(raw.status[i])
    rows = -(-m_valid // every)  # logged rows that hold valid samples

    def kept(a):  # the rows of the logged samples that are valid (the array itself where that is all of it)
        return a if every == 1 and a.shape[0] == rows else a[::every][:rows]

    t_all = np.arange(n) * dt
    t = kept(t_all)
    s = raw.series[i]
    x = s["x"][:rows]
    force, force_rate, flow = (kept(a) for a in raw.inputs_at_samples(i))
    x_ob = paper_states_kernel(np.ascontiguousarray(x[:, :3]), force, force_rate, flow, run.plant.to_array())
    ce = run.controller_entry
    logged = s["logged"][:rows]
    x_hat, theta_hat = ce.state.estimates(logged)  # the columns its state declaration names x̂, θ̂
    est = ce.has_estimates
    status = Status.from_code(code)
    return SimulationResult(
        t=t, x_ref=readonly(kept(raw.x_ref[i])), x=x, x_ob=x_ob, y_meas=s["y_meas"][:rows], u=s["u"][:rows],
        x_hat=x_hat, theta_hat=theta_hat,
        aux=s["aux"][:rows], valve_root=s["valve_root"][:rows] if est else None,
        status=status, t_stop=raw.t_stop(i, n, dt),
        plant=run.plant, controller=run.controller, reference=run.reference, dt=float(dt),
        duration=float(t_all[-1]), seed=run.seed, noise_std=run.noise_std,
        pressure_noise_std=run.pressure_noise_std, substeps=nsub, disturbance=run.disturbance,
        delay_samples=run.delay_samples, summary=raw.acc[i].copy(), steady_window=float(steady_window),
        log_every=every, logged=logged if len(ce.logged) else None, arithmetic=arithmetic,
    )


def simulate(
    plant: PlantParams,
    controller,
    reference,
    duration: float | None = RunSettings.duration,
    dt: float = RunSettings.dt,
    *,
    seed: int | None = 0,
    disturbance=RunSettings.disturbance,
    noise_std: float = RunSettings.noise_std,
    pressure_noise_std: float = RunSettings.pressure_noise_std,
    substeps: int = RunSettings.substeps,
    x0=None,
    position_limit: float = RunSettings.position_limit,
    delay_samples: int = RunSettings.delay_samples,
    steady_window: float = RunSettings.steady_window,
    tracking_bound: float | None = RunSettings.tracking_bound,
    decimate: int = 1,
    arithmetic: str = RunSettings.arithmetic,
) -> SimulationResult:
    """Simulate one closed loop: a sampled controller on the continuous plant.

    The order of operations in a sample is documented in :mod:`hydroservo.simulation.kernel`.

    Parameters
    ----------
    plant : PlantParams
        The true plant: :class:`~hydroservo.PlantParams` (the paper's ideal valve) or another
        registered plant model such as :class:`~hydroservo.ServoValvePlantParams`.
    controller : FOFA, LOFC, PID or another registered controller
        The controller and its gains. It carries its own design knowledge (nominal Ps and
        u_max); the simulator never passes it the true plant.
    reference : str, reference object or callable
        ``"sine1"``, ``"sine2"``, ``"p2p"``, an object with ``evaluate(t) -> (n, 4)``, or a
        callable ``f(t) -> (x, ẋ, ẍ, x⃛)``.
    duration : float, optional
        Simulated time [s], a whole multiple of ``dt``; defaults to the reference's own.
    dt : float
        Controller sampling period Ts [s]. Paper: 0.5 ms.
    seed : int or None
        Seed of the measurement noise (each run has its own generator, seeded from this).
    disturbance : "paper", None, callable or Disturbance
        ``"paper"`` (default) is d(t) = 2 sin t of Section 4; a callable is a lumped d(t).
    noise_std, pressure_noise_std : float
        Standard deviations of white noise on the measured y [m] and P_L [Pa].
    substeps : int or None
        RK4 steps of the plant per sample; None (default) derives them from the plant's fastest
        mode and ``dt`` (:meth:`~hydroservo.PlantParams.substeps_for`). An explicit value wins,
        but one that would make the integration unstable is refused.
    x0 : 3 floats, optional
        Initial plant state (y, ẏ, P_L) (a servo valve's spool may follow); rest by default.
    position_limit : float
        |y| beyond which the run is declared diverged [m].
    delay_samples : {0, 1}
        0: u_k acts on [t_k, t_{k+1}) (the paper's timing); 1: on [t_{k+1}, t_{k+2}), as a
        controller that needs one period to compute.
    steady_window : float
        Final window [s] of the steady-state metrics kept in ``result.summary``.
    tracking_bound : float or None
        |e| = |x_d − y| [m] beyond which the run stops with status ``lost_tracking``; None
        (default): 20 % of the reference's peak-to-peak range over the run, at least 1 cm, at
        most stroke/2, plus the initial error |x_d(0) − y(0)|
        (:func:`~hydroservo.simulation.settings.default_tracking_bound`).
    decimate : int
        Keep every ``decimate``-th sample of the time series (1, the default: every sample).
        The run itself and its ``summary`` (the metrics of :func:`hydroservo.metrics` over the
        run's own window) still see every sample; a long run's logs take 1/``decimate`` of the
        memory (the reference and input tables are still whole: a run longer than those allow
        is refused, naming the figures).
    arithmetic : {"exact", "fast"}
        "exact" (default): the kernels' arithmetic as written, the same bits on every call;
        "fast": the loop compiled with LLVM's fast-math flags (NaN and inf still checked)
        and the observer's |x|^(2/3) computed without ``pow`` (:mod:`hydroservo.fast_functions`),
        faster, with results that differ from the exact ones in the last bits, which a sliding
        mode carries to the per-cent level of its error metrics; the same whether the loop was
        compiled or loaded from the cache, not across numba versions or CPUs (docs/performance.md,
        "Fast arithmetic"). Compiled on first use.

    Returns
    -------
    SimulationResult
        Time series, status and provenance of the run (see its docstring).
    """
    plant = check_plant(plant)
    check_controller(controller)
    ref = as_reference(reference)
    if duration is None:
        duration = ref.default_duration
    n, nsub, position_limit, steady_window = run_options(duration=duration, dt=dt, substeps=substeps,
                                                         position_limit=position_limit, steady_window=steady_window,
                                                         plants=[plant])
    run = Run(plant, controller, ref, check_seed("seed", seed), check_run_value("noise_std", noise_std),
              check_run_value("pressure_noise_std", pressure_noise_std), check_delay("delay_samples", delay_samples),
              initial_state(plant, x0), as_disturbance(disturbance), check_run_value("tracking_bound", tracking_bound))
    arithmetic = check_run_value("arithmetic", arithmetic)
    raw = execute([run], n + 1, dt, nsub, position_limit, steady_window, keep_series=True,
                  log_every=v.integer("decimate", decimate, 1), arithmetic=arithmetic)
    return build_result(run, raw, 0, n + 1, dt, nsub, steady_window, arithmetic)


def simulate_open_loop(
    plant: PlantParams,
    u,
    duration: float,
    dt: float = RunSettings.dt,
    *,
    disturbance=None,
    substeps: int = RunSettings.substeps,
    x0=None,
    position_limit: float = RunSettings.position_limit,
) -> OpenLoopResult:
    """Integrate the plant alone with a held (zero-order-hold) valve voltage.

    Parameters
    ----------
    plant : PlantParams or another registered plant model
    u : array_like of shape (N,) or callable
        One voltage per sample, held on [t_k, t_{k+1}), N = duration/dt; or ``u(t)``,
        evaluated at the sample times. Saturated to ±u_max like the real valve.
    duration, dt : float
        Simulated time and sample period [s].
    disturbance : None, "paper", callable or Disturbance
        None by default.
    substeps : int or None
        RK4 steps per sample; None derives them from the plant (as for :func:`simulate`).
    x0 : 3 floats, optional
        Initial (y, ẏ, P_L) (a servo valve's spool may follow); rest by default.
    position_limit : float
        |y| beyond which the run stops [m].

    Returns
    -------
    OpenLoopResult
        ``t`` (N+1,), ``x`` (N+1, nx) with x[k] the state at t[k], ``u``, ``status``.
    """
    plant = check_plant(plant)
    entry = entry_for_plant(plant)
    n = v.sample_count(duration, dt)
    nsub = resolve_substeps([plant], dt, substeps)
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
    x0 = initial_state(plant, x0)
    force_spec, flow_spec = as_disturbance(disturbance).kernel_tables(plant)
    ftab, _, fscale = tables([force_spec], n + 1, dt, nsub)
    qtab, _, qscale = tables([flow_spec], n + 1, dt, nsub)
    x, n_valid, code = open_loop_kernel(entry.tag(), plant.to_array(), x0, np.ascontiguousarray(u_arr),
                                        ftab[0], fscale[0], qtab[0], qscale[0], dt, nsub,
                                        check_run_value("position_limit", position_limit))
    m = int(n_valid)
    status = Status.from_code(code)
    u_applied = np.clip(u_arr, -plant.u_max, plant.u_max)
    return OpenLoopResult(t=t[:m], x=x[:m], u=u_applied[: max(m - 1, 0)], status=status,
                          t_stop=float(t[min(m, n)]) if status != Status.OK else float(t[-1]), plant=plant)
