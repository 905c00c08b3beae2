"""Result objects of the simulations, with export to CSV and NPZ."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..plants.cylinder import regressor, valve_roots
from ..status import Status

__all__ = ["SimulationResult", "OpenLoopResult", "STATUS_NAMES", "json_safe"]

#: Status names by kernel code (derived from :class:`hydroservo.Status`).
STATUS_NAMES = {st.code: st.value for st in Status}


def json_safe(obj):
    """Strict-JSON copy: tuples to lists, numpy scalars and arrays to Python, non-finite floats to None."""
    if isinstance(obj, dict):
        return {str(k): json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_safe(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return json_safe(obj.tolist())
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, (np.floating, float)):
        v = float(obj)
        return v if math.isfinite(v) else None
    return obj


class _RunStatus:
    """``ok`` and ``message`` from the ``status`` and ``t_stop`` fields of a result."""

    status: Status
    t_stop: float

    @property
    def ok(self) -> bool:
        """True if the run reached its full duration."""
        return self.status == Status.OK

    @property
    def message(self) -> str:
        """A sentence saying how the run ended, and when."""
        return Status(self.status).describe(self.t_stop)


@dataclass(frozen=True, eq=False)
class SimulationResult(_RunStatus):
    """One closed-loop run. Row k of every array is sample k, at time ``t[k]``.

    Attributes
    ----------
    t : (n,) sample times [s]
    x_ref : (n, 4) reference (x1d, ẋ1d, ẍ1d, x⃛1d), read-only: the runs of a call, and calls
        on one analytic reference, share one evaluation (``x_ref.copy()`` to change it)
    x : (n, nx) plant state: (y [m], ẏ [m/s], P_L [Pa]) and any further states of the plant
        model (``plant.STATE_NAMES``; the servo valve adds its spool x_v [V])
    x_ob : (n, 4) true states of eq. (8): (y, ẏ, ÿ, d)
    y_meas : (n,) measured position (with noise) [m]
    u : (n,) applied valve voltage [V], held until the next sample
    x_hat : (n, 4) or None
        Observer estimates (x̂1..x̂4) before the update with sample k; None for PID.
    theta_hat : (n, 3) or None
        Parameter estimates; None for PID.
    aux : (n,)
        FOFA: sliding variable s (eq. 20); LOFC: e3; PID: filtered error derivative.
    valve_root : (n,) or None
        R = √(Ps − sign(u)·P_L) as the controller evaluated it (measured P_L) [√Pa]; None for PID.
        With x_hat and u it gives the regressor Φ of eq. (16): see :meth:`regressor`.
    status : Status
        :class:`~hydroservo.Status` (a ``str``: ``"ok"`` or why the run stopped early,
        ``"pressure_limit"``, ``"theta1_nonpositive"``, ``"nonfinite"``, ``"position_limit"``);
        the arrays keep every sample computed.
    t_stop : float
        End time, or the sample time at which the run was stopped.
    delay_samples : int
        Computation delay of the run (0: the paper's timing; 1: u_k applied one sample later).
    summary : ndarray or None
        The run's metrics accumulator (:mod:`hydroservo.outcomes.summary`), over ``steady_window``.
    log_every : int
        Decimation of the series (1: every sample).
    """

    t: np.ndarray
    x_ref: np.ndarray
    x: np.ndarray
    x_ob: np.ndarray
    y_meas: np.ndarray
    u: np.ndarray
    x_hat: np.ndarray | None
    theta_hat: np.ndarray | None
    aux: np.ndarray
    valve_root: np.ndarray | None
    status: Status
    t_stop: float
    plant: object
    controller: object
    reference: object
    dt: float
    duration: float
    seed: int | None
    noise_std: float
    pressure_noise_std: float
    substeps: int
    disturbance: object = field(repr=False, default=None)
    delay_samples: int = 0
    summary: np.ndarray | None = field(repr=False, default=None)
    steady_window: float = 5.0
    log_every: int = 1
    logged: np.ndarray | None = field(repr=False, default=None)
    arithmetic: str = "exact"

    @property
    def error(self) -> np.ndarray:
        """Tracking error ``y − x1d`` [m]."""
        return self.x[:, 0] - self.x_ref[:, 0]

    @property
    def disturbance_true(self) -> np.ndarray:
        """The lumped disturbance d(t) = x4 of eq. (8) [m/s³]."""
        return self.x_ob[:, 3]

    @property
    def disturbance_hat(self) -> np.ndarray | None:
        """Its estimate x̂4, or None for PID."""
        return None if self.x_hat is None else self.x_hat[:, 3]

    @property
    def theta_true(self) -> tuple[float, float, float]:
        return self.plant.theta

    @property
    def regressor(self) -> np.ndarray | None:
        """Φ = (R·u, −x̂2, −x̂3) of eq. (16) at every sample, as the controller used it; None for PID."""
        if self.valve_root is None:
            return None
        return np.column_stack(regressor(self.valve_root, self.u, self.x_hat[:, 1], self.x_hat[:, 2]))

    @property
    def effective_disturbance(self) -> np.ndarray | None:
        """d + (θ − θ̂)ᵀΦ, with Φ = (R·u, −ẏ, −ÿ) on the true states: the lumped unknown input that
        the observer's x̂4 converges to while θ̂ ≠ θ (eq. (9) minus the observer's model θ̂ᵀΦ).
        None for a controller without θ̂."""
        if self.theta_hat is None or self.t.size == 0:
            return None
        p = self.plant
        root = valve_roots(self.u, np.ascontiguousarray(self.x[:, 2]), p.Ps)  # eq. (5), true P_L
        phi = np.column_stack(regressor(root, self.u, self.x_ob[:, 1], self.x_ob[:, 2]))  # eq. (9), true states
        return self.x_ob[:, 3] + np.sum((np.asarray(p.theta) - self.theta_hat) * phi, axis=1)

    def columns(self) -> dict[str, np.ndarray]:
        """The time series as named 1-D columns."""
        cols = {
            "t": self.t, "x1d": self.x_ref[:, 0], "x1d_dot": self.x_ref[:, 1], "x1d_ddot": self.x_ref[:, 2],
            "x1d_dddot": self.x_ref[:, 3],
        }
        for i, name in enumerate(self.plant.STATE_NAMES):
            cols[name] = self.x[:, i]
        cols.update({"y_ddot": self.x_ob[:, 2], "d": self.x_ob[:, 3], "y_meas": self.y_meas, "error": self.error,
                     "u": self.u, "aux": self.aux})
        if self.x_hat is not None:
            for i in range(4):
                cols[f"x{i + 1}_hat"] = self.x_hat[:, i]
        if self.theta_hat is not None:
            for i in range(3):
                cols[f"theta{i + 1}_hat"] = self.theta_hat[:, i]
        if self.valve_root is not None:
            cols["R"] = self.valve_root
        return cols

    def info(self) -> dict:
        """Provenance: what was run, how, and how it ended (JSON-friendly; :func:`run_info`)."""
        return run_info(self.controller, self.plant, self.reference, dt=self.dt, duration=self.duration,
                        substeps=self.substeps, seed=self.seed, noise_std=self.noise_std,
                        pressure_noise_std=self.pressure_noise_std, delay_samples=self.delay_samples,
                        status=self.status, t_stop=self.t_stop, message=self.message, log_every=self.log_every,
                        arithmetic=self.arithmetic)

    def to_csv(self, path) -> Path:
        """Write the time series as CSV with a header row; returns the path."""
        path = Path(path)
        cols = self.columns()
        data = np.column_stack(list(cols.values()))
        np.savetxt(path, data, delimiter=",", header=",".join(cols), comments="", fmt="%.10g")
        return path

    def to_npz(self, path) -> Path:
        """Write the time series and the run's provenance (as JSON) to a compressed NPZ."""
        path = Path(path)
        np.savez_compressed(path, info=np.array(json.dumps(self.info())), **self.columns())
        return path

    def plot(self, kind: str = "tracking", path=None, **kwargs):
        """Figure of this run: ``"tracking"`` (paper Figs. 2/6/8), ``"parameters"`` (Fig. 3),
        ``"observer"`` (Fig. 4) or ``"control"``; saved to ``path`` if given. Returns the Figure.

        ``fig = res.plot(); fig.savefig("a.png")`` always works. Without ``path``, when the caller
        has imported :mod:`matplotlib.pyplot`, the figure is made by ``pyplot.figure`` and is
        pyplot's current figure, so ``res.plot(); plt.savefig("a.png")`` (or ``plt.show()``) works
        too; see :func:`hydroservo.plotting.style.new_figure`."""
        from .. import plotting
        from ..errors import ParameterError

        kinds = {"tracking": plotting.plot_tracking, "parameters": plotting.plot_parameters,
                 "observer": plotting.plot_observer}
        if kind == "control":
            return plotting.plot_control({getattr(self.controller, "name", "u"): self}, path=path, **kwargs)
        if kind not in kinds:
            raise ParameterError("kind", kind, f"one of {', '.join([*kinds, 'control'])}")
        return kinds[kind](self, path=path, **kwargs)

    def metrics(self, **kwargs) -> dict:
        """Shorthand for :func:`hydroservo.metrics`."""
        from .verdict import metrics

        return metrics(self, **kwargs)


