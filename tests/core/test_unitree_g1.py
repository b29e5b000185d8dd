"""A public robot as its registry package ships it (Unitree G1, example-robot-data): hips pitch-first, package://
files, spheres as feet, legs' axes shared, through the model checks with only models/unitree_g1/robot.toml."""

from __future__ import annotations

import json

import pytest

from biped.apps.cli import main
from biped.core.robot_config import RobotConfigError, load_robot

try:
    G1 = load_robot("unitree_g1")
except RobotConfigError as err:  # the `robots` extra (in `dev`) is not installed
    pytest.skip(f"example-robot-data is not installed ({err})", allow_module_level=True)


def test_the_legs_read_pitch_first_from_the_vendors_chain():
    assert G1.roles == ("hip_pitch", "hip_roll", "hip_yaw", "knee_pitch", "ankle_pitch", "ankle_roll")
    assert G1.joint_names[:3] == ("left_hip_pitch_joint", "left_hip_roll_joint", "left_hip_yaw_joint")
    assert G1.urdf.name == "g1_29dof_rev_1_0.urdf" and "example-robot-data" in str(G1.urdf)


def test_the_sole_is_the_box_under_the_four_foot_spheres():
    # by hand, from the URDF: spheres of radius 0.005 at x -0.05 and 0.12, y ±0.025 (heel) and ±0.03 (toe), z -0.03
    assert G1.sole_size == pytest.approx((0.12 + 0.05 + 0.01, 0.06 + 0.01), abs=1e-12)
    assert G1.sole_offset["left"] == pytest.approx((0.035, 0.0, -0.035), abs=1e-12)


def test_its_shared_roll_and_yaw_axes_mirror_with_a_minus_sign():
    from biped.core.robots import get_robot

    mirror = get_robot("unitree_g1").facts.mirror
    assert mirror.asymmetry is None
    assert mirror.signs == (1.0, -1.0, -1.0, 1.0, 1.0, -1.0)  # pitch, roll, yaw, knee, ankle pitch, ankle roll


def test_it_stands_with_its_measured_margin(capsys):
    assert main(["model", "--robot", "unitree_g1", "--seconds", "2", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["scene_check"]["com_error"] < 1e-9 and out["stand"]["tilt_rad"] < 0.1
    assert out["stand_scale"] < 0.55  # a margin of about 2 over the smallest gains that stand
    assert len(out["other_joints"]) == 17  # the waist and the arms, merged


def test_its_lower_walk_gives_reference_walks_that_pass(tmp_path):
    from biped.core.robots import get_robot
    from reference.generate import generate_dataset
    from reference.walk import walk_config

    robot = get_robot("unitree_g1")
    config = walk_config("unitree_g1")  # the robot.toml's [walk], not the sizes scaled from the built-in robot
    assert (config.com_height, config.gait.swing_height, robot.gait.swing_height) == (0.61, 0.0373, 0.0373)
    data = generate_dataset(n_goals=2, out_dir=tmp_path / "g1", progress=False, workers=1, robot="unitree_g1")
    assert len(data.lengths) >= 1  # with the scaled gait every goal was rejected (docs/robots.md)
