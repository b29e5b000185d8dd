"""The start bank's cells: a walk's motion and a sample's phase bin, on a hand-made dataset."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from biped.core.robots import BUILTIN_ROBOT
from biped.task.config import COMMAND_HIGH, COMMAND_LOW, command_box, default_config
from biped.task.start_bank import MOTIONS, StartBank, reference_cells

#: Six walks of two samples each, one per motion: (vx [m/s], vy [m/s], ωz [rad/s]) held over the walk.
COMMANDS = [
    (0.4, 0.05, 0.0),  # forward: 0.8 of its range against 0.1
    (-0.2, 0.0, 0.0),  # backward
    (0.1, 0.3, 0.0),  # left: 0.6 against 0.2
    (0.1, -0.3, 0.1),  # right
    (0.2, 0.0, 0.4),  # turn left: 0.8 against 0.4
    (0.2, 0.1, -0.45),  # turn right
]
#: [policy steps]; with 2 phase bins, phase 0 is in bin 0, 0.6 T in bin 1
PERIOD = default_config(BUILTIN_ROBOT).gait.period_steps


class _Walks:
    """The part of ``ReferenceDataset`` the cells read."""

    def __init__(self) -> None:
        self.offsets = np.arange(0, 2 * len(COMMANDS) + 1, 2)
        self.arrays = {
            "command": np.repeat(np.array(COMMANDS), 2, axis=0),
            "phase": np.tile([0.0, 0.6 * PERIOD], len(COMMANDS)),
            "feasible": np.array([True] * 11 + [False]),  # the last walk's second sample cannot start a reset
        }

    n_trajectories = property(lambda self: len(self.offsets) - 1)
    lengths = property(lambda self: np.diff(self.offsets))

    def __getitem__(self, name: str) -> np.ndarray:
        return self.arrays[name]

    def trajectory(self, i: int) -> dict[str, np.ndarray]:
        return {name: a[self.offsets[i]:self.offsets[i + 1]] for name, a in self.arrays.items()}


EXPECTED = [[0], [1], [2], [3], [4], [5], [6], [7], [8], [9], [10], []]  # MOTIONS-major, then phase bin


def test_each_walk_is_in_its_motions_cells_by_phase_bin():
    cells = reference_cells(_Walks(), COMMAND_LOW, COMMAND_HIGH, PERIOD, 2)
    assert [c.tolist() for c in cells] == EXPECTED
    every = reference_cells(_Walks(), COMMAND_LOW, COMMAND_HIGH, PERIOD, 2, feasible_only=False)
    assert every[-1].tolist() == [11]


def test_the_motion_is_told_in_the_command_boxs_units():
    # a box 4x as wide in vx: walk 0 is still forward (0.4 / 2 = 0.2 against vy 0.05 / 0.5 = 0.1), walk 2
    # still left (0.05 against 0.6)
    wide = reference_cells(_Walks(), (-2.0, -0.5, -0.5), (2.0, 0.5, 0.5), PERIOD, 2)
    assert wide[0].tolist() == [0] and wide[4].tolist() == [4]
    # a vy bound of 0.05 m/s: walk 0 is left (0.05 / 0.05 = 1 against 0.8), and so is walk 5 (2 against 0.9)
    narrow = reference_cells(_Walks(), (-0.5, -0.05, -0.5), (0.5, 0.04, 0.5), PERIOD, 2)
    assert narrow[0].tolist() == [] and narrow[4].tolist() == [0, 4, 10]


def test_a_fixed_command_task_has_the_same_cells_as_the_default_task():
    # the paper's §5.2: PPO trains on [0.5, 0, 0]; its start bank still tells forward from turning walks
    def bank(**overrides: object) -> StartBank:
        cfg = default_config(BUILTIN_ROBOT, **overrides)
        return StartBank(SimpleNamespace(cfg=cfg, dataset=_Walks()), phase_bins=2)

    fixed, default = bank(command_low=(0.5, 0.0, 0.0), command_high=(0.5, 0.0, 0.0)), bank()
    assert fixed.labels == default.labels
    assert len(fixed) == 2 * (1 + len(MOTIONS))
    assert [label for label in fixed.labels if "empty" in label] == ["turn_right/phase1 (empty: stands)"]
    assert command_box(default_config(BUILTIN_ROBOT).robot) == (COMMAND_LOW, COMMAND_HIGH)


@pytest.mark.parametrize("low, high", [((0.5, 0.0, 0.0), (0.5, 0.0, 0.0)), ((-0.5, -0.5, np.nan), (0.5, 0.5, 0.5))])
def test_a_box_without_extent_on_an_axis_is_refused(low, high):
    with pytest.raises(ValueError, match="reference_cells: the command box must be finite and non-zero"):
        reference_cells(_Walks(), low, high, PERIOD, 2)
