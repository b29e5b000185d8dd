"""Command sampling: the curriculum's level boxes by hand, and their bad input."""

import numpy as np
import pytest

from biped.task.commands import level_box, level_commands


def test_level_boxes_by_hand():
    # a symmetric range shrinks about 0: level l of 4 spans ±(l + 1)/4 of it
    lo, hi = level_box(np.array([0, 3]), 4, (-0.4, -0.2, -0.5), (0.4, 0.2, 0.5))
    np.testing.assert_allclose(lo, [[-0.1, -0.05, -0.125], [-0.4, -0.2, -0.5]])
    np.testing.assert_allclose(hi, [[0.1, 0.05, 0.125], [0.4, 0.2, 0.5]])
    # a range without 0 shrinks toward its point nearest 0: vx in [0.2, 0.6] at level 0 of 2 is [0.2, 0.4]
    lo, hi = level_box(np.array([0]), 2, (0.2, -0.6, -0.5), (0.6, -0.2, 0.0))
    np.testing.assert_allclose(lo, [[0.2, -0.4, -0.25]])
    np.testing.assert_allclose(hi, [[0.4, -0.2, 0.0]])


def test_level_commands_stay_in_their_box_and_fill_it():
    rng = np.random.default_rng(0)
    levels = np.repeat(np.arange(6), 2000)
    cmd = level_commands(rng, levels, 6, (-0.5, -0.5, -0.5), (0.5, 0.5, 0.5))
    bound = (levels[:, None] + 1) / 6 * 0.5
    assert np.all(np.abs(cmd) <= bound + 1e-12)
    top = cmd[levels == 5]
    assert np.abs(top).max() > 0.49 and abs(top[:, 2].mean()) < 0.02  # the top level is the whole range


def test_a_level_outside_the_curriculum_is_one_line():
    with pytest.raises(ValueError, match="levels must be in") as err:
        level_commands(np.random.default_rng(0), np.array([6]), 6, (-0.5,) * 3, (0.5,) * 3)
    assert "\n" not in str(err.value)


def test_by_default_the_task_draws_a_new_command_every_3_s():
    from biped.core.periods import COMMAND_WINDOW_S, CONTROL_DT
    from biped.core.robots import BUILTIN_ROBOT
    from biped.task.config import COMMAND_STEPS, default_config

    assert COMMAND_STEPS == 150 == round(COMMAND_WINDOW_S / CONTROL_DT)  # 3 s at 50 Hz
    assert default_config(BUILTIN_ROBOT).command_resample_steps == COMMAND_STEPS
    assert default_config(BUILTIN_ROBOT, command_resample_steps=0).command_resample_steps == 0  # the paper's
