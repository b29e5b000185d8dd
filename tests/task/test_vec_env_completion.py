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
    # one command per episode (every step counts): a 3-step episode has no settled end of a 150-step window
    cfg = default_config(BUILTIN_ROBOT, num_envs=4, nthread=1, episode_steps=3, command_resample_steps=0,
                         completion_tolerance=(10.0, 10.0, 10.0))
    env = TaskEnv(OmniWalkTask(cfg))
    env.reset()
    for _ in range(3):
        *_, info = env.step(np.zeros((4, env.action_dim)))
    assert info["episodes"]["completed"].all()  # 3 steps to the time-out, every error far inside 10
    env.task.close()
    strict = TaskEnv(OmniWalkTask(default_config(BUILTIN_ROBOT, num_envs=4, nthread=1, episode_steps=3,
                                                 command_resample_steps=0, completion_tolerance=(1e-9, 1e-9, 1e-9))))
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


def test_with_switching_commands_only_each_windows_settled_end_counts():
    from biped.task.vec_env import settled_steps

    k = np.array([1, 100, 101, 150, 151, 250, 251, 300])
    assert settled_steps(k, 150, 50).tolist() == [False, False, True, True, False, False, True, True]
    assert settled_steps(k, 0, 50).all()  # one command per episode: every step, Eq. 14 as the paper has it
    assert settled_steps(k, 20, 50).all()  # windows shorter than the settling time count whole


def test_the_env_judges_completion_on_the_settled_steps_it_sums():
    cfg = default_config(BUILTIN_ROBOT, num_envs=2, nthread=1, episode_steps=120, command_resample_steps=60,
                         reference_dataset=None, min_trunk_height=0.01, max_tilt=3.0,
                         completion_tolerance=(10.0, 10.0, 10.0))
    env = TaskEnv(OmniWalkTask(cfg))
    try:
        env.reset()
        expected = np.zeros((2, 3))
        for k in range(1, 120):
            *_, info = env.step(np.zeros((2, env.action_dim)))
            assert "episodes" not in info  # nothing falls: falls are off
            if (k - 1) % 60 >= 10:  # the last 50 steps (1 s) of each 60-step window
                expected += info["tracking_abs_err"]
        assert env._settled_count.tolist() == [99.0, 99.0]  # 50 of the first window, 49 of the second so far
        np.testing.assert_allclose(env._settled_sum, expected)
        *_, info = env.step(np.zeros((2, env.action_dim)))
        assert info["episodes"]["completed"].all() and not env._settled_count.any()
    finally:
        env.task.close()
