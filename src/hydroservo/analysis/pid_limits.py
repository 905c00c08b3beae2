"""What a PID with accepted margins can track on a plant: the smallest tracking-error gain
|S(jω)| = |1/(1 + L(e^{jωTs}))| that any PID of a gain grid reaches at a reference frequency ω
while its sampled loop meets the tuner's margin rule (6 dB / 30°, one sample of delay and none;
:func:`hydroservo.controllers.pid_design.design_violation`).

A sine x_d = A·sin(ωt) leaves a steady error of |S(jω)|·A in the linearised loop, and a run stops
as ``lost_tracking`` past 20 % of the reference's span, 0.4·A for a sine
(:func:`hydroservo.simulation.settings.default_tracking_bound`). So where even the smallest
admissible |S(jω)| exceeds 0.4, no PID of the grid that an engineer would accept follows that
sine, in the linearisation, whatever its tuning: a limit of the structure, not of a search
(docs/interpretation.md, "What a PID with accepted margins can track").

:func:`pid_completions` asks the same of the nonlinear plant in simulation: which PIDs of the
grid that pass the screens complete a given reference, and which of those meet the rule.

The search is exhaustive over the grid and exact where it matters: every candidate is first
screened by necessary conditions computed for all at once (the closed loop stable at the gain
factors 1, 1/2 and 2 that 6 dB either way implies, and no crossing on a frequency grid that
breaks the rule by a wide tolerance), the screened ones are sorted by |S(jω)|, and the first
that the package's own margin rule accepts is the answer (the rule is evaluated one loop at a
time, by :func:`hydroservo.loop_margins`).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from .. import _validate as v
from ..controllers import PID
from ..errors import ParameterError
from ..plants.cylinder import PlantParams
from ..linear.loop import pid_controller_ss, sampled_plant
from ..linear.margins import frequency_response

__all__ = ["PidLimit", "pid_tracking_limits", "PidCompletions", "pid_completions", "gain_grid", "screened",
           "DEFAULT_GRID"]

#: The documented grid [V/m, V/(m·s), V·s/m, s]: kp over three decades, ki and kd over four, each
#: with 0, at the class default's derivative filter τ_d = 29 µs (a corner at 35,000 rad/s: against
#: τ_d = 0 the limits below differ in the fourth digit; a slower filter, 1 ms, only raises them).
DEFAULT_GRID = dict(kp=np.logspace(-1.0, 2.0, 24), ki=np.concatenate([[0.0], np.logspace(-1.0, 3.0, 24)]),
                    kd=np.concatenate([[0.0], np.logspace(-3.0, 1.0, 18)]), tau_d=(PID().tau_d,))

#: Screening tolerances (necessary conditions, looser than the rule so that no admissible PID is
#: screened out): a −180° crossing fails only with |L| inside (GM_SCREEN_LOW, GM_SCREEN_HIGH) at
#: both ends of its grid interval (the rule needs |L| ≤ 1/2 or ≥ 2), a gain crossing only with a
#: phase margin below PM_SCREEN_DEG at both ends (the rule needs 30°). Where |L| and the phase are
#: monotone over an interval (2 % wide in ω), the value at the crossing lies between the ends'.
GM_SCREEN_LOW, GM_SCREEN_HIGH, PM_SCREEN_DEG = 0.52, 1.95, 28.0
#: Frequencies of the screening grid: log-spaced from SCREEN_LOW rad/s to Nyquist.
SCREEN_POINTS, SCREEN_LOW = 800, 1e-3


@dataclass(frozen=True)
class PidLimit:
    """The smallest |S(jω)| an admissible PID of the grid reaches at one frequency.

    Attributes
    ----------
    omega : float
        The reference frequency [rad/s].
    sensitivity : float
        min |S(jω)| over the admissible PIDs of the grid, the worse of delay 0 and 1 (inf if none).
    pid : PID or None
        The PID that reaches it.
    candidates : int
        PIDs in the grid.
    screened : int
        Those left by the screens (necessary conditions); the rule itself was evaluated on
        ``checked`` of them, in order of |S(jω)|, up to the first it accepts.
    checked : int
    grid_sensitivity : float
        The grid's own minimum, before the local search (``sensitivity`` ≤ it).
    """

    omega: float
    sensitivity: float
    pid: PID | None
    candidates: int
    screened: int
    checked: int
    grid_sensitivity: float

    @property
    def steady_error_share(self) -> float:
        """The steady error of a sine at ``omega`` as a share of its amplitude: ``sensitivity``."""
        return self.sensitivity


def gain_grid(kp, ki, kd) -> np.ndarray:
    """Every (kp, ki, kd) of the three 1-D arrays, as an (n, 3) array (non-negative, finite)."""
    axes = []
    for name, x in (("kp", kp), ("ki", ki), ("kd", kd)):
        try:
            a = np.asarray(x, dtype=float).ravel()
        except (TypeError, ValueError):
            raise ParameterError(name, x, "a non-empty array of finite gains ≥ 0") from None
        if a.size == 0 or not np.all(np.isfinite(a)) or np.any(a < 0):
            raise ParameterError(name, x, "a non-empty array of finite gains ≥ 0")
        axes.append(a)
    return np.array(list(itertools.product(*axes)), dtype=float)


def _unit_pids(tau_d: float, dt: float) -> list:
    """The PID's sampled state space with one unit gain each (kp, ki, kd): C(z) is linear in them."""
    return [pid_controller_ss(PID(kp=float(k == 0), ki=float(k == 1), kd=float(k == 2), tau_d=tau_d), dt)
            for k in range(3)]


