"""The project's closed loops written again the way a user would: plain NumPy, and python-control.

Run: ``PYTHONPATH=src python3 benchmarks/reference_loops.py [--repeats N]``

Issue 5, item 7 asks for our compiled closed loop to be compared, on the same inputs and in the
same process, with the same loops written (a) as a plain Python/NumPy per-sample loop and (b) with
python-control. This module holds those two re-implementations, a trajectory-agreement check, and a
``__main__`` that times all three and prints ns per sample, the ratios and the agreement.

What is re-implemented
----------------------
Everything below is written from the paper's equations and the project's docstrings, not from the
numba kernels, in plain Python scalars and small NumPy arrays:

* **Plant** (eqs. 1, 2, 5), state x = (y, ẏ, P_L):
  ``m ÿ = A P_L − B ẏ + L``, ``(V_t / 4β_e) Ṗ_L = −A ẏ − C_t P_L + Q_E + Q_L``,
  ``Q_L = k_t u √(Ps − sign(u) P_L)``, with L = 0 and the paper's disturbance d = 2 sin t realised
  as the flow error ``Q_E = d · m V_t / (4 A β_e)`` (eq. 7 inverted; docs/interpretation.md).
* **Sampled-data timing** (simulator.py's module docstring): at each t_k = k·Ts measure y and P_L
  (noise-free here), compute u_k from the estimates *before* this sample's update, saturate it to
  ±u_max, advance the controller's own state by one step of Ts using the applied u_k, then hold
  u_k and integrate the plant over [t_k, t_k+1) by one classical RK4 step with Q_E evaluated at
  t_k, t_k + Ts/2 and t_k + Ts. The last sample is controlled but not integrated.
* **FOFA** (eqs. 16-21, A14), on the law-(A14) preset ``hs.FOFA.scaled_paper_law()`` (the project's
  v0.1 default: Γ = printed × 1e-4). The project default ``hs.FOFA()`` adapts by the composite
  prediction-error law and removes an initial offset along a blend (controllers/fofa.py), which
  are not re-implemented here: ``FofaLaw`` refuses a FOFA with ``adaptation != "paper"`` or
  ``reach_time > 0``. Levant's observer (16) with the model term θ̂ᵀΦ, Φ = (R·u, −x̂2, −x̂3)
  built with the applied u; backstepping errors of eq. (17) with ẍ̂1 read as the observer rate of
  x̂2; s = c1 e1 + c2 e2 + e3; super-twisting law (21) with β2 = 2εβ1 (Theorem 1) and the
  integral state u_n advanced by −Ts·β2·sign(s)/2; adaptation τ = Φ[χ1(λ + 4ε²) − 4χ2ε] (A14).
* **LOFC**: linear ESO with all poles at −ω0, the same errors (17), u from linear feedback kL·e3,
  τ = Φ·e3.
* **Shared by FOFA and LOFC**: R = √max(Ps − sign(num)·P_L,meas, 1e-6·Ps) (sign(u) = sign of the law's
  numerator, and a floor that keeps 1/R finite); the observer advanced by Euler plus the Taylor
  terms of the integrator chain ("taylor", the default) or by plain Euler; θ̂ advanced by one
  Euler step of the projected law (13)-(14), the step clipped to [θ_min, θ_max]; the start
  x̂ = (y0, 0, 0, 0), θ̂ = θ0, u_n = 0 from the first measurement y0.
* **PID**: e = x1d − y, u = kp e + ki Σ e·Ts (rectangular, past samples) + kd·D, with D the backward
  difference of e filtered by 1/(τ_d s + 1) (backward Euler); on the first sample the previous
  error is the current one, so there is no derivative kick.

The controller laws are written once (``FofaLaw``, ``LofcLaw``, ``PidLaw``: a pure
``step(state, ref, y, p_L, dt) -> (u, next_state)``) and the plant once (``cylinder_rhs``,
``rk4_step``), and both loops below use them: what differs between the two is the loop machinery
a user pays for, which is what the benchmark measures.

How the python-control loop is built (``control_loop``)
-------------------------------------------------------
1. The cylinder is a **continuous** ``control.nlsys`` with states (y, ẏ, P_L), inputs
   (u, q_e) — the valve voltage and the disturbance flow — and outputs (y, ẏ, P_L).
2. The controller is a **discrete** ``control.nlsys(..., dt=Ts)`` whose state is its observer,
   θ̂ and integrals (FOFA: x̂1..x̂4, θ̂1..θ̂3, u_n; LOFC: x̂1..x̂4, θ̂1..θ̂3; PID: ∫e, e_prev, D and a
   "started" flag for the first-sample rule). Its inputs are the reference samples
   (xd, ẋd, ẍd, x⃛d) and the measurements (y, p_L); its output is u. The output function and the
   update function both evaluate the same pure law (python-control calls the output function
   several times per sample, so the law must not mutate its state).
3. python-control refuses to interconnect a continuous with a discrete system
   (``ValueError: Systems have incompatible timebases``), and ``input_output_response`` has no
   sampled-data (zero-order-hold) mode. So, as a user must, the plant is **discretised**: a
   second, discrete ``nlsys(dt=Ts)`` whose update does one RK4 step over Ts with u held, calling
   the continuous system's ``dynamics(t, x, [u, q_e(t)])`` at the four stage times. Q_E(t) is a
   function of time inside that update, not an interconnect input: ``input_output_response``
   only supplies inputs at the sample times, while RK4 needs Q_E at the half step too.
   Its outputs are the measurements (y, p_L).
4. ``control.interconnect([plant_zoh, controller], inplist=[xd, ẋd, ẍd, x⃛d], outlist=[y, u])``
   connects the two by signal name; both are discrete at Ts, so the loop is too.
5. ``control.input_output_response(loop, t, r, X0)`` runs it on the sample grid t = k·Ts with the
   reference samples r as input. For a discrete system it stores x_k and y_k = h(t_k, x_k, r_k),
   then steps x_k+1 = f(t_k, x_k, r_k): the same order as ours. X0 is the plant at rest and the
   controller's initial state built from y0 = x0[0] (the run is noise-free, so the first
   measurement is the initial position). The input samples are returned exactly (its linear
   interpolation has weight exactly 1 or 0 at grid points).

Agreement
---------
Nothing in python-control's own integration differs from ours: ``input_output_response`` of a
discrete system only iterates the map (solve_ivp is never used), and the interconnect's signal
routing (a 0/1 matrix product) copies values exactly. Both loops therefore agree with
``hs.simulate`` to rounding (sine2, noise-free, 2 s NumPy / 0.5 s python-control): max |Δy| at
most ~1e-16 m and max |Δu| ~1e-14 V, against the ~1e-9 m asked for.

What remains is one source: the RK4 stage times. A user writes ``t_k + Ts/2`` and ``t_k + Ts``;
the project evaluates Q_E on the grid ``j·Ts/2``. The two times differ by one ulp in about a
quarter of the samples, which now and then moves the last bit of Q_E and so of P_L, and the
closed loop carries that 1-ulp difference on. With the disturbance switched off
(``disturbance=None`` on both sides) both loops are **bit-identical** to ``hs.simulate`` for all
three controllers, in y, ẏ, P_L, u, x̂ and θ̂ (tests/test_reference_loops.py checks this): every
other operation is done in the same order.

Cost notes
----------
``interconnect`` resolves its signals by a fixed-point iteration (up to n_systems + 1 passes) on
every call, and ``input_output_response`` calls the loop's output and update separately; so the
controller's output function runs 6 times and its update once per sample, the law being
evaluated 7 times where the NumPy loop evaluates it once. That, plus ``dynamics()`` re-copying
the parameter dict at each of the 4 RK4 stages, is what a python-control user of this design
pays; we did not add a cache to the law, because a user would not.
"""

