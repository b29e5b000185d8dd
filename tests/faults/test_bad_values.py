"""Bad values, by command: every config key and every numeric flag, generated from the dataclasses and parsers.

Each case must end in exit code 2 and one ``biped <command>: error: …`` line naming the key or flag, before
any output is written (no run folder appears).
"""

from __future__ import annotations

import argparse
import json
import math

import gymnasium
import pytest
import torch

from biped.apps.cli import _COMMANDS, build_parser
from biped.apps.train_settings import TrainSettings
from biped.core.robots import BUILTIN_ROBOT
from biped.task.config import TaskConfig, default_config
from learning.ppo import PPOConfig
from learning.sac import SACConfig
from tests.faults.helpers import TINY_LEARNER, TINY_TASK, TINY_TRAIN, assert_one_line_error, bad_values, case_id, nest

TASK_CASES = list(bad_values(TaskConfig, instance=default_config(BUILTIN_ROBOT)))
PPO_CASES = list(bad_values(PPOConfig))
SAC_CASES = list(bad_values(SACConfig))
SETTINGS_CASES = list(bad_values(TrainSettings))


@pytest.mark.parametrize("case", TASK_CASES, ids=case_id)
def test_train_refuses_bad_task_value(case, capsys, tmp_path):
    path, value, name = case
    out = tmp_path / "run"
    task = {**json.loads(TINY_TASK), **nest(path, value)}  # the bad value wins; the rest keeps a slip cheap
    assert_one_line_error(capsys, "train", "--out", str(out), "--steps", "8", *TINY_TRAIN[:-2], "--task",
                          json.dumps(task), naming=(name,))
    assert not out.exists()


@pytest.mark.parametrize(("algo", "case"), [("ppo", c) for c in PPO_CASES] + [("ours", c) for c in SAC_CASES],
                         ids=lambda x: x if isinstance(x, str) else case_id(x))
def test_train_refuses_bad_learner_value(algo, case, capsys, tmp_path):
    path, value, name = case
    out = tmp_path / "run"
    learner = {**TINY_LEARNER, **nest(path, value)}
    assert_one_line_error(capsys, "train", "--algo", algo, "--out", str(out), "--steps", "8", *TINY_TRAIN,
                          "--learner", json.dumps(learner), naming=(name,))
    assert not out.exists()


@pytest.mark.parametrize("learner", [{"hidden": [0]}, {"hidden": "abc"}, {"hidden": []}, {"clip": math.nan},
                                     {"num_steps": 10.5}, {"gamma": 1.5}])
def test_train_refuses_bad_network_shapes(learner, capsys, tmp_path):
    assert_one_line_error(capsys, "train", "--out", str(tmp_path / "r"), "--steps", "8", *TINY_TRAIN,
                          "--learner", json.dumps({**TINY_LEARNER, **learner}), naming=(next(iter(learner)),))


@pytest.mark.parametrize("case", SETTINGS_CASES, ids=case_id)
def test_resume_refuses_a_run_config_with_bad_settings(case, capsys, tmp_path):
    path, value, name = case
    run = tmp_path / "run"
    run.mkdir()
    settings = {**TrainSettings().__dict__, **nest(path, value)}
    (run / "config.json").write_text(json.dumps({"settings": settings, "task": {}, "learner": {}}))
    assert_one_line_error(capsys, "train", "--resume", str(run), "--no-progress", naming=("config.json", name))


@pytest.mark.parametrize("case", TASK_CASES, ids=case_id)
def test_env_make_refuses_bad_task_value(case):
    path, value, name = case
    with pytest.raises(ValueError, match=name) as err:
        gymnasium.make("biped:BipedOmni-v0", **nest(path, value))
    assert "\n" not in str(err.value)


