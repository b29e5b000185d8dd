"""The start bank: the K candidate initial states that the initial-state agent chooses among (§4.4, Eq. 9)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from biped.task.config import command_box
from biped.task.starts import InitialStates
from biped.task.walking import OmniWalkTask
from reference.dataset import ReferenceDataset

#: Motion groups of reference walks, by their dominant mean command (scaled by the command range).
MOTIONS = ("forward", "backward", "left", "right", "turn_left", "turn_right")


def reference_cells(
    ds: ReferenceDataset,
    command_low: Sequence[float],
    command_high: Sequence[float],
    period: float,
    phase_bins: int,
    feasible_only: bool = True,
) -> list[np.ndarray]:
    r"""The reference samples of each (motion × phase bin) cell, :data:`MOTIONS`-major (flat sample indices).

    A walk's motion is the dominant axis and sign of its mean command :math:`\bar c` scaled by the command
    box :math:`[c^{lo}, c^{hi}]`:

    .. math::

        a^* = \arg\max_a \frac{|\bar c_a|}{\max(|c^{lo}_a|, |c^{hi}_a|)}

    The box is the robot's (:func:`biped.task.config.command_box`), not a task's command range: a walk's
    motion is what the walk does, whatever the policy is asked to track (the paper's §5.2 trains on the
    fixed command [0.5, 0, 0], whose zero bounds would divide by zero). A sample's phase bin is its gait
    phase in ``phase_bins`` equal parts of ``period`` [policy steps]. With ``feasible_only`` a cell keeps
    only the dataset's feasible samples (full-body ZMP inside, contact forces feasible), the ones a reset
    may start from.

    Raises:
        ValueError: An axis of the box is zero on both sides (one line).
    """
    lo, hi = np.asarray(command_low, dtype=np.float64), np.asarray(command_high, dtype=np.float64)
    scale = np.maximum(np.abs(lo), np.abs(hi))
    if not np.all(np.isfinite(scale)) or np.any(scale <= 0):
        raise ValueError(f"reference_cells: the command box must be finite and non-zero on every axis, "
                         f"got [{lo.tolist()}, {hi.tolist()}]")
    group_of_traj = []
    for i in range(ds.n_trajectories):
        mean = ds.trajectory(i)["command"].mean(axis=0) / scale
        axis = int(np.argmax(np.abs(mean)))
        group_of_traj.append(2 * axis + int(mean[axis] < 0))
    group = np.asarray(group_of_traj)[np.repeat(np.arange(ds.n_trajectories), ds.lengths)]
    phase_bin = np.minimum((np.asarray(ds["phase"]) % period) * phase_bins // period, phase_bins - 1)
    keep = np.asarray(ds["feasible"], dtype=bool) if feasible_only else np.ones(len(group), dtype=bool)
    return [np.flatnonzero((group == g) & (phase_bin == b) & keep) for g in range(len(MOTIONS))
            for b in range(phase_bins)]


class StartBank:
    """The K candidate initial states the initial-state agent chooses among (p_ω(s0), Eq. 9).

    A grid of (motion × gait-phase bin) cells, K = rows × ``phase_bins``: row 0 stands (the stand
    keyframe with the gait clock started in that phase bin); with a reference dataset, the rows after it
    are the walks' motion groups (:data:`MOTIONS`), and a start drawn from such a cell is a reference
    sample of a walk of that group at a phase in that bin. An empty cell starts standing, like row 0.
    """

    def __init__(self, task: OmniWalkTask, phase_bins: int = 5) -> None:
        self.task = task
        self.phase_bins = phase_bins
        period = task.cfg.gait.period_steps
        ds = task.dataset
        self.motions = ("stand",) if ds is None else ("stand", *MOTIONS)
        self.labels = [f"{m}/phase{b}" for m in self.motions for b in range(phase_bins)]
        self._phase_starts = np.tile(np.arange(phase_bins) * period / phase_bins, len(self.motions))
        cells: list[np.ndarray] = [np.zeros(0, dtype=np.int64)] * phase_bins
        if ds is not None:
            cells += reference_cells(ds, *command_box(task.cfg.robot), period, phase_bins)
        self._offsets = None if ds is None else np.asarray(ds.offsets)
        # a dataset row's empty cell (e.g. no backward walks among the goals) starts standing: say so
        self.labels = [label if k < phase_bins or len(cells[k]) else f"{label} (empty: stands)"
                       for k, label in enumerate(self.labels)]
        # all cells' members in one array, so a batch of picks needs no Python loop
        self._sizes = np.array([len(c) for c in cells])
        self._cell_start = np.concatenate([[0], np.cumsum(self._sizes)[:-1]])
        self._members = np.concatenate(cells)

    def __len__(self) -> int:
        return len(self.labels)

    @property
    def grid(self) -> tuple[tuple[int, int], tuple[str, str]]:
        """``((motions, phase_bins), ("motion", "phase"))``: the bank's shape, for marginal histograms."""
        return (len(self.motions), self.phase_bins), ("motion", "phase")

    def initial_states(self, start_index: np.ndarray) -> InitialStates:
        """Initial states for the chosen candidates ``start_index`` ``(n,)``."""
        task = self.task
        start_index = np.asarray(start_index, dtype=np.int64)
        if np.any((start_index < 0) | (start_index >= len(self))):
            raise ValueError(f"StartBank: start_index must be in [0, {len(self) - 1}]")
        init = task.stand_initial_states(len(start_index))
        init.gait_time = self._phase_starts[start_index]
        rows = np.flatnonzero(self._sizes[start_index] > 0)
        if len(rows):
            k = start_index[rows]
            pick = self._cell_start[k] + np.floor(task.rng.random(len(k)) * self._sizes[k]).astype(np.int64)
            flat = self._members[pick]
            traj = np.searchsorted(self._offsets, flat, side="right") - 1
            ref = task.dataset_initial_states(traj, flat - self._offsets[traj])
            for name in ("qpos", "qvel", "command", "gait_time"):
                getattr(init, name)[rows] = getattr(ref, name)
        init.from_reference = self._sizes[start_index] > 0
        return init
