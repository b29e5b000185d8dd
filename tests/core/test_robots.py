"""Loaded robots: the working URDF's names and merges, the measured dimensions, the scaling rule, mismatches."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pinocchio as pin
import pytest

from biped.core.robot_config import load_robot
from biped.core.robot_dimensions import RobotDimensions, scaled
from biped.core.robot_urdf import working_urdf
from biped.core.robots import BUILTIN_ROBOT, check_same_robot, file_hashes, get_robot, recorded_robot
from biped.model.mou_biped import HIP_LATERAL, SHANK, SOLE_FORWARD, THIGH, design_spec, stand_trunk_height
from tests.core.test_robot_config import odd_toml, odd_urdf, write_robot


def test_builtin_robot_is_its_own_working_urdf_and_measures_as_its_generator_says():
    robot = get_robot(BUILTIN_ROBOT)
    assert robot.urdf == robot.config.urdf  # already in the toolkit's names: no copy
    d = robot.dims
    assert d.stand_trunk_height == pytest.approx(stand_trunk_height(design_spec()), abs=1e-12)
    assert d.sole_forward == pytest.approx(SOLE_FORWARD, abs=1e-12)
    assert d.hip_lateral == pytest.approx(HIP_LATERAL, abs=1e-12)
    assert d.leg_length == pytest.approx(THIGH + SHANK, abs=1e-12)
    assert d.length_scale == pytest.approx(1.0) and d.fall_height == pytest.approx(0.45)


def test_kid_robot_gets_the_toolkits_names_and_its_size():
    kid = get_robot("kid_biped")
    assert kid.urdf != kid.config.urdf and kid.urdf.is_file()  # written to the cache
    assert kid.spec.joint_names[:6] == ("left_hip_yaw", "left_hip_roll", "left_hip_pitch", "left_knee_pitch",
                                        "left_ankle_pitch", "left_ankle_roll")
    model = pin.buildModelFromUrdf(str(kid.urdf), pin.JointModelFreeFlyer())
    assert model.nq == 7 + 12  # the waist and shoulders merged
    for frame in ("trunk", "left_foot", "right_foot", "left_foot_link", "imu"):
        assert model.existFrame(frame), frame
    d = kid.dims
    # thigh 0.15 + shank 0.15 (the generator's numbers): half the built-in leg
    assert d.leg_length == pytest.approx(0.30) and d.length_scale == pytest.approx(0.5)
    assert d.speed_scale == pytest.approx(math.sqrt(0.5)) and d.fall_height == pytest.approx(0.225)
    assert d.hip_lateral == pytest.approx(0.045) and d.sole_size == (0.12, 0.065)


def test_merged_joint_is_fixed_at_its_standing_angle_and_keeps_every_mass(tmp_path):
    toml = odd_toml(**{'name = "odd"': 'name = "odd"\nother_joints = "merge"', "[stand]": "[stand]\narm_pitch = 0.4"})
    cfg = load_robot(write_robot(tmp_path, toml))
    merged = pin.buildModelFromXML(working_urdf(cfg), pin.JointModelFreeFlyer())
    original = pin.buildModelFromUrdf(str(cfg.urdf), pin.JointModelFreeFlyer())
    assert merged.nq == original.nq - 1
    assert pin.computeTotalMass(merged) == pytest.approx(pin.computeTotalMass(original))
    # the arm link where the original puts it at arm_pitch = 0.4, every leg joint at 0
    q = pin.neutral(original)
    q[original.joints[original.getJointId("arm_pitch")].idx_q] = 0.4
    d0, d1 = original.createData(), merged.createData()
    pin.framesForwardKinematics(original, d0, q)
    pin.framesForwardKinematics(merged, d1, pin.neutral(merged))
    arm0, arm1 = d0.oMf[original.getFrameId("arm")], d1.oMf[merged.getFrameId("arm")]
    np.testing.assert_allclose(arm1.rotation, arm0.rotation, atol=1e-12)
    np.testing.assert_allclose(arm1.translation, arm0.translation, atol=1e-12)
    assert merged.existJointName("left_knee_pitch") and not merged.existJointName("L_KN_J")


def test_a_link_that_takes_a_toolkit_name_is_renamed(tmp_path):
    urdf = odd_urdf().replace('name="arm"', 'name="trunk"').replace('link="arm"', 'link="trunk"')
    cfg = load_robot(write_robot(tmp_path, urdf=urdf))
    model = pin.buildModelFromXML(working_urdf(cfg), pin.JointModelFreeFlyer())
    assert model.existFrame("trunk_urdf") and model.frames[model.getFrameId("trunk")].parentJoint == 1


@dataclasses.dataclass(frozen=True)
class _Sizes:
    step: float = 0.2
    box: tuple[float, float] = (1.0, -2.0)
    area: float = 0.04
    speed: float = 0.5
    kept: float = 7.0


def test_scaled_multiplies_lengths_areas_and_speeds_by_hand():
    dims = RobotDimensions(0.4, 0.3, 0.01, 0.04, 0.15, (0.1, 0.05))  # leg 0.15 m: s = 0.25
    out = scaled(_Sizes(), dims, lengths=("step", "box"), areas=("area",), speeds=("speed",), kept=8.0)
    assert out == _Sizes(step=0.05, box=(0.25, -0.5), area=0.0025, speed=0.25, kept=8.0)  # √0.25 = 0.5
    builtin = get_robot(BUILTIN_ROBOT).dims
    assert scaled(_Sizes(), builtin, lengths=("step",), areas=("area",), speeds=("speed",)) == _Sizes()


def test_another_robots_run_or_model_files_are_refused_in_one_line(tmp_path):
    kid = get_robot("kid_biped")
    check_same_robot("x", "kid_biped", kid.content_hash, kid)
    with pytest.raises(ValueError, match="made for robot 'mou_biped', not 'kid_biped'") as err:
        check_same_robot("run r", "mou_biped", None, kid)
    assert "\n" not in str(err.value)
    with pytest.raises(ValueError, match="other model files of 'kid_biped': its config or model files changed"):
        check_same_robot("dataset d", "kid_biped", "0" * 64, kid)
    # the same files are the same robot, by name, by its config's path or by its folder
    for spelling in ("kid_biped", str(kid.config.path), str(kid.config.path.parent)):
        check_same_robot("x", spelling, kid.content_hash, kid)
        check_same_robot("x", spelling, None, kid)  # no hash recorded: the spellings still name it
    # recorded file hashes name the file that changed
    files = {**file_hashes(kid.config), "urdf": "0" * 64}
    with pytest.raises(ValueError, match="its urdf changed since"):
        check_same_robot("run r", "kid_biped", "0" * 64, kid, files)
    assert recorded_robot("kid_biped", "/nowhere/robot.toml") == "kid_biped"
    assert recorded_robot("odd", str(kid.config.path)) == str(kid.config.path)  # a robot given by path
    assert recorded_robot("odd", "/nowhere/robot.toml") == "odd"
    # a robot given by path under a built-in robot's name is found by its file, not by the name
    copy = tmp_path / "robot.toml"
    copy.write_text(kid.config.path.read_text().replace('urdf = "robot.urdf"', f'urdf = "{kid.config.urdf}"'))
    assert recorded_robot("kid_biped", str(copy)) == str(copy)


def test_a_robot_asked_again_is_not_parsed_again_and_an_edited_one_is(tmp_path, monkeypatch):
    import biped.core.robots as robots

    kid = get_robot("kid_biped")
    copy = tmp_path / "robot.toml"
    copy.write_text(kid.config.path.read_text().replace('urdf = "robot.urdf"', f'urdf = "{kid.config.urdf}"'))
    first = get_robot(str(copy))
    parsed = []
    real = robots.load_robot
    monkeypatch.setattr(robots, "load_robot", lambda robot: parsed.append(robot) or real(robot))
    assert get_robot(str(copy)) is first and get_robot("kid_biped") is kid and parsed == []  # a stat, no parse
    copy.write_text(copy.read_text().replace("hip_yaw = 25", "hip_yaw = 125"))  # an edit (another size)
    edited = get_robot(str(copy))
    assert parsed[0] == str(copy) and edited is not first  # read again
    assert edited.config.kp["hip_yaw"] == 125 and first.config.kp["hip_yaw"] == 25
    assert edited.content_hash != first.content_hash


def test_an_edited_file_that_the_mjcf_includes_loads_the_robot_again(tmp_path):
    import shutil

    builtin = get_robot("mou_biped")
    folder = tmp_path / "copy"
    shutil.copytree(builtin.config.path.parent, folder)
    first = get_robot(folder)
    assert get_robot(folder) is first and first == builtin  # the same files: the same robot
    included = folder / "robot.xml"  # scene.xml includes it
    included.write_text(included.read_text() + "<!-- an edit -->\n")
    edited = get_robot(folder)
    assert edited is not first and edited.content_hash != first.content_hash and edited != builtin
