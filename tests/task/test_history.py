"""The actor's observation history: stacking by hand, resets, restore, the layout and the mirror of the past."""

import numpy as np
import pytest

from biped.core.robots import BUILTIN_ROBOT
from biped.task.config import default_config
from biped.task.history import ObservationHistory, history_layout, past_block
from biped.task.symmetry import mirror_maps
from biped.task.walking import OmniWalkTask


def test_reports_are_stacked_newest_first_and_a_reset_fills_the_past_with_its_first_report():
    h = ObservationHistory(3, 2)
    first = np.arange(6, dtype=np.float32).reshape(3, 2)
    np.testing.assert_array_equal(h.stacked(first, slice(None), reset=True), np.tile(first, 3))
    second = first + 10
    np.testing.assert_array_equal(h.stacked(second, slice(None), reset=False), np.hstack([second, first, first]))
    # robot 1 starts again; the others go on
    again = np.array([[100.0, 101.0]], dtype=np.float32)
    np.testing.assert_array_equal(h.stacked(again, np.array([1]), reset=True), np.tile(again, 3))
    third = first + 20
    out = h.stacked(third, slice(None), reset=False)
    np.testing.assert_array_equal(out[0], np.concatenate([third[0], second[0], first[0]]))
    np.testing.assert_array_equal(out[1], np.concatenate([third[1], again[0], again[0]]))
    restored = ObservationHistory(3, 2)
    restored.load_state_dict(h.state_dict())
    np.testing.assert_array_equal(restored.stacked(third, slice(None), False), h.stacked(third, slice(None), False))
    assert ObservationHistory(3, 0).stacked(first, slice(None), True) is first
    with pytest.raises(KeyError, match="history"):
        ObservationHistory(3, 2).load_state_dict(None)
    with pytest.raises(ValueError, match="observation_history must be an integer >= 0"):
        ObservationHistory(3, -1)


def test_the_layout_of_the_past_repeats_the_reports_blocks():
    layout = {"a": slice(0, 2), "b": slice(2, 5)}
    assert history_layout(layout, 2) == {"a": slice(0, 2), "b": slice(2, 5), "a@-1": slice(5, 7), "b@-1": slice(7, 10),
                                         "a@-2": slice(10, 12), "b@-2": slice(12, 15)}
    assert past_block("joint_pos@-3") == "joint_pos" and past_block("joint_pos") == "joint_pos"


def test_the_task_stacks_its_own_reports_and_mirrors_the_past_as_the_present():
    def task(history):
        return OmniWalkTask(default_config(BUILTIN_ROBOT, num_envs=2, nthread=1, reference_dataset=None, seed=3,
                                           observation_history=history,
                                           domain_randomization={"enabled": True, "push_interval_steps": 0}))
    plain, stacked = task(0), task(2)
    try:
        d = plain.obs_dim
        assert stacked.obs_dim == stacked.actor_obs_dim == 3 * d
        reports = [plain.observation()]
        np.testing.assert_array_equal(stacked.observation(), np.tile(reports[0], 3))
        rng = np.random.default_rng(0)
        for _ in range(5):
            actions = rng.uniform(-0.3, 0.3, (2, plain.action_dim))
            reports.append(plain.step(actions)[0])
            newest = [reports[max(len(reports) - 1 - k, 0)] for k in range(3)]  # the first report fills the past
            np.testing.assert_array_equal(stacked.step(actions)[0], np.hstack(newest))  # noise and all
        index, sign, _, _ = mirror_maps(stacked.obs_layout, stacked.robot.facts.mirror.signs)
        p_index, p_sign, _, _ = mirror_maps(plain.obs_layout, plain.robot.facts.mirror.signs)
        np.testing.assert_array_equal(index, np.concatenate([p_index + k * d for k in range(3)]))
        np.testing.assert_array_equal(sign, np.tile(p_sign, 3))
    finally:
        plain.close()
        stacked.close()
