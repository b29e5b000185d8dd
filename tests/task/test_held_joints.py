"""A held arm (``other_joints = "hold"``): PD-held in the physics, at its stand in everything that plans or measures.

The hand-made 12-joint biped of ``tests.core.legs_urdf`` carries a 0.4 kg arm on a pitch joint; held at
0.5 rad it is the same kinematic robot as with the arm merged at 0.5 rad, so both give the same
dimensions, the same observation and the same reference walk, while only the held one's scene has the
arm's joint and actuator.
"""

from __future__ import annotations

import io
import json
import re
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from biped.apps.cli import main
from biped.core.robots import get_robot
from biped.eval.replay import pd_replay
from biped.model.scene import load_scene
from biped.task.config import config_from_dict
from biped.task.walking import OmniWalkTask
from reference.dataset import load_dataset
from tests.core.legs_urdf import leg_urdf, legs_toml, write_legs

ARM = 0.5  # the arm's stand [rad]


def _robot(tmp_path, other: str):
    folder = tmp_path / other
    folder.mkdir()
    toml = legs_toml(other=other).replace("[stand]\n", f"[stand]\narm_pitch = {ARM}\n")
    return write_legs(folder, leg_urdf(), toml)


@pytest.fixture(scope="module")
def robots(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("held")
    return _robot(tmp, "hold"), _robot(tmp, "merge")


def test_the_kinematic_model_fixes_the_arm_and_the_physics_model_keeps_it(robots):
    held, merged = (get_robot(p) for p in robots)
    assert held.held.names == ("arm_pitch",) and held.held.angles == (ARM,) and len(merged.held) == 0
    assert held.urdf != held.scene_urdf and merged.urdf == merged.scene_urdf
    kinematic = pin.buildModelFromUrdf(str(held.urdf), pin.JointModelFreeFlyer())
    physics = pin.buildModelFromUrdf(str(held.scene_urdf), pin.JointModelFreeFlyer())
    assert (kinematic.nq, physics.nq) == (7 + 12, 7 + 13) and not kinematic.existJointName("arm_pitch")
    assert held.dims == merged.dims  # the same robot where it stands
    scene = load_scene(robot=held)
    assert (scene.nq, scene.nv, scene.nu) == (20, 19, 13)
    assert scene.joint("arm_pitch").qposadr[0] == 19 and scene.actuator(12).name == "hold_arm_pitch"
    np.testing.assert_array_equal(scene.actuator(12).forcerange, [-5.0, 5.0])  # the arm's URDF effort
    assert load_scene(robot=merged).nq == 19


def _task(path, **overrides) -> OmniWalkTask:
    return OmniWalkTask(config_from_dict({"robot": str(path), "num_envs": 2, "nthread": 1, "reference_dataset": None,
                                          "seed": 3, **overrides}))


def test_the_task_sees_the_legs_and_the_physics_holds_the_arm(robots):
    held, merged = _task(robots[0]), _task(robots[1])
    assert held.obs_dim == merged.obs_dim and held.action_dim == merged.action_dim == 12
    np.testing.assert_array_equal(held.sim.qpos[:, 19], ARM)  # every start puts the arm at its stand
    np.testing.assert_array_equal(held.sim.qpos[:, :19], merged.sim.qpos)  # the same draws for the legs
    np.testing.assert_array_equal(held.state.q, merged.state.q)
    rng = np.random.default_rng(0)
    arm = []
    for _ in range(25):
        held.step(rng.uniform(-0.3, 0.3, size=(2, 12)))
        arm.append(held.sim.qpos[:, 19].copy())
    arm = np.array(arm)
    assert held.state.q.shape == (2, 12) and np.abs(arm - ARM).max() < 0.2  # PD-held, moved by the legs' motion
    assert np.abs(arm - ARM).max() > 1e-6  # and a joint of its own, not a fixed one


def test_a_legs_only_start_gets_the_arm_at_its_stand(robots):
    task = _task(robots[0])
    init = task.default_initial_states(2)
    init.qpos, init.qvel = init.qpos[:, :19], init.qvel[:, :18]  # a reference's start: the legs alone
    task.reset(initial_states=init)
    np.testing.assert_array_equal(task.sim.qpos[:, 19], ARM)
    np.testing.assert_array_equal(task.sim.qvel[:, 18], 0.0)
    init.qpos = init.qpos[:, :15]
    with pytest.raises(ValueError, match=r"initial_states.qpos must have shape \(2, 19\) or \(2, 20\)"):
        task.reset(initial_states=init)


@pytest.fixture(scope="module")
def held_kid(tmp_path_factory):
    """The kid robot with its waist and shoulders held (its own config merges them), and its reference walks."""
    folder = tmp_path_factory.mktemp("held_kid")
    kid = Path("models/kid_biped").resolve()
    toml = (kid / "robot.toml").read_text().replace('urdf = "robot.urdf"', f'urdf = "{kid / "robot.urdf"}"')
    toml = re.sub(r'other_joints = "merge".*', 'other_joints = "hold"', toml)
    toml = toml.replace("[stand]\n", f"[stand]\nl_shoulder_pitch = {ARM}\nr_shoulder_pitch = {ARM}\n")
    (folder / "robot.toml").write_text(toml)
    data = folder / "reference"
    robot = ["--robot", str(folder / "robot.toml")]
    with pytest.MonkeyPatch.context() as mp:  # quiet
        mp.setattr("sys.stdout", io.StringIO())
        assert main(["reference", *robot, "--goals", "2", "--workers", "1", "--out", str(data), "--no-progress"]) == 0
    return folder / "robot.toml", data


def test_held_joints_leave_the_reference_walks_as_they_are_merged(held_kid):
    from reference.footsteps import plan, planner_config
    from reference.walk import WalkGenerator, walk_config

    held = get_robot(held_kid[0])
    merged = held_kid[0].parent / "merged.toml"
    merged.write_text(held_kid[0].read_text().replace('other_joints = "hold"', 'other_joints = "merge"'))
    assert held.held.names == ("waist_yaw", "l_shoulder_pitch", "r_shoulder_pitch")
    steps = plan((0.0, 0.0, 0.0), (0.3, 0.0, 0.0), None, planner_config(str(held_kid[0])))
    walks = [WalkGenerator(walk_config(str(path))).generate(steps) for path in (held_kid[0], merged)]
    np.testing.assert_array_equal(walks[0].qpos(), walks[1].qpos())  # one kinematic model


def test_model_reference_train_analyze_stress_and_play_take_held_joints(held_kid, tmp_path, capsys):
    path, data = held_kid
    robot = ["--robot", str(path)]
    assert main(["model", *robot, "--seconds", "0.5", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["other_joints"] == ["waist_yaw", "l_shoulder_pitch", "r_shoulder_pitch"]
    run = tmp_path / "run"
    task = json.dumps({"nthread": 1, "reference_dataset": str(data)})
    assert main(["train", *robot, "--algo", "ppo", "--steps", "32", "--envs", "2", "--rollout", "8", "--out",
                 str(run), "--no-progress", "--task", task]) == 0
    capsys.readouterr()
    assert main(["analyze", "--policy", str(run), *robot, "--episodes", "2", "--steps", "20", "--no-figures",
                 "--json", "--out", str(tmp_path / "omni")]) == 0
    metrics = json.loads(capsys.readouterr().out)
    assert 0.0 < metrics["held_joint_deviation_max"] < 0.5  # held, and moved by the legs
    assert main(["analyze", "--reference", str(data), "--episodes", "1", "--out", str(tmp_path / "ref"),
                 "--no-figures", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["pd_replay"]["walks"] >= 1
    trace, _ = pd_replay((load_dataset(data), 0))  # the PD replay holds them too, the legs alone in its qpos
    assert trace.qpos.shape[1] == 7 + 12 and trace.q_held.shape == (len(trace), 3)
    assert 0.0 < np.abs(trace.q_held - [0.0, ARM, ARM]).max() < 0.5
    assert main(["stress", "--policy", str(run), "--conditions", "push_100", "--episodes", "1", "--steps", "20",
                 "--out", str(tmp_path / "stress"), "--no-figures", "--json"]) == 0
    capsys.readouterr()
    assert main(["play", "--policy", str(run), *robot, "--video", str(tmp_path / "held.mp4"), "--steps", "5"]) == 0
    pytest.importorskip("pybullet")  # the second engine holds them with the same servos
    assert main(["stress", "--policy", str(run), "--engine", "pybullet", "--conditions", "push_100", "--episodes",
                 "1", "--steps", "20", "--out", str(tmp_path / "bullet"), "--no-figures", "--json"]) == 0