from __future__ import annotations

import argparse
import math
import statistics
import time
from dataclasses import dataclass

import numpy as np

import hydroservo as hs

__all__ = ["numpy_loop", "control_loop", "agreement", "LoopResult", "make_law",
           "FofaLaw", "LofcLaw", "PidLaw", "cylinder_rhs", "rk4_step"]


# --------------------------------------------------------------------------- small helpers


def sgn(x: float) -> float:
    """Signum of eq. (4)."""
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)


def spow(x: float, a: float) -> float:
    """|x|^a · sign(x)."""
    return abs(x) ** a * sgn(x)


def clip(u: float, u_max: float) -> float:
    return max(-u_max, min(u, u_max))


class PressureLimit(RuntimeError):
    """|P_L| reached Ps: the valve law (5) has no real root (Assumption 4)."""


@dataclass
class LoopResult:
    """What a re-implemented loop returns: rows are the samples t_k = k·Ts, k = 0 … N."""

    t: np.ndarray  # (N+1,)
    x: np.ndarray  # (N+1, 3) plant state (y, ẏ, P_L) at t_k
    u: np.ndarray  # (N+1,) applied voltage on [t_k, t_k+1)
    x_hat: np.ndarray | None  # (N+1, 4) observer estimate used at t_k (before its update)
    theta_hat: np.ndarray | None  # (N+1, 3)


