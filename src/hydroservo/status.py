"""How a run ended: the one status enum of hydroservo.

The kernels return a status *code*, the position of the member in :class:`Status`; the
Python layer turns it into the member. Declared once here; nothing else writes a code.
"""

from __future__ import annotations

from enum import Enum

__all__ = ["Status"]


class Status(str, Enum):
    """Numerical status of a run. A ``str`` subclass: ``result.status == "ok"`` works.

    The order of the members is the kernel code (``Status.OK.code == 0``).
    """

    OK = "ok"
    PRESSURE_LIMIT = "pressure_limit"
    THETA1_NONPOSITIVE = "theta1_nonpositive"
    NONFINITE = "nonfinite"
    POSITION_LIMIT = "position_limit"
    END_STOP = "end_stop"
    LOST_TRACKING = "lost_tracking"

    def __str__(self) -> str:  # print(status) shows "ok", not "Status.OK"
        return self.value

    @property
    def code(self) -> int:
        """The integer the kernels use for this status."""
        return _CODES[self]

    @classmethod
    def from_code(cls, code: int) -> "Status":
        """The member for a kernel code."""
        return _MEMBERS[int(code)]

    @property
    def text(self) -> str:
        """What the status means, as a sentence fragment."""
        return _TEXT[self]

    def describe(self, t_stop: float) -> str:
        """A sentence saying how the run ended, and when."""
        if self is Status.OK:
            return "completed"
        return f"{self.text} at t = {t_stop:.4f} s"


_MEMBERS = tuple(Status)
_CODES = {s: i for i, s in enumerate(_MEMBERS)}
_TEXT = {
    Status.OK: "completed",
    Status.PRESSURE_LIMIT: "|P_L| reached the supply pressure Ps: the valve law of eq. (5) has no real root "
                           "(Assumption 4 violated); stopped",
    Status.THETA1_NONPOSITIVE: "θ̂1 reached 0: the control law divides by θ̂1·R; stopped instead of dividing by it",
    Status.NONFINITE: "a state or the control became non-finite; stopped",
    Status.POSITION_LIMIT: "|y| exceeded the position limit (diverged); stopped",
    Status.END_STOP: "the cylinder reached an end stop (|y| = stroke/2); stopped",
    Status.LOST_TRACKING: "the tracking error |e| exceeded the run's tracking bound (lost tracking); stopped",
}

# Plain integers for the numba kernels (compile-time constants there).
OK = Status.OK.code
PRESSURE_LIMIT = Status.PRESSURE_LIMIT.code
THETA1_NONPOSITIVE = Status.THETA1_NONPOSITIVE.code
NONFINITE = Status.NONFINITE.code
POSITION_LIMIT = Status.POSITION_LIMIT.code
END_STOP = Status.END_STOP.code
LOST_TRACKING = Status.LOST_TRACKING.code
