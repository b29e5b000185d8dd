"""Config values checked at the boundary: type, finiteness and range, from a dataclass's own annotations.

Every config dataclass of the toolkit (the task's, the gait's, the randomization's, the training
settings; the learners' at the ``biped`` boundary) is checked by :func:`check_values` before it is built,
so a JSON file or a flag with ``NaN``, ``10.5`` for an integer, ``"abc"`` for a number or ``[0]`` for a
layer width is refused with one line naming the key and what it allows. The rules:

- ``float``: any real number (an int is fine), never a bool, always finite.
- ``int``: an integer, never a bool (``10.5`` and ``True`` are refused).
- ``bool`` / ``str``: exactly that type.
- ``X | None``: None, or an ``X``.
- ``tuple[T, T]`` / ``tuple[T, ...]``: a tuple (or list) of that many (at least one) ``T``.
- ``dict[str, T]``: string keys, ``T`` values.
- a dataclass: an instance (it checks itself); ``Any``: anything (checked where it is used).

A :class:`Bound` per field name adds the range; it applies to a number, to each element of a tuple and
to each value of a dict. A config class keeps its bounds beside its fields, as ``BOUNDS: ClassVar[dict[str,
Bound]]``, which both functions read.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
import re
import types
import typing
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np


@dataclass(frozen=True)
class Bound:
    """An interval of allowed numbers: ``low <= x <= high`` (``<`` where ``*_open``); None is unbounded."""

    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False

    def __contains__(self, value: float) -> bool:
        if self.low is not None and (value <= self.low if self.low_open else value < self.low):
            return False
        return not (self.high is not None and (value >= self.high if self.high_open else value > self.high))

    def describe(self) -> str:
        """The interval in words, e.g. ``in (0, 1]`` or ``>= 1``."""
        if self.low is not None and self.high is not None:
            return f"in {'(' if self.low_open else '['}{self.low:g}, {self.high:g}{')' if self.high_open else ']'}"
        if self.low is not None:
            return f"{'>' if self.low_open else '>='} {self.low:g}"
        if self.high is not None:
            return f"{'<' if self.high_open else '<='} {self.high:g}"
        return "any finite value"


#: Common intervals.
POSITIVE = Bound(0.0, low_open=True)
NON_NEGATIVE = Bound(0.0)
UNIT = Bound(0.0, 1.0)
AT_LEAST_ONE = Bound(1)


def _describe(hint: Any) -> str:
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if origin in (typing.Union, types.UnionType):
        return " or ".join(_describe(a) for a in args)
    if origin is tuple:
        if len(args) == 2 and args[1] is Ellipsis:
            return f"a non-empty list of {_describe(args[0])}"
        return f"a list of {len(args)} {_describe(args[0])}"
    if origin is dict:
        return f"an object of {_describe(args[1])}"
    if hint is type(None):
        return "null"
    if dataclasses.is_dataclass(hint):
        return f"an object ({hint.__name__})"
    return {float: "finite number", int: "integer", bool: "true/false", str: "string"}.get(hint, str(hint))


def _problem(hint: Any, value: Any, bound: Bound | None) -> str | None:
    """Why ``value`` is not a ``hint`` within ``bound``, or None when it is."""
    if hint is Any:
        return None
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if origin in (typing.Union, types.UnionType):
        problems = [_problem(a, value, bound) for a in args]
        if any(p is None for p in problems):
            return None
        if value is not None:  # the problem of the non-None member, e.g. "must be >= 1"
            return next(p for a, p in zip(args, problems, strict=True) if a is not type(None))
        return f"must be {_describe(hint)}"
    if hint is type(None):
        return None if value is None else "must be null"
    if origin is tuple:
        if not isinstance(value, (tuple, list)):
            return f"must be {_describe(hint)}, got {value!r}"
        variadic = len(args) == 2 and args[1] is Ellipsis
        if (variadic and not value) or (not variadic and len(value) != len(args)):
            return f"must be {_describe(hint)}, got {len(value)} values"
        for i, item in enumerate(value):
            problem = _problem(args[0] if variadic else args[i], item, bound)
            if problem:
                return f"[{i}] {problem}"
        return None
    if origin is dict:
        if not isinstance(value, Mapping):
            return f"must be {_describe(hint)}, got {value!r}"
        for key, item in value.items():
            if not isinstance(key, str):
                return f"keys must be strings, got {key!r}"
            problem = _problem(args[1], item, bound)
            if problem:
                return f"['{key}'] {problem}"
        return None
    if dataclasses.is_dataclass(hint):
        return None if isinstance(value, hint) else f"must be {_describe(hint)}, got {value!r}"
    if hint is bool:
        return None if isinstance(value, bool) else f"must be true or false, got {value!r}"
    if hint is str:
        return None if isinstance(value, str) else f"must be a string, got {value!r}"
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, numbers.Integral):
            return f"must be an integer{' ' + bound.describe() if bound else ''}, got {value!r}"
    elif hint is float:
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            return f"must be a number{' ' + bound.describe() if bound else ''}, got {value!r}"
        if not math.isfinite(value):
            return f"must be finite, got {value!r}"
    else:  # pragma: no cover - a config field of a type this module does not know
        raise TypeError(f"check_values: unsupported annotation {hint!r}")
    if bound is not None and value not in bound:
        return f"must be {bound.describe()}, got {value!r}"
    return None


def value_problem(hint: Any, value: Any, bound: Bound | None = None) -> str | None:
    """Why ``value`` is not a ``hint`` (an annotation such as ``int`` or ``float | None``) within ``bound``."""
    return _problem(hint, value, bound)


def check_values(cls: type, values: Mapping[str, Any], bounds: Mapping[str, Bound] | None = None,
                 owner: str | None = None) -> None:
    """Raise ``ValueError`` on the first value of ``values`` that ``cls``'s annotation and bounds refuse.

    The message is one line, ``owner.key must be …, got …``; ``bounds`` defaults to ``cls.BOUNDS`` and keys
    ``cls`` lacks are refused too.
    """
    owner = owner or cls.__name__
    hints = typing.get_type_hints(cls)
    fields = {f.name for f in dataclasses.fields(cls)}
    bounds = getattr(cls, "BOUNDS", {}) if bounds is None else bounds
    for key, value in values.items():
        if key not in fields:
            raise ValueError(f"{owner}: unknown key '{key}' (known: {', '.join(sorted(fields))})")
        problem = _problem(hints[key], value, bounds.get(key))
        if problem:
            separator = "" if problem.startswith("[") else " "
            raise ValueError(f"{owner}.{key}{separator}{problem}")


def check_fields(config: Any, bounds: Mapping[str, Bound] | None = None) -> None:
    """:func:`check_values` on the fields of a dataclass instance (call it first in ``__post_init__``).

    ``bounds`` defaults to the class's ``BOUNDS``.
    """
    values = {f.name: getattr(config, f.name) for f in dataclasses.fields(config)}
    check_values(type(config), values, bounds)


def float_array(name: str, value: object, shape: tuple[int, ...], finite: bool = True) -> np.ndarray:
    """``value`` as a float64 array of ``shape``; a one-line ``ValueError`` naming ``name`` otherwise.

    Args:
        name: The argument's name, for the message.
        value: Anything ``np.asarray`` takes.
        shape: The required shape.
        finite: Also refuse NaN and infinities.
    """
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be an array of numbers") from None
    if arr.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {arr.shape}")
    if finite and not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite")
    return arr


#: what a name that becomes a file or folder name may hold: letters, digits, '.', '-', '_' (not first '.')
_PLAIN = re.compile(r"[A-Za-z0-9_-][A-Za-z0-9._-]*")


def plain_name(where: str, value: object) -> str:
    """``value`` checked as a plain name, one that is used as a file or folder name and cannot leave its folder.

    Raises:
        ValueError: Not a non-empty string of letters, digits, '.', '-' and '_' that starts with neither '.'
            nor nothing (``../x``, ``/abs``, ``a/b`` are refused; one line naming ``where``).
    """
    if not isinstance(value, str) or not _PLAIN.fullmatch(value) or len(value) > 200:
        raise ValueError(f"{where} must be a plain name (letters, digits, '.', '-', '_'; not starting with '.'), "
                         f"got {value!r}")
    return value
