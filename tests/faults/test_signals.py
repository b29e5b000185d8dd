"""Signals, for ``biped train``: kill -9, SIGTERM and SIGINT at random points, then ``--resume``.

Each interrupted run (a child process), once resumed (here, in the test's process), must end bit-identical
to an uninterrupted one (here too): every tensor and array of its final checkpoint, every row of
``metrics.csv`` and every TensorBoard scalar (timings aside), and the exported policy. The interruption
point is drawn at random (seeded per case) among the run's checkpoints, plus a random delay, so it lands
anywhere: mid-rollout, mid-update, mid-write.
"""

from __future__ import annotations

import csv
import json
import os
import random
import signal
import subprocess
import sys
import time
import zlib
from pathlib import Path

import numpy as np
import pytest
import torch

from learning.checkpoint import latest_checkpoint, load_checkpoint
from tests.faults.helpers import TINY_TRAIN, biped_in_process, biped_process

STEPS = 512  # 16 iterations of 4 robots x 8 steps
ALGOS = {
    "ppo": ["--algo", "ppo", "--rollout", "8"],
    "ours": ["--algo", "ours", "--learner",
             json.dumps({"num_steps": 8, "batch_size": 16, "warmup_steps": 8, "utd_ratio": 0.5})],
}
#: ``(algo, signal, beside a busy loop)``: one case runs beside a CPU-bound process, the loaded machine users
#: run the suite on (the waits are events, so load only makes it later)
CASES = [("ppo", signal.SIGKILL, True), ("ppo", signal.SIGTERM, False), ("ppo", signal.SIGINT, False),
         ("ours", signal.SIGKILL, False), ("ours", signal.SIGTERM, False), ("ours", signal.SIGINT, False)]
#: Logged values that measure the machine, not the run.
TIMING = ("wall_time", "perf/")


def _train(out: Path, algo: str) -> list[str]:
    # a checkpoint every second iteration: the odd ones are logged with no checkpoint behind them
    return ["train", "--out", str(out), "--steps", str(STEPS), "--seed", "7", *ALGOS[algo], *TINY_TRAIN,
            "--checkpoint-every", "2"]


def _finish(process) -> str:
    """Wait for the run to end (its exit is the event; a loaded machine only makes it later)."""
    _, err = process.communicate()
    return err


@pytest.fixture(scope="module")
def straight(tmp_path_factory) -> dict[str, Path]:
    """One uninterrupted run per algorithm, in this process."""
    runs = {}
    for algo in ALGOS:
        out = tmp_path_factory.mktemp("straight") / algo
        code, err = biped_in_process(*_train(out, algo))
        assert code == 0, err
        runs[algo] = out
    return runs


def _wait_for_checkpoint(out: Path, iteration: int, process) -> bool:
    """Wait until checkpoint ``iteration`` exists; False if the process ended first (no clock: events only)."""
    while True:
        if list((out / "checkpoints").glob(f"ckpt_{iteration:06d}_*.pt")):
            return True
        if process.poll() is not None:
            return bool(list((out / "checkpoints").glob(f"ckpt_{iteration:06d}_*.pt")))
        time.sleep(0.002)


def _wait_for_row(out: Path, iteration: int, process) -> bool:
    """Wait until ``metrics.csv`` holds the row of ``iteration``; False if the process ended first (events only)."""
    path = out / "metrics.csv"

    def logged() -> bool:
        return path.is_file() and any(line.split(",", 1)[0] == str(iteration) for line in path.read_text().splitlines())

    while True:
        if logged():
            return True
        if process.poll() is not None:
            return logged()
        time.sleep(0.002)


def _flatten(tree, prefix=""):
    """``{path: leaf}`` of a nested checkpoint, leaves as numpy arrays or plain values."""
    if isinstance(tree, dict):
        out = {}
        for key, value in tree.items():
            out.update(_flatten(value, f"{prefix}/{key}"))
        return out
    if isinstance(tree, (list, tuple)) and tree and not isinstance(tree[0], (int, float, str)):
        out = {}
        for i, value in enumerate(tree):
            out.update(_flatten(value, f"{prefix}[{i}]"))
        return out
    if isinstance(tree, torch.Tensor):
        return {prefix: tree.detach().cpu().numpy()}
    return {prefix: tree}


def _state(run: Path) -> dict:
    data = load_checkpoint(latest_checkpoint(run))
    data["runner"] = {k: v for k, v in data["runner"].items() if k not in ("wall_time", "timers")}
    data.pop("config")
    return _flatten(data)


