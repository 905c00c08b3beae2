"""How a run is carried out, declared once: :class:`RunSettings`.

:func:`hydroservo.simulate`, :func:`hydroservo.simulate_batch`, a :class:`~hydroservo.Scenario`,
the ``[simulation]`` table of a configuration file, the sweeps and the command line all read
these fields (their checks, units, defaults and docs) from this one declaration.
"""

from __future__ import annotations

import math

import numpy as np

from .. import _validate as v
from ..errors import ParameterError
from ..fields import ParamSet, field_specs, param, paramset

__all__ = ["RunSettings", "PAPER_DT", "DISTURBANCES", "ARITHMETIC", "check_run_value", "resolve_substeps", "default_tracking_bound",
           "tracking_bound_cap"]

#: The paper's sampling period Ts [s] (Section 4: "simulation step 0.5 ms").
PAPER_DT = 5e-4

#: Values of ``disturbance``: the paper's d(t) = 2 sin t of Section 4, or none.
DISTURBANCES = ("paper", "none")

#: Values of ``arithmetic`` (docs/performance.md, "Fast arithmetic"): "exact", the kernels'
#: floating-point arithmetic in the order written (IEEE, no contraction into multiply-adds: the same
#: bits on every machine whose libm gives the same pow, sqrt and exp); "fast", the same kernels
#: compiled with LLVM's fast-math flags (:data:`hydroservo.simulation.dispatch.FAST_MATH`) and with the
#: substitutes of :data:`hydroservo.fast_functions.FAST_VARIANTS` (|x|^(2/3) without ``pow``).
ARITHMETIC = ("exact", "fast")


@paramset
class RunSettings(ParamSet):
    """The settings of a closed-loop run (everything but the plant, the controller, the
    reference and the seed)."""

    dt: float = param(PAPER_DT, "positive", unit="s", doc="Sampling period Ts of the controller (paper: 0.5 ms).",
                      packed=False)
    duration: float = param(None, "positive", optional=True, unit="s",
                            doc="Simulated time, a whole multiple of dt; None: the reference's own.", packed=False)
    substeps: int = param(None, "integer", optional=True, packed=False,
                          doc="RK4 steps of the plant per sample (at least 1); None: derived from the plant's "
                              "fastest mode and dt (resolve_substeps).")
    delay_samples: int = param(0, "integer", doc="Computation delay: 0 (the paper's timing) or 1 sample.",
                               packed=False)
    noise_std: float = param(0.0, "nonnegative", unit="m", doc="White noise σ on the measured position y.",
                             packed=False)
    pressure_noise_std: float = param(0.0, "nonnegative", unit="Pa",
                                      doc="White noise σ on the measured load pressure P_L.", packed=False)
    x0_offset: float = param(0.0, "real", unit="m",
                             doc="Initial position offset y(0) − x_d(0); the plant starts at rest.", packed=False)
    position_limit: float = param(10.0, "positive", unit="m", doc="|y| beyond which a run is declared diverged.",
                                  packed=False)
    tracking_bound: float = param(None, "positive", optional=True, unit="m",
                                  doc="|e| = |x_d − y| beyond which a run stops with status lost_tracking; None: "
                                      "20 % of the reference's peak-to-peak range over the run, at least 1 cm, at "
                                      "most stroke/2, plus the initial error (default_tracking_bound).", packed=False)
    steady_window: float = param(5.0, "positive", unit="s", doc="Final window of the steady-state metrics.",
                                 packed=False)
    disturbance: str = param("paper", "choice", choices=DISTURBANCES,
                             doc="'paper': d(t) = 2 sin t of Section 4 (eq. 6); 'none'.", packed=False)
    arithmetic: str = param("exact", "choice", choices=ARITHMETIC,
                            doc="'exact': the kernels' floating-point arithmetic as written (reproducible "
                                "bit for bit); 'fast': compiled with LLVM's fast-math flags (but NaN and inf "
                                "still checked) and |x|^(2/3) without pow: faster, results not bit-identical (docs/performance.md, "
                                "'Fast arithmetic').", packed=False)

    def _check(self) -> None:
        owner = type(self).__name__
        for name in ("substeps", "delay_samples"):
            object.__setattr__(self, name, check_run_value(name, getattr(self, name), f"{owner}.{name}"))
        if self.duration is not None:
            v.sample_count(self.duration, self.dt, prefix=f"{owner}.")

    def samples(self, default_duration: float) -> int:
        """Number of sample intervals N of a run (``duration`` or the reference's own)."""
        duration = default_duration if self.duration is None else self.duration
        return v.sample_count(duration, self.dt, prefix=f"{type(self).__name__}.")

    @property
    def disturbance_arg(self):
        """The ``disturbance`` argument of :func:`hydroservo.simulate` for this setting."""
        return None if self.disturbance == "none" else self.disturbance


