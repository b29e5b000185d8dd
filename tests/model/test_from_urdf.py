"""A MuJoCo scene from a URDF alone: the odd robot and the built-in one, checked against Pinocchio, standing."""

from __future__ import annotations

import mujoco
import pytest

from biped.core.robot_config import RobotConfigError
from biped.core.robots import get_robot
from biped.model.from_urdf import build_scene, check_scene, stand_state, stand_test
from tests.core.test_robot_config import odd_toml, write_robot


def _scene(path):
    robot = get_robot(path)
    return robot, robot.facts, build_scene(robot)


def test_odd_urdf_robot_builds_matches_pinocchio_and_stands(tmp_path):
    cfg, facts, model = _scene(write_robot(tmp_path))
    assert model.nu == 13  # 12 leg actuators in toolkit order, then the held arm joint
    assert [model.actuator(i).name for i in range(12)] == list(cfg.spec.joint_names)
    assert cfg.spec.joint_names[-1] == "right_ankle_roll"  # the toolkit's names, by side and role
    assert model.actuator(12).name == "hold_arm_pitch"
    assert model.actuator_forcerange[0].tolist() == [-12.0, 12.0]  # the URDF's effort
    for name in ("imu_quat", "left_foot_force", "right_foot_pos", "left_ankle_roll_torque"):
        assert mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, name) >= 0, name
    check = check_scene(cfg, model)
    assert check.mass_error < 1e-9 and check.com_error < 1e-9 and check.sole_error < 1e-9
    result = stand_test(cfg, model)
    assert result["drop_m"] < 0.02 and result["tilt_rad"] < 0.1
    qpos, ctrl = stand_state(cfg, model)
    assert len(ctrl) == model.nu and qpos[2] > 0.3


def test_merged_joints_keep_their_mass(tmp_path):
    merge = {'name = "odd"': 'name = "odd"\nother_joints = "merge"'}
    cfg, facts, model = _scene(write_robot(tmp_path, odd_toml(**merge)))
    assert model.nu == 12 and mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "arm_pitch") < 0
    assert check_scene(cfg, model).mass_error < 1e-9  # the arm is welded to the trunk, not dropped


def test_builtin_robot_from_its_urdf_alone_stands():
    cfg, facts, model = _scene("mou_biped")
    assert model.nu == 10
    check_scene(cfg, model, poses=5)
    assert stand_test(cfg, model, seconds=2.0)["tilt_rad"] < 0.1


def test_a_robot_too_weak_to_stand_is_named(tmp_path):
    gains = (("hip_pitch", 30), ("knee_pitch", 40), ("ankle_pitch", 20))
    weak = {f"{role} = {v}": f"{role} = 0.5" for role, v in gains}
    cfg, facts, model = _scene(write_robot(tmp_path, odd_toml(**weak)))
    with pytest.raises(RobotConfigError, match="does not stand under its PD gains") as err:
        stand_test(cfg, model)
    assert "\n" not in str(err.value)


def test_model_command_checks_a_robot_from_its_config(tmp_path, capsys):
    import argparse
    import json

    from biped.apps import model as app

    parser = argparse.ArgumentParser()
    app.add_arguments(parser)
    path = write_robot(tmp_path)
    assert app.run(parser.parse_args(["--robot", str(path), "--seconds", "1", "--json"])) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["robot"] == "odd" and out["roles"][-1] == "ankle_roll" and out["other_joints"] == ["arm_pitch"]
    assert out["scene_check"]["mass_error"] < 1e-9 and out["stand"]["seconds"] == 1.0
    assert len(out["hash"]) == 64