def _metrics(run: Path) -> list[dict[str, str]]:
    with (run / "metrics.csv").open(newline="") as f:
        return [{k: v for k, v in row.items() if not k.startswith(TIMING)} for row in csv.DictReader(f)]


def _scalars(run: Path) -> dict[str, list[tuple[int, float]]]:
    """Every scalar series of the run's TensorBoard files as TensorBoard reads them, timings aside.

    Only the writer's own purge marks (a ``SessionLog.START`` at ``purge_step``) hide earlier events
    at or beyond their step; TensorBoard's other heuristic, dropping whatever precedes a step that goes
    backwards, is not applied, so a wrong ``purge_step`` shows as a duplicate or a gap.
    """
    from tensorboard.backend.event_processing.event_file_loader import EventFileLoader
    from tensorboard.compat.proto.event_pb2 import SessionLog

    series: dict[str, list[tuple[int, float]]] = {}
    for path in sorted((run / "tb").glob("events.out.tfevents.*")):  # named by their start time
        for event in EventFileLoader(str(path)).Load():
            if event.HasField("session_log") and event.session_log.status == SessionLog.START:
                series = {tag: [(s, v) for s, v in points if s < event.step] for tag, points in series.items()}
            for value in event.summary.value:
                if value.HasField("simple_value") and not value.tag.startswith(TIMING):
                    series.setdefault(value.tag, []).append((event.step, value.simple_value))
    return series


def _case_id(case: object) -> str:
    if isinstance(case, bool):
        return "beside-a-busy-loop" if case else "idle"
    return getattr(case, "name", str(case))


@pytest.mark.parametrize(("algo", "signum", "busy"), CASES, ids=_case_id)
def test_interrupted_and_resumed_equals_uninterrupted(algo, signum, busy, straight, tmp_path):
    if not busy:
        _interrupt_resume_and_compare(algo, signum, straight, tmp_path)
        return
    spinner = subprocess.Popen([sys.executable, "-c", "while True: pass"])
    try:
        _interrupt_resume_and_compare(algo, signum, straight, tmp_path)
        assert spinner.poll() is None  # it spun throughout
    finally:
        spinner.kill()
        spinner.wait()


def _interrupt_resume_and_compare(algo: str, signum: signal.Signals, straight: dict[str, Path], tmp_path: Path) -> None:
    rng = random.Random(zlib.crc32(f"{algo}-{signum.name}".encode()))
    out = tmp_path / "run"
    iteration, delay = 2 * rng.randint(2, 6), rng.uniform(0.0, 0.06)
    process = biped_process(*_train(out, algo))
    assert _wait_for_checkpoint(out, iteration, process), "the run ended before the interruption"
    if signum == signal.SIGKILL:  # after a row the next checkpoint does not cover: the resume must drop it
        assert _wait_for_row(out, iteration + 1, process), "the run ended before the interruption"
    time.sleep(delay)
    process.send_signal(signum)
    err = _finish(process)
    if signum == signal.SIGKILL:
        assert process.returncode == -signal.SIGKILL
    else:  # a clean stop: checkpoint, export, exit 0
        assert process.returncode == 0 and "Traceback" not in err, err
    code, err = biped_in_process("train", "--resume", str(out), "--no-progress")
    assert code == 0, err
    a, b = _state(straight[algo]), _state(out)
    assert a.keys() == b.keys()
    for key in a:
        if isinstance(a[key], np.ndarray):
            np.testing.assert_array_equal(a[key], b[key], err_msg=key)
        else:
            assert a[key] == b[key], key
    assert _metrics(out) == _metrics(straight[algo])
    assert _scalars(out) == _scalars(straight[algo])
    assert (out / "policy.onnx").read_bytes() == (straight[algo] / "policy.onnx").read_bytes()


def test_ctrl_c_during_the_final_export_still_leaves_a_policy(tmp_path, monkeypatch, capsys):

    import biped.apps.training as train_app
    from tests.faults.helpers import run_cli

    real_export = train_app.export_onnx

    def interrupted_export(*args, **kwargs):
        os.kill(os.getpid(), signal.SIGINT)  # Ctrl-C lands while the ONNX is being written
        return real_export(*args, **kwargs)

    monkeypatch.setattr(train_app, "export_onnx", interrupted_export)
    out = tmp_path / "run"
    code, _ = run_cli(capsys, "train", "--out", str(out), "--steps", "32", "--rollout", "8", *TINY_TRAIN)
    assert code == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["reason"] == "done" and summary["onnx_max_abs_diff"] <= 1e-5  # the run had finished
    assert (out / "policy.onnx").stat().st_size > 1000 and not list(out.glob(".*.tmp"))
