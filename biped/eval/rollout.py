"""Policies in the walking task: one robot for ``biped play``, and N robots on a scenario, recorded as traces."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from biped.core.cores import usable_cores
from biped.core.memory import check_memory
from biped.core.periods import CONTROL_DT
from biped.core.progress import progress_iter
from biped.eval.policy import check_policy
from biped.eval.recorder import RolloutRecord
from biped.eval.scenarios import Scenario
from biped.eval.trace import Trace
from biped.task.config import TaskConfig, config_from_dict
from biped.task.starts import InitialStates
from biped.task.walking import OmniWalkTask

#: Task config keys of a policy's training run that an evaluation replaces with its own.
RUN_SPECIFIC_KEYS = ("num_envs", "nthread", "seed", "episode_steps", "command_resample_steps",
                     "domain_randomization", "terrain", "reference_dataset")


def evaluation_config(task_overrides: dict[str, Any] | None, num_envs: int, nthread: int, seed: int,
                      episode_steps: int, conditions: Mapping[str, Any] | None = None) -> TaskConfig:
    """The task config of an evaluation: a policy's training config without its :data:`RUN_SPECIFIC_KEYS`.

    Evaluations start every round from the noisy stand (no reference dataset is loaded or generated),
    keep the commands they set (no resampling), observe what the actor observes (no critic's blocks) and
    run on flat ground without domain randomization, unless
    ``conditions`` (task keys such as ``domain_randomization``, ``terrain``, ``physics_dt``: a stress
    condition, ``biped.eval.stress``) say otherwise; they go on last.
    """
    keep = {k: v for k, v in (task_overrides or {}).items() if k not in RUN_SPECIFIC_KEYS}
    return config_from_dict({**keep, "num_envs": num_envs, "nthread": nthread, "seed": seed,
                             "episode_steps": episode_steps, "command_resample_steps": 0, "reference_dataset": None,
                             "critic_observation": "actor", **(conditions or {})})


def check_command(command: Any, cfg: TaskConfig) -> None:
    """Raise ``ValueError`` (one line) unless ``command`` is (vx, vy, ωz) within the range the policy trained on.

    A policy knows nothing of commands outside ``[cfg.command_low, cfg.command_high]``; what it does there
    is not a measurement of it.
    """
    cmd = np.asarray(command, dtype=np.float64)
    low, high = np.asarray(cfg.command_low), np.asarray(cfg.command_high)
    if cmd.shape != (3,) or not np.all(np.isfinite(cmd)):
        raise ValueError(f"command must be three finite numbers (vx [m/s], vy [m/s], wz [rad/s]), got {command!r}")
    if np.any(cmd < low) or np.any(cmd > high):
        ranges = ", ".join(f"{n} in [{lo:g}, {hi:g}]" for n, lo, hi in zip(("vx", "vy", "wz"), low, high, strict=True))
        raise ValueError(f"command ({', '.join(f'{c:g}' for c in cmd)}) lies outside what the policy was trained "
                         f"for: {ranges}")


#: What one recorded step of :func:`rollout_policy` holds at most [bytes]: qpos, command, errors, fall flag as
#: small arrays in lists (object headers included), then their stacked copies.
_PLAY_STEP_BYTES = 1024


def check_rollout_memory(episodes: int, steps: int) -> None:
    """A one-line ``MemoryError`` when :func:`rollout_scenario`'s records of ``episodes`` × ``steps`` cannot fit."""
    check_memory(2 * 80 * 8 * (steps + 1) * episodes, f"{episodes} episodes of {steps} steps")


def rollout_policy(policy: Callable[[np.ndarray], np.ndarray], task_overrides: dict[str, Any], steps: int,
                   command: np.ndarray | None, seed: int = 0) -> tuple[OmniWalkTask, np.ndarray, dict[str, np.ndarray]]:
    """One robot for ``steps`` policy steps; returns the task, qpos per step and per-step records."""
    check_memory(_PLAY_STEP_BYTES * (steps + 1), f"{steps:,} policy steps of one robot")  # before any work
    cfg = evaluation_config(task_overrides, 1, 1, seed, steps + 1)
    if command is not None:
        check_command(command, cfg)
    task = OmniWalkTask(cfg)
    if command is not None:
        init = task.default_initial_states(1)
        init = InitialStates(init.qpos, init.qvel, np.asarray(command, dtype=np.float64)[None], init.gait_time)
        obs = task.reset(initial_states=init)
    else:
        obs = task.reset()
    qpos, records = [task.sim.qpos[0].copy()], {"command": [], "tracking_abs_err": [], "fell": []}
    for _ in progress_iter(range(steps), "rollout"):
        obs, _, terminated, _, info = task.step(policy(obs))
        qpos.append(task.sim.qpos[0].copy())
        records["command"].append(task.command[0].copy())
        records["tracking_abs_err"].append(info["tracking_abs_err"][0])
        records["fell"].append(bool(terminated[0]))
    return task, np.array(qpos), {k: np.array(v) for k, v in records.items()}


def rollout_scenario(
    policy: Any,
    scenario: Scenario,
    episodes: int = 3,
    steps: int = 1800,
    task_overrides: dict[str, Any] | None = None,
    seed: int = 0,
    nthread: int | None = None,
    conditions: Mapping[str, Any] | None = None,
) -> list[Trace]:
    """Run a policy on a scenario: ``episodes`` robots batched in one task, ``steps`` policy steps each.

    Rounds last ``scenario.round_steps`` (the task truncates and resets then, and after falls); the scenario's
    commands are set after every step for the next one (the task's own command resampling is off), so the
    policy sees a new command one step after it starts, as it does in training. Domain randomization is off.

    Args:
        policy: Callable ``(N, obs_dim) float32 → (N, 10)``, e.g. ``biped.eval.policy.OnnxPolicy``.
        scenario: The command schedule.
        episodes: Robots (one trace each).
        steps: Policy steps per robot.
        task_overrides: Task config of the policy's training run (``resolve_policy``); run-specific keys
            (envs, threads, seed, episode length, resampling, randomization, reference dataset) are replaced.
        seed: Task seed (reset noise).
        nthread: Rollout threads (default: min(episodes, cores)).
        conditions: Task keys applied last (:func:`evaluation_config`): a perturbation, terrain, physics rate.

    Returns:
        One :class:`Trace` per robot, ``steps + 1`` samples (the initial state first).

    Raises:
        ValueError: The policy's input or output size does not fit the task (one line).
    """
    if episodes < 1 or steps < 1:
        raise ValueError(f"episodes and steps must be >= 1, got {episodes} and {steps}")
    threads = nthread or max(1, min(episodes, usable_cores()))
    cfg = evaluation_config(task_overrides, episodes, threads, seed, scenario.round_steps, conditions)
    # the records below and the traces copied from them: about 2 x 80 float64 per robot and sample
    check_rollout_memory(episodes, steps)
    task = OmniWalkTask(cfg)
    try:
        ids = np.arange(episodes)
        round_index = np.zeros(episodes, dtype=np.int64)

        def initial_states(env_ids: np.ndarray) -> InitialStates:
            init = task.default_initial_states(len(env_ids))
            cmd = scenario.commands(env_ids, round_index[env_ids], np.zeros(len(env_ids), dtype=np.int64),
                                    init.qpos[:, :3], np.zeros(len(env_ids)))
            return InitialStates(init.qpos, init.qvel, cmd, init.gait_time)

        def on_reset(env_ids: np.ndarray) -> InitialStates:
            round_index[env_ids] += 1
            return initial_states(env_ids)

        obs = task.reset(initial_states=initial_states(ids))
        check_policy(policy, obs, task.action_dim)
        task.initial_state_fn = on_reset
        record = RolloutRecord(task, steps + 1)
        falls = np.zeros(episodes, dtype=np.int64)
        fall_times: list[list[float]] = [[] for _ in range(episodes)]
        record.record(0, task.command.copy(), round_index)
        for k in progress_iter(range(1, steps + 1), f"{scenario.name}: {episodes} robots"):
            active = task.command.copy()
            obs, _, terminated, truncated, _ = task.step(policy(obs))
            for i in np.flatnonzero(terminated):
                falls[i] += 1
                fall_times[i].append(k * CONTROL_DT)
            done = terminated | truncated
            # a robot that ended this step was reset inside it: the sample is its next round's first state
            record.record(k, np.where(done[:, None], task.command, active), round_index)
            task.set_commands(ids, scenario.commands(ids, round_index, task.episode_step, task.state.p_world_trunk,
                                                     task.state.yaw))
        return record.traces(scenario, falls, fall_times)
    finally:
        task.close()
