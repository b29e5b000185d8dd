"""Training on the walking task: the task as the runner's ``VecEnv``, and ``biped train`` itself.

This module sits above both ``biped.task`` and ``learning``: it is where the two meet.
"""

from __future__ import annotations

import dataclasses
import json
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from biped.task import InitialStates, OmniWalkTask, TaskConfig, config_from_dict, config_to_dict, default_config
from learning.export import export_onnx, verify_onnx
from learning.registry import CURRICULUM, AlgorithmSpec, ablate, build, get_algorithm, learner_config
from learning.runner import Runner, RunnerConfig, latest_checkpoint, save_weights

#: Motion groups of reference walks, by their dominant mean command (scaled by the command range).
MOTIONS = ("forward", "backward", "left", "right", "turn_left", "turn_right")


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
            lo, hi = np.array(task.cfg.command_low), np.array(task.cfg.command_high)
            scale = np.maximum(np.abs(lo), np.abs(hi))
            group_of_traj = []
            for i in range(ds.n_trajectories):
                mean = ds.trajectory(i)["command"].mean(axis=0) / scale
                axis = int(np.argmax(np.abs(mean)))
                group_of_traj.append(2 * axis + int(mean[axis] < 0))
            group = np.asarray(group_of_traj)[np.repeat(np.arange(ds.n_trajectories), ds.lengths)]
            phase_bin = np.minimum((np.asarray(ds["phase"]) % period) * phase_bins // period, phase_bins - 1)
            cells += [np.flatnonzero((group == g) & (phase_bin == b)) for g in range(len(MOTIONS))
                      for b in range(phase_bins)]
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
        return init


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
    ablations: dict[str, Any] = dataclasses.field(default_factory=dict)
    init_from: str | None = None


def _configs(settings: TrainSettings) -> tuple[AlgorithmSpec, dict[str, Any], TaskConfig]:
    """The algorithm spec, the learner overrides and the task config that ``settings`` ask for."""
    spec, ablation_overrides = ablate(get_algorithm(settings.algo), settings.ablations)
    # Training draws starts from the reference dataset (generated on first use, ~30 s) unless told otherwise.
    task_cfg = config_from_dict({"reference_dataset": "default", **settings.task, "num_envs": settings.num_envs,
                                 "seed": settings.seed})
    return spec, {**ablation_overrides, **settings.learner}, task_cfg


def _differing(saved: dict[str, Any], current: dict[str, Any]) -> dict[str, Any]:
    """Saved values that ``current`` (today's defaults plus the overrides) would change, compared as JSON."""
    now = json.loads(json.dumps(current, default=str))
    return {key: value for key, value in saved.items() if key in now and now[key] != value}


def keep_saved_config(settings: TrainSettings, saved_config: dict[str, Any]) -> tuple[TrainSettings, list[str]]:
    """Pin the task and learner values a run was started with, where today's defaults differ.

    A resume rebuilds its configs from the defaults plus the run's overrides; a default changed since the
    run started (a new physics rate, a new ``utd_ratio``) would otherwise change the algorithm halfway.
    Returns the settings with those values as overrides, and their names. Keys the run's config.json
    lacks (options added since) take today's defaults.
    """
    spec, learner_overrides, task_cfg = _configs(settings)
    learner = _differing(saved_config.get("learner", {}),
                         dataclasses.asdict(learner_config(spec, learner_overrides)))
    task = _differing(saved_config.get("task", {}), config_to_dict(task_cfg))
    pinned = dataclasses.replace(settings, learner={**settings.learner, **learner}, task={**settings.task, **task})
    return pinned, [f"learner.{k}" for k in learner] + [f"task.{k}" for k in task]


def _build(settings: TrainSettings, out_dir: Path, progress: bool) -> tuple[Runner, TaskEnv]:
    spec, learner_overrides, task_cfg = _configs(settings)
    env = TaskEnv(OmniWalkTask(task_cfg), num_levels=CURRICULUM.num_levels)
    learner, parts = build(spec, env.obs_dim, env.action_dim, env.num_envs, settings.seed, learner_overrides,
                           settings.device, num_initial_states=env.num_initial_states)
    config = {
        "settings": dataclasses.asdict(settings),
        "task": config_to_dict(task_cfg),
        "algorithm": spec.name,
        "learner": dataclasses.asdict(learner_config(spec, learner_overrides)),
        # what critic_dtype "auto" became on this machine (it depends on the CPU)
        "critic_hidden_dtype": str(learner.critic_hidden_dtype or "float32").removeprefix("torch."),
        "start_bank": env.bank.labels,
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
        saved_config = json.loads(config_path.read_text())
        saved = saved_config["settings"]
        settings = TrainSettings(**{**saved, "total_samples": max(settings.total_samples, saved["total_samples"])})
        settings, pinned = keep_saved_config(settings, saved_config)
        if pinned:
            print(f"resume: keeping this run's {', '.join(pinned)} (today's defaults differ)", file=sys.stderr)
    elif config_path.exists():
        raise ValueError(f"{out_dir}: a run already exists there (use --resume, or another --out)")
    runner, env = _build(settings, out_dir, progress)
    if resume:
        checkpoint = latest_checkpoint(out_dir)
        if checkpoint is None:
            raise FileNotFoundError(f"{out_dir}/checkpoints: no checkpoint to resume from")
        runner.load(checkpoint)
    elif settings.init_from is not None:
        runner.init_from(settings.init_from)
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


#: What a shipped policy folder holds, copied from its run (``policy.pt`` is written from the last checkpoint).
SHIPPED_FILES = ("policy.onnx", "config.json", "summary.json", "metrics.csv")


def ship_policy(run_dir: Path | str, out_dir: Path | str) -> list[Path]:
    """Copy a finished run's policy into a small folder that ``biped play/analyze/demo`` take as ``--policy``.

    Writes :data:`SHIPPED_FILES` and ``policy.pt`` (networks and normaliser of the last checkpoint,
    :func:`learning.runner.save_weights`). Raises ``FileNotFoundError`` (one line) if the run lacks one.
    """
    import shutil

    run_dir, out_dir = Path(run_dir), Path(out_dir)
    missing = [name for name in SHIPPED_FILES if not (run_dir / name).is_file()]
    checkpoint = latest_checkpoint(run_dir)
    if missing or checkpoint is None:
        raise FileNotFoundError(f"{run_dir}: not a finished run (missing {', '.join(missing) or 'checkpoints/'})")
    out_dir.mkdir(parents=True, exist_ok=True)
    written = [Path(shutil.copy2(run_dir / name, out_dir / name)) for name in SHIPPED_FILES]
    return [*written, save_weights(checkpoint, out_dir / "policy.pt")]


def default_train_settings(**overrides: Any) -> TrainSettings:
    """``TrainSettings`` with overrides; the task part is validated by building its config."""
    settings = TrainSettings(**overrides)
    default_config(**settings.task)  # fail early, naming the bad key
    return settings