@dataclass(frozen=True, eq=False)
class OpenLoopResult(_RunStatus):
    """An open-loop run: ``x[k]`` is the plant state (y, ẏ, P_L) at ``t[k]``; ``u[k]`` the
    (saturated) voltage held on [t_k, t_{k+1})."""

    t: np.ndarray
    x: np.ndarray
    u: np.ndarray
    status: Status
    t_stop: float
    plant: object


def run_info(controller, plant, reference, *, dt: float, duration: float, substeps: int, seed, noise_std: float,
             pressure_noise_std: float, delay_samples: int, status, t_stop: float, message: str,
             log_every: int | None, arithmetic: str = "exact") -> dict:
    """A run's provenance, JSON-friendly: what was run (the controller's and the plant's fields,
    the reference), how (dt, duration, substeps, seed, noise, delay, arithmetic) and how it ended;
    ``log_every`` the decimation of its series (None: a metrics-only run kept none). What
    :meth:`SimulationResult.info` and :meth:`hydroservo.BatchResult.info_of` return."""
    from dataclasses import asdict, is_dataclass

    def plain(obj):
        if is_dataclass(obj):
            return {k: v for k, v in asdict(obj).items() if not callable(v) and not isinstance(v, np.ndarray)}
        return repr(obj)

    ctrl_params = plain(controller)
    if hasattr(controller, "beta2_effective"):
        ctrl_params["beta2_effective"] = controller.beta2_effective
    return {
        "controller": getattr(controller, "name", type(controller).__name__),
        "controller_params": ctrl_params,
        "plant_params": plain(plant),
        "theta_true": list(plant.theta),
        "reference": getattr(reference, "name", repr(reference)),
        "plant_model": type(plant).__name__, "delay_samples": delay_samples,
        "dt": dt, "duration": duration, "substeps": substeps, "seed": seed,
        "noise_std": noise_std, "pressure_noise_std": pressure_noise_std,
        "status": str(status), "t_stop": t_stop, "message": message,
        "log_every": log_every, "arithmetic": arithmetic,
    }
