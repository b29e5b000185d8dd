"""What the actor sees: presets, the velocity estimate's low-pass, noise, latency; pushes and terrain in the task."""

import numpy as np
import pytest

from biped.core.robots import BUILTIN_ROBOT
from biped.sim.randomization import DomainRandomizationConfig
from biped.task.config import config_from_dict, default_config
from biped.task.pushes import Pushes
from biped.task.sensing import Sensing
from biped.task.walking import OmniWalkTask


def _blocks(n, v):
    return {"trunk_lin_vel": np.tile(v, (n, 1)).astype(np.float64), "joint_pos": np.zeros((n, 10))}


def test_the_velocity_estimate_is_a_first_order_low_pass():
    dt, tau = 0.02, 0.05
    s = Sensing("measurable", tau, 0.0, DomainRandomizationConfig(), 2, dt, np.random.default_rng(0))
    s.blocks(_blocks(2, [1.0, 0.0, 0.0]), slice(None), reset=True)  # starts at the true velocity
    alpha = dt / (tau + dt)
    for k in range(1, 6):
        out = s.blocks(_blocks(2, [0.0, 0.5, 0.0]), slice(None), reset=False)
        expected = np.array([0.0, 0.5, 0.0]) + (np.array([1.0, 0.0, 0.0]) - [0.0, 0.5, 0.0]) * (1 - alpha) ** k
        np.testing.assert_allclose(out["trunk_lin_vel"], np.tile(expected, (2, 1)))


def test_the_estimates_noise_is_the_filtered_measurement_noise():
    dt, tau, sigma = 0.02, 0.05, 0.15
    s = Sensing("measurable", tau, sigma, DomainRandomizationConfig(), 4000, dt, np.random.default_rng(1))
    s.blocks(_blocks(4000, [0.0, 0.0, 0.0]), slice(None), reset=True)
    for _ in range(40):
        out = s.blocks(_blocks(4000, [0.0, 0.0, 0.0]), slice(None), reset=False)
    alpha = dt / (tau + dt)
    assert out["trunk_lin_vel"].std() == pytest.approx(sigma * np.sqrt(alpha / (2 - alpha)), rel=0.03)


def test_paper_preset_passes_blocks_through_and_noise_has_its_std():
    exact = Sensing("paper", 0.05, 0.15, DomainRandomizationConfig(), 3, 0.02, np.random.default_rng(0))
    out = exact.blocks(_blocks(3, [0.3, 0.0, 0.0]), slice(None), reset=False)
    np.testing.assert_array_equal(out["trunk_lin_vel"], np.tile([0.3, 0.0, 0.0], (3, 1)))
    dr = DomainRandomizationConfig.neutral(noise_joint_pos=0.02)
    noisy = Sensing("paper", 0.05, 0.0, dr, 5000, 0.02, np.random.default_rng(0))
    out = noisy.blocks(_blocks(5000, [0.3, 0.0, 0.0]), slice(None), reset=False)
    assert out["joint_pos"].std() == pytest.approx(0.02, rel=0.02)
    np.testing.assert_array_equal(out["trunk_lin_vel"][:, 0], 0.3)  # no noise configured there


def test_an_observation_delay_hands_out_the_observation_of_that_many_steps_ago():
    dr = DomainRandomizationConfig.neutral(observation_delay_steps=(2, 2))
    s = Sensing("paper", 0.05, 0.0, dr, 2, 0.02, np.random.default_rng(0))
    first = s.delayed(np.full((2, 3), 0.0, np.float32), slice(None), reset=True)
    np.testing.assert_array_equal(first, 0.0)
    got = [s.delayed(np.full((2, 3), float(k), np.float32), slice(None), reset=False)[0, 0] for k in range(1, 6)]
    assert got == [0.0, 0.0, 1.0, 2.0, 3.0]


def test_proprioceptive_preset_drops_the_estimated_blocks():
    paper = OmniWalkTask(default_config(BUILTIN_ROBOT, num_envs=1, nthread=1, reference_dataset=None))
    proprio = OmniWalkTask(default_config(BUILTIN_ROBOT, num_envs=1, nthread=1, reference_dataset=None,
                                          observation="proprioceptive"))
    assert "trunk_lin_vel" not in proprio.obs_layout and "trunk_target_pos" not in proprio.obs_layout
    assert proprio.obs_dim == paper.obs_dim - 6
    paper.close()
    proprio.close()
    with pytest.raises(ValueError, match="observation must be one of"):
        default_config(BUILTIN_ROBOT, observation="telepathy")


def test_pushes_last_their_duration_across_policy_steps():
    cfg = DomainRandomizationConfig.neutral(push_interval_steps=4, push_force=(100.0, 100.0), push_duration=0.03,
                                            push_direction=0.0, push_phase="switch")
    pushes = Pushes(cfg, 2, 5, 0.004)  # 0.03 s = 8 substeps: one full step and 3 substeps of the next
    rows = slice(None)
    pushes.schedule(np.array([3, 0]), rows, np.random.default_rng(0))  # robot 0 is due after its 4th step
    f1, f2, f3 = (pushes.forces(rows) for _ in range(3))
    assert np.count_nonzero(f1[0, :, 0]) == 5 and np.count_nonzero(f2[0, :, 0]) == 3 and not f3.any()
    assert not f1[1].any() and f1[0, 0, 0] == 100.0


