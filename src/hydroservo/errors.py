"""Exceptions raised at the public boundary of hydroservo.

Every error a user can cause is a subclass of :class:`ValueError` or :class:`TypeError`
and names the offending field, the value given and what is allowed.
"""

from __future__ import annotations

__all__ = ["HydroservoError", "ParameterError", "ParameterTypeError", "ConfigError", "UsageError", "HydroservoWarning"]


class HydroservoError(Exception):
    """Base class of every exception raised by hydroservo."""


class ParameterError(HydroservoError, ValueError):
    """A parameter has a value outside its allowed range.

    Parameters
    ----------
    field : str
        Name of the offending field, e.g. ``"PlantParams.m"``.
    value : object
        The value that was given.
    allowed : str
        Human-readable description of what is allowed.
    """

    def __init__(self, field: str, value: object, allowed: str):
        self.field = field
        self.value = value
        self.allowed = allowed
        super().__init__(f"{field} = {value!r} is not allowed: {allowed}")

    def __reduce__(self):  # pickled with its fields (a Dask worker's error reaches the client whole)
        return type(self), (self.field, self.value, self.allowed)


class ParameterTypeError(HydroservoError, TypeError):
    """A parameter has the wrong type."""

    def __init__(self, field: str, value: object, allowed: str):
        self.field = field
        self.value = value
        self.allowed = allowed
        super().__init__(f"{field} = {value!r} has the wrong type: expected {allowed}")

    def __reduce__(self):
        return type(self), (self.field, self.value, self.allowed)


class ConfigError(HydroservoError, ValueError):
    """A configuration file has an unknown key or a bad value."""


class UsageError(HydroservoError, ValueError):
    """A command-line error found after parsing: a bad combination of flags, an unreadable file.
    The CLI prints it as one line and exits with code 2."""


class HydroservoWarning(UserWarning):
    """Base class of the warnings hydroservo emits (the CLI prints them as one line each)."""
