"""The one training loop for every algorithm: collection, updates, logging, checkpoints, resume.

The runner sees a batched env through :class:`VecEnv` (sizes, reward-term names, reset requests)
and knows nothing about bipeds. An algorithm is a learner (``act / process_step / update /
state_dict``) plus optional episode-level parts (curriculum, initial-state agent) that choose what
each reset starts from and learn from the episodes that end.
"""

from __future__ import annotations

import contextlib
import csv
import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from learning.checkpoint import (
    CHECKPOINT_FORMAT,
    CHECKPOINT_VERSION,
    INIT_KEYS,
    CheckpointError,
    checkpoint_files,
    latest_checkpoint,
    load_checkpoint,
    load_networks,
    newest_readable_checkpoint,
    save_checkpoint,
    write_atomic_bytes,
)
from learning.interrupts import DeferredSignals
from learning.protocols import EpisodePart, Learner, VecEnv
from learning.validation import check_int

#: What the loop times per iteration (logged as ``perf/<name>_share``): the env's step as a whole, the
#: learner's ``act`` and ``process_step``, and its update. An env with a ``timings`` dict (cumulative
#: seconds, e.g. physics / task / reset) adds ``perf/env_<name>_share``.
TIMERS = ("env", "inference", "update")
#: The most iterations or samples a checkpoint may claim (10^12: about a thousand years at 30 k samples/s).
MAX_SAMPLES = 10**12
#: the ended episodes' values the loop logs as iteration means (``episode/<key>``)
EPISODE_KEYS = ("return", "length", "completed", "vx_abs_err", "vy_abs_err", "wz_abs_err")


@dataclass(frozen=True)
class RunnerConfig:
    """Loop settings.

    Attributes:
        total_samples: stop after this many env steps (all envs counted).
        checkpoint_every: iterations between checkpoints.
        keep_checkpoints: how many recent checkpoints to keep.
        progress: show a progress bar with ETA.
        env_groups: split the envs into this many groups, stepped as a pipeline: one group's physics
            runs in the background while the learner acts for the next group and the env finishes the
            previous one (double-buffered sampling; docs/learning.md).
        max_wall_time: a training-time budget [s] as well: the run also ends at the first iteration whose
            summed wall time (the ``wall_time`` column, across resumes) reaches it. None: samples only.
    """

    total_samples: int
    checkpoint_every: int = 10
    keep_checkpoints: int = 3
    progress: bool = True
    env_groups: int = 1
    max_wall_time: float | None = None

    def __post_init__(self) -> None:
        for name in ("total_samples", "checkpoint_every", "keep_checkpoints", "env_groups"):
            check_int("RunnerConfig", name, getattr(self, name), 1)
        budget = self.max_wall_time
        if budget is not None and (isinstance(budget, bool) or not isinstance(budget, (int, float))
                                   or not math.isfinite(budget) or budget <= 0):
            raise ValueError(f"RunnerConfig.max_wall_time must be a finite number of seconds > 0 or None, "
                             f"got {budget!r}")

    def budget_spent(self, samples: int, wall_time: float) -> str | None:
        """The budget a run at ``samples`` and ``wall_time`` [s] has spent: ``"samples"``, ``"wall_time"`` or None."""
        if samples >= self.total_samples:
            return "samples"
        if self.max_wall_time is not None and wall_time >= self.max_wall_time:
            return "wall_time"
        return None


def group_slices(num_envs: int, groups: int) -> list[slice]:
    """``groups`` contiguous slices covering ``num_envs`` envs, sizes differing by at most one."""
    if not 1 <= groups <= num_envs:
        raise ValueError(f"env_groups must be in [1, num_envs={num_envs}], got {groups}")
    bounds = np.linspace(0, num_envs, groups + 1).round().astype(int)
    return [slice(int(a), int(b)) for a, b in zip(bounds[:-1], bounds[1:], strict=True)]


def metrics_until(path: Path | str, iteration: int) -> str:
    """The text of a ``metrics.csv``: its header and its rows of iterations ``<= iteration``, as written.

    A half-written last line (a process killed mid-row) and rows that do not parse are left out.
    """
    lines = Path(path).read_text().splitlines(keepends=True)
    if lines and not lines[-1].endswith("\n"):
        lines.pop()
    if not lines:
        return ""
    column = lines[0].rstrip("\r\n").split(",").index("iteration")
    kept = lines[:1]
    for line in lines[1:]:
        fields = line.split(",")
        try:
            if len(fields) > column and int(float(fields[column])) <= iteration:
                kept.append(line)
        except ValueError:
            continue
    return "".join(kept)


