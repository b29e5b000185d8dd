"""What the runner sees of the rest: a batched env, a learner, and episode-level parts.

These protocols are the whole interface between :class:`learning.runner.Runner` and the code it runs.
An algorithm is a :class:`Learner` plus any :class:`EpisodePart` s (curriculum, initial-state agent,
composed in :mod:`learning.registry`); the env is anything with :class:`VecEnv`'s surface, so the runner
knows nothing about bipeds.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol

import numpy as np
import torch


class VecEnv(Protocol):
    """What the runner needs from a batched environment.

    Optionally it keeps ``timings``, a dict of cumulative seconds per part of its step (say physics,
    task code, resets), which the runner logs as ``perf/env_<part>_share``, and ``actor_obs_dim``: the
    actor's prefix of each observation, the rest being for the critic alone (an asymmetric critic).
    """

    num_envs: int
    obs_dim: int
    action_dim: int
    reward_terms: tuple[str, ...]

    def reset(self) -> np.ndarray:
        """Reset every env; return ``(N, obs_dim)`` observations."""

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """Step; ``info`` has ``reward_terms``, ``final_obs`` and ``episodes`` (the episodes that ended)."""

    # With ``RunnerConfig.env_groups`` > 1 the env also needs ``step_async(actions, envs)`` and
    # ``step_wait(envs)``: the step of the envs of one slice, started and finished apart (``episodes``
    # then name envs by their global index).

    def set_reset_request(self, fn: Callable[[np.ndarray], dict[str, np.ndarray]] | None) -> None:
        """Install the function that chooses what each reset of ``env_ids`` starts from."""

    def state_dict(self) -> dict[str, Any]:
        """Everything needed to continue bit-identically."""

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore :meth:`state_dict`."""


def mean_action_rows(envs: slice, num_envs: int, mean_action_envs: int) -> slice | None:
    """The rows of the group ``envs`` that are among the last ``mean_action_envs`` envs (None: no such row)."""
    first, stop, _ = envs.indices(num_envs)
    rows = slice(max(num_envs - mean_action_envs - first, 0), stop - first)
    return rows if mean_action_envs and rows.start < rows.stop else None


class Learner(Protocol):
    """The learner's public surface (PPO, the entropy-regularised actor-critic).

    Optionally it has ``mean_action_envs``: how many envs, the last ones, act with its mean action; the
    runner then marks their ended episodes ``mean_action`` (the curriculum's gate reads only those).
    """

    name: str

    def act(self, obs: np.ndarray, envs: slice = slice(None)) -> np.ndarray:
        """Actions to take for the envs ``envs`` (recorded for learning)."""

    def process_step(self, rewards: np.ndarray, terminated: np.ndarray, truncated: np.ndarray,
                     info: dict[str, Any], envs: slice = slice(None)) -> None:
        """Record the step's outcome for ``envs``; the group that ends at the last env completes the step."""

    @property
    def ready(self) -> bool:
        """True when an update is due."""

    def update(self, last_obs: np.ndarray) -> dict[str, float]:
        """Learn; return scalars to log."""

    def state_dict(self) -> dict[str, Any]:
        """Checkpoint content."""

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore :meth:`state_dict`."""

    def export_policy(self) -> torch.nn.Module:
        """Raw observation → action module for ONNX."""


class EpisodePart(Protocol):
    """An episode-level part: chooses reset requests and learns from ended episodes."""

    name: str

    def request(self, env_ids: np.ndarray) -> dict[str, np.ndarray]:
        """Reset requests for ``env_ids`` (e.g. ``{"level": ...}``)."""

    def on_episodes(self, episodes: dict[str, np.ndarray]) -> None:
        """Ended episodes: ``return``, ``length``, ``completed`` and the requests they started from."""

    def update(self) -> dict[str, float]:
        """Per-iteration learning step; scalars to log."""

    def state_dict(self) -> dict[str, Any]:
        """Checkpoint content."""

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore :meth:`state_dict`."""
