"""Memory asked for before it is allocated: a request the machine cannot hold is a one-line error.

``--episodes 100000000`` or ``num_envs`` of millions would otherwise allocate until the kernel kills the
process (or numpy raises a ``MemoryError`` deep inside). :func:`check_memory` compares an estimate with
the memory available now (``MemAvailable`` of ``/proc/meminfo``; the physical memory elsewhere).
:func:`release_freed_memory` gives what a finished world freed back to the system, so that the next
estimate is compared with memory that is really there.
"""

from __future__ import annotations

import ctypes
import functools
import gc
import os
from collections.abc import Callable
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


@functools.cache
def _malloc_trim() -> Callable[[int], int] | None:
    """The C library's ``malloc_trim`` (glibc) of this process, or None (another C library: nothing to call)."""
    try:
        return ctypes.CDLL(None).malloc_trim
    except (OSError, AttributeError, TypeError):  # no such symbol, or no process handle (Windows)
        return None


def release_freed_memory() -> bool:
    """Free unreachable objects and hand the C heap's free pages back to the system; True where it could.

    A task's world (its robots' ``MjModel`` copies, scratch ``MjData``) is freed in pieces that glibc keeps
    in its heap, and a task sits in a reference cycle until the collector runs: a process that builds one
    world after another (``biped stress``'s conditions) grew by about 200 MB per condition of 50 G1 robots
    with their own models, until the memory check refused the next one. ``malloc_trim(0)`` returns the free
    pages; the call is skipped (False) where the C library has none.
    """
    gc.collect()
    trim = _malloc_trim()
    if trim is None:
        return False
    trim(0)
    return True