def _apply(target: Any, state: Any, path: Path, what: str) -> None:
    """``target.load_state_dict(state)`` with shape and key errors turned into one line naming the file."""
    try:
        target.load_state_dict(state)
    except (RuntimeError, KeyError, ValueError, TypeError) as err:
        text = " ".join(str(err).split())
        if "size mismatch" in text:
            reason = "wrong shape: " + text[text.index("size mismatch"):][:200]
        elif isinstance(err, KeyError):
            reason = f"missing key {err}"
        else:
            reason = text[:200]
        raise CheckpointError(f"checkpoint {path}: {what}: {reason}") from None


#: What a run folder holds, by kind: a stray FIFO, device or link in their place would block or redirect a write.
RUN_ENTRIES = {"metrics.csv": "file", "tb": "folder", "checkpoints": "folder"}


def _check_run_entries(out_dir: Path) -> None:
    """Refuse a run folder whose ``metrics.csv``, ``tb`` or ``checkpoints`` is a link or of the wrong kind.

    Raises:
        ValueError: One line naming the entry.
    """
    for name, kind in RUN_ENTRIES.items():
        path = out_dir / name
        if not (path.exists() or path.is_symlink()):
            continue
        right = path.is_file() if kind == "file" else path.is_dir()
        if path.is_symlink() or not right:
            raise ValueError(f"{path}: not a regular {kind} (a link, FIFO or device), which a run would block on or "
                             f"write through; move it away")


