"""The task on another robot: sizes derived from it, defaults scaled by hand-computed factors, clear refusals."""

from __future__ import annotations

import math

import numpy as np
import pytest

from biped.core.robots import BUILTIN_ROBOT, get_robot
from biped.task.config import COMMAND_HIGH, command_box, command_range, default_config, push_force_scale
from biped.task.walking import OmniWalkTask
from tests.core.test_robot_config import write_robot


@pytest.fixture(scope="module")
def kid_task():
    task = OmniWalkTask(default_config(robot="kid_biped", num_envs=2, nthread=1, reference_dataset=None))
    yield task
    task.close()


def test_kid_task_sizes_follow_the_robot(kid_task):
    assert kid_task.action_dim == 12
    layout = kid_task.obs_layout
    for block in ("joint_pos", "joint_vel", "joint_targets"):
        assert layout[block].stop - layout[block].start == 12, block
    # the contact sensors of the links built from the URDF: a shank on the floor ends an episode
    assert len(kid_task.readout.contact_cols) > 0


def test_kid_defaults_are_the_builtin_ones_scaled_by_hand():
    cfg = default_config(robot="kid_biped")
    v = math.sqrt(0.5)  # the kid's leg is half the built-in one's: s = 0.5
    # the paper's box at its size is the envelope's starting point; the task asks for the measured box in it
    assert command_box(get_robot("kid_biped"))[1] == pytest.approx((COMMAND_HIGH[0] * v, COMMAND_HIGH[1] * v,
                                                                    COMMAND_HIGH[2]))
    assert cfg.command_high == command_range(get_robot("kid_biped"))[1] and cfg.command_high[1] < COMMAND_HIGH[1] * v
    assert cfg.gait.swing_height == pytest.approx(0.035) and cfg.min_trunk_height == pytest.approx(0.225)
    assert cfg.kernels.footstep == pytest.approx(0.05 * 0.25)  # an area: s²
    assert cfg.domain_randomization.trunk_com_offset == pytest.approx(0.01)
    kid, mou = get_robot("kid_biped"), get_robot(BUILTIN_ROBOT)
    assert push_force_scale(get_robot("kid_biped")) == pytest.approx(kid.facts.total_mass / mou.facts.total_mass * v)
    assert default_config(robot="kid_biped", max_path_lag=0.05).max_path_lag == 0.05  # explicit values stay


def test_kid_stands_on_zero_actions(kid_task):
    kid_task.reset()
    falls = 0
    for _ in range(100):
        _, _, terminated, _, _ = kid_task.step(np.zeros((2, 12)))
        falls += int(terminated.sum())
    assert falls == 0
    assert kid_task.state.trunk_height.min() > 0.8 * get_robot("kid_biped").dims.stand_trunk_height


def test_robots_the_task_cannot_use_are_named(tmp_path):
    odd = default_config(robot=str(write_robot(tmp_path)), num_envs=1, nthread=1, reference_dataset=None)
    assert OmniWalkTask(odd).robot.held.names == ("arm_pitch",)  # it holds its arm by PD: the task takes it
    with pytest.raises(ValueError, match="no robot config"):
        default_config(robot="no_such_robot")
    with pytest.raises(ValueError, match="the spec's joints"):
        OmniWalkTask(default_config(robot="kid_biped", num_envs=1, nthread=1, reference_dataset=None),
                     spec=get_robot(BUILTIN_ROBOT).spec)
