"""The curriculum's completion test (Eq. 14, ``biped.task.vec_env.episode_completed``): by hand and from the env."""

from __future__ import annotations

import numpy as np
import pytest

from biped.core.robots import BUILTIN_ROBOT, get_robot
from biped.task.config import COMPLETION_TOLERANCE, default_config, robot_defaults
from biped.task.vec_env import TaskEnv, episode_completed
from biped.task.walking import OmniWalkTask


def test_completion_by_hand():
    tol = (0.15, 0.15, 0.2)
    err = np.array([[0.05, 0.07, 0.13],   # level-0 tracking of the clppo run: completed
                    [0.15, 0.15, 0.2],    # on the tolerance: completed
                    [0.16, 0.05, 0.05],   # vx off
                    [0.05, 0.05, 0.21],   # ωz off
                    [0.0, 0.0, 0.0]])     # perfect, but it fell
    timed_out = np.array([True, True, True, True, False])
    assert episode_completed(timed_out, err, tol).tolist() == [True, True, False, False, False]


def test_small_commands_tracked_closely_complete_whatever_the_reward_kernel():
    # the same absolute errors complete at a small command and at a large one: the test does not scale
    # with |v_cmd| as the tracking reward's kernel does
    err = np.array([[0.06, 0.06, 0.1]])
    assert episode_completed(np.array([True]), err, COMPLETION_TOLERANCE).all()


def test_the_env_reports_completion_with_its_configs_tolerance():
    cfg = default_config(BUILTIN_ROBOT, num_envs=4, nthread=1, episode_steps=3, completion_tolerance=(10.0, 10.0, 10.0))
    env = TaskEnv(OmniWalkTask(cfg))
    env.reset()
    for _ in range(3):
        *_, info = env.step(np.zeros((4, env.action_dim)))
    assert info["episodes"]["completed"].all()  # 3 steps to the time-out, every error far inside 10
    env.task.close()
    strict = TaskEnv(OmniWalkTask(default_config(BUILTIN_ROBOT, num_envs=4, nthread=1, episode_steps=3,
                                                 completion_tolerance=(1e-9, 1e-9, 1e-9))))
    strict.reset()
    for _ in range(3):
        *_, info = strict.step(np.zeros((4, strict.action_dim)))
    assert not info["episodes"]["completed"].any()
    strict.task.close()


def test_the_tolerance_is_checked_and_scales_with_a_robots_speed():
    with pytest.raises(ValueError, match="completion_tolerance"):
        default_config(BUILTIN_ROBOT, completion_tolerance=(0.15, -0.1, 0.2))
    kid = robot_defaults(get_robot("kid_biped"))["completion_tolerance"]
    ratio = kid[0] / COMPLETION_TOLERANCE[0]
    assert 0 < ratio < 1 and kid[1] == pytest.approx(COMPLETION_TOLERANCE[1] * ratio)
    assert kid[2] == COMPLETION_TOLERANCE[2]  # a turning rate [rad/s] keeps its tolerance