class Runner:
    """Owns the loop for ``learner`` (+ ``parts``) on ``env``, writing into ``out_dir``.

    ``out_dir`` receives ``tb/`` (TensorBoard), ``metrics.csv``, ``checkpoints/`` and whatever the
    caller writes there (config, exports). SIGINT/SIGTERM stop the loop after the current step with a
    checkpoint that resumes exactly (:class:`learning.interrupts.DeferredSignals`).
    """

    def __init__(self, env: VecEnv, learner: Learner, parts: list[EpisodePart], cfg: RunnerConfig,
                 out_dir: Path | str, config: dict[str, Any]) -> None:
        self.env, self.learner, self.parts, self.cfg = env, learner, parts, cfg
        self.out_dir = Path(out_dir)
        _check_run_entries(self.out_dir)
        self.config = config
        self.iteration = 0
        self.samples = 0
        self.wall_time = 0.0
        self.obs: np.ndarray | None = None
        self._stop = False
        self._timers = dict.fromkeys(TIMERS, 0.0)
        self._reset_stats()
        env.set_reset_request(self._request if parts else None)
        self._writer = None
        self._csv_keys: list[str] | None = None
        self._resumed_at: tuple[int, int] | None = None  # (iteration, samples) of the checkpoint resumed from
        self._metrics_trimmed = False
        self._env_timings: dict[str, float] = dict(getattr(env, "timings", None) or {})
        self._groups = group_slices(env.num_envs, cfg.env_groups)

    # -- reset requests and episodes ---------------------------------------------------------------
    def _request(self, env_ids: np.ndarray) -> dict[str, np.ndarray]:
        merged: dict[str, np.ndarray] = {}
        for part in self.parts:
            merged.update(part.request(env_ids))
        return merged

    def _reset_stats(self) -> None:
        self._term_sums = {name: 0.0 for name in self.env.reward_terms}
        self._steps_in_iter = 0
        self._episodes: dict[str, list[np.ndarray]] = {}

    # -- persistence -------------------------------------------------------------------------------
    def state_dict(self) -> dict[str, Any]:
        """The full checkpoint: learner, parts, env, loop counters, current observations, config."""
        return {
            "format": CHECKPOINT_FORMAT,
            "version": CHECKPOINT_VERSION,
            "algo_name": self.learner.name,
            "algo": self.learner.state_dict(),
            "parts": {part.name: part.state_dict() for part in self.parts},
            "env": self.env.state_dict(),
            "runner": {
                "iteration": self.iteration,
                "samples": self.samples,
                "wall_time": self.wall_time,
                "obs": self.obs,
                "term_sums": dict(self._term_sums),
                "steps_in_iter": self._steps_in_iter,
                "episodes": {k: list(v) for k, v in self._episodes.items()},
                "timers": dict(self._timers),
                "csv_keys": self._csv_keys,
            },
            "config": self.config,
        }

    def save(self, path: Path | str | None = None) -> Path:
        """Write a checkpoint atomically (default: ``checkpoints/ckpt_<iteration>_<samples>.pt``); prune old ones."""
        name = f"ckpt_{self.iteration:06d}_{self.samples:010d}.pt"
        path = Path(path) if path else self.out_dir / "checkpoints" / name
        save_checkpoint(self.state_dict(), path)
        for old in checkpoint_files(self.out_dir)[: -self.cfg.keep_checkpoints]:
            old.unlink()
        return path

    def init_from(self, path: Path | str) -> None:
        """Start this (new) run from another run's learner: :data:`INIT_KEYS` of its checkpoint (fine-tuning).

        Counters, environments, parts, rollouts and replay start fresh; ``path`` is a checkpoint file, a run
        folder (its newest checkpoint) or a shipped weights file (``policy.pt``: the networks and normaliser,
        with a fresh optimiser). Errors name the file and the problem.
        """
        path = Path(path)
        if path.is_dir():
            found = latest_checkpoint(path)
            if found is None:
                raise CheckpointError(f"checkpoint {path}/checkpoints: no checkpoint to start from")
            path = found
        data = load_networks(path)
        if data["algo_name"] != self.learner.name:
            raise CheckpointError(f"checkpoint {path}: algorithm '{data['algo_name']}', not '{self.learner.name}'")
        state = self.learner.state_dict()
        state.update({k: v for k, v in data["algo"].items() if k in INIT_KEYS})
        _apply(self.learner, state, path, "algo")

    def load(self, path: Path | str, data: dict[str, Any] | None = None) -> None:
        """Continue from a checkpoint written by :meth:`save` (errors name the file and the problem).

        ``data``: the file's content when the caller has already read it.
        """
        path = Path(path)
        data = load_checkpoint(path) if data is None else data
        if data["algo_name"] != self.learner.name:
            raise CheckpointError(f"checkpoint {path}: algorithm '{data['algo_name']}', not '{self.learner.name}'")
        _apply(self.learner, data["algo"], path, "algo")
        for part in self.parts:
            if part.name not in data["parts"]:
                raise CheckpointError(f"checkpoint {path}: missing key 'parts.{part.name}'")
            _apply(part, data["parts"][part.name], path, f"parts.{part.name}")
        _apply(self.env, data["env"], path, "env")
        r = data["runner"]
        try:
            self.iteration, self.samples, self.wall_time = int(r["iteration"]), int(r["samples"]), float(r["wall_time"])
            self.obs = r["obs"]
            self._term_sums, self._steps_in_iter = dict(r["term_sums"]), int(r["steps_in_iter"])
            self._episodes = {k: list(v) for k, v in r["episodes"].items()}
            self._timers = {**dict.fromkeys(TIMERS, 0.0), **{k: v for k, v in r["timers"].items() if k in TIMERS}}
            self._csv_keys = r["csv_keys"]
        except (KeyError, TypeError, ValueError, AttributeError) as err:
            raise CheckpointError(f"checkpoint {path}: bad 'runner' entry ({type(err).__name__}: {err})") from None
        counts = {"iteration": self.iteration, "samples": self.samples}
        bad = next((k for k, v in counts.items() if not 0 <= v <= MAX_SAMPLES), None)
        if bad is not None or not (math.isfinite(self.wall_time) and self.wall_time >= 0):
            what = f"runner.{bad} = {counts[bad]}" if bad else f"runner.wall_time = {self.wall_time}"
            raise CheckpointError(f"checkpoint {path}: {what} is out of range (0 to {MAX_SAMPLES:.0e})")
        if self.samples < self.iteration:
            raise CheckpointError(f"checkpoint {path}: runner.samples = {self.samples} is fewer than its "
                                  f"iterations ({self.iteration}): every iteration collects samples")
        if self.obs is None or np.shape(self.obs) != (self.env.num_envs, self.env.obs_dim):
            raise CheckpointError(f"checkpoint {path}: wrong shape for runner.obs: {np.shape(self.obs)}")
        # what the logs keep: the checkpoint's iterations and samples (a killed run logged beyond them)
        self._resumed_at = (self.iteration, self.samples)

    def resume(self) -> tuple[Path, list[str]] | None:
        """Continue from the newest readable checkpoint of ``out_dir``: its path and the newer ones skipped.

        A truncated or corrupt newer checkpoint (a crash while the disk filled up) is set aside as
        ``*.corrupt`` and the next older one is used (:func:`learning.checkpoint.newest_readable_checkpoint`).
        None when the run has no checkpoint yet.
        """
        found = newest_readable_checkpoint(self.out_dir)
        if found is None:
            return None
        path, data, skipped = found
        self.load(path, data)
        return path, skipped

    # -- logging -----------------------------------------------------------------------------------
    def _log(self, row: dict[str, float]) -> None:
        if self._writer is None:
            from torch.utils.tensorboard import SummaryWriter

            # Scalars are logged at the sample count: a resumed run hides what the lost iterations logged
            # after its checkpoint (steps > samples), so its curves read as one uninterrupted run.
            purge_step = self._resumed_at[1] + 1 if self._resumed_at else None
            self._writer = SummaryWriter(str(self.out_dir / "tb"), purge_step=purge_step)
        for key, value in row.items():
            if key != "iteration" and value is not None and np.isfinite(value):
                self._writer.add_scalar(key, value, self.samples)
        for part in self.parts:  # distributions (the initial-state agent's) as TensorBoard histograms
            if hasattr(part, "log_histograms"):
                shape, names = getattr(self.env, "initial_state_grid", (None, None))
                part.log_histograms(self._writer, self.samples, shape, names)
        path = self.out_dir / "metrics.csv"
        if self._resumed_at and not self._metrics_trimmed:
            self._trim_metrics(path, self._resumed_at[0])
        if self._csv_keys is None:
            self._csv_keys = list(row)
        write_header = not path.exists()
        with path.open("a", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=self._csv_keys, extrasaction="ignore")
            if write_header:
                writer.writeheader()
            writer.writerow({k: row.get(k, math.nan) for k in self._csv_keys})

    def _trim_metrics(self, path: Path, iteration: int) -> None:
        """Drop the rows after ``iteration`` (the checkpoint's) and a half-written last line from ``metrics.csv``."""
        self._metrics_trimmed = True
        if path.is_file():
            write_atomic_bytes(metrics_until(path, iteration).encode(), path)

    def _iteration_row(self, update_stats: dict[str, float], part_stats: dict[str, float], elapsed: float,
                       samples: int) -> dict[str, float]:
        steps = max(self._steps_in_iter, 1)
        row: dict[str, float] = {"iteration": self.iteration, "samples": self.samples, "wall_time": self.wall_time}
        row["perf/samples_per_s"] = samples / max(elapsed, 1e-9)
        for key, value in self._timers.items():
            row[f"perf/{key}_share"] = value / max(elapsed, 1e-9)
        env_timings = getattr(self.env, "timings", None)  # the env's own split of its step, if it keeps one
        if env_timings is not None:
            for key, value in env_timings.items():
                row[f"perf/env_{key}_share"] = (value - self._env_timings.get(key, 0.0)) / max(elapsed, 1e-9)
            self._env_timings = dict(env_timings)
        for name, total in self._term_sums.items():
            row[f"reward/{name}"] = total / steps
        episodes = {k: np.concatenate(v) for k, v in self._episodes.items() if v}
        groups = {"episode": np.ones(len(episodes.get("length", [])), dtype=bool)}
        if getattr(self.learner, "mean_action_envs", 0):  # the mean-action envs' episodes on their own too
            groups["episode_mean_action"] = episodes.get("mean_action", np.zeros(0, dtype=bool))
        for group, rows in groups.items():
            for key in EPISODE_KEYS:
                values = episodes.get(key)
                values = values[rows] if values is not None and len(values) else None
                row[f"{group}/{key}"] = float(np.mean(values)) if values is not None and len(values) else math.nan
            row[f"{group}/count"] = float(rows.sum())
        row.update(update_stats)
        row.update(part_stats)
        return row

    # -- the loop ----------------------------------------------------------------------------------
    def _step_all(self) -> None:
        """One step of every env: act, step, record."""
        t0 = time.perf_counter()
        actions = self.learner.act(self.obs)
        t1 = time.perf_counter()
        obs, reward, terminated, truncated, info = self.env.step(actions)
        t2 = time.perf_counter()
        self.learner.process_step(reward, terminated, truncated, info)
        t3 = time.perf_counter()
        self._timers["inference"] += (t1 - t0) + (t3 - t2)
        self._timers["env"] += t2 - t1
        self.obs = obs
        self._record(info, 1.0)

    def _step_groups(self) -> None:
        """One step of every env, group by group, as a pipeline.

        Each group's physics starts as soon as its actions are known, so it runs while the learner acts
        for the next group and while the env finishes the previous one. The order of every call on this
        thread is fixed, so a run is the same whether the env steps its physics in the background or not.
        """
        assert self.obs is not None
        env, learner, timers = self.env, self.learner, self._timers
        for envs in self._groups:
            t0 = time.perf_counter()
            actions = learner.act(self.obs[envs], envs)
            t1 = time.perf_counter()
            env.step_async(actions, envs)
            timers["inference"] += t1 - t0
            timers["env"] += time.perf_counter() - t1
        obs = np.empty_like(self.obs)
        for envs in self._groups:
            t1 = time.perf_counter()
            obs[envs], reward, terminated, truncated, info = env.step_wait(envs)
            t2 = time.perf_counter()
            learner.process_step(reward, terminated, truncated, info, envs)
            timers["env"] += t2 - t1
            timers["inference"] += time.perf_counter() - t2
            self._record(info, len(reward) / env.num_envs)
        self.obs = obs

    def _record(self, info: dict[str, Any], share: float) -> None:
        """Fold one step's reward terms (of a ``share`` of the envs) and ended episodes into the iteration."""
        for name in self._term_sums:
            self._term_sums[name] += share * float(np.mean(info["reward_terms"][name]))
        episodes = info.get("episodes")
        if episodes is not None and len(episodes.get("length", ())):
            mean_action_envs = getattr(self.learner, "mean_action_envs", 0)
            if mean_action_envs:  # the learner's last envs act with its mean action: say which episodes
                episodes = {**episodes, "mean_action": np.asarray(episodes["env_ids"]) >= self.env.num_envs
                            - mean_action_envs}
            for key, value in episodes.items():
                self._episodes.setdefault(key, []).append(np.asarray(value))
            for part in self.parts:
                part.on_episodes(episodes)

    def _checkpoint(self) -> None:
        """Flush the logs, then save: what a checkpoint covers is on disk before it (kill -9 loses no log)."""
        if self._writer is not None:
            self._writer.flush()
        self.save()

    def request_stop(self) -> None:
        """Stop after the current step with a checkpoint that resumes exactly (what SIGINT/SIGTERM do)."""
        self._stop = True

    def train(self) -> dict[str, Any]:
        """Run until a budget is spent (or a signal); return the last logged row, the stop reason and the budget.

        ``reason`` is ``"done"`` (``budget`` then names the one spent: samples or wall time) or ``"signal"``.
        """
        self.out_dir.mkdir(parents=True, exist_ok=True)
        stack = contextlib.ExitStack()
        signals = stack.enter_context(DeferredSignals())
        bar = None
        if self.cfg.progress:
            from tqdm import tqdm

            bar = tqdm(total=self.cfg.total_samples, initial=min(self.samples, self.cfg.total_samples), unit="sample",
                       unit_scale=True, dynamic_ncols=True)
        if self.obs is None:
            self.obs = self.env.reset()
        last_row: dict[str, float] = {}
        reason = "done"
        try:
            iter_start, iter_samples = time.perf_counter(), 0
            while self.cfg.budget_spent(self.samples, self.wall_time) is None:
                if self._stop or signals.received is not None:
                    reason = "signal"
                    break
                if len(self._groups) == 1:
                    self._step_all()
                else:
                    self._step_groups()
                self.samples += self.env.num_envs
                iter_samples += self.env.num_envs
                self._steps_in_iter += 1
                if bar is not None:
                    bar.update(self.env.num_envs)
                if self.learner.ready:
                    t4 = time.perf_counter()
                    stats = self.learner.update(self.obs)
                    part_stats: dict[str, float] = {}
                    for part in self.parts:
                        part_stats.update(part.update())
                    self._timers["update"] += time.perf_counter() - t4
                    self.iteration += 1
                    elapsed = time.perf_counter() - iter_start
                    self.wall_time += elapsed
                    last_row = self._iteration_row(stats, part_stats, elapsed, iter_samples)
                    self._log(last_row)
                    if bar is not None:
                        bar.set_postfix(len=f"{last_row['episode/length']:.0f}",
                                        vel=f"{last_row.get('reward/velocity_tracking', math.nan):.2f}")
                    self._timers = dict.fromkeys(self._timers, 0.0)
                    self._reset_stats()
                    if self.iteration % self.cfg.checkpoint_every == 0:
                        self._checkpoint()
                    iter_start, iter_samples = time.perf_counter(), 0
            self._checkpoint()
        finally:
            stack.close()
            if bar is not None:
                bar.close()
            if self._writer is not None:
                self._writer.flush()
        return {"reason": reason, "budget": self.cfg.budget_spent(self.samples, self.wall_time), "last": last_row,
                "samples": self.samples, "iteration": self.iteration, "wall_time": self.wall_time}
