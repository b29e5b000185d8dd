"""Legs as they come: roles read from axes and places in the chain, any hip order or axis sign, soles from shapes."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from biped.core.leg_chain import find_legs, roles_of_chain
from biped.core.robot_config import RobotConfigError, load_robot
from biped.core.robots import get_robot
from biped.model.scene import load_scene
from tests.core.legs_urdf import SPHERE_RADIUS, leg_urdf, legs_toml, write_legs

X, Y, Z = np.eye(3)


def test_the_usual_leg_reads_in_chain_order():
    names = ["a", "b", "c", "d", "e", "f"]
    assert roles_of_chain(names, [Z, X, Y, Y, Y, X]) == {
        "hip_yaw": "a", "hip_roll": "b", "hip_pitch": "c", "knee_pitch": "d", "ankle_pitch": "e", "ankle_roll": "f"}


def test_a_pitch_first_hip_with_negated_axes_reads_alike():
    roles = roles_of_chain(["p", "r", "y", "k", "ar", "ap"], [-Y, X, -Z, -Y, -X, Y])
    assert list(roles.items()) == [("hip_pitch", "p"), ("hip_roll", "r"), ("hip_yaw", "y"), ("knee_pitch", "k"),
                                   ("ankle_roll", "ar"), ("ankle_pitch", "ap")]
    tilted = np.array([0.95, 0.0, np.sqrt(1 - 0.95**2)])  # 18 deg off x: still a roll joint
    assert roles_of_chain(list("abcde"), [Z, tilted, Y, Y, Y])["hip_roll"] == "b"


@pytest.mark.parametrize(
    ("axes", "message"),
    [
        ([Z, X, Y, Y], "three pitch joints .* has 2"),
        ([Z, (X + Y) / np.sqrt(2), Y, Y, Y], r"joint 'b' turns about \[0.707, 0.707, 0.0\].*along none"),
        ([X, Y, Y, Y, Z], "one yaw, one roll and one pitch joint before the knee"),
        ([Z, X, Y, Y, Y, X, X], "at most a roll joint after the knee"),
        ([Z, X, Y, Y, Z, Y], "at most a roll joint after the knee"),
    ],
)
def test_chains_that_are_not_legs_are_named_in_one_line(axes, message):
    with pytest.raises(ValueError, match=message) as err:
        roles_of_chain(list("abcdefg"[: len(axes)]), axes)
    assert "\n" not in str(err.value) and "->" in str(err.value)


@pytest.mark.parametrize("order", [("hp", "hr", "hy", "kn", "ap", "ar"), ("hr", "hy", "hp", "kn", "ar", "ap")])
def test_a_robot_with_hips_in_another_order_loads_in_chain_order(tmp_path, order):
    path = write_legs(tmp_path, leg_urdf(order, flip=("hp", "ar")), legs_toml())
    cfg = load_robot(path)
    role = {"hy": "hip_yaw", "hr": "hip_roll", "hp": "hip_pitch", "kn": "knee_pitch", "ap": "ankle_pitch",
            "ar": "ankle_roll"}
    assert list(cfg.legs["left"].items()) == [(role[r], f"L_{r.upper()}_J") for r in order]
    assert cfg.joint_names[6:] == tuple(f"R_{r.upper()}_J" for r in order)
    assert cfg.roles == tuple(role[r] for r in order)
    robot = get_robot(path)
    assert robot.spec.joint_names == tuple(f"{s}_{role[r]}" for s in ("left", "right") for r in order)
    # the leg is measured from the hip pitch axis, wherever the hip puts it
    model = pin.buildModelFromUrdf(str(cfg.urdf), pin.JointModelFreeFlyer())
    data = model.createData()
    pin.forwardKinematics(model, data, pin.neutral(model))
    hp, ap = (data.oMi[model.getJointId(f"L_{r}_J")].translation for r in ("HP", "AP"))
    assert robot.dims.leg_length == pytest.approx(np.linalg.norm(hp - ap), abs=1e-12)
    scene = load_scene(robot=robot)  # qpos[7:] are the leg joints in the spec's order
    assert [int(scene.joint(name).qposadr[0]) for name in robot.spec.joint_names] == list(range(7, 19))


def test_the_config_may_still_name_roles_and_is_checked(tmp_path):
    named = legs_toml().replace("[stand]", '[legs.left]\nhip_pitch = "L_HP_J"\n[stand]')
    assert load_robot(write_legs(tmp_path, leg_urdf(), named)).legs["left"]["hip_pitch"] == "L_HP_J"
    wrong = legs_toml().replace("[stand]", '[legs.right]\nknee_pitch = "R_AP_J"\n[stand]')
    with pytest.raises(RobotConfigError, match="legs.right.knee_pitch names 'R_AP_J', but the chain makes it the "
                                               "ankle_pitch"):
        load_robot(write_legs(tmp_path, leg_urdf(), wrong))


def test_legs_in_different_orders_are_refused(tmp_path):
    urdf = leg_urdf(right_order=("hr", "hy", "hp", "kn", "ap", "ar"))
    order = "different orders .*left: hip_yaw -> hip_roll.*right: hip_roll -> hip_yaw"
    with pytest.raises(RobotConfigError, match=order):
        load_robot(write_legs(tmp_path, urdf, legs_toml()))


def test_spheres_as_feet_give_the_sole_without_a_sole_frame(tmp_path):
    feet = 'left = "L_ar_link"\nright = "R_ar_link"'
    path = write_legs(tmp_path, leg_urdf(feet="spheres"), legs_toml(feet))
    cfg = load_robot(path)
    # by hand: spheres of radius r at x ±0.05, y ±0.025, z -0.03 in the last link's frame
    r = SPHERE_RADIUS
    assert cfg.sole_size == pytest.approx((0.1 + 2 * r, 0.05 + 2 * r), abs=1e-9)
    assert cfg.sole_offset["left"] == pytest.approx((0.0, 0.0, -0.03 - r), abs=1e-9)
    robot = get_robot(path)
    kin = robot.kinematics()
    q = pin.neutral(kin.model)
    kin_data = kin.model.createData()
    pin.framesForwardKinematics(kin.model, kin_data, q)
    sole = kin_data.oMf[kin.model.getFrameId("left_foot")].translation
    ankle = kin_data.oMi[kin.model.getJointId("left_ankle_roll")].translation
    np.testing.assert_allclose(sole - ankle, [0.0, 0.0, -0.03 - r], atol=1e-9)  # the working URDF's sole link


def test_a_sole_given_by_link_offset_and_size(tmp_path):
    feet = 'left = "L_ar_link"\nright = "R_ar_link"\nsole_offset = [0.01, 0.002, -0.04]\nsole_size = [0.1, 0.05]'
    cfg = load_robot(write_legs(tmp_path, leg_urdf(feet="spheres"), legs_toml(feet)))
    assert cfg.sole_offset == {"left": (0.01, 0.002, -0.04), "right": (0.01, -0.002, -0.04)}  # mirrored
    assert cfg.sole_size == (0.1, 0.05)
    per_side = feet.replace("sole_offset = [0.01, 0.002, -0.04]",
                            "sole_offset = {left = [0.01, 0.0, -0.04], right = [0.02, 0.0, -0.04]}")
    cfg = load_robot(write_legs(tmp_path, leg_urdf(feet="spheres"), legs_toml(per_side)))
    assert cfg.sole_offset["right"] == (0.02, 0.0, -0.04)


def test_a_foot_without_shapes_or_size_is_named(tmp_path):
    with pytest.raises(RobotConfigError, match="has no collision shape to read a sole from: give feet.sole_size"):
        load_robot(write_legs(tmp_path, leg_urdf(), legs_toml('left = "l_sole"\nright = "r_sole"')))


def test_find_legs_reads_a_pinocchio_model_directly(tmp_path):
    (tmp_path / "x.urdf").write_text(leg_urdf(("hp", "hy", "hr", "kn", "ap")))
    model = pin.buildModelFromUrdf(str(tmp_path / "x.urdf"), pin.JointModelFreeFlyer())
    legs = find_legs(model, {"left": "l_sole", "right": "r_sole"}, {})
    assert tuple(legs["right"]) == ("hip_pitch", "hip_yaw", "hip_roll", "knee_pitch", "ankle_pitch")