# --------------------------------------------------------------------------- plant


def paper_disturbance(t: float) -> float:
    """d(t) = 2 sin t [m/s³], Section 4."""
    return 2.0 * math.sin(t)


def flow_error_of(plant: hs.PlantParams, lumped):
    """Q_E(t) that realises the lumped disturbance d(t) with L = 0: Q_E = d·m V_t/(4 A β_e)."""
    if lumped is None:
        return lambda t: 0.0
    gain = plant.m * plant.Vt / (4.0 * plant.A * plant.beta_e)
    return lambda t: gain * lumped(t)


def cylinder_rhs(x, u: float, q_e: float, plant: hs.PlantParams, force: float = 0.0) -> np.ndarray:
    """d/dt (y, ẏ, P_L) of eqs. (1), (2) and (5) for the applied voltage u and flow error Q_E."""
    y, v, p_load = x
    arg = plant.Ps - sgn(u) * p_load
    if arg < 0.0:
        raise PressureLimit(f"|P_L| = {abs(p_load):.6g} Pa reached Ps")
    q_load = plant.kt * u * math.sqrt(arg)  # eq. (5)
    acc = (plant.A * p_load - plant.B * v + force) / plant.m  # eq. (1)
    dp = 4.0 * plant.beta_e / plant.Vt * (-plant.A * v - plant.Ct * p_load + q_e + q_load)  # eq. (2)
    return np.array([v, acc, dp])


def rk4_step(f, t: float, x: np.ndarray, h: float) -> np.ndarray:
    """One classical Runge-Kutta step of dx/dt = f(t, x) from t to t + h."""
    k1 = f(t, x)
    k2 = f(t + h / 2, x + h / 2 * k1)
    k3 = f(t + h / 2, x + h / 2 * k2)
    k4 = f(t + h, x + h * k3)
    return x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


# --------------------------------------------------------------------------- controller pieces


def backstepping_errors(xh, r1, r2, ref, k1, k2):
    """Error variables of eq. (17) and their derivatives from the estimates.

    ``r1``, ``r2`` are the observer's rates of x̂1, x̂2 (ẍ̂1 is read as r2). Returns
    (e1, e2, e3, ė1, ė2, ẋ5eq).
    """
    xd, xd1, xd2, xd3 = ref
    e1 = xh[0] - xd
    x4eq = xd1 - k1 * e1
    e2 = xh[1] - x4eq
    de1 = r1 - xd1
    dx4eq = xd2 - k1 * de1
    x5eq = dx4eq - k2 * e2
    e3 = xh[2] - x5eq
    de2 = r2 - dx4eq
    dx5eq = xd3 - k1 * (r2 - xd2) - k2 * de2
    return e1, e2, e3, de1, de2, dx5eq


