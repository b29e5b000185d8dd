"""The CPU cores this process may use: its affinity mask where the OS has one, else the machine's count."""

from __future__ import annotations

import os


def usable_cores() -> int:
    """Cores the process may run on (``os.sched_getaffinity`` on Linux, ``os.cpu_count()`` elsewhere), at least 1.

    A container or ``taskset`` limits the affinity below the machine's count, which is what workers and a
    run's machine record should see.
    """
    if hasattr(os, "sched_getaffinity"):
        return max(1, len(os.sched_getaffinity(0)))
    return os.cpu_count() or 1
