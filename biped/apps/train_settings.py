"""What ``biped train`` is asked for (``TrainSettings``), light enough for the command line's ``--help``.

One definition of every run setting's default: the command line, sweeps, tunes and the benchmark all build
their settings from this class (``biped.apps.training.default_train_settings`` checks the parts it names).
"""

from __future__ import annotations

import dataclasses
from typing import Any, ClassVar

from biped.core.validate import AT_LEAST_ONE, NON_NEGATIVE, POSITIVE, Bound, check_fields

__all__ = ["TrainSettings"]


@dataclasses.dataclass(frozen=True)
class TrainSettings:
    """What ``biped train`` was asked for; written to ``config.json`` in the run folder."""

    algo: str = "ppo"
    total_samples: int = 5_000_000
    num_envs: int = 64
    seed: int = 0
    task: dict[str, Any] = dataclasses.field(default_factory=dict)
    learner: dict[str, Any] = dataclasses.field(default_factory=dict)
    checkpoint_every: int = 10
    keep_checkpoints: int = 3
    device: str | None = None
    ablations: dict[str, Any] = dataclasses.field(default_factory=dict)
    init_from: str | None = None
    env_groups: int = 1
    parts: dict[str, Any] = dataclasses.field(default_factory=dict)
    max_wall_time: float | None = None  # a training-time budget [s] besides total_samples (RunnerConfig)

    BOUNDS: ClassVar[dict[str, Bound]] = {"total_samples": AT_LEAST_ONE, "num_envs": AT_LEAST_ONE,
                                          "seed": NON_NEGATIVE, "checkpoint_every": AT_LEAST_ONE,
                                          "keep_checkpoints": AT_LEAST_ONE, "env_groups": AT_LEAST_ONE,
                                          "max_wall_time": POSITIVE}

    def __post_init__(self) -> None:
        check_fields(self)
        if self.env_groups > self.num_envs:
            raise ValueError(f"env_groups must be at most num_envs={self.num_envs}, got {self.env_groups}")
