"""The reward table: every term by hand through its table row, the defaults derived from it, the sum's weights."""

import math
from types import SimpleNamespace

import numpy as np
import pytest

from biped.core.robots import BUILTIN_ROBOT, get_robot
from biped.task.config import default_config
from biped.task.rewards import REWARDS, RewardInputs, RewardKernels, default_reward_scales, reward_velocity_tracking

K = RewardKernels(velocity_delta=1.0, velocity_sigma_min=0.01, orientation=0.02, action=1.0, torque=0.2,
                  foot_height=0.0025, footstep=0.05, forward=0.25, zmp_margin=0.01, landing=0.0025)


def _inputs(**changes):
    """One robot standing upright at the origin, everything zero, then ``changes`` (state fields as ``state_*``)."""
    state = dict(
        v_heading=np.zeros((1, 2)), wz=np.zeros(1), command=np.zeros((1, 3)),
        quat_wxyz=np.array([[1.0, 0.0, 0.0, 0.0]]), yaw_ref=np.zeros(1),
        foot_height_target=np.zeros((1, 2)), stance=np.ones((1, 2), dtype=bool),
        footsteps=np.array([[[0.0, 0.1, 0.0], [0.0, -0.1, 0.0], [0.0, 0.1, 0.0]]]),
        footstep_sides=np.array([[0, 1, 0]]),  # the right foot swings: it lands next
        p_world_trunk=np.zeros((1, 3)), footstep_path=np.zeros((1, 3, 2)),
    )
    state.update({k.removeprefix("state_"): v for k, v in changes.items() if k.startswith("state_")})
    fields = dict(actions=np.zeros((1, 10)), last_action=np.zeros((1, 10)), torque=np.zeros((1, 10)),
                  last_torque=np.zeros((1, 10)), peak_torque=np.full(10, 10.0),
                  contact=np.ones((1, 2), dtype=bool),
                  sole_pos=np.array([[[0.0, 0.1, 0.0], [0.0, -0.1, 0.0]]]), sole_height=np.zeros((1, 2)),
                  terminated=np.zeros(1, dtype=bool), zmp_margin=np.array([0.01]),
                  touchdown=np.array([[False, True]]))  # the right foot lands, on its footstep
    fields.update({k: v for k, v in changes.items() if not k.startswith("state_")})
    return RewardInputs(state=SimpleNamespace(**state), **fields)


#: term -> (inputs, the value computed by hand)
CASES = {
    # err = 0.1² + 0.1² + 0.1², σ = max(1.0 · 0.5², 0.01)
    "velocity_tracking": (_inputs(state_v_heading=np.array([[0.4, 0.1]]), state_wz=np.array([0.1]),
                                  state_command=np.array([[0.5, 0.0, 0.0]])), math.exp(-0.03 / 0.25)),
    # a 0.1 rad roll: 1 - <q, q̂>² = sin²(0.05)
    "orientation": (_inputs(state_quat_wxyz=np.array([[math.cos(0.05), math.sin(0.05), 0.0, 0.0]])),
                    math.exp(-math.sin(0.05) ** 2 / 0.02)),
    "action_smoothness": (_inputs(actions=np.full((1, 10), 0.1)), math.exp(-0.1 / 1.0)),
    # each joint's torque changed by a tenth of its peak: Σ 0.1² = 0.1
    "torque_smoothness": (_inputs(torque=np.full((1, 10), 1.0)), math.exp(-0.1 / 0.2)),
    "alive": (_inputs(terminated=np.array([True])), -1.0),
    "foot_height": (_inputs(state_foot_height_target=np.array([[0.02, 0.0]])), math.exp(-0.0004 / 0.0025)),
    # the swinging right foot aims at the next footstep, 0.1 m ahead of it; the left stays on its own
    "footstep": (_inputs(state_footsteps=np.array([[[0.0, 0.1, 0.0], [0.1, -0.1, 0.0], [0.0, 0.1, 0.0]]])),
                 math.exp(-0.01 / 0.05)),
    "forward_progress": (_inputs(state_footstep_path=np.array([[[0.0, 0.0], [0.3, 0.4], [0.0, 0.0]]])),
                         math.exp(-0.25 / 0.25)),
    "contact_phase": (_inputs(contact=np.array([[True, False]])), 0.5),
    # 4 mm inside: 0.4 of the 1 cm that earns it all
    "zmp_margin": (_inputs(zmp_margin=np.array([0.004])), 0.4),
    # the right foot lands 3 cm ahead and 4 cm outside its footstep: 5 cm off, e^(-0.0025 / 0.0025)
    "landing": (_inputs(touchdown=np.array([[False, True]]),
                        sole_pos=np.array([[[0.0, 0.1, 0.0], [0.03, -0.14, 0.0]]])), math.exp(-1.0)),
}


def test_foot_height_reads_the_height_above_the_ground_not_world_z():
    # two metres up a 5° slope: the soles are 17.5 cm above z = 0 but 2 cm above the ground, as targeted
    on_slope = _inputs(state_foot_height_target=np.array([[0.02, 0.02]]),
                       sole_pos=np.array([[[2.0, 0.1, 0.195], [2.0, -0.1, 0.195]]]), sole_height=np.full((1, 2), 0.02))
    assert REWARDS["foot_height"].compute(on_slope, K)[0] == pytest.approx(1.0)


def test_every_term_has_a_case():
    assert set(CASES) == set(REWARDS)