def advance_observer(xh, rates, model, dt, discretisation):
    """x̂ at the next sample: Euler, plus (taylor) the integrator chain's dt²/2, dt³/6 terms."""
    r1, r2, r3, r4 = rates
    x1 = xh[0] + dt * r1
    x2 = xh[1] + dt * r2
    x3 = xh[2] + dt * r3
    x4 = xh[3] + dt * r4
    if discretisation == "taylor":
        jerk = model + xh[3]  # d x̂3/dt without the correction term
        x1 += dt * dt / 2 * xh[2] + dt * dt * dt / 6 * jerk
        x2 += dt * dt / 2 * jerk
    elif discretisation != "euler":
        raise ValueError(f"unknown discretisation {discretisation!r}")
    return [x1, x2, x3, x4]


def projected_step(theta, rate, lo, hi, dt):
    """One Euler step of θ̂' = Proj(Γτ) (eqs. 13-14), the result clipped into [lo, hi]."""
    out = []
    for th, r, a, b in zip(theta, rate, lo, hi):
        if (th >= b and r > 0.0) or (th <= a and r < 0.0):
            r = 0.0  # eq. (13): no rate outwards at a bound
        out.append(min(max(th + dt * r, a), b))
    return out


def controller_root(numerator, p_meas, p_supply):
    """R = √(Ps − sign(u)·P_L) with the measured P_L; sign(u) = sign(numerator); floored."""
    return math.sqrt(max(p_supply - sgn(numerator) * p_meas, 1e-6 * p_supply))


# --------------------------------------------------------------------------- controller laws
# Each law: initial_state(y0) -> list, step(state, ref, y, p_L, dt) -> (u, next_state) (pure),
# estimates(state) -> (x_hat, theta_hat) for logging.


class _AdaptiveLaw:
    n_extra = 0

    def __init__(self, ctrl, plant: hs.PlantParams):
        self.c = ctrl
        self.Ps, self.u_max = plant.Ps, plant.u_max

    def initial_state(self, y0):
        return [y0, 0.0, 0.0, 0.0, *self.c.theta0] + [0.0] * self.n_extra

    def estimates(self, state):
        return state[0:4], state[4:7]

    def _valve(self, numerator, theta1, p_meas):
        if theta1 <= 0.0:
            raise RuntimeError("θ̂1 reached 0: the control law divides by it")
        root = controller_root(numerator, p_meas, self.Ps)
        return clip(numerator / (theta1 * root), self.u_max), root


class FofaLaw(_AdaptiveLaw):
    """FOFA, eqs. (16)-(21) and (A14); state (x̂1..x̂4, θ̂1..θ̂3, u_n)."""

    name = "fofa"
    labels = ["x1h", "x2h", "x3h", "x4h", "th1", "th2", "th3", "u_n"]
    n_extra = 1

    def __init__(self, ctrl, plant: hs.PlantParams):
        if ctrl.adaptation != "paper" or ctrl.reach_time > 0.0 or ctrl.st_discretisation != "explicit":
            raise ValueError(f"FofaLaw re-implements law (A14), explicitly sampled, only: adaptation = "
                             f"{ctrl.adaptation!r}, reach_time = {ctrl.reach_time!r}, st_discretisation = "
                             f"{ctrl.st_discretisation!r}; use hs.FOFA.scaled_paper_law()")
        super().__init__(ctrl, plant)

    def step(self, state, ref, y, p_meas, dt):
        c = self.c
        xh, th, un = state[0:4], state[4:7], state[7]
        L, (v1, v2, v3, v4) = c.L, c.v
        r1 = -v1 * L ** 0.25 * spow(xh[0] - y, 0.75) + xh[1]  # eq. (16), line 1
        r2 = -v2 * L ** (1 / 3) * spow(xh[1] - r1, 2 / 3) + xh[2]  # line 2
        e1, e2, e3, de1, de2, dx5eq = backstepping_errors(xh, r1, r2, ref, c.k1, c.k2)
        s = c.c1 * e1 + c.c2 * e2 + e3  # eq. (20)
        num = (th[1] * xh[1] + th[2] * xh[2] - xh[3] - c.c1 * de1 - c.c2 * de2 + dx5eq + un
               - c.beta1 * spow(s, 0.5))  # eq. (21)
        u, root = self._valve(num, th[0], p_meas)
        phi = (root * u, -xh[1], -xh[2])
        model = th[0] * phi[0] + th[1] * phi[1] + th[2] * phi[2]  # θ̂ᵀΦ
        r3 = model - v3 * math.sqrt(L) * spow(xh[2] - r2, 0.5) + xh[3]  # line 3
        r4 = -v4 * L * sgn(xh[3] - (r3 - model))  # line 4
        xh_next = advance_observer(xh, (r1, r2, r3, r4), model, dt, c.discretisation)
        w = spow(s, 0.5) * (c.lam + 4 * c.eps ** 2) - 4 * un * c.eps  # eq. (A14)
        rate = [g * p * w for g, p in zip(c.gamma, phi)]
        th_next = projected_step(th, rate, c.theta_min, c.theta_max, dt)
        beta2 = 2 * c.eps * c.beta1 if c.beta2 is None else c.beta2  # Theorem 1
        un_next = un - dt * beta2 * sgn(s) / 2  # eq. (21), second line
        return u, [*xh_next, *th_next, un_next]


