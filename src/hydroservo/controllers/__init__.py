"""Tracking controllers: the paper's FOFA and its two baselines, LOFC and PID.

Each is one module (parameters, dispatch tag, ``init`` and ``step`` kernels) plus one line in
:mod:`hydroservo.registry`.
"""

from .fofa import FOFA
from .lofc import LOFC
from .pid import PID

__all__ = ["FOFA", "LOFC", "PID"]
