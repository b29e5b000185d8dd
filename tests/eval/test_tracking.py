"""Command windows, settled errors, speed gains and response times against hand-built traces."""

from types import SimpleNamespace

import numpy as np
import pytest

from biped.eval.tracking import command_windows, tracking_summary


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

    out = tracking_summary([_trace([[0.5, 0.0, 0.0], [-0.4, 0.0, 0.3], [0.2, -0.35, 0.0]], velocity)])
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


def test_the_omni_scenario_switches_commands_as_often_as_the_task_trains_by_default():
    from biped.core.robots import BUILTIN_ROBOT
    from biped.eval.scenarios import OMNI_COMMAND_STEPS
    from biped.task.config import default_config

    assert OMNI_COMMAND_STEPS == default_config(BUILTIN_ROBOT).command_resample_steps == 150  # 3 s windows