#: The field declarations of :class:`RunSettings`, read once (every run checks its values against them).
_RUN_SPECS = field_specs(RunSettings)


def check_run_value(name: str, value, label: str | None = None):
    """Validate one value of a :class:`RunSettings` field (e.g. one run's ``noise_std`` in a
    batch), naming it ``label`` in the error; returns the normalised value."""
    out = _RUN_SPECS[name].validate(label or name, value)
    if name == "delay_samples" and out > 1:
        raise ParameterError(label or name, value, "0 (the paper's timing) or 1 (one sample of computation delay)")
    if name == "substeps" and out is not None:
        out = v.integer(label or name, value, 1)
    return out


#: The default tracking bound (docs/interpretation.md, "Lost tracking"): this fraction of the
#: reference's peak-to-peak range over the run, at least TRACKING_FLOOR, at most stroke/2.
TRACKING_FRACTION = 0.2
TRACKING_FLOOR = 0.01  # m


def default_tracking_bound(positions, plant, initial_error: float = 0.0) -> float:
    """The tracking bound [m] of a run whose reference takes the ``positions`` x_d(t_k) on the
    plant ``plant`` when ``tracking_bound`` is None: 20 % of the peak-to-peak range of x_d, at
    least 1 cm (a set-point hold still has a bound), at most half the plant's stroke (an error
    that large is no longer tracking whatever the reference; a plant without a stroke has no cap),
    plus the run's initial error |x_d(0) − y(0)| (a run that starts away from the reference is
    reaching, not lost)."""
    return tracking_bound_of_span(position_span(positions), plant, initial_error)


def position_span(positions) -> float:
    """The peak-to-peak range of the positions x_d(t_k) (0 for none): what
    :func:`default_tracking_bound` reads of a reference."""
    x = np.asarray(positions, dtype=float)
    return float(x.max() - x.min()) if x.size else 0.0  # np.ptp's value, without its overhead


def tracking_bound_of_span(span: float, plant, initial_error: float = 0.0) -> float:
    """:func:`default_tracking_bound` of a reference whose positions span ``span`` [m]
    (:func:`position_span`): computed once per reference for the runs that share it."""
    bound = min(max(TRACKING_FRACTION * span, TRACKING_FLOOR), tracking_bound_cap(plant))
    return bound + abs(float(initial_error))


def tracking_bound_cap(plant) -> float:
    """The largest :func:`default_tracking_bound` on ``plant`` whatever the reference, before the
    initial error is added: half its stroke (inf for a plant without one)."""
    stroke = getattr(plant, "stroke", None)
    return 0.5 * stroke if stroke is not None and math.isfinite(stroke) else math.inf


def resolve_substeps(plants, dt: float, substeps) -> int:
    """The RK4 steps per sample of a call: ``substeps`` if given, checked against the stability
    of every plant's fastest mode; else the fewest that keep every plant's integration accurate
    (:meth:`hydroservo.PlantParams.substeps_for`: h·|λ|max ≤ 0.25)."""
    substeps = check_run_value("substeps", substeps)
    if substeps is None:
        return max(p.substeps_for(dt) for p in plants)
    for p in plants:
        h_max = p.max_stable_step()
        if dt / substeps > h_max:
            need = math.ceil(dt / h_max)
            raise ParameterError(
                "substeps", substeps,
                f"at least {need} for dt = {dt:g} s on this plant: its fastest mode (|λ| = {p.fastest_rate:.3g} 1/s) "
                f"makes RK4 steps longer than {h_max:.3g} s unstable, and the overshoot would look like physics; "
                f"leave substeps unset to derive it ({p.substeps_for(dt)})")
    return substeps
