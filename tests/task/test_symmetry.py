"""The mirror: the observation of a mirrored state is the mirrored observation, and the maps are involutions."""

import numpy as np
import pytest

from biped.core.robots import BUILTIN_ROBOT
from biped.task.config import default_config
from biped.task.starts import InitialStates
from biped.task.symmetry import mirror_maps, swap_halves
from biped.task.walking import OmniWalkTask


def _mirror_state(qpos, qvel, command, gait_time, q_target, half_steps):
    """The physical state reflected through the x-z plane, by hand."""
    qpos, qvel = qpos.copy(), qvel.copy()
    qpos[1] = -qpos[1]
    qpos[3:7] = qpos[3:7] * [1.0, -1.0, 1.0, -1.0]  # wxyz: R' = S R S, S = diag(1, -1, 1)
    qpos[7:] = qpos[7:][swap_halves(10)]
    qvel[1] = -qvel[1]  # world linear velocity
    qvel[3:6] = qvel[3:6] * [-1.0, 1.0, -1.0]  # body angular velocity: a pseudovector
    qvel[6:] = qvel[6:][swap_halves(10)]
    return qpos, qvel, command * [1.0, -1.0, -1.0], gait_time + half_steps, q_target[swap_halves(10)]


def test_observation_of_the_mirrored_state_is_the_mirrored_observation():
    task = OmniWalkTask(default_config(BUILTIN_ROBOT, num_envs=2, nthread=1, reference_dataset=None))
    rng = np.random.default_rng(4)
    qpos = np.zeros(task.sim.nq)
    qpos[:3] = [0.3, 0.2, 0.72]
    quat = rng.normal(size=4) * [1.0, 0.05, 0.05, 0.5] + [3.0, 0.0, 0.0, 0.0]
    qpos[3:7] = quat / np.linalg.norm(quat)
    qpos[7:] = task.spec.nominal_q() + rng.uniform(-0.1, 0.1, 10)
    qvel = rng.uniform(-0.5, 0.5, task.sim.nv)
    command, gait_time, q_target = np.array([0.3, 0.2, -0.4]), 7.0, qpos[7:] + rng.uniform(-0.05, 0.05, 10)
    m = _mirror_state(qpos, qvel, command, gait_time, q_target, task.cfg.gait.half_steps)
    init = InitialStates(qpos=np.stack([qpos, m[0]]), qvel=np.stack([qvel, m[1]]), command=np.stack([command, m[2]]),
                         gait_time=np.array([gait_time, m[3]]), q_target=np.stack([q_target, m[4]]),
                         lift_to_floor=False)
    obs = task.reset(initial_states=init)
    obs_index, obs_sign, _, _ = mirror_maps(task.obs_layout, task.robot.facts.mirror.signs)
    np.testing.assert_allclose(obs[1], obs[0][obs_index] * obs_sign, atol=2e-6)
    task.close()


def test_the_maps_are_involutions_of_the_derived_sizes():
    task = OmniWalkTask(default_config(BUILTIN_ROBOT, num_envs=1, nthread=1, reference_dataset=None))
    obs_index, obs_sign, action_index, action_sign = mirror_maps(task.obs_layout, task.robot.facts.mirror.signs)
    assert len(obs_index) == task.obs_dim and len(action_index) == task.action_dim
    x = np.random.default_rng(0).normal(size=task.obs_dim)
    np.testing.assert_array_equal((x[obs_index] * obs_sign)[obs_index] * obs_sign, x)
    np.testing.assert_array_equal(action_index, [5, 6, 7, 8, 9, 0, 1, 2, 3, 4])
    task.close()
    with pytest.raises(ValueError, match="no reflection known for observation block 'mystery'"):
        mirror_maps({"mystery": slice(0, 2)}, [1.0] * 5)
    with pytest.raises(ValueError, match="even size"):
        swap_halves(3)
