"""Bad files, by command: checkpoints, weights, policies and configs that are empty, cut, random, foreign or crafted.

A crafted pickle must never run (its payload would create a marker file); every case ends in one line.
"""

from __future__ import annotations

import json
import os
import pickle
import shutil
from pathlib import Path

import numpy as np
import onnx
import pytest
import torch

from biped.apps.ship import SHIPPED_FILES
from learning.checkpoint import checkpoint_files, latest_checkpoint, load_checkpoint, load_weights
from tests.faults.helpers import TINY_TRAIN, assert_one_line_error, run_cli


class _Payload:
    """Unpickling this calls ``os.system``: what a malicious checkpoint does."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self):
        return os.system, (f"touch {self.marker}",)


def _bad_file(kind: str, good: Path, dst: Path, marker: Path) -> Path:
    """Write a bad variant ``kind`` of the good checkpoint ``good`` to ``dst``."""
    data = good.read_bytes()
    if kind == "empty":
        dst.write_bytes(b"")
    elif kind == "truncated":
        dst.write_bytes(data[: len(data) // 2])
    elif kind == "random":
        dst.write_bytes(np.random.default_rng(0).bytes(4096))
    elif kind == "json":
        dst.write_text(json.dumps({"format": "biped-omni-checkpoint"}))
    elif kind == "foreign":  # a valid torch file of something else
        torch.save([1, 2, 3], dst)
    elif kind == "crafted-zip":  # a torch file whose pickle runs code
        torch.save({"format": "biped-omni-checkpoint", "algo": _Payload(marker)}, dst)
    elif kind == "crafted-pickle":  # a plain (legacy) pickle that runs code
        dst.write_bytes(pickle.dumps({"x": _Payload(marker)}))
    elif kind == "bitflip":
        flipped = bytearray(data)
        for i in range(len(flipped) // 3, len(flipped) // 3 + 64):
            flipped[i] ^= 0xFF
        dst.write_bytes(bytes(flipped))
    else:  # pragma: no cover
        raise ValueError(kind)
    return dst


pytestmark = pytest.mark.filterwarnings("ignore:Detected pickle protocol")  # the crafted legacy pickle

KINDS = ("empty", "truncated", "random", "json", "foreign", "crafted-zip", "crafted-pickle", "bitflip")


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory) -> Path:
    """A finished tiny PPO run with three checkpoints."""
    out = tmp_path_factory.mktemp("faults") / "run"
    from biped.apps.cli import main

    assert main(["train", "--out", str(out), "--steps", "96", "--rollout", "8", *TINY_TRAIN]) == 0
    assert len(checkpoint_files(out)) == 3
    return out


def _copy_run(run_dir: Path, tmp_path: Path) -> Path:
    dst = tmp_path / "run"
    shutil.copytree(run_dir, dst, ignore=shutil.ignore_patterns(".lock*"))
    return dst


@pytest.mark.parametrize("kind", KINDS)
def test_init_from_refuses_a_bad_checkpoint(kind, run_dir, capsys, tmp_path):
    marker = tmp_path / "pwned"
    bad = _bad_file(kind, latest_checkpoint(run_dir), tmp_path / "bad.pt", marker)
    line = assert_one_line_error(capsys, "train", "--out", str(tmp_path / "new"), "--steps", "8", "--rollout", "8",
                                 *TINY_TRAIN, "--init-from", str(bad), naming=(str(bad),))
    assert not marker.exists(), "a checkpoint ran code"
    if kind.startswith("crafted"):
        assert "refused" in line or "corrupt" in line


@pytest.mark.parametrize("kind", KINDS)
def test_resume_falls_back_to_the_newest_readable_checkpoint(kind, run_dir, capsys, tmp_path):
    run = _copy_run(run_dir, tmp_path)
    marker = tmp_path / "pwned"
    newest = latest_checkpoint(run)
    older = checkpoint_files(run)[-2]
    _bad_file(kind, newest, newest, marker)
    stale = run / "checkpoints" / ".ckpt_000004_0000000128.pt.999.tmp"  # a write that kill -9 cut short
    stale.write_bytes(b"partial")
    code, _ = run_cli(capsys, "train", "--resume", str(run), "--steps", "112", "--no-progress")
    assert code == 0 and not marker.exists() and not stale.exists()
    assert (newest.with_name(newest.name + ".corrupt")).is_file()
    assert load_checkpoint(latest_checkpoint(run))["runner"]["samples"] == 112
    assert older.is_file() or older not in checkpoint_files(run)  # pruned by age, never replaced by a bad one


def test_resume_with_no_readable_checkpoint_is_one_line(run_dir, capsys, tmp_path):
    run = _copy_run(run_dir, tmp_path)
    for path in checkpoint_files(run):
        path.write_bytes(b"\0" * 100)
    assert_one_line_error(capsys, "train", "--resume", str(run), "--no-progress", naming=("no readable checkpoint",))


@pytest.mark.parametrize("kind", KINDS)
def test_ship_never_pairs_or_runs_a_bad_checkpoint(kind, run_dir, capsys, tmp_path):
    run = _copy_run(run_dir, tmp_path)
    marker = tmp_path / "pwned"
    for path in checkpoint_files(run):
        _bad_file(kind, path, path, marker)
    shipped = tmp_path / "shipped"
    shipped.mkdir()
    (shipped / "policy.onnx").write_text("the old policy")
    assert_one_line_error(capsys, "ship", str(run), "--out", str(shipped), naming=("checkpoint",))
    assert not marker.exists()
    assert sorted(p.name for p in shipped.iterdir()) == ["policy.onnx"]  # untouched
    assert (shipped / "policy.onnx").read_text() == "the old policy"


def test_ship_builds_everything_from_one_checkpoint(run_dir, capsys, tmp_path):
    run = _copy_run(run_dir, tmp_path)
    (run / "policy.onnx").write_bytes(b"stale export from another checkpoint")  # as after a killed resume
    shipped = tmp_path / "shipped"
    code, _ = run_cli(capsys, "ship", str(run), "--out", str(shipped))
    assert code == 0
    summary = json.loads((shipped / "summary.json").read_text())
    newest = latest_checkpoint(run)
    assert summary["checkpoint"] == newest.name and summary["samples"] == 96
    assert summary["onnx_max_abs_diff"] <= 1e-5
    weights = load_weights(shipped / "policy.pt")
    for key, value in load_checkpoint(newest)["algo"]["model"].items():
        assert torch.equal(weights["algo"]["model"][key], value)
    rows = (shipped / "metrics.csv").read_text().splitlines()
    assert len(rows) == 1 + summary["iteration"]
    (shipped / "evaluation").mkdir()  # what a user adds beside a policy is never removed without --replace
    line = assert_one_line_error(capsys, "ship", str(run), "--out", str(shipped), naming=("evaluation", "--replace"))
    assert (shipped / "evaluation").is_dir() and "which ship does not write" in line
    assert run_cli(capsys, "ship", str(run), "--out", str(shipped), "--replace")[0] == 0
    assert sorted(p.name for p in shipped.iterdir()) == sorted(SHIPPED_FILES)


@pytest.mark.parametrize("kind", ("empty", "truncated", "random", "crafted-zip", "crafted-pickle"))
def test_weights_file_is_loaded_safely(kind, run_dir, tmp_path):
    marker = tmp_path / "pwned"
    bad = _bad_file(kind, latest_checkpoint(run_dir), tmp_path / "policy.pt", marker)
    with pytest.raises(ValueError, match=str(bad)) as err:
        load_weights(bad)
    assert "\n" not in str(err.value) and not marker.exists()


def _damaged_onnx(src: Path, dst: Path) -> Path:
    """The policy with its last layer's weights scaled by 1e35 (bit damage in the exponent bytes)."""
    model = onnx.load(str(src))
    weight = model.graph.node[-1].input[1]  # the output layer's weight matrix
    last = next(i for i in model.graph.initializer if i.name == weight)
    array = onnx.numpy_helper.to_array(last) * np.float32(1e35)
    last.CopyFrom(onnx.numpy_helper.from_array(array.astype(np.float32), last.name))
    onnx.save(model, str(dst))
    return dst


