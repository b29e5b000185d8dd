"""The periodic gait function (Eq. 4-5 as resolved in docs/paper-map.md)."""

import numpy as np
import pytest

from biped.core.gait import GaitConfig, foot_height_targets, phase_features, stance_mask

CFG = GaitConfig()


def test_symmetric_halves():
    t = np.arange(0, CFG.half_steps, 0.25)
    first = foot_height_targets(t, CFG)
    second = foot_height_targets(t + CFG.half_steps, CFG)
    np.testing.assert_allclose(first[:, 0], second[:, 1])  # left in 2nd half == right in 1st half
    np.testing.assert_allclose(first[:, 1], second[:, 0])
    assert np.all(first[:, 0] == 0.0)  # left stands while the right swings


def test_zero_in_stance_and_double_support():
    t = np.arange(0, CFG.period_steps, 0.1)
    h = foot_height_targets(t, CFG)
    stance = stance_mask(t, CFG)
    assert np.all(h[stance] == 0.0)
    double = (np.mod(t, CFG.half_steps) < CFG.stance_steps)
    assert np.all(h[double] == 0.0) and np.all(stance[double])
    assert np.all(stance.any(axis=1))  # never both feet in the air


def test_peak_at_mid_swing_and_parabola():
    mid = CFG.stance_steps + CFG.swing_steps / 2
    assert foot_height_targets(mid, CFG)[1] == pytest.approx(CFG.swing_height)
    assert foot_height_targets(mid + CFG.half_steps, CFG)[0] == pytest.approx(CFG.swing_height)
    # hand-computed point: a quarter into the swing, h = h_max (1 - (0.5 - 1)^2) = 0.75 h_max
    assert foot_height_targets(CFG.stance_steps + CFG.swing_steps / 4, CFG)[1] == pytest.approx(0.75 * CFG.swing_height)
    h = foot_height_targets(np.linspace(0, CFG.period_steps, 2001), CFG)
    assert h.max() == pytest.approx(CFG.swing_height)


def test_continuity_and_periodicity():
    t = np.linspace(0, 3 * CFG.period_steps, 30001)
    h = foot_height_targets(t, CFG)
    step = np.abs(np.diff(h, axis=0)).max()
    # slope of the parabola is at most 4 h_max / T_swi per step
    assert step <= 4 * CFG.swing_height / CFG.swing_steps * (t[1] - t[0]) + 1e-12
    np.testing.assert_allclose(foot_height_targets(t[:100] + CFG.period_steps, CFG), h[:100], atol=1e-12)


def test_phase_features():
    p = phase_features(np.array([0.0, CFG.period_steps / 4]), CFG)
    np.testing.assert_allclose(p, [[0.0, 1.0], [1.0, 0.0]], atol=1e-12)


def test_config_validation():
    with pytest.raises(ValueError, match="period_steps"):
        GaitConfig(period_steps=30, stance_steps=4, swing_steps=14)  # the paper's numbers do not add up
    with pytest.raises(ValueError, match="swing_height"):
        GaitConfig(swing_height=0.0)
    GaitConfig(period_steps=36, stance_steps=4, swing_steps=14)  # a consistent variant is accepted


def test_the_gait_runs_at_the_policy_period_only():
    """``dt`` is the task's clock: another value would put the footstep targets out of step with it."""
    from biped.core.gait import GaitConfig
    from biped.core.periods import CONTROL_DT

    assert GaitConfig().dt == CONTROL_DT
    with pytest.raises(ValueError, match="GaitConfig.dt is the policy period"):
        GaitConfig(dt=0.01)
