"""One writer per run folder: an OS file lock held for the whole run, released when the process dies.

``RunLock(run_dir)`` takes ``run_dir/.lock`` with ``flock`` (through the ``filelock`` package) without
waiting: a second training, resume or ship into the same folder is refused at once with a one-line
:class:`RunLockedError` naming the folder and the holder's PID (written to ``run_dir/.lock.pid`` once the
lock is held). The kernel drops the lock when its process exits, however it exits (``kill -9``
included), so a stale lock never blocks a resume. ``flock`` is reliable on local file systems; on NFS it
depends on the server (docs/reliability.md).
"""

from __future__ import annotations

import contextlib
import os
from pathlib import Path
from types import TracebackType

from filelock import FileLock, Timeout


class RunLockedError(RuntimeError):
    """Another process holds the run folder's lock."""


class RunLock:
    """Context manager holding ``run_dir``'s lock; creates ``run_dir`` if needed.

    A folder it created is removed again if the block fails before anything else was written there.
    """

    def __init__(self, run_dir: Path | str) -> None:
        self.run_dir = Path(run_dir)
        self._lock = FileLock(str(self.run_dir / ".lock"), timeout=0)
        self._pid_file = self.run_dir / ".lock.pid"

    def holder(self) -> str:
        """The PID the holder wrote, or ``unknown``."""
        try:
            return self._pid_file.read_text().strip() or "unknown"
        except OSError:
            return "unknown"

    def __enter__(self) -> RunLock:
        if self.run_dir.exists() and not self.run_dir.is_dir():
            raise NotADirectoryError(f"{self.run_dir}: exists and is not a folder")
        self._created = not self.run_dir.exists()
        self.run_dir.mkdir(parents=True, exist_ok=True)
        try:
            self._lock.acquire()
        except Timeout:
            raise RunLockedError(f"{self.run_dir}: in use by another process (PID {self.holder()}); "
                                 "one writer per run folder") from None
        tmp = self._pid_file.with_name(f".lock.pid.{os.getpid()}.tmp")
        tmp.write_text(f"{os.getpid()}\n")
        os.replace(tmp, self._pid_file)
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self._pid_file.unlink(missing_ok=True)
        self._lock.release()
        if exc is not None and self._created:  # a run that failed before writing anything leaves no folder
            leftovers = {p.name for p in self.run_dir.iterdir()} - {".lock"}
            if not leftovers:
                with contextlib.suppress(OSError):  # another process got in meanwhile: its folder now
                    (self.run_dir / ".lock").unlink(missing_ok=True)
                    self.run_dir.rmdir()
