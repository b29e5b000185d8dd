"""Where episodes start: the initial states a reset takes, and the reference dataset they may come from."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

import numpy as np

if TYPE_CHECKING:
    from biped.core.robot import RobotSpec
    from biped.core.robots import Robot
    from biped.task.config import TaskConfig
    from reference.dataset import ReferenceDataset


@dataclass
class InitialStates:
    """Initial states chosen by the caller for :meth:`OmniWalkTask.reset` (the initial-state agent's hook).

    Attributes:
        qpos: ``(n, 7 + J)`` MuJoCo positions (wxyz quaternion).
        qvel: ``(n, 6 + J)`` MuJoCo velocities (world linear, trunk angular).
        command: ``(n, 3)`` heading-frame command.
        gait_time: ``(n,)`` policy steps into the gait cycle at the start.
        q_target: ``(n, J)`` initial joint targets (default: the joint positions).
        lift_to_floor: shift the base so that the lowest sole touches the floor.
        from_reference: ``(n,)`` bool, the row is a reference walk's state with that walk's own command
            (None: none is). Its command belongs to its state: a curriculum level does not replace it.
    """

    qpos: np.ndarray
    qvel: np.ndarray
    command: np.ndarray
    gait_time: np.ndarray
    q_target: np.ndarray | None = None
    lift_to_floor: bool = True
    from_reference: np.ndarray | None = None

    def reference_rows(self) -> np.ndarray:
        """``(n,)`` bool: the rows that are reference states (:attr:`from_reference`, all False if None)."""
        n = len(self.gait_time)
        return np.zeros(n, dtype=bool) if self.from_reference is None else np.asarray(self.from_reference, bool)


def resolve_dataset(source: str | None, robot: Robot) -> ReferenceDataset | None:
    """The reference dataset of ``robot`` a ``TaskConfig.reference_dataset`` names (see there); None for none.

    Raises:
        DatasetError: The dataset is for another robot or other model files of this one (one line).
    """
    if source is None or source == "none":
        return None
    from reference.dataset import JSON_NAME, default_dataset_dir, load_dataset
    from reference.generate import load_or_generate

    if source == "auto":
        folder = default_dataset_dir(robot)
        return load_dataset(folder, robot=robot) if (folder / JSON_NAME).is_file() else None
    if source == "default":
        return load_or_generate(robot=robot)
    return load_dataset(source, robot=robot)


class StartSource(Protocol):
    """What a start distribution reads of its task (``biped.task.walking.OmniWalkTask`` has it all)."""

    cfg: TaskConfig
    robot: Robot
    spec: RobotSpec
    dataset: ReferenceDataset | None
    action_dim: int

    def sample_commands(self, n: int, rng: np.random.Generator | None = None) -> np.ndarray:
        """``(n, 3)`` commands of the task's range."""
        ...


def stand_starts(task: StartSource, n: int, rng: np.random.Generator) -> InitialStates:
    """``n`` stands: the stand keyframe with small joint and velocity noise, double support, sampled commands.

    The joints are uniform within ``±reset_joint_noise`` [rad] of the stand, the velocities within
    ``±reset_velocity_noise``; the held joints at their stand, still. Everything is drawn from ``rng``.
    """
    cfg, legs = task.cfg, task.action_dim
    qpos = np.zeros((n, 7 + legs))
    qpos[:, 2] = task.robot.dims.stand_trunk_height
    qpos[:, 3] = 1.0
    noise = cfg.reset_joint_noise
    qpos[:, 7:] = task.spec.nominal_q() + rng.uniform(-noise, noise, size=(n, legs))
    qvel = rng.uniform(-1.0, 1.0, size=(n, 6 + legs)) * cfg.reset_velocity_noise
    qpos, qvel = task.robot.held.full(qpos, qvel)
    return InitialStates(qpos=qpos, qvel=qvel, command=task.sample_commands(n, rng), gait_time=np.zeros(n))


def reference_starts(task: StartSource, traj_idx: np.ndarray, time_idx: np.ndarray) -> InitialStates:
    """The task's reference walks' states at ``(traj_idx, time_idx)``, with their equivalent commands and phases.

    Raises:
        ValueError: The task has no reference dataset (one line).
    """
    dataset = task.dataset
    if dataset is None:
        raise ValueError("dataset_initial_states: this task has no reference dataset")
    qpos, qvel = task.robot.held.full(*dataset.state(traj_idx, time_idx))  # held joints at their stand
    return InitialStates(qpos=qpos, qvel=qvel, command=dataset.command(traj_idx, time_idx),
                         gait_time=dataset.phase(traj_idx, time_idx),
                         from_reference=np.ones(len(np.atleast_1d(traj_idx)), dtype=bool))


def default_starts(task: StartSource, n: int, rng: np.random.Generator) -> InitialStates:
    """The task's default resets: a ``dataset_reset_fraction`` share of reference states, the rest stands.

    Each row is a reference state with probability ``dataset_reset_fraction`` (when the task has a dataset),
    drawn uniformly over the dataset's feasible samples; every draw comes from ``rng``.
    """
    init = stand_starts(task, n, rng)
    if task.dataset is None or task.cfg.dataset_reset_fraction == 0.0:
        return init
    from_data = np.flatnonzero(rng.uniform(size=n) < task.cfg.dataset_reset_fraction)
    if len(from_data):
        traj, time_idx = task.dataset.sample(rng, len(from_data))
        ref = reference_starts(task, traj, time_idx)
        for name in ("qpos", "qvel", "command", "gait_time"):
            getattr(init, name)[from_data] = getattr(ref, name)
        init.from_reference = np.zeros(n, dtype=bool)
        init.from_reference[from_data] = True
    return init
