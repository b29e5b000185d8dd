"""Command windows, settled errors, speed gains and response times against hand-built traces."""

from types import SimpleNamespace

import numpy as np
import pytest

from biped.eval.tracking import command_windows, gain_thresholds, tracking_summary

PAPER_RANGE = ((-0.5, -0.5, -0.5), (0.5, 0.5, 0.5))


def test_windows_split_at_new_commands_and_resets():
    cmd = np.array([[0, 0, 0]] * 3 + [[1, 0, 0]] * 4 + [[1, 0, 0]] * 2 + [[2, 0, 0]], dtype=float)
    valid = np.ones(10, dtype=bool)
    valid[[0, 7]] = False  # sample 0 and 7 are reset states
    assert command_windows(cmd, valid) == [slice(1, 3), slice(3, 7), slice(8, 9), slice(9, 10)]


def _trace(commands, velocity_of, dt=0.02):
    """A trace of a robot facing +x whose heading-frame velocity is ``velocity_of(k, command)``."""
    cmd = np.repeat(np.asarray(commands, dtype=float), 150, axis=0)
    T = len(cmd)
    qpos = np.zeros((T, 17))
    qpos[:, 3] = 1.0
    qvel = np.zeros((T, 16))
    for k in range(T):
        v = velocity_of(k % 150, cmd[k])
        qvel[k, 0:2], qvel[k, 5] = v[:2], v[2]
    valid = np.ones(T, dtype=bool)
    valid[0] = False
    return SimpleNamespace(trace=SimpleNamespace(qpos=qpos, qvel=qvel, command=cmd, dt=dt), valid=valid)


def test_gains_settled_errors_and_response_by_hand():
    # walks at 80 % of vx after 10 samples (0.2 s) and tracks vy and ωz exactly
    def velocity(k, c):
        return np.array([0.8 * c[0], c[1], c[2]]) if k >= 10 else np.zeros(3)

    out = tracking_summary([_trace([[0.5, 0.0, 0.0], [-0.4, 0.0, 0.3], [0.2, -0.35, 0.0]], velocity)], PAPER_RANGE)
    assert out["speed_gain"]["forward"] == pytest.approx(0.8)
    assert out["speed_gain"]["backward"] == pytest.approx(0.8)
    assert out["speed_gain"]["turn_left"] == pytest.approx(1.0) and out["speed_gain"]["right"] == pytest.approx(1.0)
    assert np.isnan(out["speed_gain"]["left"]) and out["speed_gain_windows"]["left"] == 0
    # settled |vx err| per window: 0.1, 0.08, 0.04 (the 0.2 command is below the gain threshold but settles too)
    assert out["settled_vx_abs_err"] == pytest.approx((0.1 + 0.08 + 0.04) / 3)
    assert out["settled_vy_abs_err"] == pytest.approx(0.0) and out["windows"] == 3
    # within 0.1 of each command from sample 10 on (the first window starts at sample 1): 10, 11, 11 samples
    assert out["response_time_median_s"] == pytest.approx(11 * 0.02)
    assert out["response_reached"] == 1.0


def test_gain_thresholds_are_a_share_of_each_sides_extreme():
    # an envelope-like box: backward 0.285, forward 0.321 m/s, sideways 0.252 m/s, turning 0.5 rad/s
    t = gain_thresholds((-0.285, -0.252, -0.5), (0.321, 0.252, 0.5))
    assert t["forward"] == pytest.approx(0.6 * 0.321) and t["backward"] == pytest.approx(0.6 * 0.285)
    assert t["left"] == pytest.approx(0.6 * 0.252) == pytest.approx(t["right"])
    assert t["turn_left"] == pytest.approx(0.3) == pytest.approx(t["turn_right"])
    # the paper's section 5.2 PPO box, forward only: no other side has a gain
    t = gain_thresholds((0.5, 0.0, 0.0), (0.5, 0.0, 0.0))
    assert t["forward"] == pytest.approx(0.3) and all(np.isinf(t[k]) for k in t if k != "forward")


def test_a_small_sideways_range_still_gives_sideways_gains():
    # 0.2 m/s leftward is out of reach of a fixed 0.3 m/s threshold, but 0.79 of a 0.252 m/s envelope
    def velocity(k, c):
        return np.array([c[0], 0.5 * c[1], c[2]]) if k >= 10 else np.zeros(3)

    box = ((-0.285, -0.252, -0.5), (0.321, 0.252, 0.5))
    out = tracking_summary([_trace([[0.0, 0.2, 0.0], [0.0, -0.1, 0.0]], velocity)], box)
    assert out["speed_gain"]["left"] == pytest.approx(0.5) and out["speed_gain_windows"]["left"] == 1
    assert out["speed_gain_windows"]["right"] == 0  # 0.1 < 0.6 x 0.252
    assert out["speed_gain_min_command"]["left"] == pytest.approx(0.1512)


@pytest.mark.parametrize("box", [((0.5, 0, 0), (0.4, 0, 0)), ((0, 0), (1, 1)), ((0, 0, float("nan")), (1, 1, 1))])
def test_a_bad_command_range_is_one_line(box):
    with pytest.raises(ValueError, match="^tracking: command range must be three finite"):
        gain_thresholds(*box)


def test_the_omni_scenario_switches_commands_as_often_as_the_task_trains_by_default():
    from biped.core.robots import BUILTIN_ROBOT
    from biped.eval.scenarios import OMNI_COMMAND_STEPS
    from biped.task.config import default_config

    assert OMNI_COMMAND_STEPS == default_config(BUILTIN_ROBOT).command_resample_steps == 150  # 3 s windows