POLICY_KINDS = ("empty", "truncated", "random", "json", "foreign", "damaged")


@pytest.mark.parametrize("command", ("play", "analyze"))
@pytest.mark.parametrize("kind", POLICY_KINDS)
def test_play_and_analyze_refuse_a_bad_policy(command, kind, run_dir, capsys, tmp_path):
    folder = tmp_path / "policy"
    folder.mkdir()
    shutil.copy(run_dir / "config.json", folder / "config.json")
    onnx_path = folder / "policy.onnx"
    if kind == "damaged":
        _damaged_onnx(run_dir / "policy.onnx", onnx_path)
    else:
        _bad_file(kind, run_dir / "policy.onnx", onnx_path, tmp_path / "pwned")
    args = ["--steps", "3"] + (["--video", str(tmp_path / "v.mp4")] if command == "play" else
                               ["--episodes", "1", "--no-figures", "--out", str(tmp_path / "a")])
    line = assert_one_line_error(capsys, command, "--policy", str(folder), *args, naming=(str(onnx_path),))
    if kind == "damaged":
        assert "broken actions" in line
    assert not (tmp_path / "v.mp4").exists() and not (tmp_path / "a").exists()


@pytest.mark.parametrize("config", ["not json", "[1, 2]", '{"task": 5}', '{"task": {"action_scale": "x"}}',
                                    '{"task": {"no_such_key": 1}}', '{"settings": {}}', "fifo"])
