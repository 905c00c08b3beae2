"""The report's analyses that run beside its simulations (in a second process, where there are
two CPUs: :func:`~.reproduction.run_studies`): the PID's stability over the sampling period, the
loop margins of the default PID and PIDFF, the printed PID's continuous-time analysis and its
run at Ts = 1 µs.
"""

from __future__ import annotations

import math
import time

import numpy as np

from ...linear.loop import pid_spectral_radius
from ...controllers import PID
from ...plants.cylinder import PlantParams
from .plan import DT, PID_DT_RANGE
from .records import LoopMarginsRecord, LoopMarginsRow, PidStabilityRecord

__all__ = ["pid_stability", "loop_margins_study", "side_analyses", "beside_simulations"]


def _pid_dt_limit(plant: PlantParams, pid: PID) -> float | None:
    """Largest sampling period below which the linearised sampled PID loop is stable."""
    from scipy.optimize import brentq

    def g(dt):
        return math.log(pid_spectral_radius(plant, pid, dt)) / dt

    lo, hi = PID_DT_RANGE
    if g(lo) >= 0 or g(hi) < 0:
        return None
    return float(brentq(g, lo, hi, xtol=1e-10, rtol=1e-6))


def pid_stability() -> PidStabilityRecord:
    plant = PlantParams()
    printed, default = PID.paper_literal(), PID()
    dts = np.logspace(np.log10(PID_DT_RANGE[0]), np.log10(PID_DT_RANGE[1]), 41)
    return PidStabilityRecord(
        DT, (printed.kp, printed.ki, printed.kd), (default.kp, default.ki, default.kd),
        pid_spectral_radius(plant, printed, DT), pid_spectral_radius(plant, default, DT),
        _pid_dt_limit(plant, printed), PID_DT_RANGE, tuple(float(d) for d in dts),
        tuple(pid_spectral_radius(plant, printed, d) for d in dts),
        tuple(pid_spectral_radius(plant, default, d) for d in dts))


def loop_margins_study() -> LoopMarginsRecord:
    """GM, PM and Ms (:func:`hydroservo.loop_margins`) of the default PID and PIDFF on the paper's
    plant at Ts = :data:`DT`, without and with one sample of delay, and whether each meets the
    tuner's margin rule (:func:`hydroservo.linear.margins.margin_violation`)."""
    from ...linear.margins import loop_margins
    from ...controllers import PIDFF
    from ...linear.margins import MIN_GAIN_MARGIN_DB, MIN_PHASE_MARGIN_DEG, margin_violation

    plant, rows = PlantParams(), []
    for name, ctrl in (("pid", PID()), ("pidff", PIDFF())):
        for d in (0, 1):
            m = loop_margins(plant, ctrl, DT, d)
            rows.append(LoopMarginsRow(name, d, m.gain_margin, m.lower_gain_margin, m.upper_gain_margin,
                                       m.upper_gain_margin_db, m.phase_margin, m.worst_phase_margin,
                                       m.sensitivity_peak, m.spectral_radius, m.stable, m.conditionally_stable,
                                       margin_violation(m) == 0.0))
    return LoopMarginsRecord(DT, MIN_GAIN_MARGIN_DB, MIN_PHASE_MARGIN_DEG, tuple(rows))


def side_analyses(quick: bool = False) -> dict:
    """The report's analyses that run no compiled simulation (linear algebra, python-control):
    ``"pid"`` (:func:`pid_stability`), ``"loop_margins"`` (:func:`loop_margins_study`) and, in a
    full report, ``"pid_continuous"``: the printed PID's continuous-time analysis
    (:func:`.fairness.pid_continuous_study` without its 1 µs runs, which :func:`run_studies`
    adds); ``"seconds"``: the time they took."""
    from . import fairness

    t0 = time.perf_counter()
    out = {"pid": pid_stability(), "loop_margins": loop_margins_study()}
    if not quick:
        out["pid_continuous"] = fairness.pid_continuous_study((), stored=fairness.load_tuned().get("pid_continuous"))
    out["seconds"] = time.perf_counter() - t0
    return out


def beside_simulations(quick: bool = False, pid_runs: bool | None = None) -> dict:
    """What :func:`run_studies` computes in its second process: :func:`side_analyses` and, with
    ``pid_runs`` (None: in a full report), the printed PID's runs at Ts = 1 µs (``"pid_runs"``,
    :func:`.fairness.simulate_printed_pid`: one streamed run each; else empty); ``"seconds"``:
    the time all of it took."""
    from . import fairness

    t0 = time.perf_counter()
    out = side_analyses(quick)
    run = not quick if pid_runs is None else pid_runs
    out["pid_runs"] = fairness.simulate_printed_pid(fairness.PID_SIMULATED_CASES) if run else {}
    out["seconds"] = time.perf_counter() - t0
    return out
