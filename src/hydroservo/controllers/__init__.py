"""Tracking controllers: the paper's FOFA and its two baselines, LOFC and PID."""

from .fofa import FOFA
from .lofc import LOFC
from .pid import PID

__all__ = ["FOFA", "LOFC", "PID", "Controller"]

Controller = FOFA | LOFC | PID