def _sampled_plants(plant: PlantParams, dt: float) -> list:
    """The plant's sampled state space with no delay and with one sample of computation delay."""
    return [sampled_plant(plant, dt, delay) for delay in (0, 1)]


def _closed_loop_radius(pd, units: list, gains: np.ndarray) -> np.ndarray:
    """Spectral radius of the closed loop of each PID of ``gains`` on ``pd`` (e = −y), all at once:
    the PID's output matrices are linear in the gains, its state matrices are not."""
    a_c, b_c = np.asarray(units[0].A), np.asarray(units[0].B)
    c_c = np.einsum("ng,gij->nij", gains, np.stack([np.asarray(u.C) for u in units]))
    d_c = np.einsum("ng,gij->nij", gains, np.stack([np.asarray(u.D) for u in units]))
    a_p, b_p, c_p = np.asarray(pd.A), np.asarray(pd.B), np.asarray(pd.C)
    n, m = a_p.shape[0], a_c.shape[0]
    a = np.zeros((gains.shape[0], n + m, n + m))
    a[:, :n, :n] = a_p - b_p @ (d_c @ c_p)
    a[:, :n, n:] = b_p @ c_c
    a[:, n:, :n] = -b_c @ c_p
    a[:, n:, n:] = a_c
    return np.abs(np.linalg.eigvals(a)).max(axis=1)


def _loops(pd, units: list, gains: np.ndarray, omega: np.ndarray, dt: float) -> np.ndarray:
    """L(e^{jωdt}) of every PID of ``gains`` on ``pd`` at every ω: (n, len(omega))."""
    p = frequency_response(pd, omega, dt)
    c = np.stack([frequency_response(u, omega, dt) for u in units])
    return (gains @ c) * p


def _breaks_rule_widely(loop: np.ndarray) -> np.ndarray:
    """Loops whose grid shows a crossing that breaks the margin rule by more than the screening
    tolerances at both ends of its interval."""
    mag = np.abs(loop)
    lo, hi = np.minimum(mag[:, 1:], mag[:, :-1]), np.maximum(mag[:, 1:], mag[:, :-1])
    phase_cross = (np.signbit(loop.imag[:, 1:]) != np.signbit(loop.imag[:, :-1])) & (loop.real[:, 1:] < 0) \
        & (loop.real[:, :-1] < 0)
    bad_gm = phase_cross & (lo > GM_SCREEN_LOW) & (hi < GM_SCREEN_HIGH)
    pm = 180.0 - np.degrees(np.abs(np.angle(loop)))
    gain_cross = np.signbit(mag[:, 1:] - 1.0) != np.signbit(mag[:, :-1] - 1.0)
    bad_pm = gain_cross & (pm[:, 1:] < PM_SCREEN_DEG) & (pm[:, :-1] < PM_SCREEN_DEG)
    return np.any(bad_gm | bad_pm, axis=1)


