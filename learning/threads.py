"""How many torch threads an update uses: the configured count, else the cores this process may run on."""

from __future__ import annotations

import os

__all__ = ["update_threads"]


def update_threads(configured: int | None) -> int:
    """``configured`` if set, else the cores of this process's affinity mask (``os.cpu_count()`` without one).

    A ``taskset``, a container or a test worker pinned to one core limits the mask below the machine's count:
    more threads than cores only wait for each other.
    """
    if configured:
        return configured
    if hasattr(os, "sched_getaffinity"):
        return max(1, len(os.sched_getaffinity(0)))
    return os.cpu_count() or 1
