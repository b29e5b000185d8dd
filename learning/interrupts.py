"""SIGINT and SIGTERM recorded instead of acted on, so a stop request ends work at a safe point.

The runner checks :attr:`DeferredSignals.received` between steps and stops with a checkpoint; the final
export and a policy folder's swap run inside one too, so Ctrl-C there cannot leave half a folder. A
second Ctrl-C is deferred like the first (``kill -9`` is the way to stop at once; nothing is lost then
either, since every write is atomic).
"""

from __future__ import annotations

import signal
import threading
from types import FrameType, TracebackType

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


class DeferredSignals:
    """Context manager: inside it, SIGINT/SIGTERM set :attr:`received` (the last signal number).

    Outside the main thread (where Python cannot install handlers) it records nothing and changes nothing.
    """

    def __init__(self) -> None:
        self.received: int | None = None
        self._previous: dict[int, object] = {}

    def _record(self, signum: int, frame: FrameType | None) -> None:
        self.received = signum

    def __enter__(self) -> DeferredSignals:
        if threading.current_thread() is threading.main_thread():
            self._previous = {s: signal.signal(s, self._record) for s in STOP_SIGNALS}
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        for s, handler in self._previous.items():
            signal.signal(s, handler)  # type: ignore[arg-type]
        self._previous = {}