def screened(plant: PlantParams, gains: np.ndarray, tau_d: float, dt: float) -> np.ndarray:
    """Which PIDs of ``gains`` (n × (kp, ki, kd), filter ``tau_d``) pass the necessary conditions
    of the margin rule on ``plant`` at ``dt``, with delay 0 and 1: the closed loop is stable at
    the gain factors 1 (by the rule's stability margin), 0.502 and 1.99, and no crossing of the
    screening grid breaks the rule widely (:data:`GM_SCREEN_LOW` …). Every PID the rule accepts
    passes (``tests/test_pid_limits.py`` checks it on a sample)."""
    units = _unit_pids(tau_d, dt)
    omega = np.logspace(math.log10(SCREEN_LOW), math.log10(math.pi / dt * (1 - 1e-9)), SCREEN_POINTS)
    keep = np.ones(gains.shape[0], dtype=bool)
    for pd in _sampled_plants(plant, dt):
        for factor, bound in ((1.0, 1.0 - 1e-5), (0.502, 1.0), (1.99, 1.0)):
            idx = np.flatnonzero(keep)
            keep[idx] = _closed_loop_radius(pd, units, factor * gains[idx]) < bound
        idx = np.flatnonzero(keep)
        for start in range(0, idx.size, 2048):  # the grid's loops in blocks: n × 800 complex each
            part = idx[start:start + 2048]
            keep[part] = ~_breaks_rule_widely(_loops(pd, units, gains[part], omega, dt))
    return keep


def _checked(plant, dt, grid):
    """(plant, dt, the (n, 3) gains, the τ_d values) of a search, checked (defaults: the paper's
    plant, :data:`DEFAULT_GRID`)."""
    plant = PlantParams() if plant is None else plant
    if not isinstance(plant, PlantParams):
        raise ParameterError("plant", plant, "a hydroservo.PlantParams")
    grid = dict(DEFAULT_GRID if grid is None else grid)
    taus = tuple(float(v.nonnegative("tau_d", t)) for t in grid["tau_d"])
    return plant, v.positive("dt", dt), gain_grid(grid["kp"], grid["ki"], grid["kd"]), taus


def pid_tracking_limits(plant: PlantParams | None = None, omegas=(math.pi, 4 * math.pi), *, dt: float = 5e-4,
                        grid: dict | None = None, refine: bool = True) -> list[PidLimit]:
    """For each ω of ``omegas`` [rad/s], the smallest |S(jω)| (the worse of delay 0 and 1) that a
    PID of ``grid`` (:data:`DEFAULT_GRID`: kp, ki, kd arrays and a tuple of τ_d) reaches on
    ``plant`` (default: the paper's) while it meets the margin rule at ``dt``; see the module
    docstring for the method. With ``refine``, a pattern search (:func:`_refined`) goes on from
    the grid's best; ``grid_sensitivity`` keeps the grid's own value."""
    from ..controllers.pid_design import design_violation

    plant, dt, gains, taus = _checked(plant, dt, grid)
    omegas = [float(v.positive("omega", w)) for w in np.atleast_1d(omegas)]
    pools = []  # (tau_d, screened gains, |S| at each ω)
    for tau in taus:
        ok = gains[screened(plant, gains, tau, dt)]
        units = _unit_pids(tau, dt)
        s = np.zeros((ok.shape[0], len(omegas)))
        for pd in _sampled_plants(plant, dt):
            s = np.maximum(s, np.abs(1.0 / (1.0 + _loops(pd, units, ok, np.array(omegas), dt))))
        pools.append((tau, ok, s))
    out = []
    for k, w in enumerate(omegas):
        order = sorted(((s[i, k], tau, ok[i]) for tau, ok, s in pools for i in range(ok.shape[0])),
                       key=lambda r: r[0])
        best, checked = (math.inf, None), 0
        for sens, tau, g in order:
            checked += 1
            pid = PID(kp=float(g[0]), ki=float(g[1]), kd=float(g[2]), tau_d=tau)
            if design_violation(plant, pid, 1.0, 1.0, dt) == 0.0:
                best = (float(sens), pid)
                break
        refined = best
        if best[1] is not None and refine:
            refined = _refined(plant, best[1], best[0], w, dt)
        out.append(PidLimit(w, refined[0], refined[1], gains.shape[0] * len(taus), len(order), checked,
                            best[0]))
    return out


#: The local search after the grid (:func:`_refined`): gain steps ×/÷ 2^(1/REFINE_STEPS_PER_OCTAVE),
#: halved down to ×/÷ 2^(1/REFINE_FINEST) when no step improves.
REFINE_STEPS_PER_OCTAVE, REFINE_FINEST = 2, 32


