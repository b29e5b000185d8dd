"""The legs' mirror read from the model: signs by hand, asymmetries named, and the task's mirror exact with them."""

from __future__ import annotations

import numpy as np
import pytest

from biped.core.robot_config import load_robot
from biped.core.robot_model import check_robot_model
from biped.core.robots import get_robot
from biped.task.config import default_config
from biped.task.starts import InitialStates
from biped.task.symmetry import mirror_maps, swap_halves
from biped.task.walking import OmniWalkTask
from tests.core.legs_urdf import leg_urdf, legs_toml, write_legs


def _mirror(tmp_path, **urdf):
    return get_robot(write_legs(tmp_path, leg_urdf(**urdf), legs_toml())).facts.mirror


def test_the_shipped_robots_mirror_with_plain_swaps():
    for name in ("mou_biped", "kid_biped"):
        mirror = get_robot(name).facts.mirror
        assert mirror.asymmetry is None and set(mirror.signs) == {1.0}, name


def test_reflected_axes_give_plus_and_shared_axes_minus(tmp_path):
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    assert _mirror(tmp_path / "a").signs == (1.0,) * 6
    shared = _mirror(tmp_path / "b", same_axes=True)
    # hip_yaw, hip_roll, hip_pitch, knee, ankle_pitch, ankle_roll: R a_L = -a_R for the shared yaw and roll axes
    assert shared.signs == (-1.0, -1.0, 1.0, 1.0, 1.0, -1.0) and shared.asymmetry is None


@pytest.mark.parametrize(
    ("urdf", "change", "message"),
    [
        ({"right_mass": 0.5}, {}, "the knee_pitch joints move bodies of 0.3 and 0.5 kg"),
        ({}, {"R_HP_J = 0.3": "R_HP_J = 0.4"}, "the standing pose is not mirrored at the hip_pitch"),
        ({"same_axes": True}, {"[stand]": "[stand]\nL_HR_J = 0.05\nR_HR_J = 0.05"}, "not mirrored at the hip_roll"),
    ],
)
def test_what_breaks_the_mirror_is_named(tmp_path, urdf, change, message):
    toml = legs_toml()
    for old, new in change.items():
        toml = toml.replace(old, new, 1)
    mirror = check_robot_model(load_robot(write_legs(tmp_path, leg_urdf(**urdf), toml))).mirror
    assert mirror.asymmetry is not None and message in mirror.asymmetry


def test_equal_roll_angles_mirror_when_the_axes_are_reflected(tmp_path):
    toml = legs_toml().replace("[stand]", "[stand]\nL_HR_J = 0.05\nR_HR_J = 0.05")
    assert check_robot_model(load_robot(write_legs(tmp_path, leg_urdf(), toml))).mirror.asymmetry is None


def test_an_asymmetric_robot_has_no_mirror_and_says_why(tmp_path):
    from biped.task.vec_env import TaskEnv

    path = write_legs(tmp_path, leg_urdf(right_mass=0.5), legs_toml())
    env = TaskEnv(OmniWalkTask(default_config(robot=str(path), num_envs=1, nthread=1, reference_dataset=None)))
    try:
        assert env.mirror is None and "is not mirror-symmetric: the knee_pitch joints" in env.mirror_refusal
    finally:
        env.task.close()


def test_the_observation_of_the_mirrored_state_is_the_mirrored_observation_with_shared_axes(tmp_path):
    path = write_legs(tmp_path, leg_urdf(same_axes=True), legs_toml())
    task = OmniWalkTask(default_config(robot=str(path), num_envs=2, nthread=1, reference_dataset=None))
    signs = np.tile(task.robot.facts.mirror.signs, 2)
    n = task.action_dim
    rng = np.random.default_rng(4)
    qpos = np.zeros(task.sim.nq)
    qpos[:3] = [0.3, 0.2, task.robot.dims.stand_trunk_height]
    quat = rng.normal(size=4) * [1.0, 0.05, 0.05, 0.5] + [3.0, 0.0, 0.0, 0.0]
    qpos[3:7] = quat / np.linalg.norm(quat)
    qpos[7:] = task.spec.nominal_q() + rng.uniform(-0.1, 0.1, n)
    qvel = rng.uniform(-0.5, 0.5, task.sim.nv)
    command, q_target = np.array([0.3, 0.2, -0.4]), qpos[7:] + rng.uniform(-0.05, 0.05, n)
    # the state reflected through the x-z plane, by hand: each joint takes its twin's value times its sign
    m_qpos, m_qvel = qpos.copy(), qvel.copy()
    m_qpos[1], m_qvel[1] = -qpos[1], -qvel[1]
    m_qpos[3:7] = qpos[3:7] * [1.0, -1.0, 1.0, -1.0]
    m_qvel[3:6] = qvel[3:6] * [-1.0, 1.0, -1.0]
    m_qpos[7:], m_qvel[6:] = qpos[7:][swap_halves(n)] * signs, qvel[6:][swap_halves(n)] * signs
    init = InitialStates(qpos=np.stack([qpos, m_qpos]), qvel=np.stack([qvel, m_qvel]),
                         command=np.stack([command, command * [1.0, -1.0, -1.0]]),
                         gait_time=np.array([7.0, 7.0 + task.cfg.gait.half_steps]),
                         q_target=np.stack([q_target, q_target[swap_halves(n)] * signs]), lift_to_floor=False)
    try:
        obs = task.reset(initial_states=init)
        index, sign, a_index, a_sign = mirror_maps(task.obs_layout, task.robot.facts.mirror.signs)
        np.testing.assert_allclose(obs[1], obs[0][index] * sign, atol=2e-6)
        np.testing.assert_array_equal(a_sign, signs)
        p_index, p_sign, _, _ = mirror_maps(task.obs_layout, [1.0] * (n // 2))
        assert not np.allclose(obs[1], obs[0][p_index] * p_sign, atol=1e-3)  # the signs matter here
    finally:
        task.close()
