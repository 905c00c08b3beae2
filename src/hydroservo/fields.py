"""One declaration per parameter field: name, default, check, unit, doc and kernel slot.

A parameter set is a frozen dataclass decorated with :func:`paramset` whose fields are
declared with :func:`param`. From that one declaration come

* validation in ``__post_init__`` (a :class:`~hydroservo.errors.ParameterError` naming
  ``Class.field``, the value and what is allowed),
* the packed float array the kernels read (:meth:`ParamSet.to_array`) and its layout
  (``Class.SLOTS``, a named tuple of start indices that kernels use as constants),
* the keys of the TOML configuration (:mod:`hydroservo.config`),
* the *Parameters* section of the class docstring and the CLI's ``--help`` key lists.
"""

from __future__ import annotations

import dataclasses
import math
import weakref
from collections import namedtuple
from dataclasses import dataclass
from typing import Any

import numpy as np

from . import _validate as v
from .errors import ParameterError, ParameterTypeError

__all__ = ["param", "paramset", "ParamSet", "FieldSpec", "field_specs"]

_CHECKS = ("real", "positive", "nonnegative", "boolean", "choice", "integer", "text")


@dataclass(frozen=True)
class FieldSpec:
    """What one parameter field is: read by validation, packing, config and docs."""

    check: str
    size: int | None = None  # None: a scalar; n: a vector of n numbers
    unit: str = ""
    doc: str = ""
    choices: tuple = ()
    optional: bool = False  # None allowed
    pack: str | None = None  # pack this attribute (e.g. a derived property) instead of the value
    packed: bool = True  # part of the kernel array

    @property
    def width(self) -> int:
        return 1 if self.size is None else self.size

    def allowed(self) -> str:
        """What the field accepts, in words."""
        base = {"real": "a real number", "positive": "a number > 0", "nonnegative": "a number >= 0",
                "boolean": "True or False", "integer": "an integer >= 0", "text": "a string",
                "choice": "one of " + ", ".join(repr(c) for c in self.choices)}[self.check]
        if self.size is not None:
            base = f"{self.size} numbers, each {base.split(' ', 1)[1] if self.check != 'real' else 'real'}"
        return base + (" or None" if self.optional else "")

    def validate(self, name: str, value: Any):
        """Return the normalised value or raise naming ``name``."""
        if value is None and self.optional:
            return None
        if self.check == "boolean":
            return v.boolean(name, value)
        if self.check == "choice":
            if not isinstance(value, str):
                raise ParameterTypeError(name, value, self.allowed())
            if value not in self.choices:
                raise ParameterError(name, value, self.allowed())
            return value
        if self.check == "integer":
            return v.integer(name, value, 0)
        if self.check == "text":  # what strings are allowed, the class's _check says
            if not isinstance(value, str):
                raise ParameterTypeError(name, value, self.allowed())
            return value
        if self.size is not None:
            vec = v.vector(name, value, self.size)
            if self.check == "positive" and any(x <= 0.0 for x in vec):
                raise ParameterError(name, value, self.allowed())
            if self.check == "nonnegative" and any(x < 0.0 for x in vec):
                raise ParameterError(name, value, self.allowed())
            return vec
        return getattr(v, self.check)(name, value)

    def packed_values(self, value) -> list[float]:
        if self.check == "choice":
            return [float(self.choices.index(value))]
        if self.size is None:
            return [float(value)]
        return [float(x) for x in value]


def param(default, check: str = "real", *, size: int | None = None, unit: str = "", doc: str = "",
          choices=(), optional: bool = False, pack: str | None = None, packed: bool = True):
    """Declare a parameter field (use as the default value in a :func:`paramset` class)."""
    if check not in _CHECKS:
        raise ValueError(f"check = {check!r}: one of {_CHECKS}")
    spec = FieldSpec(check, size, unit, doc, tuple(choices), optional, pack, packed)
    return dataclasses.field(default=default, metadata={"spec": spec})


_SPECS: "weakref.WeakKeyDictionary[type, tuple]" = weakref.WeakKeyDictionary()


def field_specs(cls) -> dict[str, FieldSpec]:
    """``{name: FieldSpec}`` of a parameter-set class, in declaration order (a new dict each call,
    from the class's fields read once: every run validates its settings through this)."""
    items = _SPECS.get(cls)
    if items is None:
        items = tuple((f.name, f.metadata["spec"]) for f in dataclasses.fields(cls) if "spec" in f.metadata)
        _SPECS[cls] = items
    return dict(items)


