"""The critic's privileged blocks: after the actor's untouched observation, each block by hand, the mirror."""

import math

import numpy as np
import pytest

from biped.core.robots import BUILTIN_ROBOT
from biped.eval.rollout import evaluation_config
from biped.sim.randomization import perturbed_model
from biped.task.config import default_config
from biped.task.privileged import PRIVILEGED_BLOCKS, actor_obs_dim, model_factors
from biped.task.symmetry import mirror_maps
from biped.task.walking import OmniWalkTask

PUSHED = {"enabled": True, "push_interval_steps": 5, "push_force": [100.0, 100.0], "push_duration": 0.1}


def _task(critic, **extra):
    cfg = default_config(BUILTIN_ROBOT, num_envs=3, nthread=1, reference_dataset=None, critic_observation=critic,
                         seed=4, **extra)
    return OmniWalkTask(cfg)


def test_the_actors_observation_is_untouched_and_the_critics_blocks_follow_it():
    plain, privileged = _task("actor", domain_randomization=PUSHED), _task("privileged", domain_randomization=PUSHED)
    try:
        k = privileged.actor_obs_dim
        assert k == plain.obs_dim == actor_obs_dim(plain.obs_layout) and privileged.obs_dim == k + 3 + 3 + 3 + 8 + 4 + 1
        assert list(privileged.obs_layout)[-len(PRIVILEGED_BLOCKS):] == list(PRIVILEGED_BLOCKS)
        rng = np.random.default_rng(0)
        for _ in range(8):
            actions = rng.uniform(-0.3, 0.3, size=(3, plain.action_dim))
            a, b = plain.step(actions)[0], privileged.step(actions)[0]
            np.testing.assert_array_equal(b[:, :k], a)  # bit-identical: the critic's blocks change nothing else
        s, layout = privileged.state, privileged.obs_layout
        obs = privileged.observation()
        v_trunk = np.einsum("nji,nj->ni", s.R_world_trunk, s.v_world_trunk)
        np.testing.assert_allclose(obs[:, layout["true_lin_vel"]], v_trunk, rtol=1e-6, atol=1e-6)
        np.testing.assert_allclose(obs[:, layout["true_ang_vel"]], s.w_trunk, rtol=1e-6, atol=1e-6)
        drawn = model_factors(privileged.model, privileged.sim.models)  # the randomization's draws, per robot
        np.testing.assert_allclose(obs[:, layout["model_params"]], drawn, rtol=1e-6)
        assert not np.allclose(drawn[:, 0], 1.0)  # friction was drawn
        np.testing.assert_allclose(obs[:, layout["ground_sagittal"]], 0.0)  # flat ground
    finally:
        plain.close()
        privileged.close()


def test_the_push_block_is_the_force_of_the_last_step_in_the_heading_frame():
    task = _task("privileged", domain_randomization=PUSHED)
    try:
        cols, seen = task.obs_layout["push_force"], []
        for _ in range(20):
            obs = task.step(np.zeros((3, task.action_dim)))[0]
            acting = task.pushes.acting.copy()
            force = obs[:, cols]
            assert np.allclose(force[~acting], 0.0)
            seen.append(np.linalg.norm(force[acting], axis=1))
            world = task.pushes.force[acting]
            yaw = task.state.yaw[acting]
            expected_x = np.cos(yaw) * world[:, 0] + np.sin(yaw) * world[:, 1]
            np.testing.assert_allclose(force[acting, 0], expected_x, rtol=1e-5, atol=1e-3)
        pushed = np.concatenate(seen)
        assert len(pushed) > 0 and np.allclose(pushed, 100.0, rtol=1e-5)  # 100 N, horizontal
    finally:
        task.close()


def test_the_ground_samples_read_the_slope_by_hand():
    task = _task("privileged", terrain={"kind": "slope", "slope_deg": [8.0, 8.0], "slope_direction": 0.5})
    try:
        layout, obs, s = task.obs_layout, task.observation(), task.state
        theta, phi = math.radians(8.0), 0.5
        a = 0.2  # the built-in robot's reach
        # the plane rises at tan θ along φ: ahead of a trunk heading ψ it is a·tanθ·cos(φ − ψ) higher
        ahead = a * math.tan(theta) * np.cos(phi - s.yaw)
        left = a * math.tan(theta) * np.cos(phi - s.yaw - math.pi / 2)
        np.testing.assert_allclose(obs[:, layout["ground_sagittal"]], np.stack([ahead, -ahead], 1), atol=1e-6)
        np.testing.assert_allclose(obs[:, layout["ground_lateral"]], np.stack([left, -left], 1), atol=1e-6)
    finally:
        task.close()


def test_model_factors_read_what_the_randomization_changed():
    task = _task("actor")
    try:
        base = task.model
        m = perturbed_model(base, friction_scale=0.5, trunk_mass_scale=1.2, kp_scale=0.8, motor_strength=0.9,
                            trunk_com_offset=np.array([0.01, -0.02, 0.0]), contact_timeconst=0.01)
        np.testing.assert_allclose(model_factors(base, [base, m]),  # the scene's time constant is 0.02 s
                                   [[1, 1, 1, 1, 0, 0, 0, 1], [0.5, 1.2, 0.8, 0.9, 0.01, -0.02, 0.0, 0.5]], atol=1e-12)
    finally:
        task.close()


def test_the_mirror_knows_every_critic_block_and_is_an_involution():
    task = _task("privileged")
    try:
        index, sign, a_index, a_sign = mirror_maps(task.obs_layout, task.robot.facts.mirror.signs)
        x = np.random.default_rng(1).normal(size=task.obs_dim)
        np.testing.assert_allclose((x[index] * sign)[index] * sign, x)
        lateral = task.obs_layout["ground_lateral"]
        assert index[lateral].tolist() == [lateral.start + 1, lateral.start]  # left ↔ right
        offset_y = task.obs_layout["model_params"].start + 5
        assert sign[offset_y] == -1.0 and sign[task.obs_layout["true_lin_vel"].start + 1] == -1.0
    finally:
        task.close()


def test_an_evaluation_sees_what_the_actor_sees_and_a_bad_choice_is_one_line():
    assert evaluation_config({"critic_observation": "privileged"}, 1, 1, 0, 10).critic_observation == "actor"
    with pytest.raises(ValueError, match="critic_observation must be one of"):
        default_config(BUILTIN_ROBOT, critic_observation="oracle")


def test_a_restored_task_observes_the_same_privileged_blocks():
    extra = {"domain_randomization": {**PUSHED, "observation_delay_steps": [0, 2]}}
    first, second = _task("privileged", **extra), None
    try:
        for _ in range(10):  # into a push
            first.step(np.zeros((3, first.action_dim)))
        assert first.pushes.acting.any()  # saved while a push acts
        saved = first.state_dict()
        later = [first.step(np.full((3, first.action_dim), 0.1))[0] for _ in range(4)]
        second = OmniWalkTask(default_config(BUILTIN_ROBOT, num_envs=3, nthread=1, reference_dataset=None, seed=4,
                                             critic_observation="privileged", **extra))
        second.load_state_dict(saved)  # a resumed run: the same config, its state restored mid-push
        again = [second.step(np.full((3, second.action_dim), 0.1))[0] for _ in range(4)]
        for a, b in zip(later, again, strict=True):
            np.testing.assert_array_equal(a, b)
    finally:
        first.close()
        if second is not None:
            second.close()