def test_policy_folder_with_a_bad_config(config, run_dir, capsys, tmp_path):
    folder = tmp_path / "policy"
    folder.mkdir()
    shutil.copy(run_dir / "policy.onnx", folder / "policy.onnx")
    if config == "fifo":
        os.mkfifo(folder / "config.json")  # reading it would block; skipping it would use the default task
    else:
        (folder / "config.json").write_text(config)
    naming = {'{"settings": {}}': ("no 'task'",), "fifo": ("not a regular file",)}.get(config, ())
    assert_one_line_error(capsys, "play", "--policy", str(folder), "--steps", "2", "--video", str(tmp_path / "v.mp4"),
                          naming=naming)


@pytest.mark.parametrize("edit", ["not json", "settings-missing", "settings-extra", "settings-not-object",
                                  "task-not-object", "empty"])
def test_resume_refuses_a_bad_run_config(edit, run_dir, capsys, tmp_path):
    run = _copy_run(run_dir, tmp_path)
    path = run / "config.json"
    config = json.loads(path.read_text())
    if edit == "not json":
        path.write_text("{not json")
    elif edit == "empty":
        path.write_text("")
    elif edit == "settings-missing":
        path.write_text(json.dumps({k: v for k, v in config.items() if k != "settings"}))
    elif edit == "settings-extra":
        config["settings"]["turbo"] = True
        path.write_text(json.dumps(config))
    elif edit == "settings-not-object":
        config["settings"] = [1]
        path.write_text(json.dumps(config))
    else:
        config["task"] = "fast"
        path.write_text(json.dumps(config))
    assert_one_line_error(capsys, "train", "--resume", str(run), "--no-progress", naming=("config.json",))


@pytest.mark.parametrize("text", ["{", "[1]", "nan", '"string"'])
def test_task_json_file_that_is_not_an_object(text, capsys, tmp_path):
    path = tmp_path / "task.json"
    path.write_text(text)
    assert_one_line_error(capsys, "train", "--task", str(path), naming=("--task",))


@pytest.mark.parametrize("depth", [33, 100_000])
def test_deep_json_and_toml_are_one_line_errors(depth, capsys, tmp_path):
    deep = "[" * depth + "]" * depth
    assert_one_line_error(capsys, "train", "--out", str(tmp_path / "r"), *TINY_TRAIN, "--task", '{"x": ' + deep + "}",
                          naming=("nested deeper than 32 levels",))
    (tmp_path / "task.json").write_text('{"x": ' + deep + "}")
    assert_one_line_error(capsys, "train", "--out", str(tmp_path / "r"), *TINY_TRAIN, "--task",
                          str(tmp_path / "task.json"), naming=("nested deeper than 32 levels",))
    robot = tmp_path / "robot"
    robot.mkdir()
    (robot / "robot.toml").write_text(f"name = \"deep\"\nx = {deep}\n")
    assert_one_line_error(capsys, "model", "--robot", str(robot), naming=("nested deeper than 32 levels",))
    (tmp_path / "sweep.toml").write_text(f"x = {deep}\n")
    assert_one_line_error(capsys, "sweep", str(tmp_path / "sweep.toml"), naming=("nested deeper than 32 levels",))
    assert not (tmp_path / "r").exists()


