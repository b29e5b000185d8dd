"""Child processes that do not outlive their parent (Linux's parent-death signal)."""

from __future__ import annotations

import contextlib
import ctypes
import os
import signal

__all__ = ["die_with_parent"]

#: ``prctl`` option: the signal the calling process gets when its parent thread dies
_PR_SET_PDEATHSIG = 1


def die_with_parent(sig: int = signal.SIGTERM, parent: int | None = None) -> None:
    """Ask the OS to send this process ``sig`` when its parent dies (Linux; elsewhere nothing happens).

    Called in a child (a worker's initializer, or ``preexec_fn`` between fork and exec: ``prctl`` alone is
    async-signal-safe), so that a killed parent, even by SIGKILL, leaves no worker behind. ``parent``: the
    pid the child was started by; a parent that died before the request (a spawned worker takes seconds to
    get here) is caught by comparing it with the current one, and the child exits at once.
    """
    with contextlib.suppress(OSError, AttributeError):
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(_PR_SET_PDEATHSIG, sig)
    if parent is not None and os.getppid() != parent:
        os._exit(1)
