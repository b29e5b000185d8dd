"""Held joints: the legs' state as a prefix of the physics state, the held joints appended at their stand."""

from __future__ import annotations

import numpy as np
import pytest

from biped.core.held_joints import HeldJoints

HELD = HeldJoints(2, ("waist", "arm"), (0.5, -0.25))


def test_a_legs_state_gets_the_held_joints_standing_still():
    qpos = np.array([[1.0, 2.0, 0.6, 1.0, 0.0, 0.0, 0.0, 0.1, 0.2]])
    qvel = np.array([[0.3, 0.0, 0.0, 0.0, 0.0, 0.4, 1.0, 2.0]])
    full_q, full_v = HELD.full(qpos, qvel)
    np.testing.assert_array_equal(full_q, [[1.0, 2.0, 0.6, 1.0, 0.0, 0.0, 0.0, 0.1, 0.2, 0.5, -0.25]])
    np.testing.assert_array_equal(full_v, [[0.3, 0.0, 0.0, 0.0, 0.0, 0.4, 1.0, 2.0, 0.0, 0.0]])
    np.testing.assert_array_equal(full_q[:, HELD.leg_positions], qpos)  # the legs are the prefix
    np.testing.assert_array_equal(full_v[:, HELD.leg_velocities], qvel)


def test_a_single_state_and_a_physics_state_keep_their_shape():
    q, v = HELD.full(np.zeros(9), np.zeros(8))
    assert q.shape == (11,) and v.shape == (10,)
    physics_q, physics_v = np.arange(11.0), np.arange(10.0)
    q, v = HELD.full(physics_q, physics_v)
    np.testing.assert_array_equal(q, physics_q)
    assert q is not physics_q  # a copy


def test_controls_append_the_stand_angles():
    np.testing.assert_array_equal(HELD.controls(np.array([[0.1, 0.2], [0.3, 0.4]])),
                                  [[0.1, 0.2, 0.5, -0.25], [0.3, 0.4, 0.5, -0.25]])


def test_nothing_held_changes_nothing():
    none = HeldJoints(2)
    targets = np.array([[0.1, 0.2]])
    assert none.controls(targets) is targets and len(none) == 0
    q, v = none.full(np.zeros((3, 9)), np.zeros((3, 8)))
    assert q.shape == (3, 9) and v.shape == (3, 8)


@pytest.mark.parametrize(("qpos", "qvel"), [(np.zeros(10), np.zeros(8)), (np.zeros(9), np.zeros(10)),
                                            (np.zeros(4), np.zeros(3))])
def test_a_state_of_another_width_is_one_line(qpos, qvel):
    with pytest.raises(ValueError, match="neither the legs"):
        HELD.full(qpos, qvel)


def test_bad_joints_are_refused():
    with pytest.raises(ValueError, match="names for"):
        HeldJoints(2, ("arm",), (0.1, 0.2))
    with pytest.raises(ValueError, match="finite"):
        HeldJoints(2, ("arm",), (float("nan"),))