def _push_steps(phase, interval=10, windows=40, seed=0):
    """The episode steps after which each push of one robot starts, over ``windows`` windows."""
    cfg = DomainRandomizationConfig.neutral(push_interval_steps=interval, push_force=(50.0, 50.0), push_phase=phase)
    pushes, rng, starts = Pushes(cfg, 1, 5, 0.004), np.random.default_rng(seed), []
    for step in range(interval * windows):  # as the task does: a step's forces, its physics, then the schedule
        pushes.forces(slice(None))
        pushes.schedule(np.array([step]), slice(None), rng)
        if pushes.remaining[0] == pushes.duration:
            starts.append(step)
    return np.array(starts), pushes


def test_switch_pushes_land_on_every_window_end_after_the_first():
    starts, pushes = _push_steps("switch")
    np.testing.assert_array_equal(starts, 10 * np.arange(1, 41) - 1)  # they start with steps 10, 20, ..., 400
    assert pushes.started[0] == 39  # the one due after the last step (the 400th) never acts


def test_random_pushes_land_once_in_every_window_after_the_first_at_any_phase():
    starts, pushes = _push_steps("random")
    windows = (starts + 1) // 10  # a push starts with step starts + 1, inside window (starts + 1) // 10
    np.testing.assert_array_equal(windows, np.arange(1, len(starts) + 1))  # one per window, none in the first
    assert len(starts) >= 39 and pushes.started[0] == np.sum(starts < 399)
    phases = (starts + 1) % 10
    assert len(set(phases.tolist())) >= 8  # every phase of the window, not only its end
    np.testing.assert_array_equal(starts, _push_steps("random")[0])  # seeded


def test_a_reset_starts_the_push_schedule_over():
    cfg = DomainRandomizationConfig.neutral(push_interval_steps=10, push_force=(50.0, 50.0), push_phase="switch")
    pushes = Pushes(cfg, 1, 5, 0.004)
    rng = np.random.default_rng(0)
    for step in range(25):
        pushes.schedule(np.array([step]), slice(None), rng)
        pushes.forces(slice(None))
    assert pushes.started[0] == 2  # after steps 9 and 19
    pushes.reset(np.array([0]))
    pushes.schedule(np.array([5]), slice(None), rng)
    assert pushes.remaining[0] == 0  # a new episode's first window has none
    pushes.schedule(np.array([9]), slice(None), rng)  # its end
    pushes.forces(slice(None))
    assert pushes.started[0] == 3


def test_task_on_terrain_measures_height_and_falls_above_the_ground():
    task = OmniWalkTask(config_from_dict({"num_envs": 2, "nthread": 1, "reference_dataset": None,
                                          "terrain": {"kind": "steps", "step_height": 0.02}}))
    init = task.stand_initial_states(2, np.random.default_rng(0))
    init.qpos[1, 0] = 1.0  # on a raised square
    task.reset(initial_states=init)
    assert task.state.ground_z[1] == pytest.approx(0.02) and task.state.ground_z[0] == 0.0
    np.testing.assert_allclose(task.state.trunk_height[1], task.state.trunk_height[0], atol=0.01)
    layout = task.obs_layout["trunk_target_pos"]
    obs = task.observation()
    np.testing.assert_allclose(obs[0, layout][2], obs[1, layout][2], atol=0.01)  # height above the ground
    task.close()


def test_checkpoint_round_trip_keeps_pushes_estimate_and_delays():
    cfg = config_from_dict({"num_envs": 3, "nthread": 1, "reference_dataset": None, "observation": "measurable",
                            "domain_randomization": {"enabled": True, "push_interval_steps": 5,
                                                     "observation_delay_steps": [0, 2]}})
    a, b = OmniWalkTask(cfg), OmniWalkTask(cfg)
    rng = np.random.default_rng(0)
    for _ in range(7):
        a.step(rng.uniform(-1, 1, (3, 10)))
    b.load_state_dict(a.state_dict())
    for _ in range(6):
        actions = rng.uniform(-1, 1, (3, 10))
        for x, y in zip(a.step(actions)[:4], b.step(actions)[:4], strict=True):
            np.testing.assert_array_equal(x, y)
    a.close()
    b.close()


def test_a_robot_on_terrain_keeps_its_randomized_model():
    """Terrain gives each robot its own model; a randomized one (here the only robot's) is that model."""
    task = OmniWalkTask(config_from_dict({"num_envs": 1, "nthread": 1, "reference_dataset": None,
                                          "terrain": {"kind": "slope"},
                                          "domain_randomization": {"enabled": True, "kp_scale": [1.2, 1.2]}}))
    try:
        assert task.sim.models[0].actuator_gainprm[0, 0] == pytest.approx(1.2 * task.model.actuator_gainprm[0, 0])
    finally:
        task.close()