def _box_stl(path, half=0.02):
    """A binary STL of a cube of side ``2 half`` [m] (12 triangles)."""
    import struct

    import numpy as np

    v = np.array([[x, y, z] for x in (-half, half) for y in (-half, half) for z in (-half, half)])
    faces = [(0, 1, 3), (0, 3, 2), (4, 6, 7), (4, 7, 5), (0, 4, 5), (0, 5, 1), (2, 3, 7), (2, 7, 6), (0, 2, 6),
             (0, 6, 4), (1, 5, 7), (1, 7, 3)]
    data = b"\0" * 80 + struct.pack("<I", len(faces))
    for a, b, c in faces:
        data += struct.pack("<12fH", 0, 0, 0, *v[a], *v[b], *v[c], 0)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(data)


def test_stl_meshes_of_a_cad_export_are_loaded(tmp_path):
    from tests.core.test_robot_config import odd_urdf

    _box_stl(tmp_path / "meshes" / "arm.stl")
    mesh = '<visual><geometry><mesh filename="meshes/arm.stl"/></geometry></visual>'
    urdf = odd_urdf().replace('<link name="arm"><inertial>', f'<link name="arm">{mesh}<inertial>')
    robot, _, model = _scene(write_robot(tmp_path, odd_toml(), urdf))
    assert str(tmp_path / "meshes" / "arm.stl") in robot.urdf.read_text()  # made absolute in the working URDF
    assert model.nmesh == 1 and model.mesh_vertnum[0] >= 8
    arm = model.body("arm").id
    shapes = [model.geom_type[g] for g in range(model.ngeom) if model.geom_bodyid[g] == arm]
    assert mujoco.mjtGeom.mjGEOM_MESH in shapes
    assert check_scene(robot, model, poses=3).mass_error < 1e-9  # the mesh adds a shape, not a mass


@pytest.mark.parametrize(("mode", "kind"), [(None, mujoco.mjtGeom.mjGEOM_BOX), ("shapes", mujoco.mjtGeom.mjGEOM_MESH)])
def test_a_links_mesh_collides_as_its_box_unless_asked_otherwise(tmp_path, mode, kind):
    """By default a mesh shape of a non-foot link touches the floor as the box around it (MuJoCo's fitaabb)."""
    from tests.core.test_robot_config import odd_urdf
    from tests.core.test_urdf_packages import _stl

    _stl(tmp_path / "shank.stl")  # a 5 cm tetrahedron: its box is 5 cm a side, centred at 2.5 cm
    urdf = odd_urdf().replace(
        '<link name="L_kn_link"><inertial>',
        '<link name="L_kn_link"><collision><geometry><mesh filename="shank.stl"/></geometry></collision><inertial>')
    toml = odd_toml(**({'name = "odd"': f'name = "odd"\nlink_collisions = "{mode}"'} if mode else {}))
    _, _, model = _scene(write_robot(tmp_path, toml, urdf))
    body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "L_kn_link")
    shapes = [g for g in range(model.ngeom) if model.geom_bodyid[g] == body and model.geom_conaffinity[g]]
    assert [model.geom_type[g] for g in shapes] == [kind]
    if kind == mujoco.mjtGeom.mjGEOM_BOX:  # it holds every vertex of the mesh (given in the link's frame)
        import numpy as np
        from scipy.spatial.transform import Rotation

        g = shapes[0]
        R_link_box = Rotation.from_quat(model.geom_quat[g], scalar_first=True).as_matrix()
        corners = np.array([(0, 0, 0), (0.05, 0, 0), (0, 0.05, 0), (0, 0, 0.05)])
        in_box = (corners - model.geom_pos[g]) @ R_link_box
        assert np.all(np.abs(in_box) <= model.geom_size[g] + 1e-9)
        assert np.prod(2 * model.geom_size[g]) <= 0.05**3 * (1 + 1e-6)  # no bigger than the world-aligned box
    assert mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, "L_kn_link_floor_contact") >= 0


def test_an_unknown_link_collision_mode_is_one_line(tmp_path):
    with pytest.raises(RobotConfigError, match="'link_collisions' must be one of boxes, shapes"):
        get_robot(write_robot(tmp_path, odd_toml(**{'name = "odd"': 'name = "odd"\nlink_collisions = "exact"'})))
