"""The step's sensor readout against hand-made sensor values, and a scene missing a sensor."""

from __future__ import annotations

import numpy as np
import pytest

from biped.core.robots import BUILTIN_ROBOT, get_robot
from biped.model.scene import load_scene
from biped.task.readout import SensorReadout


@pytest.fixture(scope="module")
def scene():
    robot = get_robot(BUILTIN_ROBOT)
    return load_scene(robot.spec, drop_sensors=("imu_acc",), robot=get_robot(BUILTIN_ROBOT)), robot.spec


def test_reduction_over_substeps_by_hand(scene):
    model, spec = scene
    readout = SensorReadout(model, spec)
    n, substeps = 2, 4
    data = np.zeros((n, substeps, model.nsensordata))
    # robot 0: torques 1, 2, 3, 6 on the first joint (mean 3); left sole 10 N at every substep, right 30 N
    # at one substep only (mean 7.5); robot 1: nothing pushing, one non-foot contact at substep 2
    data[0, :, readout.torque_cols[0]] = [1.0, 2.0, 3.0, 6.0]
    # the contact sensors report the foot's net force on the ground (world frame): the ground's load is -z
    data[0, :, readout.force_cols[0, 2]] = -10.0
    data[0, :, readout.force_cols[0, 0]] = 3.0  # friction is not load
    data[0, 0, readout.force_cols[1, 2]] = -30.0
    if len(readout.contact_cols):
        data[1, 2, readout.contact_cols[0]] = 1.0
    data[:, -1, readout.sole_cols] = np.arange(6.0)  # left (0, 1, 2), right (3, 4, 5) at the last substep
    data[:, 0, readout.sole_cols] = -99.0  # an earlier substep is not read
    sensed = readout.read(data, contact_force_threshold=8.0)
    assert sensed.torque.shape == (n, spec.num_joints)
    assert sensed.torque[0, 0] == pytest.approx(3.0) and np.all(sensed.torque[1] == 0.0)
    np.testing.assert_array_equal(sensed.contact, [[True, False], [False, False]])
    np.testing.assert_allclose(sensed.sole_force[0], [10.0, 7.5])
    np.testing.assert_array_equal(sensed.sole_pos[1], [[0.0, 1.0, 2.0], [3.0, 4.0, 5.0]])
    np.testing.assert_array_equal(sensed.non_foot_contact, [False, len(readout.contact_cols) > 0])


def test_sole_positions_of_one_row_each(scene):
    model, spec = scene
    readout = SensorReadout(model, spec)
    rows = np.zeros((3, model.nsensordata))
    rows[:, readout.sole_cols] = np.arange(18.0).reshape(3, 6)
    np.testing.assert_array_equal(readout.sole_positions(rows)[2, 1], [15.0, 16.0, 17.0])


def test_sole_face_points_of_a_turned_sole_by_hand(scene):
    model, spec = scene
    readout = SensorReadout(model, spec)
    row = np.zeros((1, model.nsensordata))
    row[0, readout.sole_cols] = [1.0, 2.0, 0.5, 0.0, 0.0, 0.0]
    row[0, readout.sole_quat_cols] = [np.cos(np.pi / 4), 0.0, 0.0, np.sin(np.pi / 4), 1.0, 0.0, 0.0, 0.0]
    half_l, half_w = spec.sole_size[0] / 2, spec.sole_size[1] / 2
    corners = readout.sole_face_points(row, max(spec.sole_size))  # a grid of 2 x 2: the corners, x then y
    assert corners.shape == (1, 2, 4, 3)
    # the left sole turned by 90°: its front-left corner (+l/2, +w/2) lies at (-w/2, +l/2) from its centre
    np.testing.assert_allclose(corners[0, 0, 3], [1.0 - half_w, 2.0 + half_l, 0.5], atol=1e-12)
    np.testing.assert_allclose(corners[0, 1, 0], [-half_l, -half_w, 0.0], atol=1e-12)
    grid = readout.sole_face_points(row, 0.01)
    spacing = np.diff(np.unique(np.round(grid[0, 1, :, 0], 12)))
    assert grid.shape[2] == (int(np.ceil(spec.sole_size[0] / 0.01)) + 1) * (int(np.ceil(spec.sole_size[1] / 0.01)) + 1)
    assert spacing.max() <= 0.01 + 1e-12  # no two neighbours further apart than asked


