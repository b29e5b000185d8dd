"""The walking task: observation layout, reward terms by hand, terminations, resets, determinism."""

import math

import numpy as np
import pytest

from biped.core.frames import path_displacement
from biped.core.gait import GaitConfig
from biped.core.robots import BUILTIN_ROBOT
from biped.model.mou_biped import HIP_LATERAL, SOLE_FORWARD, stand_trunk_height
from biped.task.config import config_from_dict, default_config
from biped.task.path import footstep_targets
from biped.task.starts import InitialStates
from biped.task.walking import OmniWalkTask


@pytest.fixture(scope="module")
def task():
    t = OmniWalkTask(default_config(BUILTIN_ROBOT, num_envs=4, nthread=1))
    yield t
    t.close()


def _stand_states(task, n, command=(0.0, 0.0, 0.0), yaw=0.0, xy=(0.0, 0.0)):
    qpos = np.zeros((n, 17))
    qpos[:, :2] = xy
    qpos[:, 2] = stand_trunk_height(task.spec)
    qpos[:, 3], qpos[:, 6] = math.cos(yaw / 2), math.sin(yaw / 2)
    qpos[:, 7:] = task.spec.nominal_q()
    return InitialStates(qpos=qpos, qvel=np.zeros((n, 16)), command=np.tile(command, (n, 1)),
                         gait_time=np.zeros(n))


# -------------------------------------------------------------------------------- observation


def test_observation_layout_and_size(task):
    layout = task.obs_layout
    sizes = {name: s.stop - s.start for name, s in layout.items()}
    paper_state = ["trunk_rpy", "trunk_lin_vel", "trunk_ang_vel", "trunk_target_pos", "joint_pos", "joint_vel",
                   "command", "footsteps"]
    assert list(layout)[:8] == paper_state
    assert sum(sizes[n] for n in paper_state) == 41  # the paper's 41-D state
    assert sizes["phase"] == 2 and sizes["foot_height_targets"] == 2 and sizes["joint_targets"] == 10
    assert task.obs_dim == sum(sizes.values()) == layout["joint_targets"].stop
    small = OmniWalkTask(default_config(BUILTIN_ROBOT, num_envs=1, nthread=1, include_joint_targets=False))
    assert small.obs_dim == task.obs_dim - 10  # derived, not declared
    small.close()


def test_observation_values_on_a_crafted_state(task):
    yaw = 0.7
    obs = task.reset(initial_states=_stand_states(task, 4, command=(0.3, -0.1, 0.2), yaw=yaw, xy=(1.0, 2.0)))
    L = task.obs_layout
    o = obs[0]
    np.testing.assert_allclose(o[L["trunk_rpy"]], [0.0, 0.0, 0.0], atol=1e-6)  # yaw relative to the reference
    np.testing.assert_allclose(o[L["command"]], [0.3, -0.1, 0.2], atol=1e-6)
    np.testing.assert_allclose(o[L["phase"]], [0.0, 1.0], atol=1e-6)
    np.testing.assert_allclose(o[L["joint_pos"]], 0.0, atol=1e-6)
    np.testing.assert_allclose(o[L["trunk_target_pos"]], 0.0, atol=1e-6)
    # next footstep: the right foot, half a period ahead on the commanded arc, in the pelvis frame
    tau = GaitConfig().half_steps * GaitConfig().dt
    dp, dyaw = path_displacement(np.array([[0.3, -0.1, 0.2]]), np.array([tau]))
    c, s = math.cos(dyaw[0]), math.sin(dyaw[0])
    expected = dp[0] + np.array([c * SOLE_FORWARD + s * HIP_LATERAL, s * SOLE_FORWARD - c * HIP_LATERAL])
    steps = o[L["footsteps"]].reshape(2, 3)
    np.testing.assert_allclose(steps[0, :2], expected, atol=1e-5)
    assert steps[0, 2] == pytest.approx(dyaw[0], abs=1e-6)


