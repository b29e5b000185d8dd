"""Episode-level parts that compose with a learner: the curriculum (CLPPO, ours)."""

from __future__ import annotations

from typing import Any

import numpy as np

from learning.curriculum import CurriculumConfig, GaussianCurriculum


class CurriculumPart:
    """The discretized-Gaussian curriculum (Eq. 13-18, Algorithm 1) as a runner part.

    Each reset draws a level from D(l); each ended episode records S_l (its ``completed`` flag) at the
    level it started with; once per iteration Algorithm 1 decides whether the level advances. Where the
    learner acts with its mean action on some envs (their episodes carry ``mean_action``), only those
    episodes are recorded: the gate judges the policy that is deployed, not its exploration noise.
    """

    name = "curriculum"

    def __init__(self, config: CurriculumConfig) -> None:
        self.curriculum = GaussianCurriculum(config)

    @property
    def num_levels(self) -> int:
        """Number of difficulty levels."""
        return self.curriculum.config.num_levels

    def request(self, env_ids: np.ndarray) -> dict[str, np.ndarray]:
        """A level per reset, drawn from D(l) (Eq. 18)."""
        return {"level": self.curriculum.sample(len(env_ids))}

    def on_episodes(self, episodes: dict[str, np.ndarray]) -> None:
        """Record completions at the levels the episodes started with (Eq. 14)."""
        levels = np.asarray(episodes["level"])
        valid = levels >= 0  # episodes begun before the part was installed carry no level
        if "mean_action" in episodes:
            valid &= np.asarray(episodes["mean_action"], dtype=bool)
        if valid.any():
            self.curriculum.record(levels[valid], np.asarray(episodes["completed"])[valid])

    def update(self) -> dict[str, float]:
        """Algorithm 1, then the curriculum's log scalars."""
        self.curriculum.update()
        return self.curriculum.log_dict()

    def state_dict(self) -> dict[str, Any]:
        """The curriculum's state."""
        return self.curriculum.state_dict()

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore :meth:`state_dict`."""
        self.curriculum.load_state_dict(state)
