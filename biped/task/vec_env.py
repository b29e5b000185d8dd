"""The walking task as the learning runner's ``VecEnv``: reset requests in, ended episodes out.

``learning`` knows nothing about bipeds; this adapter speaks its protocol (``num_envs``, ``obs_dim``,
``action_dim``, ``reset``, ``step``, ``step_async`` / ``step_wait`` for groups of robots,
``set_reset_request``, ``state_dict``) without importing it.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from biped.core.periods import CONTROL_DT, SETTLE_S
from biped.task.start_bank import StartBank
from biped.task.starts import InitialStates
from biped.task.symmetry import mirror_maps
from biped.task.walking import ALL_ROWS, OmniWalkTask


def episode_completed(timed_out: np.ndarray, mean_abs_err: np.ndarray,
                      tolerance: tuple[float, float, float]) -> np.ndarray:
    r"""Eq. 14's :math:`S_l` per episode: it reached its time-out and tracked its commands within ``tolerance``.

    .. math::

        S = [\text{time-out}] \prod_{a \in \{v_x, v_y, \omega_z\}} [\,\overline{|e_a|} \le \epsilon_a\,]

    with :math:`\overline{|e_a|}` the episode's mean absolute tracking error on axis :math:`a`
    (``mean_abs_err``, ``(B, 3)``). The test is absolute on purpose. The tracking reward's kernel is
    relative: its width scales with :math:`|v_{cmd}|^2` down to a floor, so with a reward threshold the
    small commands of the first curriculum levels were the hardest to complete. ``clppo`` then stayed at
    level 0 for 10 M samples while tracking better than PPO on the full range (docs/learning-components.md).
    """
    return np.asarray(timed_out, dtype=bool) & np.all(np.asarray(mean_abs_err) <= np.asarray(tolerance), axis=-1)


def settled_steps(steps_taken: np.ndarray, resample_steps: int, settle_steps: int) -> np.ndarray:
    r"""``(B,)`` bool: whether the step each episode just took (its ``steps_taken``-th) counts toward completion.

    With commands switching every :math:`P` = ``resample_steps`` steps, a step counts when it lies in the
    last :math:`L` = ``settle_steps`` of its command window, after the response to the switch, as the
    evaluation's settled errors count (``biped.eval.tracking``); with one command per episode
    (:math:`P = 0`), every step counts, Eq. 14 as the paper has it:

    .. math:: \text{counts}(k) = [P = 0] \lor [\,(k - 1) \bmod P \ge P - L\,]

    A window of the response alone would fail every robot that turns: the paper's episodes never switched.
    """
    steps_taken = np.asarray(steps_taken, dtype=np.int64)
    if resample_steps == 0:
        return np.ones(steps_taken.shape, dtype=bool)
    return (steps_taken - 1) % resample_steps >= resample_steps - min(settle_steps, resample_steps)


class TaskEnv:
    """``OmniWalkTask`` as the runner's ``VecEnv``: reset requests in, ended episodes out.

    Reset requests: ``level`` (a curriculum level → a command at that turning rate, for standing starts; a
    reference start keeps its walk's command), ``start_index``
    (a :class:`StartBank` candidate, the initial-state agent's choice) and ``perturbation`` (a joint
    noise scale [rad] for that start). Ended episodes are reported in ``info["episodes"]``:
    ``env_ids``, ``return``, ``length``, ``completed`` (:func:`episode_completed`), the mean |vx|, |vy|,
    |ωz| tracking errors, and the requests the episode started from (−1 where none was made).
    """

    def __init__(self, task: OmniWalkTask, num_levels: int = 6) -> None:
        self.task = task
        self.num_envs, self.obs_dim, self.action_dim = task.num_envs, task.obs_dim, task.action_dim
        #: the actor's prefix of the observation; the rest is the critic's privileged blocks (``biped.task.privileged``)
        self.actor_obs_dim = task.actor_obs_dim
        self.reward_terms = task.reward_terms
        self.num_levels = num_levels
        task.command_sampler = self._resampled_commands
        self._request_fn: Callable[[np.ndarray], dict[str, np.ndarray]] | None = None
        n = self.num_envs
        self._level = np.full(n, -1, dtype=np.int64)
        self._start = np.full(n, -1, dtype=np.int64)
        self._perturbation = np.zeros(n)
        #: the left/right mirror of observations and actions (``biped.task.symmetry``), for a symmetry loss;
        #: None for a robot that is not mirror-symmetric (``mirror_refusal`` says why)
        leg_mirror = task.robot.facts.mirror
        self.mirror = None if leg_mirror.asymmetry else mirror_maps(task.obs_layout, leg_mirror.signs)
        self.mirror_refusal = (None if leg_mirror.asymmetry is None else
                               f"robot {task.robot.name!r} is not mirror-symmetric: {leg_mirror.asymmetry}")
        self.bank = StartBank(task)
        self.num_initial_states = len(self.bank)
        self.initial_state_grid = self.bank.grid
        self._err_sum = np.zeros((n, 3))
        #: the completion test's sums: tracking errors of the steps that count (:func:`settled_steps`), and those steps
        self._settled_sum = np.zeros((n, 3))
        self._settled_count = np.zeros(n)
        self._settle_steps = round(SETTLE_S / CONTROL_DT)
        self._before: dict[tuple[int, int], tuple[np.ndarray, ...]] = {}  # requests of the rows now stepping
        #: groups' physics on the simulator's background thread (False: the same steps, one after another)
        self.background_physics = True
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
            legs = slice(7, 7 + self.task.action_dim)  # the held joints keep their stand
            init.qpos[:, legs] += self.task.rng.standard_normal(init.qpos[:, legs].shape) * scale[:, None]
            self._perturbation[env_ids] = scale
        if "level" in request:
            # a level sets the commands of standing starts only: a reference start keeps its walk's command,
            # which belongs to its state (a walking start given another command is a bad start, not a level)
            levels = np.asarray(request["level"], dtype=np.int64)
            stand = ~init.reference_rows()
            init.command = np.where(stand[:, None], self.task.level_commands(levels, self.num_levels), init.command)
            self._level[env_ids] = levels
        return init

    def _resampled_commands(self, env_ids: np.ndarray) -> np.ndarray:
        """A command switch mid-episode stays in the box of the episode's curriculum level (uniform without one)."""
        commands = self.task.sample_commands(len(env_ids))
        levels = self._level[env_ids]
        if (levels >= 0).any():
            commands[levels >= 0] = self.task.level_commands(levels[levels >= 0], self.num_levels)
        return commands

    def reset(self) -> np.ndarray:
        """Reset every robot (through the installed request function)."""
        self._err_sum[:], self._settled_sum[:], self._settled_count[:] = 0.0, 0.0, 0.0
        return self.task.reset()

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """Step the task; add ``info["episodes"]`` for the episodes that ended."""
        self.step_async(actions, ALL_ROWS, background=False)
        return self.step_wait(ALL_ROWS)

    def step_async(self, actions: np.ndarray, envs: slice, background: bool | None = None) -> None:
        """Start the step of the robots ``envs`` (a slice).

        Their physics runs in the background unless ``background`` (default :attr:`background_physics`) is False.
        """
        self._before[envs.indices(self.num_envs)[:2]] = (self._level[envs].copy(), self._start[envs].copy(),
                                                         self._perturbation[envs].copy())
        self.task.step_async(actions, envs, self.background_physics if background is None else background)

    def step_wait(self, envs: slice) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """Finish the step of ``envs``; ``info["episodes"]`` has the episodes that ended (global ``env_ids``)."""
        levels_before, starts_before, perturbation_before = self._before.pop(envs.indices(self.num_envs)[:2])
        obs, reward, terminated, truncated, info = self.task.step_wait(envs)
        err_sum, settled_sum, settled_count = self._err_sum[envs], self._settled_sum[envs], self._settled_count[envs]
        err_sum += info["tracking_abs_err"]  # views: these write the accumulators
        done = terminated | truncated
        taken = np.where(done, info["episode_length"], self.task.episode_step[envs])  # before a reset zeroed it
        counts = settled_steps(taken, self.task.cfg.command_resample_steps, self._settle_steps)
        settled_sum += info["tracking_abs_err"] * counts[:, None]
        settled_count += counts
        if done.any():
            ids = np.flatnonzero(done)
            length = info["episode_length"][ids].astype(np.float64)
            mean_err = err_sum[ids] / length[:, None]
            settled_err = settled_sum[ids] / np.maximum(settled_count[ids], 1.0)[:, None]
            completed = episode_completed(truncated[ids] & (settled_count[ids] > 0), settled_err,
                                          self.task.cfg.completion_tolerance)
            info["episodes"] = {
                "env_ids": envs.indices(self.num_envs)[0] + ids,
                "return": info["episode_return"][ids],
                "length": length,
                "completed": completed,
                "vx_abs_err": mean_err[:, 0],
                "vy_abs_err": mean_err[:, 1],
                "wz_abs_err": mean_err[:, 2],
                "level": levels_before[ids],
                "start_index": starts_before[ids],
                "perturbation": perturbation_before[ids],
            }
            err_sum[ids], settled_sum[ids], settled_count[ids] = 0.0, 0.0, 0.0
        return obs, reward, terminated, truncated, info

    def state_dict(self) -> dict[str, Any]:
        """Task state plus the episode accumulators."""
        return {"task": self.task.state_dict(), "level": self._level.copy(), "start": self._start.copy(),
                "perturbation": self._perturbation.copy(), "err_sum": self._err_sum.copy(),
                "settled_sum": self._settled_sum.copy(), "settled_count": self._settled_count.copy()}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore :meth:`state_dict` (an older checkpoint's ``track_sum`` is not used any more)."""
        self.task.load_state_dict(state["task"])
        self._level[:] = state["level"]
        self._start[:] = state["start"]
        self._perturbation[:] = state["perturbation"]
        self._err_sum[:] = state["err_sum"]
        if "settled_sum" in state:  # an older checkpoint's episodes in progress are judged on what follows
            self._settled_sum[:] = state["settled_sum"]
            self._settled_count[:] = state["settled_count"]