def test_path_displacement_arc_by_hand():
    # quarter circle: v = 1 m/s, w = pi/2 rad/s for 1 s -> radius 2/pi, end at (2/pi, 2/pi)
    dp, dyaw = path_displacement(np.array([[1.0, 0.0, math.pi / 2]]), np.array([1.0]))
    np.testing.assert_allclose(dp[0], [2 / math.pi, 2 / math.pi], atol=1e-12)
    assert dyaw[0] == pytest.approx(math.pi / 2)
    dp, _ = path_displacement(np.array([[0.5, -0.2, 0.0]]), np.array([2.0]))  # straight line, no special case
    np.testing.assert_allclose(dp[0], [1.0, -0.4], atol=1e-12)


def test_footstep_sides_alternate():
    gait = GaitConfig()
    t = np.array([0.0, 14.0, 15.0, 29.0])
    targets, sides, _ = footstep_targets(np.zeros((4, 2)), np.zeros(4), np.zeros((4, 3)), t, gait,
                                         (SOLE_FORWARD, HIP_LATERAL))
    assert sides[:, 1].tolist() == [1, 1, 0, 0]  # right lands at the end of the first half
    assert np.all(sides[:, 0] != sides[:, 1]) and np.all(sides[:, 2] == sides[:, 0])
    np.testing.assert_allclose(targets[0, 1, :2], [SOLE_FORWARD, -HIP_LATERAL])  # standing still


# ------------------------------------------------------------------------------- reward terms


def test_step_reports_every_term_and_the_scaled_sum(task):
    task.reset(initial_states=_stand_states(task, 4))
    obs, reward, term, trunc, info = task.step(np.zeros((4, 10)))
    assert set(info["reward_terms"]) == set(task.cfg.reward_scales)
    expected = sum(task.cfg.reward_scales[n] * v for n, v in info["reward_terms"].items())
    np.testing.assert_allclose(reward, expected, rtol=1e-6)


# ------------------------------------------------------------------------- terminations, resets


def test_truncation_is_not_termination():
    t = OmniWalkTask(default_config(BUILTIN_ROBOT, num_envs=2, nthread=1, episode_steps=5))
    t.reset(initial_states=_stand_states(t, 2))
    for k in range(5):
        _, _, term, trunc, info = t.step(np.zeros((2, 10)))
        if k < 4:
            assert not trunc.any() and not term.any()
    assert trunc.all() and not term.any() and info["time_outs"].all()
    assert info["reward_terms"]["alive"].tolist() == [0.0, 0.0]
    t.close()


def test_fall_terminates(task):
    init = _stand_states(task, 4)
    init.qpos[1, 2] = 0.3  # trunk far below the height limit, legs through the floor is fine: no lift
    init.lift_to_floor = False
    task.reset(initial_states=init)
    _, reward, term, trunc, info = task.step(np.zeros((4, 10)))
    assert term.tolist() == [False, True, False, False] and not trunc.any()
    assert info["reward_terms"]["alive"][1] == -1.0
    assert task.episode_step[1] == 0  # reset in the same step


def test_reset_reproduces_given_state_exactly(task):
    rng = np.random.default_rng(3)
    init = _stand_states(task, 4)
    init.qpos[:, 7:] += rng.uniform(-0.05, 0.05, size=(4, 10))
    init.qvel[:] = rng.normal(size=(4, 16)) * 0.1
    init.lift_to_floor = False
    task.reset(initial_states=init)
    np.testing.assert_array_equal(task.sim.qpos, init.qpos)
    np.testing.assert_array_equal(task.sim.qvel, init.qvel)


def test_lift_to_floor_puts_lowest_sole_on_floor(task):
    init = _stand_states(task, 4)
    init.qpos[:, 2] -= 0.04  # 4 cm inside the floor: a reset must not start a sole inside it
    task.reset(initial_states=init)
    np.testing.assert_allclose(task.sim.qpos[:, 2], stand_trunk_height(task.spec), atol=1e-9)


