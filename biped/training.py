"""Training on the walking task: the task as the runner's ``VecEnv``, and ``biped train`` itself.

This module sits above both ``biped.task`` and ``learning``: it is where the two meet.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from biped.task import InitialStates, OmniWalkTask, config_from_dict, config_to_dict, default_config
from learning.export import export_onnx, verify_onnx
from learning.registry import CURRICULUM, build, get_algorithm, learner_config
from learning.runner import Runner, RunnerConfig, latest_checkpoint


class TaskEnv:
    """``OmniWalkTask`` as the runner's ``VecEnv``: reset requests in, ended episodes out.

    Reset requests: ``level`` (a curriculum level → a command at that turning rate). Ended episodes
    are reported in ``info["episodes"]``: ``env_ids``, ``return``, ``length``, ``completed`` (reached
    the time-out with a mean velocity-tracking reward ≥ ``completion_tracking``), the mean
    |vx|, |vy|, |ωz| tracking errors, and the requests the episode started from.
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
        self._err_sum = np.zeros((n, 3))
        self._track_sum = np.zeros(n)
        task.initial_state_fn = self._initial_states

    def set_reset_request(self, fn: Callable[[np.ndarray], dict[str, np.ndarray]] | None) -> None:
        """Install the function choosing what resets start from (curriculum, initial-state agent)."""
        self._request_fn = fn

    def _initial_states(self, env_ids: np.ndarray) -> InitialStates:
        init = self.task.default_initial_states(len(env_ids))
        request = self._request_fn(env_ids) if self._request_fn is not None else {}
        unknown = set(request) - {"level"}
        if unknown:
            raise ValueError(f"TaskEnv: unknown reset request(s) {sorted(unknown)}")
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
        levels_before = self._level.copy()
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
            }
            self._err_sum[ids] = 0.0
            self._track_sum[ids] = 0.0
        return obs, reward, terminated, truncated, info

    def state_dict(self) -> dict[str, Any]:
        """Task state plus the episode accumulators."""
        return {"task": self.task.state_dict(), "level": self._level.copy(), "err_sum": self._err_sum.copy(),
                "track_sum": self._track_sum.copy()}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore :meth:`state_dict`."""
        self.task.load_state_dict(state["task"])
        self._level[:] = state["level"]
        self._err_sum[:] = state["err_sum"]
        self._track_sum[:] = state["track_sum"]


@dataclasses.dataclass(frozen=True)
class TrainSettings:
    """What ``biped train`` was asked for; written to ``config.json`` in the run folder."""

    algo: str = "ppo"
    total_samples: int = 1_000_000
    num_envs: int = 64
    seed: int = 0
    task: dict[str, Any] = dataclasses.field(default_factory=dict)
    learner: dict[str, Any] = dataclasses.field(default_factory=dict)
    checkpoint_every: int = 10
    keep_checkpoints: int = 3
    device: str | None = None


def _build(settings: TrainSettings, out_dir: Path, progress: bool) -> tuple[Runner, TaskEnv]:
    spec = get_algorithm(settings.algo)
    task_cfg = config_from_dict({**settings.task, "num_envs": settings.num_envs, "seed": settings.seed})
    env = TaskEnv(OmniWalkTask(task_cfg), num_levels=CURRICULUM.num_levels)
    learner, parts = build(spec, env.obs_dim, env.action_dim, env.num_envs, settings.seed, settings.learner,
                           settings.device)
    config = {
        "settings": dataclasses.asdict(settings),
        "task": config_to_dict(task_cfg),
        "learner": dataclasses.asdict(learner_config(spec, settings.learner)),
        "obs_layout": {k: [v.start, v.stop] for k, v in env.task.obs_layout.items()},
    }
    runner_cfg = RunnerConfig(settings.total_samples, settings.checkpoint_every, settings.keep_checkpoints, progress)
    return Runner(env, learner, parts, runner_cfg, out_dir, config), env


def train(settings: TrainSettings, out_dir: Path | str, resume: bool = False, progress: bool = True) -> dict[str, Any]:
    """Train (or resume) in ``out_dir``; export ``policy.onnx`` at the end. Returns the runner's summary."""
    out_dir = Path(out_dir)
    config_path = out_dir / "config.json"
    if resume:
        if not config_path.is_file():
            raise FileNotFoundError(f"{config_path}: no run to resume (config.json missing)")
        saved = json.loads(config_path.read_text())["settings"]
        settings = TrainSettings(**{**saved, "total_samples": max(settings.total_samples, saved["total_samples"])})
    elif config_path.exists():
        raise ValueError(f"{out_dir}: a run already exists there (use --resume, or another --out)")
    runner, env = _build(settings, out_dir, progress)
    if resume:
        checkpoint = latest_checkpoint(out_dir)
        if checkpoint is None:
            raise FileNotFoundError(f"{out_dir}/checkpoints: no checkpoint to resume from")
        runner.load(checkpoint)
    out_dir.mkdir(parents=True, exist_ok=True)
    config_path.write_text(json.dumps(runner.config, indent=2, default=str))
    try:
        summary = runner.train()
    finally:
        env.task.close()
    policy = runner.learner.export_policy()
    onnx_path = export_onnx(policy, env.obs_dim, out_dir / "policy.onnx")
    summary["onnx_max_abs_diff"] = verify_onnx(policy, onnx_path, env.obs_dim)
    (out_dir / "summary.json").write_text(json.dumps(summary, indent=2, default=float))
    return summary


def default_train_settings(**overrides: Any) -> TrainSettings:
    """``TrainSettings`` with overrides; the task part is validated by building its config."""
    settings = TrainSettings(**overrides)
    default_config(**settings.task)  # fail early, naming the bad key
    return settings