def _refined(plant: PlantParams, pid: PID, sens: float, omega: float, dt: float) -> tuple[float, PID]:
    """A pattern search from the grid's best admissible ``pid``: each of kp, ki, kd (a zero gain
    stays zero) is moved up or down by a factor; a move is kept when it lowers |S(jω)| and the
    margin rule still accepts the PID; the factor is halved (on a log scale) when no move is kept."""
    from ..controllers.pid_design import design_violation

    w, units = np.array([omega]), _unit_pids(pid.tau_d, dt)  # τ_d is not searched
    # the plants' and the unit PIDs' responses at ω, once: L is linear in the gains (:func:`_loops`)
    responses = [(frequency_response(pd, w, dt)[0], np.array([frequency_response(u, w, dt)[0] for u in units]))
                 for pd in _sampled_plants(plant, dt)]

    def sensitivity(p: PID) -> float:
        g = np.array([p.kp, p.ki, p.kd])
        return max(float(abs(1.0 / (1.0 + (g @ c) * r))) for r, c in responses)

    steps = REFINE_STEPS_PER_OCTAVE
    while steps <= REFINE_FINEST:
        factor, moved = 2.0 ** (1.0 / steps), False
        for name in ("kp", "ki", "kd"):
            if getattr(pid, name) == 0.0:
                continue
            for f in (factor, 1.0 / factor):
                trial = pid.replace(**{name: getattr(pid, name) * f})
                s = sensitivity(trial)
                if s < sens and design_violation(plant, trial, 1.0, 1.0, dt) == 0.0:
                    pid, sens, moved = trial, s, True
                    break
        if not moved:
            steps *= 2
    return sens, pid


@dataclass(frozen=True)
class PidCompletions:
    """Which PIDs of a grid that could meet the margin rule complete one reference.

    Attributes
    ----------
    reference : str
        The reference's name.
    candidates : int
        PIDs in the grid.
    screened : int
        Those left by the screens (:func:`screened`): every PID of the grid that meets the rule is
        among them.
    completed : int
        Of those, the runs that complete (status ``ok``: no stop, ``lost_tracking`` included).
    admissible : tuple of PID
        Of those, the PIDs that meet the margin rule.
    """

    reference: str
    candidates: int
    screened: int
    completed: int
    admissible: tuple


def pid_completions(references, plant: PlantParams | None = None, *, duration: float | None = None,
                    dt: float = 5e-4, grid: dict | None = None, base: PID | None = None) -> list[PidCompletions]:
    """For each reference of ``references`` (objects or names of :func:`hydroservo.reference`),
    run every PID of ``grid`` (:data:`DEFAULT_GRID`) that passes the screens on ``plant`` (the
    package's simulator, one metrics-only batch per reference, noise-free, ``duration``: the
    reference's default if None) and keep those whose run completes and which meet the margin
    rule. An empty ``admissible`` says that no PID of the grid an engineer would accept follows
    that reference on that plant, in simulation, not only in the linearisation.

    ``base`` (default ``PID()``) is the controller whose feedback gains kp, ki, kd, τ_d the grid
    replaces: a :class:`~hydroservo.PIDFF` without pressure feedback (kp_L = 0, so that its loop is
    the PID's the screens judge) keeps its feed-forward."""
    from ..controllers.pid_design import design_violation
    from ..signals.references import reference as named_reference
    from ..simulation.batch import simulate_batch

    from ..controllers import PIDFF

    plant, dt, gains, taus = _checked(plant, dt, grid)
    base = PID() if base is None else base
    if not isinstance(base, PID | PIDFF) or getattr(base, "kp_L", 0.0) != 0.0:
        raise ParameterError("base", base, "a hydroservo.PID, or a hydroservo.PIDFF with kp_L = 0")
    pids = [base.replace(kp=float(g[0]), ki=float(g[1]), kd=float(g[2]), tau_d=tau)
            for tau in taus for g in gains[screened(plant, gains, tau, dt)]]
    meets: dict[int, bool] = {}  # the rule's verdict per PID, whichever references it completes

    def meets_rule(i: int) -> bool:
        if i not in meets:
            meets[i] = design_violation(plant, pids[i], 1.0, 1.0, dt) == 0.0
        return meets[i]

    out = []
    for ref in references:
        ref = named_reference(ref) if isinstance(ref, str) else ref
        done = []
        if pids:
            kw = {} if duration is None else {"duration": v.positive("duration", duration)}
            runs = simulate_batch(plant, pids, ref, dt=dt, keep="metrics", **kw)
            done = np.flatnonzero(np.asarray(runs.ok)).tolist()
        admissible = tuple(pids[i] for i in done if meets_rule(i))
        out.append(PidCompletions(getattr(ref, "name", "reference"), gains.shape[0] * len(taus), len(pids),
                                  len(done), admissible))
    return out