def _rollout(seed, n, actions, nthread=1):
    t = OmniWalkTask(default_config(BUILTIN_ROBOT, num_envs=n, nthread=nthread, seed=seed))
    obs = [t.reset()]
    for a in actions:
        obs.append(t.step(a[:n])[0])
    qpos = t.sim.qpos.copy()
    t.close()
    return np.array(obs), qpos


def test_same_seed_same_trajectory():
    actions = np.random.default_rng(0).uniform(-0.5, 0.5, size=(30, 3, 10))
    a, qa = _rollout(7, 3, actions)
    b, qb = _rollout(7, 3, actions, nthread=2)
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(qa, qb)
    c, _ = _rollout(8, 3, actions)
    assert not np.array_equal(a, c)


def test_batched_equals_one_by_one():
    rng = np.random.default_rng(1)
    actions = rng.uniform(-0.5, 0.5, size=(25, 3, 10))
    batched = OmniWalkTask(default_config(BUILTIN_ROBOT, num_envs=3, nthread=2, episode_steps=1000))
    init = batched.default_initial_states(3)
    batched.reset(initial_states=init)
    for a in actions:
        batched.step(a)
    for i in range(3):
        single = OmniWalkTask(default_config(BUILTIN_ROBOT, num_envs=1, nthread=1, episode_steps=1000))
        one = InitialStates(qpos=init.qpos[i:i + 1], qvel=init.qvel[i:i + 1], command=init.command[i:i + 1],
                            gait_time=init.gait_time[i:i + 1])
        single.reset(initial_states=one)
        for a in actions:
            single.step(a[i:i + 1])
        np.testing.assert_array_equal(single.sim.qpos[0], batched.sim.qpos[i])
        single.close()
    batched.close()


def _grouped_rollout(background, steps=120, n=6, groups=(slice(0, 2), slice(2, 6))):
    """Steps of a task in two groups (the runner's pipeline order): obs, rewards, physics, draws."""
    cfg = config_from_dict({"num_envs": n, "nthread": 2, "seed": 5, "episode_steps": 40, "reference_dataset": None,
                            "command_resample_steps": 25, "domain_randomization": {"enabled": True}})
    task = OmniWalkTask(cfg)
    rng = np.random.default_rng(0)
    out = []
    for _ in range(steps):
        actions = rng.uniform(-1.0, 1.0, size=(n, 10))
        for rows in groups:
            task.step_async(actions[rows], rows, background=background)
        for rows in groups:
            obs, reward, terminated, truncated, info = task.step_wait(rows)
            out += [obs, reward, terminated, truncated, info["final_obs"]]
        out += [task.sim.state.copy(), task.command.copy()]
    task.close()
    return out


def test_groups_stepped_in_the_background_equal_the_same_groups_stepped_in_turn():
    background, serial = _grouped_rollout(True), _grouped_rollout(False)
    assert sum(np.count_nonzero(a) for a in background[3::12]) > 0  # episodes ended (resets drew) on the way
    for a, b in zip(background, serial, strict=True):
        np.testing.assert_array_equal(a, b)


def test_one_group_of_all_robots_is_the_plain_step():
    cfg = default_config(BUILTIN_ROBOT, num_envs=3, nthread=1, reference_dataset=None)
    plain, grouped = OmniWalkTask(cfg), OmniWalkTask(cfg)
    actions = np.random.default_rng(2).uniform(-1.0, 1.0, size=(60, 3, 10))
    for a in actions:
        expected = plain.step(a)
        grouped.step_async(a, slice(0, 3))
        got = grouped.step_wait(slice(0, 3))
        for x, y in zip(expected[:4], got[:4], strict=True):
            np.testing.assert_array_equal(x, y)
    np.testing.assert_array_equal(plain.sim.state, grouped.sim.state)
    with pytest.raises(RuntimeError, match="were not started"):
        grouped.step_wait(slice(0, 3))
    grouped.step_async(actions[0], slice(0, 3))
    with pytest.raises(RuntimeError, match="already stepping"):
        grouped.sim.step_async(np.zeros((3, 10)), slice(0, 3))
    grouped.step_wait(slice(0, 3))
    plain.close()
    grouped.close()