class ParamSet:
    """Base of the frozen parameter dataclasses (use with :func:`paramset`)."""

    SLOTS = ()
    N_PACKED = 0
    _LAYOUT = ()
    #: Names of derived scalar properties packed after the fields (constants the kernels
    #: would otherwise recompute every sample).
    DERIVED = ()

    def __post_init__(self) -> None:
        owner = type(self).__name__
        for name, spec in field_specs(type(self)).items():
            object.__setattr__(self, name, spec.validate(f"{owner}.{name}", getattr(self, name)))
        self._check()
        for name in type(self).DERIVED:  # what the kernels read must be a number, not inf or a crash
            try:
                value = float(getattr(self, name))
            except (ZeroDivisionError, OverflowError, ValueError):
                value = math.nan
            if not math.isfinite(value):
                doc = (getattr(type(self), name).__doc__ or "").split("\n")[0].strip()
                raise ParameterError(f"{owner}.{name}", value,
                                     f"fields whose derived constant {name} ({doc}) is a finite number: "
                                     f"{self!r} is outside any physical range")

    def _check(self) -> None:
        """Cross-field checks of a subclass (after each field has been validated)."""

    def replace(self, **changes):
        """Return a copy with some fields changed (validated again)."""
        return v.replace(self, **changes)

    def to_array(self) -> np.ndarray:
        """Pack into the float array read by the kernels (layout ``SLOTS``): a fresh copy of the
        packing, which is computed once per instance (the fields are frozen)."""
        return self._memo("packed", self._pack).copy()

    def _pack(self) -> np.ndarray:
        out: list[float] = []
        specs = field_specs(type(self))
        for name in type(self)._LAYOUT:
            spec = specs.get(name)
            if spec is None:  # a derived constant
                out.append(float(getattr(self, name)))
            else:
                out.extend(spec.packed_values(getattr(self, spec.pack or name)))
        return np.array(out, dtype=np.float64)

    def _memo(self, key, make):
        """``make()``, computed once per instance and kept with it under ``key``: for what depends
        on the (frozen) fields alone and costs more than a look-up (the packed array, a plant's
        substeps at a dt). Not a field: equality, hashing, ``repr`` and ``replace`` ignore it."""
        memo = self.__dict__.get("_memos")
        if memo is None:
            memo = {}
            object.__setattr__(self, "_memos", memo)
        hit = memo.get(key)
        if hit is None:
            hit = memo[key] = make()
        return hit

    def as_dict(self) -> dict:
        """The fields and their values (JSON-friendly: tuples stay tuples)."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}


def _parameters_doc(cls) -> str:
    lines = ["", "    Parameters", "    ----------"]
    for name, spec in field_specs(cls).items():
        kind = {"boolean": "bool", "choice": "{" + ", ".join(repr(c) for c in spec.choices) + "}",
                "integer": "int", "text": "str"}.get(spec.check, "float" if spec.size is None else f"{spec.size} floats")
        if spec.optional:
            kind += " or None"
        unit = f" [{spec.unit}]" if spec.unit else ""
        default = getattr(cls, name, None) if not isinstance(getattr(cls, name, None), dataclasses.Field) else None
        lines.append(f"    {name} : {kind}")
        lines.append(f"        {spec.doc}{unit} Default: {default!r}.")
    return "\n".join(lines) + "\n"


def paramset(cls):
    """Class decorator: a frozen dataclass whose layout and docs come from its :func:`param` fields."""
    cls = dataclass(frozen=True)(cls)
    # A base parameter set's layout is a prefix of its subclass's (kernels of the base read a
    # subclass's array with the base's slots): inherited entries first, then this class's
    # new packed fields, then its new derived constants.
    base = next((b for b in cls.__mro__[1:] if "_LAYOUT" in b.__dict__), None)
    layout = list(base._LAYOUT) if base is not None else []
    specs = field_specs(cls)
    layout += [name for name, spec in specs.items() if spec.packed and name not in layout]
    layout += [name for name in cls.DERIVED if name not in layout]
    cls._LAYOUT = tuple(layout)
    names, starts, pos = [], [], 0
    for name in layout:
        names.append(name)
        starts.append(pos)
        pos += specs[name].width if name in specs else 1
    cls.SLOTS = namedtuple(f"{cls.__name__}Slots", names)(*starts)
    cls.N_PACKED = pos
    cls.__doc__ = (cls.__doc__ or "").rstrip() + "\n" + _parameters_doc(cls)
    return cls