class LofcLaw(_AdaptiveLaw):
    """LOFC baseline: linear ESO (poles at −ω0), u with kL·e3, τ = Φ·e3; state (x̂, θ̂)."""

    name = "lofc"
    labels = ["x1h", "x2h", "x3h", "x4h", "th1", "th2", "th3"]

    def step(self, state, ref, y, p_meas, dt):
        c = self.c
        xh, th = state[0:4], state[4:7]
        w0 = c.omega0
        err = y - xh[0]
        r1 = xh[1] + 4 * w0 * err
        r2 = xh[2] + 6 * w0 ** 2 * err
        e1, e2, e3, de1, de2, dx5eq = backstepping_errors(xh, r1, r2, ref, c.k1, c.k2)
        num = th[1] * xh[1] + th[2] * xh[2] - xh[3] + dx5eq - c.kL * e3
        u, root = self._valve(num, th[0], p_meas)
        phi = (root * u, -xh[1], -xh[2])
        model = th[0] * phi[0] + th[1] * phi[1] + th[2] * phi[2]
        r3 = model + xh[3] + 4 * w0 ** 3 * err
        r4 = w0 ** 4 * err
        xh_next = advance_observer(xh, (r1, r2, r3, r4), model, dt, c.discretisation)
        rate = [g * p * e3 for g, p in zip(c.gamma, phi)]
        th_next = projected_step(th, rate, c.theta_min, c.theta_max, dt)
        return u, [*xh_next, *th_next]


class PidLaw:
    """PID baseline; state (∫e, e_prev, D, started)."""

    name = "pid"
    labels = ["integral", "e_prev", "d_filt", "started"]

    def __init__(self, ctrl, plant: hs.PlantParams):
        self.c = ctrl
        self.u_max = plant.u_max

    def initial_state(self, y0):
        return [0.0, 0.0, 0.0, 0.0]

    def estimates(self, state):
        return None, None

    def step(self, state, ref, y, p_meas, dt):
        c = self.c
        integral, e_prev, d_filt, started = state
        e = ref[0] - y
        if not started:  # first sample: no previous error, so no derivative kick
            e_prev = e
        d = (c.tau_d * d_filt + (e - e_prev)) / (c.tau_d + dt)  # backward Euler of s/(τ_d s + 1)
        u = clip(c.kp * e + c.ki * integral + c.kd * d, self.u_max)
        return u, [integral + dt * e, e, d, 1.0]


def make_law(controller, plant: hs.PlantParams):
    """The plain-Python law for one of the project's controller objects."""
    if isinstance(controller, hs.FOFA):
        return FofaLaw(controller, plant)
    if isinstance(controller, hs.LOFC):
        return LofcLaw(controller, plant)
    if isinstance(controller, hs.PID):
        return PidLaw(controller, plant)
    raise TypeError(f"no reference law for {controller!r}")