def test_the_nesting_bound_is_exact():
    from biped.core.io import MAX_NESTING, TooDeep, check_nesting, parse_json

    ok = "[" * MAX_NESTING + "]" * MAX_NESTING
    assert parse_json(ok) == json.loads(ok)
    check_nesting({"a": {"b": [1, {"c": 2}]}}, limit=4)
    with pytest.raises(TooDeep, match="deeper than 3 levels"):
        check_nesting({"a": {"b": [1, {"c": 2}]}}, limit=3)
    with pytest.raises(TooDeep):
        parse_json("[" + ok + "]")


def _edited_checkpoints(run, edit):
    """Every checkpoint of ``run`` rewritten with ``edit(data)`` applied (still a valid file)."""
    from learning.checkpoint import save_checkpoint

    for path in checkpoint_files(run):
        data = load_checkpoint(path)
        edit(data)
        save_checkpoint(data, path)


def _nan_weights(data):
    model = data["algo"]["model"]
    name = next(k for k, v in model.items() if torch.is_tensor(v) and v.is_floating_point())
    model[name] = model[name].clone().fill_(float("nan"))


def test_a_diverged_checkpoint_is_neither_shipped_nor_resumed(run_dir, capsys, tmp_path):
    run = _copy_run(run_dir, tmp_path)
    _edited_checkpoints(run, _nan_weights)
    before = sorted(p.name for p in (run / "checkpoints").iterdir())
    assert_one_line_error(capsys, "ship", str(run), "--out", str(tmp_path / "p"), naming=("non-finite values in",))
    assert sorted(p.name for p in (run / "checkpoints").iterdir()) == before  # ship renames nothing
    assert not (tmp_path / "p").exists()
    metrics = (run / "metrics.csv").read_text()
    assert_one_line_error(capsys, "train", "--resume", str(run), "--no-progress", naming=("no readable checkpoint",))
    # the resume set them aside; a second resume refuses to start over on top of them, and keeps the logs
    assert_one_line_error(capsys, "train", "--resume", str(run), "--no-progress", naming=("only set-aside",))
    assert (run / "metrics.csv").read_text() == metrics


@pytest.mark.parametrize(("key", "value", "message"), [
    ("samples", 10**15, "runner.samples = 1000000000000000 is out of range"),
    ("iteration", -5, "runner.iteration = -5 is out of range"),
    ("wall_time", float("nan"), "runner.wall_time = nan is out of range"),
])
def test_a_checkpoint_with_impossible_counters_is_not_resumed(key, value, message, run_dir, capsys, tmp_path):
    run = _copy_run(run_dir, tmp_path)
    _edited_checkpoints(run, lambda data: data["runner"].__setitem__(key, value))
    assert_one_line_error(capsys, "train", "--resume", str(run), "--no-progress", naming=(message,))


@pytest.mark.parametrize("kind", ["fifo", "symlink", "folder"])
def test_a_run_whose_metrics_csv_is_not_a_file_is_refused_not_blocked_on(kind, run_dir, capsys, tmp_path):
    run = _copy_run(run_dir, tmp_path)
    metrics = run / "metrics.csv"
    metrics.unlink()
    if kind == "fifo":
        os.mkfifo(metrics)  # opening it to append would block until a reader came
    elif kind == "symlink":
        (tmp_path / "elsewhere.csv").write_text("iteration\n")
        metrics.symlink_to(tmp_path / "elsewhere.csv")
    else:
        metrics.mkdir()
    assert_one_line_error(capsys, "train", "--resume", str(run), "--no-progress",
                          naming=("metrics.csv: not a regular file",))
    if kind == "symlink":
        assert (tmp_path / "elsewhere.csv").read_text() == "iteration\n"


