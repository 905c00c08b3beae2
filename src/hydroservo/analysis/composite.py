"""The assumption of the stability argument for FOFA's composite law, checked along a run.

Theorem 1 covers law (A14) only. The argument for the composite law (docs/interpretation.md,
"A stability argument for the composite law") rests on one assumption that a run can check: the
unknown input of the observer of eq. (16), w = d + (θ − θ̂)ᵀΦ (eq. 9 minus the observer's model
θ̂ᵀΦ, :attr:`~hydroservo.SimulationResult.effective_disturbance`), changes no faster than the
observer's Lipschitz constant L, |ẇ| ≤ L. While it holds, x̂4 follows w exactly after a finite
time, whatever θ̂ does inside Ω_θ, and the super-twisting term sees an unperturbed ṡ.
:func:`observer_input_rate` measures |ẇ| sample to sample against L.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import _validate as val
from ..errors import ParameterError, ParameterTypeError

__all__ = ["ObserverInputRate", "observer_input_rate"]


@dataclass(frozen=True)
class ObserverInputRate:
    """|ẇ| of the observer's unknown input w = d + (θ − θ̂)ᵀΦ along a run, against L [m/s⁵]."""

    L: float
    median: float
    p99: float
    max: float
    share_within: float
    after: float

    @property
    def holds(self) -> bool:
        """Whether |ẇ| ≤ L at every sample after :attr:`after`: the argument's assumption."""
        return self.max <= self.L

    def text(self) -> str:
        return (f"|dw/dt| after {self.after:g} s: median {self.median:.3g}, p99 {self.p99:.3g}, max {self.max:.3g} "
                f"m/s⁵ against L = {self.L:.3g} ({100 * self.share_within:.1f} % of samples within)")


def observer_input_rate(result, after: float = 1.0) -> ObserverInputRate:
    """The rate of the observer's unknown input along a FOFA run, from ``after`` [s] to the end.

    Parameters
    ----------
    result : SimulationResult
        A run of :class:`~hydroservo.FOFA` with full logs (``keep="series"``, any ``log_every`` of 1).
    after : float
        Start of the window [s], past the observer's convergence from its initial estimate.

    Returns
    -------
    ObserverInputRate
        Median, 99th percentile and maximum of |w_{k+1} − w_k|/Ts, the share of samples within L.
    """
    from ..controllers.fofa import FOFA

    ctrl = getattr(result, "controller", None)
    if not isinstance(ctrl, FOFA):
        raise ParameterTypeError("result.controller", type(ctrl).__name__, "a FOFA run (the observer of eq. 16)")
    if getattr(result, "log_every", 1) != 1:
        raise ParameterError("result.log_every", result.log_every, "1: the rate needs every sample")
    after = val.nonnegative("after", after)
    w = result.effective_disturbance
    t = result.t
    keep = t[1:] >= after
    if w is None or int(np.count_nonzero(keep)) < 2:
        raise ParameterError("after", after, f"a time with at least 2 samples after it (the run ends at {t[-1]:g} s)")
    rate = np.abs(np.diff(w))[keep] / result.dt
    if not np.all(np.isfinite(rate)):
        raise ParameterError("result", "non-finite w", "a run whose states stayed finite")
    return ObserverInputRate(float(ctrl.L), float(np.median(rate)), float(np.percentile(rate, 99)),
                             float(rate.max()), float(np.mean(rate <= ctrl.L)), float(after))
