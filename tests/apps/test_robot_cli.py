"""Every command on the kid-size robot from its config, and the one-line refusals of another robot's files."""

from __future__ import annotations

import json

import pytest

from biped.apps.cli import main
from biped.core.constants import SHIPPED_POLICIES
from biped.core.robot_config import UNNAMED_ROBOT
from biped.core.robots import get_robot
from biped.eval.policy import resolve_policy


def test_the_whole_pipeline_runs_on_the_kid_robot(tmp_path, capsys):
    kid = ["--robot", "kid_biped"]
    assert main(["model", *kid, "--seconds", "0.5", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["dims"]["leg_length"] > 0
    data = tmp_path / "reference"
    assert main(["reference", *kid, "--goals", "2", "--workers", "1", "--out", str(data), "--no-progress"]) == 0
    assert "robot kid_biped" in capsys.readouterr().out
    assert main(["reference", "--audit", str(data), *kid, "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["walks"] >= 1
    run = tmp_path / "run"
    task = json.dumps({"nthread": 1, "reference_dataset": str(data)})
    assert main(["train", *kid, "--algo", "ppo", "--steps", "32", "--envs", "2", "--rollout", "8", "--out", str(run),
                 "--no-progress", "--task", task]) == 0
    capsys.readouterr()
    config = json.loads((run / "config.json").read_text())
    assert config["robot"]["name"] == "kid_biped" and config["task"]["robot"] == "kid_biped"
    assert config["obs_layout"]["joint_pos"] == [12, 24]
    analyze = ["analyze", "--policy", str(run), "--scenario", "omni", "--episodes", "2", "--steps", "20",
               "--no-figures", "--json"]
    assert main([*analyze, "--out", str(tmp_path / "omni"), *kid]) == 0
    metrics = json.loads(capsys.readouterr().out)
    assert metrics["source"]["robot"] == "kid_biped" and metrics["scenario"]["command_range"][1][0] < 0.36
    assert main(["analyze", "--reference", str(data), "--episodes", "1", "--out", str(tmp_path / "ref"),
                 "--no-figures", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["source"]["robot"] == "kid_biped"
    assert main(["analyze", "--reference", str(data), "--episodes", "1", "--out", str(tmp_path / "ref2"),
                 "--no-figures"]) == 0
    assert "open-loop PD replays of the reference walks (no policy)" in capsys.readouterr().out  # not "episodes"
    assert main(["stress", "--policy", str(run), "--conditions", "push_100", "--episodes", "1", "--steps", "20",
                 "--out", str(tmp_path / "stress"), "--no-figures", "--json"]) == 0
    stress = json.loads(capsys.readouterr().out.splitlines()[-1])
    assert stress["robot"] == "kid_biped" and stress["push_force_scale"] < 0.25
    assert main(["play", "--policy", str(run), *kid, "--video", str(tmp_path / "kid.mp4"), "--steps", "5"]) == 0
    assert main(["ship", str(run), *kid, "--out", str(tmp_path / "policy")]) == 0
    capsys.readouterr()
    # the built-in robot refuses all of them, each in one line
    for argv in (["analyze", "--policy", str(run), "--robot", "mou_biped", "--steps", "5", "--no-figures"],
                 ["play", "--policy", str(run), "--robot", "mou_biped", "--steps", "5"],
                 ["ship", str(run), "--robot", "mou_biped", "--out", str(tmp_path / "p2")],
                 ["analyze", "--reference", str(data), "--robot", "mou_biped", "--no-figures"],
                 ["train", "--init-from", str(run), "--steps", "8", "--envs", "2", "--rollout", "4", "--no-progress",
                  "--out", str(tmp_path / "ft"), "--task", '{"nthread": 1, "reference_dataset": null}']):
        assert main(argv) == 2, argv
        err = capsys.readouterr().err.strip()
        assert "made for robot 'kid_biped', not 'mou_biped'" in err and "\n" not in err, argv


def test_a_robot_that_is_not_there_is_one_line(capsys, tmp_path):
    for command in (["train", "--steps", "8"], ["reference", "--goals", "1"], ["analyze", "--steps", "1"],
                    ["model"], ["bench", "walk"], ["play"], ["stress"], ["demo"], ["ship", "run"]):
        with pytest.raises(SystemExit) as exit_:
            main([*command, "--robot", str(tmp_path / "nothing")])
        assert exit_.value.code == 2, command
        error = capsys.readouterr().err.strip().splitlines()[-1]  # argparse: the usage, then one error line
        assert "argument --robot" in error and "nothing: no robot config" in error, command


def test_a_robot_given_by_path_is_the_same_robot_in_every_later_command(tmp_path, capsys):
    from biped.core.robots import get_robot
    from biped.model.stand_gains import copy_with_gains

    folder = tmp_path / "my_kid"
    toml = copy_with_gains(get_robot("kid_biped"), folder, {}).config.path  # its own name: my_kid
    assert get_robot(toml).name == "my_kid"
    mine = ["--robot", str(toml)]
    data = tmp_path / "reference"
    assert main(["reference", *mine, "--goals", "2", "--workers", "1", "--out", str(data), "--no-progress"]) == 0
    capsys.readouterr()
    # later commands find it from what the dataset recorded, by path or by its folder: the hash decides
    assert main(["reference", "--audit", str(data), "--json"]) == 0
    assert main(["reference", "--audit", str(data), "--robot", str(folder), "--json"]) == 0
    capsys.readouterr()
    run = tmp_path / "run"
    task = json.dumps({"nthread": 1, "reference_dataset": str(data)})
    assert main(["train", *mine, "--algo", "ppo", "--steps", "32", "--envs", "2", "--rollout", "8", "--out", str(run),
                 "--no-progress", "--task", task]) == 0
    analyze = ["analyze", "--policy", str(run), "--scenario", "straight", "--episodes", "1", "--steps", "10",
               "--no-figures", "--json"]
    assert main([*analyze, "--out", str(tmp_path / "a")]) == 0
    assert main([*analyze, "--out", str(tmp_path / "b"), "--robot", str(folder)]) == 0
    capsys.readouterr()
    # another robot is refused naming both; changed model files are refused naming the file that changed
    assert main([*analyze, "--out", str(tmp_path / "c"), "--robot", "kid_biped"]) == 2
    err = capsys.readouterr().err
    assert f"made for robot {str(toml)!r}, not 'kid_biped'" in err and err.count("\n") == 1
    urdf = next(folder.glob("*.urdf"))
    urdf.write_text(urdf.read_text() + "\n<!-- edited -->\n")
    code = subprocess_main(["reference", "--audit", str(data), "--json"])
    assert code[0] == 2 and "made for other model files of 'my_kid': its urdf changed" in code[1]


def subprocess_main(argv):
    """Run ``biped ARGV`` in a fresh process (a changed robot file is read again): ``(rc, stderr)``."""
    import subprocess
    import sys

    done = subprocess.run([sys.executable, "-m", "biped", *argv], capture_output=True, text=True, check=False)
    return done.returncode, done.stderr


@pytest.mark.parametrize("name", sorted(SHIPPED_POLICIES))
def test_each_robots_shipped_policy_is_for_its_current_files(name):
    """A shipped policy records its robot and that robot's content hash; editing the robot's files breaks this."""
    onnx, task_cfg, robot = resolve_policy(SHIPPED_POLICIES[name], get_robot(name))
    assert onnx.is_file() and robot.name == name and task_cfg.get("robot", UNNAMED_ROBOT) == name
    assert all((onnx.parent / report / "metrics.json").is_file() for report in ("analysis-omni", "stress"))
