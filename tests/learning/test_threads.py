"""An update's torch threads: the configured count, else the cores of the affinity mask (a pinned worker's one)."""

from __future__ import annotations

import os

from learning.threads import update_threads


def test_the_configured_count_wins(monkeypatch):
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: {0, 1, 2, 3}, raising=False)
    assert update_threads(3) == 3


def test_unset_it_is_the_affinity_mask_not_the_machine(monkeypatch):
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: {5}, raising=False)
    monkeypatch.setattr(os, "cpu_count", lambda: 64)
    assert update_threads(None) == 1 and update_threads(0) == 1


def test_without_a_mask_the_machines_count_and_at_least_one(monkeypatch):
    monkeypatch.delattr(os, "sched_getaffinity", raising=False)
    monkeypatch.setattr(os, "cpu_count", lambda: 8)
    assert update_threads(None) == 8
    monkeypatch.setattr(os, "cpu_count", lambda: None)
    assert update_threads(None) == 1
