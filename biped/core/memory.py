"""Memory asked for before it is allocated: a request the machine cannot hold is a one-line error.

``--episodes 100000000`` or ``num_envs`` of millions would otherwise allocate until the kernel kills the
process (or numpy raises a ``MemoryError`` deep inside). :func:`check_memory` compares an estimate with
the memory available now (``MemAvailable`` of ``/proc/meminfo``; the physical memory elsewhere).
"""

from __future__ import annotations

import os
from pathlib import Path

GIB = 2**30


def available_memory() -> int:
    """Bytes of memory available to a new allocation now (Linux ``MemAvailable``, else physical memory)."""
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):  # pragma: no cover - no way to tell: do not refuse
        return 2**62


def check_memory(n_bytes: float, what: str) -> None:
    """Raise ``MemoryError`` (one line naming ``what``) when ``n_bytes`` exceed the available memory."""
    available = available_memory()
    if n_bytes > available:
        raise MemoryError(f"{what} needs about {n_bytes / GIB:,.1f} GiB of memory; {available / GIB:.1f} GiB "
                          "are available (ask for fewer)")
