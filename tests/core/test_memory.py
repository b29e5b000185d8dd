"""Memory asked for before it is allocated, and memory a finished world freed given back to the system."""

from __future__ import annotations

import gc
import os
from pathlib import Path

import pytest

from biped.core import memory
from biped.core.memory import GIB, check_memory, release_freed_memory

MIB = 2**20


def _resident_bytes() -> int:
    """This process's resident memory [bytes] (Linux ``/proc/self/statm``)."""
    pages = int(Path("/proc/self/statm").read_text().split()[1])
    return pages * os.sysconf("SC_PAGE_SIZE")


def test_a_request_beyond_what_is_available_is_one_line_naming_it(monkeypatch):
    monkeypatch.setattr(memory, "available_memory", lambda: 2 * GIB)
    check_memory(1.5 * GIB, "fits")
    with pytest.raises(MemoryError, match=r"^task.num_envs=50 needs about 2.4 GiB of memory; 2.0 GiB are available"):
        check_memory(2.4 * GIB, "task.num_envs=50")


@pytest.mark.skipif(not Path("/proc/self/statm").exists() or memory._malloc_trim() is None,
                    reason="needs glibc's malloc_trim and Linux's /proc")
def test_freed_heap_memory_goes_back_to_the_system():
    # 3,000 blocks of 64 kB sit in the C heap (under glibc's mmap threshold); the last one keeps the heap's
    # top in use, so that freeing the others leaves ~190 MB of free pages that only a trim returns
    blocks = [bytearray(64 * 1024) for _ in range(3000)]
    for block in blocks:
        block[::4096] = b"\x01" * len(block[::4096])  # touch every page: resident
    pin = blocks.pop()
    del blocks
    gc.collect()
    before = _resident_bytes()
    assert release_freed_memory() is True
    after = _resident_bytes()
    assert before - after > 100 * MIB, f"resident {before / MIB:.0f} MB -> {after / MIB:.0f} MB"
    assert pin[0] == 1


def test_without_malloc_trim_it_only_collects(monkeypatch):
    monkeypatch.setattr(memory, "_malloc_trim", lambda: None)
    assert release_freed_memory() is False