@pytest.mark.parametrize("name", sorted(REWARDS))
def test_term_by_hand(name):
    inputs, expected = CASES[name]
    assert REWARDS[name].compute(inputs, K)[0] == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize("name", sorted(set(REWARDS) - {"alive"}))
def test_kernel_terms_are_one_when_perfect(name):
    assert REWARDS[name].compute(_inputs(), K)[0] == pytest.approx(1.0)


def test_alive_is_zero_without_a_fall():
    assert REWARDS["alive"].compute(_inputs(), K)[0] == 0.0


def test_scales_and_term_list_come_from_the_table():
    scales = default_config(BUILTIN_ROBOT).reward_scales
    assert scales == default_reward_scales() == {n: t.scale for n, t in REWARDS.items() if t.scale is not None}
    with pytest.raises(ValueError, match="unknown term"):
        default_config(BUILTIN_ROBOT, reward_scales={"not_a_term": 1.0})


def test_standing_earns_little_velocity_reward():
    # the standing-still trap: with a 0.5 m/s command, standing must earn almost nothing
    r = reward_velocity_tracking(np.zeros((1, 2)), np.zeros(1), np.array([[0.5, 0.0, 0.0]]), 0.2, 0.01)
    assert r[0] < 0.01


def test_the_zmp_margin_term_by_hand_and_off_by_default():
    from biped.task.rewards import reward_zmp_margin

    np.testing.assert_allclose(reward_zmp_margin(np.array([0.005, 0.02, -0.004, -0.5, np.nan]), 0.01),
                               [0.5, 1.0, -0.4, -1.0, 0.0])
    assert "zmp_margin" not in default_reward_scales() and REWARDS["zmp_margin"].scale is None
    cfg = default_config(BUILTIN_ROBOT, reward_scales={"zmp_margin": 2.0})
    assert cfg.reward_scales["zmp_margin"] == 2.0 and cfg.reward_scales["alive"] == REWARDS["alive"].scale
    kid = default_config("kid_biped")
    assert kid.kernels.zmp_margin == pytest.approx(0.01 * get_robot("kid_biped").dims.length_scale)


def test_the_task_pays_the_zmp_margin_it_reads_when_the_term_is_on():
    from biped.task.walking import OmniWalkTask

    task = OmniWalkTask(default_config(BUILTIN_ROBOT, num_envs=2, nthread=1, reference_dataset=None,
                                       reward_scales={"zmp_margin": 1.0}))
    plain = OmniWalkTask(default_config(BUILTIN_ROBOT, num_envs=2, nthread=1, reference_dataset=None))
    try:
        task.reset(), plain.reset()
        for _ in range(5):
            _, reward, _, _, info = task.step(np.zeros((2, task.action_dim)))
            _, reward_plain, _, _, info_plain = plain.step(np.zeros((2, plain.action_dim)))
        term = info["reward_terms"]["zmp_margin"]
        assert "zmp_margin" not in info_plain["reward_terms"]
        assert np.all(term > 0.0) and np.all(term <= 1.0)  # standing: the ZMP inside the soles' hull
        np.testing.assert_allclose(reward, reward_plain + term)  # the same robots, one more term
    finally:
        task.close()
        plain.close()


def test_landing_pays_each_touchdown_once_at_its_own_target():
    from biped.task.rewards import reward_landing

    feet = np.array([[[0.0, 0.1], [0.0, -0.1]]] * 3)
    targets = np.array([[[0.0, 0.1], [0.05, -0.1]]] * 3)
    touchdown = np.array([[False, False], [True, False], [True, True]])
    np.testing.assert_allclose(reward_landing(touchdown, feet, targets, 0.0025),
                               [0.0, 1.0, 1.0 + math.exp(-1.0)])
    assert "landing" not in default_reward_scales() and REWARDS["landing"].scale is None
    kid = default_config("kid_biped")
    assert kid.kernels.landing == pytest.approx(0.0025 * get_robot("kid_biped").dims.length_scale ** 2)


def test_the_task_finds_touchdowns_from_the_contacts_of_consecutive_steps():
    from biped.task.walking import OmniWalkTask

    task = OmniWalkTask(default_config(BUILTIN_ROBOT, num_envs=2, nthread=1, reference_dataset=None,
                                       reward_scales={"landing": 1.0}))
    try:
        task.reset(initial_states=task.stand_initial_states(2))
        zero = np.zeros((2, task.action_dim))
        landed = np.zeros(2)
        for _ in range(10):  # a stand starts a few millimetres up: each sole lands once, then stays down
            _, _, _, _, info = task.step(zero)
            landed += info["reward_terms"]["landing"] > 0.0
        for _ in range(3):
            _, _, _, _, info = task.step(zero)
            assert np.all(info["contact"]) and np.all(info["reward_terms"]["landing"] == 0.0)
        assert np.all(landed >= 1)
        task._last_contact[1, 0] = False  # robot 1's left sole was in the air a step ago: it lands now
        _, _, _, _, info = task.step(zero)
        term = info["reward_terms"]["landing"]
        assert term[0] == 0.0 and 0.0 < term[1] <= 1.0
        saved = task.state_dict()
        assert np.all(saved["_last_contact"])
        del saved["_last_contact"]  # a checkpoint from before the term: it loads, nothing counted as landed
        task.load_state_dict(saved)
    finally:
        task.close()