def test_action_delay_sends_the_previous_targets():
    t = OmniWalkTask(config_from_dict({"num_envs": 8, "nthread": 1, "reference_dataset": None,
                                       "domain_randomization": {"enabled": True, "action_delay_steps": [0, 1]}}))
    delayed = t._delay == 1
    assert delayed.any() and (~delayed).any()
    sent = []
    original = t.sim.step

    def record(ctrl, rows=slice(None), force=None):
        sent.append(np.array(ctrl))
        return original(ctrl, rows, force)

    t.sim.step = record
    targets = []
    for k in range(3):
        t.step(np.full((8, 10), 0.5 * (-1) ** k))
        targets.append(t.q_target.copy())
    for k in (1, 2):
        np.testing.assert_array_equal(sent[k][delayed], targets[k - 1][delayed])
        np.testing.assert_array_equal(sent[k][~delayed], targets[k][~delayed])
    t.close()


# ----------------------------------------------------------------------------------- bad input


def test_non_finite_action_names_env(task):
    task.reset()
    actions = np.zeros((4, 10))
    actions[2, 3] = np.nan
    with pytest.raises(ValueError, match="env index 2"):
        task.step(actions)
    actions[2, 3] = np.inf
    with pytest.raises(ValueError, match="env index 2"):
        task.step(actions)
    with pytest.raises(ValueError, match="shape"):
        task.step(np.zeros((3, 10)))


def test_out_of_range_actions_are_clipped(task):
    init = _stand_states(task, 4)
    task.reset(initial_states=init)
    task.step(np.full((4, 10), 5.0))
    after_big = task.q_target.copy()
    task.reset(initial_states=init)
    task.step(np.full((4, 10), 1.0))
    np.testing.assert_array_equal(task.q_target, after_big)
    assert np.all(task.q_target <= task.spec.array("upper"))


def test_injected_divergence_terminates_only_that_env(task):
    init = _stand_states(task, 4)
    init.qvel[2, 6:] = 1e12
    init.lift_to_floor = False
    task.reset(initial_states=init)
    obs, reward, term, trunc, info = task.step(np.zeros((4, 10)))
    assert info["diverged"].tolist() == [False, False, True, False]
    assert term.tolist() == [False, False, True, False]
    assert np.all(np.isfinite(obs)) and np.all(np.isfinite(reward))
    obs, reward, term, trunc, info = task.step(np.zeros((4, 10)))  # the others go on, the reset one too
    assert not info["diverged"].any() and not term.any()


def test_config_errors_name_the_key():
    with pytest.raises(ValueError, match="unknown key 'num_env'"):
        config_from_dict({"num_env": 3})
    with pytest.raises(ValueError, match="task.kernels: unknown key 'sigma'"):
        config_from_dict({"kernels": {"sigma": 1.0}})
    with pytest.raises(ValueError, match="unknown term"):
        config_from_dict({"reward_scales": {"speed": 1.0}})
    cfg = config_from_dict({"num_envs": 3, "gait": {"swing_height": 0.05}, "command_low": [-0.1, -0.1, -0.1]})
    assert cfg.num_envs == 3 and cfg.gait.swing_height == 0.05 and cfg.command_low == (-0.1, -0.1, -0.1)


def test_physics_dt_sets_timestep_and_derives_substeps():
    t = OmniWalkTask(default_config(BUILTIN_ROBOT, num_envs=1, nthread=1))
    assert t.sim.dt == pytest.approx(0.004) and t.sim.substeps == 5  # the default 250 Hz, 50 Hz policy
    t.close()
    t = OmniWalkTask(default_config(BUILTIN_ROBOT, num_envs=1, nthread=1, physics_dt=None))
    assert t.sim.dt == pytest.approx(0.002) and t.sim.substeps == 10  # the model file's 500 Hz
    t.step(np.zeros((1, 10)))
    assert t.sim.state[0, 0] == pytest.approx(0.02)  # one policy step is 20 ms of physics either way
    t.close()
    with pytest.raises(ValueError, match="physics_dt 0.003 s does not divide"):
        OmniWalkTask(default_config(BUILTIN_ROBOT, num_envs=1, nthread=1, physics_dt=0.003))
    with pytest.raises(ValueError, match=r"physics_dt must be in \(0, 0.02\]"):
        default_config(BUILTIN_ROBOT, physics_dt=0.0)


