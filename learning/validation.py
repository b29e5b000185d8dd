"""Checks of config values at the learners' boundary: one line naming the owner, the field and the value."""

from __future__ import annotations

import numbers


def check_int(owner: str, name: str, value: object, minimum: int) -> None:
    """Raise ``ValueError`` unless ``value`` is an integer ``>= minimum`` (never a bool: a slipped True is a bug)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < minimum:
        raise ValueError(f"{owner}.{name} must be an integer >= {minimum}, got {value!r}")