def test_sole_poses_of_a_turned_sole_by_hand(scene):
    model, spec = scene
    readout = SensorReadout(model, spec)
    row = np.zeros((1, model.nsensordata))
    row[0, readout.sole_cols] = [1.0, 2.0, 0.5, -1.0, 0.0, 0.25]
    # wxyz: the left sole turned by +90 deg about z, the right one by 180 deg about x
    row[0, readout.sole_quat_cols] = [np.cos(np.pi / 4), 0.0, 0.0, np.sin(np.pi / 4), 0.0, 1.0, 0.0, 0.0]
    T = readout.T_world_soles(row)
    np.testing.assert_allclose(T[0, 0], [[0, -1, 0, 1.0], [1, 0, 0, 2.0], [0, 0, 1, 0.5], [0, 0, 0, 1]], atol=1e-12)
    np.testing.assert_allclose(T[0, 1], [[1, 0, 0, -1.0], [0, -1, 0, 0.0], [0, 0, -1, 0.25], [0, 0, 0, 1]],
                               atol=1e-12)


def test_zmp_margin_of_the_loaded_soles_by_hand(scene):
    model, spec = scene
    readout = SensorReadout(model, spec)
    half_l, half_w = spec.sole_size[0] / 2, spec.sole_size[1] / 2
    rows = np.zeros((3, model.nsensordata))
    rows[:, readout.sole_quat_cols] = [1.0, 0.0, 0.0, 0.0] * 2  # both soles unturned
    rows[:, readout.sole_cols] = [0.0, 0.1, 0.0, 0.0, -0.1, 0.0]  # left at y = 0.1, right at y = -0.1
    # robot 0: left only loaded (100 N), its CoP 0.01 m behind its front edge and 0.02 m inside its left edge
    rows[0, readout.force_cols[0, 2]] = -100.0
    rows[0, readout.cop_cols[0]] = [half_l - 0.01, 0.1 + half_w - 0.02, 0.0]
    # robot 1: both loaded, 300 N and 100 N at their centres: the ZMP is at y = 0.05, inside the hull of both
    rows[1, readout.force_cols[:, 2]] = [-300.0, -100.0]
    rows[1, readout.cop_cols[0]], rows[1, readout.cop_cols[1]] = [0.0, 0.1, 0.0], [0.0, -0.1, 0.0]
    # robot 2: flight (a load below the threshold counts as none)
    rows[2, readout.force_cols[0, 2]] = -1.0
    margin = readout.zmp_margin(rows, contact_force_threshold=5.0)
    assert margin[0] == pytest.approx(0.01)  # the front edge is the nearest
    assert margin[1] == pytest.approx(min(half_l, 0.1 + half_w - 0.05))  # the hull's front/back or left edge
    assert np.isnan(margin[2])
    rows[0, readout.cop_cols[0]] = [half_l + 0.03, 0.1, 0.0]  # a CoP ahead of the sole: outside by 3 cm
    assert readout.zmp_margin(rows[:1], 5.0)[0] == pytest.approx(-0.03)
    sensed = readout.read(rows[:, None, :], 5.0, zmp=True)
    assert readout.read(rows[:, None, :], 5.0).zmp_margin is None and sensed.zmp_margin[0] == pytest.approx(-0.03)


def test_a_foot_sensor_that_is_not_a_net_force_contact_sensor_is_named(scene):
    import mujoco

    from biped.model.scene import scene_spec
    from biped.task.readout import force_columns

    robot = get_robot(BUILTIN_ROBOT)
    ms = scene_spec(robot)
    sensor = next(s for s in ms.sensors if s.name == "left_foot_force")
    ms.delete(sensor)
    ms.add_sensor(name="left_foot_force", type=mujoco.mjtSensor.mjSENS_TOUCH, objtype=mujoco.mjtObj.mjOBJ_SITE,
                  objname="left_foot")
    with pytest.raises(ValueError, match="left_foot_force is not a net-force contact sensor"):
        force_columns(ms.compile())


def test_a_scene_without_a_sole_sensor_is_a_one_line_error():
    robot = get_robot(BUILTIN_ROBOT)
    model = load_scene(robot.spec, drop_sensors=("right_foot_force",), robot=get_robot(BUILTIN_ROBOT))
    with pytest.raises(ValueError, match="no sensor 'right_foot_force'"):
        SensorReadout(model, robot.spec)