def _numeric_flags() -> list[tuple[str, str, str]]:
    """``(command, flag, bad text)`` for every flag whose argparse type carries a kind and a bound."""
    cases = []
    for command in _COMMANDS:
        parser = build_parser([command])
        sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction)).choices[command]
        for action in sub._actions:
            kind = getattr(action.type, "kind", None)
            if kind is None:
                continue
            flag = action.option_strings[0]
            bad = ["nan", "inf", "-inf", "abc", ""] + (["10.5", "1e3"] if kind is int else [])
            bound = action.type.bound
            if bound is not None and bound.low is not None:
                bad.append(str(kind(bound.low) if bound.low_open else kind(bound.low) - 1))
            if bound is not None and bound.high is not None:
                bad.append(str(kind(bound.high) * 2 + 1))
            cases += [(command, flag, text) for text in bad]
    return cases


#: What each command needs besides the flag under test.
_REQUIRED = {"ship": ["some-run"], "bench": ["env"]}


@pytest.mark.parametrize(("command", "flag", "text"), _numeric_flags(), ids=lambda x: str(x))
def test_numeric_flag_refuses_bad_value(command, flag, text, capsys):
    nargs = 3 if flag == "--command" else 1
    values = [text] + ["0"] * (nargs - 1)
    line = assert_one_line_error(capsys, command, *_REQUIRED.get(command, []), flag, *values, naming=(flag,))
    assert "argument" in line


@pytest.mark.parametrize("args", [
    ["play", "--command", "100", "-100", "50", "--steps", "2", "--video", "x.mp4"],
    ["analyze", "--policy", "models/policies/omni-v1", "--episodes", "100000000", "--no-figures"],
    ["train", "--device", "tpu:3", "--steps", "8", *TINY_TRAIN],
    ["train", "--task", "[1, 2]"],
    ["train", "--task", "nan"],
    ["train", "--algo", "nope"],
    ["train", "--fixed-entropy", "0.1", "--steps", "8", *TINY_TRAIN],  # ppo has no entropy coefficient to fix
    ["train", "--steps", "8", "--rollout", "8", *TINY_TRAIN[2:], "--envs", "100000000"],
    ["play", "--steps", "2", "--video", "."],  # a folder
    ["play", "--steps", "2", "--video", "clip"],  # no extension
    ["play", "--steps", "2", "--video", "clip.gif"],  # not what the encoder writes
    ["play", "--steps", str(10**12), "--video", "clip.mp4"],  # ran silently for ever: bounded by memory first
    ["demo", "--policy", "no-such-policy", "--no-video"],  # a typo is not "no policy"
    ["demo", "--policy-steps", str(10**12), "--no-video"],  # refused after a minute of planning: now before it
], ids=lambda a: " ".join(a[:3]))
def test_semantic_bad_values(args, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    for i, a in enumerate(args):
        if a == "models/policies/omni-v1":
            from biped.core.constants import DEFAULT_POLICY

            args[i] = str(DEFAULT_POLICY.parent)
    assert_one_line_error(capsys, *args)
    assert not [p for p in tmp_path.rglob("*") if p.is_file()]  # nothing written: no run, no video


@pytest.mark.skipif(torch.cuda.is_available(), reason="this machine has CUDA: --device cuda is valid here")
def test_cuda_device_without_cuda(capsys, tmp_path):
    assert_one_line_error(capsys, "train", "--device", "cuda", "--out", str(tmp_path / "r"), "--steps", "8",
                          *TINY_TRAIN, naming=("CUDA is not available",))


@pytest.mark.parametrize("flag", ["--algo ppo", "--envs 8", "--seed 3", "--out x", "--rollout 16",
                                  "--task {}", "--learner {}", "--init-from x", "--checkpoint-every 2",
                                  "--no-curriculum", "--fixed-entropy 0.1"])
def test_resume_refuses_flags_that_would_change_the_run(flag, capsys, tmp_path):
    line = assert_one_line_error(capsys, "train", "--resume", str(tmp_path), *flag.split(), naming=(flag.split()[0],))
    assert "cannot change it" in line