def test_domain_randomization_off_by_default_and_applies_when_on():
    t = OmniWalkTask(default_config(BUILTIN_ROBOT, num_envs=2, nthread=1))
    assert t.sim.models[0] is t.sim.models[1]
    t.close()
    t = OmniWalkTask(config_from_dict({"num_envs": 2, "nthread": 1, "domain_randomization": {"enabled": True}}))
    m0, m1 = t.sim.models
    assert m0 is not m1 and m0.geom_friction[0, 0] != m1.geom_friction[0, 0]
    assert 0.5 <= m0.geom_friction[0, 0] <= 1.5  # the floor's friction is 1
    t.step(np.zeros((2, 10)))
    t.close()


@pytest.fixture(scope="module")
def tiny_dataset(tmp_path_factory):
    from reference.generate import generate_dataset

    folder = tmp_path_factory.mktemp("reference")
    generate_dataset(n_goals=3, seed=0, out_dir=folder, progress=False, robot=BUILTIN_ROBOT)
    return folder


def test_default_resets_draw_from_the_reference_dataset(tiny_dataset):
    t = OmniWalkTask(default_config(BUILTIN_ROBOT, num_envs=6, nthread=1, reference_dataset=str(tiny_dataset),
                                    dataset_reset_fraction=1.0))
    assert t.dataset is not None
    state = t.rng.bit_generator.state
    obs = t.reset()
    t.rng.bit_generator.state = state  # replay the same draws by hand: stand noise, the mask, the samples
    t.stand_initial_states(6)
    assert np.all(t.rng.uniform(size=6) < 1.0)
    traj, time_idx = t.dataset.sample(t.rng, 6)
    qpos, _ = t.dataset.state(traj, time_idx)
    np.testing.assert_allclose(t.sim.qpos[:, 7:], qpos[:, 7:])
    np.testing.assert_allclose(t.sim.qpos[:, :2], qpos[:, :2])
    np.testing.assert_allclose(t.command, t.dataset.command(traj, time_idx))
    np.testing.assert_allclose(t.gait_time, t.dataset.phase(traj, time_idx))
    assert np.all(np.isfinite(obs))
    t.close()


def test_auto_dataset_falls_back_to_standing():
    t = OmniWalkTask(default_config(BUILTIN_ROBOT, num_envs=2, nthread=1))  # conftest keeps the default folder empty
    assert t.dataset is None
    t.close()
    with pytest.raises(ValueError, match="reference.json|not found|No such"):
        OmniWalkTask(default_config(BUILTIN_ROBOT, num_envs=2, nthread=1, reference_dataset="/nonexistent/ref"))


def test_reference_path_stays_within_the_lag_limit():
    t = OmniWalkTask(default_config(BUILTIN_ROBOT, num_envs=2, nthread=1, episode_steps=1000, reference_dataset=None))
    t.reset(initial_states=_stand_states(t, 2, command=(0.5, 0.0, 0.3)))
    for _ in range(80):  # a robot that does not walk: the path would run 0.8 m ahead without the limit
        obs, *_ = t.step(np.zeros((2, 10)))
    lag = np.linalg.norm(t.p_world_ref - t.sim.qpos[:, :2], axis=1)
    assert np.all(lag <= t.cfg.max_path_lag + 1e-9) and np.all(lag > 0.4)
    np.testing.assert_allclose(np.linalg.norm(obs[:, t.obs_layout["trunk_target_pos"]][:, :2], axis=1), lag,
                               rtol=1e-5)  # the observation sees the clamped path
    t.close()