def _reference_samples(reference, t: np.ndarray) -> np.ndarray:
    ref = hs.reference(reference) if isinstance(reference, str) else reference
    return np.asarray(ref.evaluate(t), dtype=float)


def _grid(duration: float, dt: float) -> np.ndarray:
    n = round(duration / dt)
    return np.arange(n + 1) * dt


# --------------------------------------------------------------------------- 1. plain NumPy loop


def numpy_loop(controller, plant, reference, duration, dt, *, disturbance=paper_disturbance) -> LoopResult:
    """The closed loop as a plain per-sample Python/NumPy loop (noise-free, plant at rest)."""
    law = make_law(controller, plant)
    t = _grid(duration, dt)
    r = _reference_samples(reference, t)
    q_e = flow_error_of(plant, disturbance)
    n = t.size
    x_log, u_log = np.empty((n, 3)), np.empty(n)
    xh_log, th_log = np.full((n, 4), np.nan), np.full((n, 3), np.nan)

    x = np.zeros(3)  # (y, ẏ, P_L) at rest
    state = law.initial_state(x[0])
    for k in range(n):
        y_meas, p_meas = x[0], x[2]  # 1. measure
        x_log[k] = x  # 2. log, estimates before this sample's update
        xh, th = law.estimates(state)
        if xh is not None:
            xh_log[k], th_log[k] = xh, th
        u, state = law.step(state, r[k], y_meas, p_meas, dt)  # 3. control
        u_log[k] = u
        if k == n - 1:
            break
        x = rk4_step(lambda tt, xx: cylinder_rhs(xx, u, q_e(tt), plant), t[k], x, dt)  # 4. hold, integrate
        if abs(x[2]) >= plant.Ps:
            raise PressureLimit(f"|P_L| reached Ps at t = {t[k + 1]}")
    adaptive = not isinstance(law, PidLaw)
    return LoopResult(t, x_log, u_log, xh_log if adaptive else None, th_log if adaptive else None)


# --------------------------------------------------------------------------- 2. python-control loop


def control_systems(controller, plant, dt, *, disturbance=paper_disturbance):
    """(continuous cylinder, discrete RK4-held cylinder, discrete controller, interconnected loop)."""
    import control as ct

    law = make_law(controller, plant)
    q_e = flow_error_of(plant, disturbance)

    cylinder = ct.nlsys(
        lambda t, x, u, params: cylinder_rhs(x, u[0], u[1], plant), None,
        inputs=["u", "q_e"], states=["y", "v", "p_L"], outputs=["y", "v", "p_L"], name="cylinder",
    )

    def held_update(t, x, u, params):  # u held over [t, t + dt], one RK4 step
        x_next = rk4_step(lambda tt, xx: cylinder.dynamics(tt, xx, [u[0], q_e(tt)]), t, x, dt)
        if abs(x_next[2]) >= plant.Ps:
            raise PressureLimit(f"|P_L| reached Ps at t = {t + dt}")
        return x_next

    cylinder_zoh = ct.nlsys(
        held_update, lambda t, x, u, params: [x[0], x[2]], dt=dt,
        inputs=["u"], states=["y", "v", "p_L"], outputs=["y", "p_L"], name="cylinder_zoh",
    )
    ctrl_inputs = ["xd", "xd1", "xd2", "xd3", "y", "p_L"]
    ctrl = ct.nlsys(
        lambda t, xc, w, params: law.step(list(xc), w[:4], w[4], w[5], dt)[1],
        lambda t, xc, w, params: [law.step(list(xc), w[:4], w[4], w[5], dt)[0]],
        dt=dt, inputs=ctrl_inputs, states=law.labels, outputs=["u"], name=law.name,
    )
    loop = ct.interconnect([cylinder_zoh, ctrl], inplist=ctrl_inputs[:4], outlist=["y", "u"],
                           name="closed_loop")
    return cylinder, cylinder_zoh, ctrl, loop, law