def test_ship_cleans_what_a_killed_ship_left(run_dir, capsys, tmp_path):
    import subprocess
    import sys

    run = _copy_run(run_dir, tmp_path)
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True,
                          check=True).stdout.strip()  # a process that has ended
    out = tmp_path / "policy"
    (tmp_path / f".policy.staging-{dead}").mkdir()  # killed while writing
    (tmp_path / f".policy.old-{dead}").mkdir()  # killed between its two renames: the previous policy
    (tmp_path / f".policy.old-{dead}" / "policy.onnx").write_text("the previous policy")
    (tmp_path / f".policy.staging-{os.getpid()}x").mkdir()  # not a pid: left alone
    code, _ = run_cli(capsys, "ship", str(run), "--out", str(out))
    assert code == 0 and (out / "policy.onnx").read_bytes() != b"the previous policy"
    left = sorted(p.name for p in tmp_path.iterdir() if p.name.startswith(".policy"))
    assert left == [f".policy.staging-{os.getpid()}x"]


@pytest.mark.parametrize("damage", ["flip", "scale"])
def test_a_shipped_policy_changed_since_is_refused(damage, capsys, tmp_path):
    from biped.core.constants import POLICY_DIR

    folder = tmp_path / "policy"
    shutil.copytree(POLICY_DIR, folder)
    onnx_path = folder / "policy.onnx"
    if damage == "flip":
        data = bytearray(onnx_path.read_bytes())
        data[len(data) // 2: len(data) // 2 + 64] = bytes(b ^ 0xFF for b in data[len(data) // 2: len(data) // 2 + 64])
        onnx_path.write_bytes(bytes(data))
    else:  # the last layer times 5: a valid model, another policy
        model = onnx.load(onnx_path)
        last = model.graph.initializer[-1]
        values = onnx.numpy_helper.to_array(last) * 5
        last.CopyFrom(onnx.numpy_helper.from_array(values, last.name))
        onnx.save(model, onnx_path)
    for command, args in (("play", ("--steps", "2", "--video", str(tmp_path / "v.mp4"))),
                          ("analyze", ("--episodes", "1", "--steps", "5", "--out", str(tmp_path / "a")))):
        assert_one_line_error(capsys, command, "--policy", str(folder), *args,
                              naming=("not the file summary.json recorded",))
    assert not (tmp_path / "v.mp4").exists() and not (tmp_path / "a").exists()


def test_every_shipped_policy_matches_its_recorded_hashes():
    from biped.core.constants import MODELS_DIR
    from biped.eval.policy import resolve_policy

    for folder in sorted((MODELS_DIR / "policies").iterdir()):
        assert "policy.onnx" in json.loads((folder / "summary.json").read_text())["files_sha256"]
        resolve_policy(folder)  # raises on a mismatch


def test_a_policy_with_control_flow_is_refused_before_it_runs(capsys, tmp_path):
    from onnx import TensorProto, helper

    # a Loop of 2^62 trips around an identity: onnxruntime would spin in it for ever
    body = helper.make_graph([helper.make_node("Identity", ["x_in"], ["x_out"]),
                              helper.make_node("Identity", ["cond_in"], ["cond_out"])], "body",
                             [helper.make_tensor_value_info("i", TensorProto.INT64, []),
                              helper.make_tensor_value_info("cond_in", TensorProto.BOOL, []),
                              helper.make_tensor_value_info("x_in", TensorProto.FLOAT, None)],
                             [helper.make_tensor_value_info("cond_out", TensorProto.BOOL, []),
                              helper.make_tensor_value_info("x_out", TensorProto.FLOAT, None)])
    trips = helper.make_tensor("trips", TensorProto.INT64, [], [2**62])
    cond = helper.make_tensor("cond", TensorProto.BOOL, [], [True])
    graph = helper.make_graph([helper.make_node("Loop", ["trips", "cond", "obs"], ["action"], body=body)], "g",
                              [helper.make_tensor_value_info("obs", TensorProto.FLOAT, [None, 10])],
                              [helper.make_tensor_value_info("action", TensorProto.FLOAT, None)],
                              initializer=[trips, cond])
    folder = tmp_path / "policy"
    folder.mkdir()
    onnx.save(helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)]), folder / "policy.onnx")
    assert_one_line_error(capsys, "play", "--policy", str(folder), "--steps", "2", "--video", str(tmp_path / "v.mp4"),
                          naming=("ONNX operator ai.onnx.Loop",))
