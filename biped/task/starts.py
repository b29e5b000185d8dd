"""Where episodes start: the initial states a reset takes, and the reference dataset they may come from."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from biped.core.robots import Robot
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
