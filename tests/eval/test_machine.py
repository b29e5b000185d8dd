"""The machine record: a run's bare physics and matrix speeds at each start of training, and what a sweep reads."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from biped.core.robots import BUILTIN_ROBOT
from biped.eval.machine import MACHINE_FILE, machine_records, matmul_rate, raw_rollout_rate, record_machine
from biped.task.config import default_config
from biped.task.walking import OmniWalkTask
from biped.viz.sweep_report import machine_line


@pytest.fixture(scope="module")
def task():
    task = OmniWalkTask(default_config(BUILTIN_ROBOT, num_envs=2, nthread=1, reference_dataset=None))
    task.reset()
    yield task
    task.close()


def test_the_measurement_leaves_the_task_as_it_was(task):
    before = task.sim.get_state().copy()
    rate = raw_rollout_rate(task, 5)
    assert np.isfinite(rate) and rate > 0
    assert np.array_equal(task.sim.get_state(), before)


def test_the_matrix_measurement_restores_torchs_threads():
    before = torch.get_num_threads()
    rate = matmul_rate(1, size=64, reps=3)
    assert np.isfinite(rate) and rate > 0 and torch.get_num_threads() == before


def test_each_start_appends_a_record_and_a_broken_file_starts_over(task, tmp_path):
    first = record_machine(tmp_path, task, steps=2)
    record_machine(tmp_path, task, steps=2)
    starts = machine_records(tmp_path)
    assert len(starts) == 2 and starts[0] == first
    assert first["num_envs"] == 2 and first["threads"] == 1 and first["cores"] >= 1 and first["cpu"]
    assert first["matmul_gflops"] > 0
    (tmp_path / MACHINE_FILE).write_text("{not json")
    record_machine(tmp_path, task, steps=2)
    assert len(machine_records(tmp_path)) == 1
    assert machine_records(tmp_path / "no-run") == []


@pytest.mark.parametrize("content", [[], {"starts": {}}, {"starts": [{"raw_samples_per_s": -1.0}]},
                                     {"starts": [{"raw_samples_per_s": True}]}, {"starts": [{"cpu": "x"}]},
                                     {"starts": [{"raw_samples_per_s": 1.0, "matmul_gflops": float("nan")}]},
                                     {"starts": [{"raw_samples_per_s": 1.0, "matmul_gflops": "fast"}]}])
def test_a_bad_record_is_one_line_naming_the_file(tmp_path, content):
    (tmp_path / MACHINE_FILE).write_text(json.dumps(content))
    with pytest.raises(ValueError, match=rf"{MACHINE_FILE}: not a machine record") as info:
        machine_records(tmp_path)
    assert "\n" not in str(info.value)


def _start(speed: float, envs: int = 64, gflops: float | None = None) -> dict[str, float]:
    return {"raw_samples_per_s": speed, "num_envs": envs, "threads": 2,
            **({"matmul_gflops": gflops} if gflops is not None else {})}


def test_the_report_says_how_far_apart_the_machines_were():
    line = machine_line({"ppo": [[_start(8000.0)], [_start(28000.0), _start(27000.0)]], "ours": [[]]})
    assert "2 of 3 trials" in line and "ppo 8.0k–28.0k" in line and "ours" not in line
    assert "the slowest: physics 3.5×: the per-second view compares machines as well as methods" in line
    assert "1 trial recorded no machine, and may have run on another one" in line
    alike = machine_line({"a": [[_start(10000.0)]], "b": [[_start(12000.0)]]})
    assert "the slowest: physics 1.2×: the recorded machines were alike, within 1.5×." in alike
    assert "recorded no machine" not in alike
    # 256 envs step faster than 64 on the same machine: not a machine difference
    envs = machine_line({"a": [[_start(10000.0)], [_start(11000.0)]], "b": [[_start(30000.0, envs=256)]]})
    assert "the slowest: physics 1.1×: the recorded machines were alike" in envs
    assert machine_line({"a": [[]]}).startswith("No trial recorded its machine")


def test_one_recorded_start_is_not_called_a_match():
    # one trial of eight recorded its machine: nothing to compare it with, and seven are unknown
    line = machine_line({"a": [[_start(7900.0)], [], [], []], "b": [[], [], [], []]})
    assert "1 of 8 trials" in line and "No two starts alike in envs and threads to compare" in line
    assert "alike, within" not in line and "7 trials recorded no machine" in line


def test_machines_alike_in_physics_but_not_in_matrices_are_called_out():
    # 20k and 21k samples/s (1.05×) but 100 and 40 GFLOP/s (2.5×): the updates ran on different machines
    line = machine_line({"a": [[_start(20000.0, gflops=100.0)]], "b": [[_start(21000.0, gflops=40.0)]]})
    assert "Float32 matrix products (2 of 2 starts): 40–100 GFLOP/s." in line
    assert "physics 1.1×, matrices 2.5×: the per-second view compares machines as well as methods" in line
    # an older record without the matrix speed: the physics alone, and the matrices of the one that has it
    old = machine_line({"a": [[_start(20000.0)]], "b": [[_start(21000.0, gflops=40.0)]]})
    assert "(1 of 2 starts): 40–40 GFLOP/s" in old and "physics 1.1×: the recorded machines were alike" in old
