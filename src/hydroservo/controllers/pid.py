"""PID baseline of Section 4, item 3: ``u = kp·e + ki·∫e dt + kd·de/dt`` with e = x1d − y."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from .. import _validate as v
from ._common import CTRL_OK, KIND_PID, saturate

P_KP, P_KI, P_KD, P_TAU = range(4)
N_PID_PARAMS = 4

# PID state layout.
S_INTEGRAL, S_EPREV, S_DFILT, S_PINIT = 0, 1, 2, 3


@dataclass(frozen=True)
class PID:
    """Gains of the PID baseline.

    The derivative is the backward difference of the sampled error, ``(e_k − e_{k−1})/Ts``,
    passed through a first-order filter ``1/(tau_d·s + 1)`` discretised by backward Euler;
    ``tau_d = 0`` is the unfiltered difference. The integral is the rectangular sum of past
    errors. No anti-windup: the paper prints none.

    Parameters
    ----------
    kp, ki, kd : float
        Gains [V/m, V/(m·s), V·s/m]. Paper: 4000, 2000, 4500, which are unstable when
        sampled at 0.5 ms (docs/interpretation.md, "PID"); the defaults 10, 50, 4 are the
        best-tracking stable set of a scan.
    tau_d : float
        Derivative filter time constant [s]; 0 = none. Not printed.
    """

    kp: float = 10.0
    ki: float = 50.0
    kd: float = 4.0
    tau_d: float = 0.0

    name = "PID"
    kind = KIND_PID

    def __post_init__(self) -> None:
        for name in ("kp", "ki", "kd", "tau_d"):
            object.__setattr__(self, name, v.nonnegative(f"PID.{name}", getattr(self, name)))

    @classmethod
    def paper_literal(cls) -> "PID":
        """The printed gains, unfiltered backward-difference derivative."""
        return cls(kp=4000.0, ki=2000.0, kd=4500.0, tau_d=0.0)

    def replace(self, **changes) -> "PID":
        return v.replace(self, **changes)

    def to_array(self) -> np.ndarray:
        return np.array([self.kp, self.ki, self.kd, self.tau_d], dtype=np.float64)


@njit(cache=True)
def pid_init(st, cp, y0):
    st[S_INTEGRAL] = 0.0
    st[S_EPREV] = 0.0
    st[S_DFILT] = 0.0
    st[S_PINIT] = 0.0


@njit(cache=True)
def pid_step(st, cp, xd, y, u_max, dt):
    """One sample of the PID; returns (u, derivative term, 0 (no valve model), status)."""
    e = xd - y
    if st[S_PINIT] == 0.0:  # first sample: no previous error, no derivative kick
        st[S_EPREV] = e
        st[S_PINIT] = 1.0
    tau = cp[P_TAU]
    deriv = (tau * st[S_DFILT] + (e - st[S_EPREV])) / (tau + dt)  # backward Euler of s/(τs+1)
    u = saturate(cp[P_KP] * e + cp[P_KI] * st[S_INTEGRAL] + cp[P_KD] * deriv, u_max)
    st[S_INTEGRAL] += dt * e
    st[S_EPREV] = e
    st[S_DFILT] = deriv
    return u, deriv, 0.0, CTRL_OK
