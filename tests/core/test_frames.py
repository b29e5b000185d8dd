"""Frames and falls by hand: wrapping, yaw/roll/pitch, tilt, the heading frame, the fall rule."""

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from biped.core.falls import FALL_MAX_TILT, FALL_MIN_TRUNK_HEIGHT, fall_reason, is_fallen
from biped.core.frames import heading_velocity, roll_pitch_yaw, rotate2d, tilt_from_quat, wrap_angle, yaw_from_matrix


def test_wrap_angle_scalars_and_arrays():
    assert wrap_angle(math.pi) == pytest.approx(-math.pi)
    assert wrap_angle(3 * math.pi / 2) == pytest.approx(-math.pi / 2)
    assert isinstance(wrap_angle(0.5), float)
    wrapped = wrap_angle(np.array([-3 * math.pi / 2, 0.1, 7.0]))
    np.testing.assert_allclose(wrapped, [math.pi / 2, 0.1, 7.0 - 2 * math.pi])


def test_euler_angles_of_a_known_rotation():
    R = Rotation.from_euler("ZYX", [0.7, -0.2, 0.3]).as_matrix()  # yaw, pitch, roll
    roll, pitch, yaw = roll_pitch_yaw(R[None])
    assert (roll[0], pitch[0], yaw[0]) == pytest.approx((0.3, -0.2, 0.7))
    assert yaw_from_matrix(R) == pytest.approx(0.7)


def test_tilt_is_the_angle_of_the_body_z_axis():
    quat_xyzw = Rotation.from_euler("ZYX", [1.2, 0.0, 0.4]).as_quat()  # yaw does not tilt
    quat_wxyz = np.roll(quat_xyzw, 1)
    assert tilt_from_quat(quat_wxyz) == pytest.approx(0.4)
    assert tilt_from_quat(np.array([[1.0, 0.0, 0.0, 0.0]]))[0] == 0.0


def test_rotate2d_quarter_turn():
    np.testing.assert_allclose(rotate2d(np.array([math.pi / 2]), np.array([[1.0, 2.0]])), [[-2.0, 1.0]], atol=1e-15)


def test_heading_velocity_by_hand():
    # trunk yawed 90° left, moving along world +y at 0.3 m/s: 0.3 m/s forward in its heading frame;
    # a trunk-frame ω about its own z is the world yaw rate
    R = Rotation.from_euler("z", math.pi / 2).as_matrix()[None]
    out = heading_velocity(R, np.array([[0.0, 0.3, 0.0]]), np.array([[0.0, 0.0, 0.2]]))
    np.testing.assert_allclose(out, [[0.3, 0.0, 0.2]], atol=1e-15)


def test_fall_rule():
    upright = np.array([1.0, 0.0, 0.0, 0.0])
    tilted = np.array([math.cos(0.45), math.sin(0.45), 0.0, 0.0])  # 0.9 rad roll
    assert not is_fallen(0.8, upright)
    assert is_fallen(FALL_MIN_TRUNK_HEIGHT - 0.01, upright)
    assert is_fallen(0.8, tilted) and 0.9 > FALL_MAX_TILT
    np.testing.assert_array_equal(is_fallen(np.array([0.8, 0.3]), np.stack([upright, upright])), [False, True])
    assert fall_reason(0.3) == "height" and fall_reason(0.8) == "tilt"


def test_mean_angle_across_the_wrap():
    from biped.core.frames import mean_angle

    assert mean_angle(0.2, 0.6) == pytest.approx(0.4)
    assert abs(wrap_angle(mean_angle(math.pi - 0.1, -math.pi + 0.1) - math.pi)) < 1e-12  # not 0


def test_ordered_sum_is_a_left_fold_independent_of_memory_layout():
    from biped.core.numerics import ordered_sum

    x = np.array([[1e16, 1.0, -1e16, 1.0], [0.1, 0.2, 0.3, 0.4]])
    # ((1e16 + 1) - 1e16) + 1 = 0 + 1 in float64 (the 1 is lost in the first addition): 1.0
    assert ordered_sum(x, axis=1).tolist() == [1.0, ((0.1 + 0.2) + 0.3) + 0.4]
    shifted = np.empty(x.size + 1)[1:].reshape(x.shape)  # the same numbers at another alignment
    shifted[:] = x
    assert np.array_equal(ordered_sum(shifted, axis=1), ordered_sum(x, axis=1))
    cube = np.arange(24.0).reshape(2, 3, 4)
    assert ordered_sum(cube, axis=(1, 2)).tolist() == [66.0, 210.0]
    assert ordered_sum(cube, axis=0).tolist() == (cube[0] + cube[1]).tolist()
