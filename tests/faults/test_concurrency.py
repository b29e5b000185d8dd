"""Two writers, for ``biped train`` and ``biped ship``: one run folder has one writer; the second is refused.

The lock is the OS's (``flock``): it dies with its process, so a run killed with -9 resumes at once.
"""

from __future__ import annotations

import csv
import json
import signal
import time
from pathlib import Path

from learning.checkpoint import checkpoint_files, load_checkpoint
from tests.faults.helpers import TINY_TRAIN, biped_in_process, biped_process

LONG = ["--steps", "100000000", "--rollout", "8", *TINY_TRAIN]


def _wait_for_checkpoint(run: Path, process) -> None:
    """Wait until ``run`` holds a checkpoint (not just its folder, made before the first one is written); the
    process ending first fails (events, no clock: a busy machine is slower)."""
    while not checkpoint_files(run):
        assert process.poll() is None, process.communicate()[1]
        time.sleep(0.01)


def _refused(args: list[str], holder_pid: int) -> str:
    """``biped *args`` from this process (another process than the holder) is refused, naming the holder."""
    code, err = biped_in_process(*args)
    assert code == 2, err
    last = err.strip().splitlines()[-1]
    assert "in use by another process" in last and f"PID {holder_pid}" in last, last
    assert "Traceback" not in err
    return last


def _iterations(run: Path) -> list[int]:
    """The iteration column of ``metrics.csv`` (a row being written while we read is left out)."""
    with (run / "metrics.csv").open(newline="") as f:
        return [int(row["iteration"]) for row in csv.DictReader(f) if (row.get("iteration") or "").isdigit()]


def test_a_second_writer_is_refused_while_the_first_runs(tmp_path):
    run = tmp_path / "run"
    first = biped_process("train", "--out", str(run), "--seed", "1", *LONG)
    try:
        _wait_for_checkpoint(run, first)
        _refused(["train", "--out", str(run), "--seed", "2", *LONG], first.pid)  # a second start
        _refused(["train", "--resume", str(run), "--no-progress"], first.pid)  # a resume of the live run
        _refused(["ship", str(run), "--out", str(tmp_path / "shipped")], first.pid)  # a ship of a moving target
    finally:
        first.send_signal(signal.SIGKILL)
        first.communicate()
    assert not (tmp_path / "shipped").exists()
    config = json.loads((run / "config.json").read_text())
    assert config["settings"]["seed"] == 1
    for path in checkpoint_files(run):
        assert load_checkpoint(path)["config"]["settings"]["seed"] == 1
    # the lock died with the process: the run resumes at once, and its rows stay one per iteration
    target = str(load_checkpoint(checkpoint_files(run)[-1])["runner"]["samples"] + 64)
    code, err = biped_in_process("train", "--resume", str(run), "--steps", target, "--no-progress")
    assert code == 0, err
    iterations = _iterations(run)
    assert iterations == list(range(1, len(iterations) + 1))


def test_two_simultaneous_starts_and_resumes_leave_one_consistent_run(tmp_path):
    run = tmp_path / "run"
    starts = [biped_process("train", "--out", str(run), "--seed", str(seed), "--steps", "256", "--rollout", "8",
                            *TINY_TRAIN) for seed in (1, 2)]
    results = [(p.wait(), p.communicate()[1]) for p in starts]
    codes = sorted(code for code, _ in results)
    assert codes == [0, 2], results
    refused = next(err for code, err in results if code == 2).strip().splitlines()[-1]
    assert "in use by another process" in refused or "a run already exists" in refused
    seed = json.loads((run / "config.json").read_text())["settings"]["seed"]
    assert {load_checkpoint(p)["config"]["settings"]["seed"] for p in checkpoint_files(run)} == {seed}
    # two resumes at once, both asking for far more than the test waits for: one is refused, then the other stops
    resumes = [biped_process("train", "--resume", str(run), "--steps", "100000000", "--no-progress")
               for _ in range(2)]
    while all(p.poll() is None for p in resumes):  # until one is refused (both run forever otherwise)
        time.sleep(0.05)
    loser = next(p for p in resumes if p.poll() is not None)
    winner = next(p for p in resumes if p is not loser)
    assert loser.returncode == 2 and "in use by another process" in loser.communicate()[1]
    before = len(_iterations(run))
    while len(_iterations(run)) < before + 2:  # the winner is training (not still starting up)
        assert winner.poll() is None, winner.communicate()[1]
        time.sleep(0.05)
    winner.send_signal(signal.SIGTERM)
    _, err = winner.communicate()
    assert winner.returncode == 0, err
    iterations = _iterations(run)
    assert len(iterations) > 8 and iterations == list(range(1, len(iterations) + 1))
