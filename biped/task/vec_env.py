"""The walking task as the learning runner's ``VecEnv``: reset requests in, ended episodes out.

``learning`` knows nothing about bipeds; this adapter speaks its protocol (``num_envs``, ``obs_dim``,
``action_dim``, ``reset``, ``step``, ``set_reset_request``, ``state_dict``) without importing it.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from biped.task.start_bank import StartBank
from biped.task.starts import InitialStates
from biped.task.walking import OmniWalkTask


class TaskEnv:
    """``OmniWalkTask`` as the runner's ``VecEnv``: reset requests in, ended episodes out.

    Reset requests: ``level`` (a curriculum level → a command at that turning rate), ``start_index``
    (a :class:`StartBank` candidate, the initial-state agent's choice) and ``perturbation`` (a joint
    noise scale [rad] for that start). Ended episodes are reported in ``info["episodes"]``:
    ``env_ids``, ``return``, ``length``, ``completed`` (reached the time-out with a mean
    velocity-tracking reward ≥ ``completion_tracking``), the mean |vx|, |vy|, |ωz| tracking errors,
    and the requests the episode started from (−1 where none was made).
    """

    def __init__(self, task: OmniWalkTask, num_levels: int = 6, completion_tracking: float = 0.5) -> None:
        self.task = task
        self.num_envs, self.obs_dim, self.action_dim = task.num_envs, task.obs_dim, task.action_dim
        self.reward_terms = task.reward_terms
        self.num_levels = num_levels
        self.completion_tracking = completion_tracking
        self._request_fn: Callable[[np.ndarray], dict[str, np.ndarray]] | None = None
        n = self.num_envs
        self._level = np.full(n, -1, dtype=np.int64)
        self._start = np.full(n, -1, dtype=np.int64)
        self._perturbation = np.zeros(n)
        self.bank = StartBank(task)
        self.num_initial_states = len(self.bank)
        self.initial_state_grid = self.bank.grid
        self._err_sum = np.zeros((n, 3))
        self._track_sum = np.zeros(n)
        task.initial_state_fn = self._initial_states

    @property
    def timings(self) -> dict[str, float]:
        """Cumulative seconds of the task step's parts (physics, task, reset): the runner logs their shares."""
        return self.task.timings

    def set_reset_request(self, fn: Callable[[np.ndarray], dict[str, np.ndarray]] | None) -> None:
        """Install the function choosing what resets start from (curriculum, initial-state agent)."""
        self._request_fn = fn

    def _initial_states(self, env_ids: np.ndarray) -> InitialStates:
        request = self._request_fn(env_ids) if self._request_fn is not None else {}
        unknown = set(request) - {"level", "start_index", "perturbation"}
        if unknown:
            raise ValueError(f"TaskEnv: unknown reset request(s) {sorted(unknown)}")
        if "start_index" in request:
            start = np.asarray(request["start_index"], dtype=np.int64)
            init = self.bank.initial_states(start)
            self._start[env_ids] = start
        else:
            init = self.task.default_initial_states(len(env_ids))
        if "perturbation" in request:
            scale = np.asarray(request["perturbation"], dtype=np.float64)
            init.qpos[:, 7:] += self.task.rng.standard_normal(init.qpos[:, 7:].shape) * scale[:, None]
            self._perturbation[env_ids] = scale
        if "level" in request:
            levels = np.asarray(request["level"], dtype=np.int64)
            init.command = self.task.level_commands(levels, self.num_levels)
            self._level[env_ids] = levels
        return init

    def reset(self) -> np.ndarray:
        """Reset every robot (through the installed request function)."""
        self._err_sum[:] = 0.0
        self._track_sum[:] = 0.0
        return self.task.reset()

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """Step the task; add ``info["episodes"]`` for the episodes that ended."""
        levels_before, starts_before = self._level.copy(), self._start.copy()
        perturbation_before = self._perturbation.copy()
        obs, reward, terminated, truncated, info = self.task.step(actions)
        self._err_sum += info["tracking_abs_err"]
        self._track_sum += info["reward_terms"]["velocity_tracking"]
        done = terminated | truncated
        if done.any():
            ids = np.flatnonzero(done)
            length = info["episode_length"][ids].astype(np.float64)
            mean_err = self._err_sum[ids] / length[:, None]
            info["episodes"] = {
                "env_ids": ids,
                "return": info["episode_return"][ids],
                "length": length,
                "completed": (truncated[ids] & (self._track_sum[ids] / length >= self.completion_tracking)),
                "vx_abs_err": mean_err[:, 0],
                "vy_abs_err": mean_err[:, 1],
                "wz_abs_err": mean_err[:, 2],
                "level": levels_before[ids],
                "start_index": starts_before[ids],
                "perturbation": perturbation_before[ids],
            }
            self._err_sum[ids] = 0.0
            self._track_sum[ids] = 0.0
        return obs, reward, terminated, truncated, info

    def state_dict(self) -> dict[str, Any]:
        """Task state plus the episode accumulators."""
        return {"task": self.task.state_dict(), "level": self._level.copy(), "start": self._start.copy(),
                "perturbation": self._perturbation.copy(), "err_sum": self._err_sum.copy(),
                "track_sum": self._track_sum.copy()}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore :meth:`state_dict`."""
        self.task.load_state_dict(state["task"])
        self._level[:] = state["level"]
        self._start[:] = state["start"]
        self._perturbation[:] = state["perturbation"]
        self._err_sum[:] = state["err_sum"]
        self._track_sum[:] = state["track_sum"]
