"""Pinocchio kinematics: state conversion, ZMP, support polygons, URDF errors."""

import numpy as np
import pinocchio as pin
import pytest

from biped.core.constants import GRAVITY
from biped.core.kinematics import RobotKinematics, mujoco_to_pinocchio, pinocchio_to_mujoco
from biped.core.robots import get_robot
from biped.core.support import polygon_signed_distance, sole_corners, support_polygon
from biped.core.zmp import zmp_from_centroidal
from biped.model.mou_biped import JOINT_NAMES, URDF_PATH, design_spec


@pytest.fixture(scope="module")
def kin():
    return get_robot("mou_biped").kinematics()


def test_quaternion_and_velocity_conversion_round_trip():
    rng = np.random.default_rng(1)
    quat = rng.normal(size=(5, 4))
    qpos = np.concatenate([rng.normal(size=(5, 3)), quat / np.linalg.norm(quat, axis=1, keepdims=True),
                           rng.normal(size=(5, 10))], axis=1)
    qvel = rng.normal(size=(5, 16))
    q, v = mujoco_to_pinocchio(qpos, qvel)
    # wxyz -> xyzw
    np.testing.assert_array_equal(q[:, 3:7], qpos[:, [4, 5, 6, 3]])
    # linear velocity: world frame -> trunk frame, checked against pinocchio's own quaternion
    R = pin.Quaternion(q[0, 6], q[0, 3], q[0, 4], q[0, 5]).toRotationMatrix()
    np.testing.assert_allclose(v[0, :3], R.T @ qvel[0, :3], atol=1e-12)
    np.testing.assert_array_equal(v[:, 3:], qvel[:, 3:])  # angular and joint rates are unchanged
    qpos2, qvel2 = pinocchio_to_mujoco(q, v)
    np.testing.assert_allclose(qpos2, qpos, atol=1e-12)
    np.testing.assert_allclose(qvel2, qvel, atol=1e-12)


def test_static_pose_zmp_is_com_projection(kin):
    q = kin.configuration(np.array([0.1, -0.2, 0.73]), np.array([0.0, 0.0, 0.0, 1.0]), design_spec().nominal_q())
    zero = np.zeros(kin.model.nv)
    p_world_zmp = kin.zmp(q, zero, zero)
    np.testing.assert_allclose(p_world_zmp, kin.com(q)[:2], atol=1e-12)


def test_zmp_with_zero_angular_momentum_is_lipm():
    # synthetic CoM motion, no angular momentum rate: p = c - (c_z / g) c_ddot  (c_ddot_z = 0)
    mass, c = 30.0, np.array([0.2, 0.05, 0.7])
    c_ddot = np.array([1.5, -0.8, 0.0])
    p = zmp_from_centroidal(c, mass * c_ddot, np.zeros(3), mass)
    np.testing.assert_allclose(p, c[:2] - c[2] / GRAVITY * c_ddot[:2], atol=1e-12)
    # hand-computed with vertical acceleration and angular momentum rate
    c_ddot = np.array([1.0, 0.0, 1.0])
    dL = np.array([0.0, 2.0, 0.0])
    p = zmp_from_centroidal(c, mass * c_ddot, dL, mass)
    fz = mass * (1.0 + GRAVITY)
    assert p[0] == pytest.approx(0.2 - (0.7 * mass * 1.0 + 2.0) / fz)
    assert p[1] == pytest.approx(0.05)


def test_centroidal_zmp_matches_formula_on_real_motion(kin):
    rng = np.random.default_rng(2)
    q = kin.configuration(np.array([0.0, 0.0, 0.73]), np.array([0.0, 0.0, 0.0, 1.0]), design_spec().nominal_q())
    v, a = rng.normal(size=kin.model.nv) * 0.3, rng.normal(size=kin.model.nv)
    c = kin.centroidal(q, v, a)
    # the rate of linear momentum is m * CoM acceleration
    pin.centerOfMass(kin.model, kin.data, q, v, a)
    np.testing.assert_allclose(c.dh_linear, kin.mass * kin.data.acom[0], atol=1e-9)
    p = kin.zmp(q, v, a)
    assert np.all(np.isfinite(p))


def test_sole_corners_and_support_polygon():
    T = np.eye(4)
    T[:3, 3] = [1.0, 2.0, 0.0]
    corners = sole_corners(T, (0.2, 0.1))
    np.testing.assert_allclose(sorted(corners[:, 0]), [0.9, 0.9, 1.1, 1.1])
    np.testing.assert_allclose(sorted(corners[:, 1]), [1.95, 1.95, 2.05, 2.05])
    left, right = np.eye(4), np.eye(4)
    left[:3, 3], right[:3, 3] = [0.0, 0.1, 0.0], [0.0, -0.1, 0.0]
    double = support_polygon(left, right, True, True, (0.2, 0.1))
    assert len(double) == 4  # hull of two aligned rectangles is a rectangle
    np.testing.assert_allclose(double.min(axis=0), [-0.1, -0.15])
    np.testing.assert_allclose(double.max(axis=0), [0.1, 0.15])
    assert len(support_polygon(left, right, False, False, (0.2, 0.1))) == 0


def test_signed_margins_hand_made():
    square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])  # CCW
    assert polygon_signed_distance(np.array([0.5, 0.5]), square) == pytest.approx(0.5)
    assert polygon_signed_distance(np.array([0.9, 0.5]), square) == pytest.approx(0.1)
    assert polygon_signed_distance(np.array([1.3, 0.5]), square) == pytest.approx(-0.3)
    assert polygon_signed_distance(np.array([2.0, 2.0]), square) == pytest.approx(-np.sqrt(2))  # corner
    assert polygon_signed_distance(np.array([0.5, 0.0]), square) == pytest.approx(0.0)
    assert polygon_signed_distance(np.array([0.0, 0.0]), np.zeros((0, 2))) == float("-inf")
    # single support on a rotated sole: margin of its centre is half the width
    T = np.eye(4)
    T[:2, :2] = [[0.0, -1.0], [1.0, 0.0]]
    left = np.eye(4)
    poly = support_polygon(T, left, True, False, (0.22, 0.11))
    assert polygon_signed_distance(np.zeros(2), poly) == pytest.approx(0.055)


def _urdf_without(tmp_path, frame):
    text = URDF_PATH.read_text()
    text = text.replace(f'<link name="{frame}"/>', f'<link name="{frame}_renamed"/>')
    text = text.replace(f'<child link="{frame}"/>', f'<child link="{frame}_renamed"/>')
    text = text.replace(f'<link name="{frame}">', f'<link name="{frame}_renamed">')
    text = text.replace(f'<parent link="{frame}"/>', f'<parent link="{frame}_renamed"/>')
    path = tmp_path / "bad.urdf"
    path.write_text(text)
    return path


@pytest.mark.parametrize("frame", ["trunk", "left_foot"])
def test_missing_frame_gives_one_line_error(tmp_path, frame):
    path = _urdf_without(tmp_path, frame)
    with pytest.raises(ValueError) as err:
        RobotKinematics(path, JOINT_NAMES)
    message = str(err.value)
    assert f"missing frame '{frame}'" in message and str(path) in message and "\n" not in message


def test_bad_urdf_files(tmp_path):
    with pytest.raises(FileNotFoundError, match="not found"):
        RobotKinematics(tmp_path / "nope.urdf", JOINT_NAMES)
    broken = tmp_path / "broken.urdf"
    broken.write_text("<robot name='x'><link name='a'>")
    with pytest.raises(ValueError, match="broken.urdf"):
        RobotKinematics(broken, JOINT_NAMES)
