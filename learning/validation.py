"""Checks of config values at the learners' boundary: one line naming the owner, the field and the value."""

from __future__ import annotations

import dataclasses
import math
import numbers


def check_int(owner: str, name: str, value: object, minimum: int) -> None:
    """Raise ``ValueError`` unless ``value`` is an integer ``>= minimum`` (never a bool: a slipped True is a bug)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < minimum:
        raise ValueError(f"{owner}.{name} must be an integer >= {minimum}, got {value!r}")


def check_finite(config: object) -> None:
    """Raise ``ValueError`` naming the first float field of a config dataclass (or float in a tuple) not finite."""
    for f in dataclasses.fields(config):  # type: ignore[arg-type]
        value = getattr(config, f.name)
        items = value if isinstance(value, tuple) else (value,)
        if any(isinstance(v, float) and not math.isfinite(v) for v in items):
            raise ValueError(f"{type(config).__name__}.{f.name} must be finite, got {value!r}")