def control_loop(controller, plant, reference, duration, dt, *, disturbance=paper_disturbance) -> LoopResult:
    """The closed loop with python-control: interconnected discrete nlsys, input_output_response."""
    import control as ct

    *_, loop, law = control_systems(controller, plant, dt, disturbance=disturbance)
    t = _grid(duration, dt)
    r = _reference_samples(reference, t)
    x0 = np.zeros(3)
    X0 = np.concatenate([x0, law.initial_state(x0[0])])  # noise-free: first measurement y0 = x0[0]
    resp = ct.input_output_response(loop, t, r.T, X0)
    states = resp.states.T
    y, u = resp.outputs
    assert np.array_equal(y, states[:, 0])
    adaptive = not isinstance(law, PidLaw)
    return LoopResult(resp.time, states[:, :3].copy(), np.array(u),
                      states[:, 3:7].copy() if adaptive else None,
                      states[:, 7:10].copy() if adaptive else None)


# --------------------------------------------------------------------------- 3. agreement and timing


def agreement(ours, theirs) -> dict[str, float]:
    """Max abs difference of the position y [m] and of u [V] over the common samples."""
    n = min(len(ours.t), len(theirs.t))
    return {
        "position": float(np.max(np.abs(np.asarray(ours.x)[:n, 0] - np.asarray(theirs.x)[:n, 0]))),
        "u": float(np.max(np.abs(np.asarray(ours.u)[:n] - np.asarray(theirs.u)[:n]))),
    }


def ours(controller, plant, reference, duration, dt):
    """hydroservo's own compiled loop on the same inputs (noise-free, paper disturbance)."""
    return hs.simulate(plant, controller, reference, duration, dt, seed=0, noise_std=0.0, disturbance="paper")


def median_time(fn, repeats: int) -> tuple[float, object]:
    times, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3, help="repeats of the slow loops (ours: 7x as many)")
    ap.add_argument("--numpy-duration", type=float, default=2.0)
    ap.add_argument("--control-duration", type=float, default=0.5)
    ap.add_argument("--reference", default="sine2")
    args = ap.parse_args()
    try:
        import control
        control_version = control.__version__
    except ImportError:
        control_version = None

    plant, dt = hs.PlantParams(), 5e-4
    print(f"closed loop on {args.reference}, Ts = {dt} s, noise-free, d = 2 sin t; ns per sample = "
          f"median wall time / (duration/Ts); median of {args.repeats} (hydroservo: {7 * args.repeats})")
    print(f"python-control {control_version}, numpy {np.__version__}")
    head = (f"{'controller':<6} {'loop':<15} {'dur [s]':>7} {'ns/sample':>12} {'ours ns/sample':>14} "
            f"{'ratio':>8} {'max|Δy| [m]':>12} {'max|Δu| [V]':>12}")
    print(head)
    print("-" * len(head))
    for ctrl in (hs.FOFA.scaled_paper_law(), hs.LOFC(), hs.PID()):
        ours(ctrl, plant, args.reference, 0.01, dt)  # warm-up: compile / load the numba cache
        cases = [("numpy", numpy_loop, args.numpy_duration)]
        if control_version is not None:
            cases.append(("python-control", control_loop, args.control_duration))
        for label, loop, duration in cases:
            n = round(duration / dt)
            t_ours, res_ours = median_time(lambda: ours(ctrl, plant, args.reference, duration, dt), 7 * args.repeats)
            t_them, res_them = median_time(lambda: loop(ctrl, plant, args.reference, duration, dt), args.repeats)
            a = agreement(res_ours, res_them)
            print(f"{ctrl.name:<6} {label:<15} {duration:>7.2f} {1e9 * t_them / n:>12.0f} "
                  f"{1e9 * t_ours / n:>14.0f} {t_them / t_ours:>8.0f} {a['position']:>12.2e} {a['u']:>12.2e}")


if __name__ == "__main__":
    main()
