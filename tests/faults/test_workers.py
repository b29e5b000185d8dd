"""A killed ``biped reference --workers 2`` leaves no worker behind (the parent-death signal)."""

from __future__ import annotations

import os
import signal
import time
from pathlib import Path

from biped.core.processes import die_with_parent
from tests.faults.helpers import biped_process


def _children(pid: int) -> set[int]:
    """The live processes whose parent is ``pid`` (Linux's /proc)."""
    out = set()
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid and fields[0] != "Z":
            out.add(int(stat.parent.name))
    return out


def _alive(pid: int) -> bool:
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return False
    return fields[0] != "Z"


def test_the_workers_of_a_killed_reference_run_end_with_it(tmp_path):
    parent = biped_process("reference", "--goals", "400", "--workers", "2", "--out", str(tmp_path / "ds"),
                           "--no-progress")
    workers: set[int] = set()
    try:
        while len(workers) < 2:  # the event: the spawned workers exist (and the resource tracker)
            assert parent.poll() is None, parent.communicate()[1]
            workers = _children(parent.pid)
            time.sleep(0.05)
        parent.send_signal(signal.SIGKILL)
        parent.wait()  # not communicate(): a surviving worker would hold the pipes open
        cap = time.monotonic() + 120  # only bounds a failure: the signal arrives the moment the parent dies
        while any(_alive(w) for w in workers):
            assert time.monotonic() < cap, f"workers {sorted(w for w in workers if _alive(w))} outlived their parent"
            time.sleep(0.05)
    finally:  # a failure leaves nothing running either
        for w in workers:
            if _alive(w):
                os.kill(w, signal.SIGKILL)
        if parent.poll() is None:
            parent.kill()
        parent.wait()


def test_die_with_parent_is_harmless_where_it_does_nothing():
    pid = os.fork()
    if pid == 0:  # the child: ask, and exit cleanly
        die_with_parent()
        os._exit(0)
    assert os.waitpid(pid, 0)[1] == 0
