"""``biped bench env`` and ``biped bench train``: the task step and training against bare ``mujoco.rollout``."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np

from biped.eval.machine import raw_rollout_rate
from biped.task.config import default_config
from biped.task.walking import OmniWalkTask


def _env_rate(task: OmniWalkTask, steps: int, rng: np.random.Generator) -> tuple[float, dict[str, float]]:
    for key in task.timings:
        task.timings[key] = 0.0
    actions = rng.uniform(-0.3, 0.3, size=(steps, task.num_envs, task.action_dim))
    start = time.perf_counter()
    for k in range(steps):
        task.step(actions[k])
    elapsed = time.perf_counter() - start
    return task.num_envs * steps / elapsed, {key: value / elapsed for key, value in task.timings.items()}


def bench_env(env_counts: tuple[int, ...] = (64, 256), steps: int = 150, rounds: int = 5,
              nthread: int | None = None, task_overrides: dict[str, Any] | None = None) -> dict[str, Any]:
    """Raw ``mujoco.rollout`` physics against the full task step, in interleaved pairs.

    Each round measures raw physics and then the env back to back, so that load changes on the
    machine hit both; the reported ratio is the median of the per-round ratios, the rates are
    medians too. Returns per env count: ``raw_samples_per_s``, ``env_samples_per_s``, ``ratio``, the
    env step's time shares (physics / task / reset) and memory per env; the top level repeats the
    figures of the largest count. ``task_overrides`` change the task config (e.g. ``physics_dt``).
    """
    results: dict[str, Any] = {"per_num_envs": {}, "task_overrides": dict(task_overrides or {})}
    rng = np.random.default_rng(0)
    for n in env_counts:
        task = OmniWalkTask(default_config(**{**(task_overrides or {}), "num_envs": n, "nthread": nthread}))
        _env_rate(task, 10, rng)  # warm-up
        raw, env, shares = [], [], []
        for _ in range(rounds):
            raw.append(raw_rollout_rate(task, steps))
            rate, shares_k = _env_rate(task, steps, rng)
            env.append(rate)
            shares.append(shares_k)
        ratios = np.array(env) / np.array(raw)
        mid = int(np.argsort(ratios)[len(ratios) // 2])
        entry = {
            "num_envs": n,
            "nthread": task.sim.nthread,
            "substeps": task.sim.substeps,
            "physics_dt": task.sim.dt,
            "raw_samples_per_s": float(np.median(raw)),
            "env_samples_per_s": float(np.median(env)),
            "ratio": float(np.median(ratios)),
            "ratio_min": float(ratios.min()),
            "ratio_max": float(ratios.max()),
            "time_shares": shares[mid],
            "memory_per_env_bytes": task.memory_per_env_bytes(),
        }
        results["per_num_envs"][str(n)] = entry
        task.close()
    last = results["per_num_envs"][str(env_counts[-1])]
    results.update({k: last[k] for k in ("raw_samples_per_s", "env_samples_per_s", "ratio")})
    return results


def bench_train(algo: str = "ppo", iterations: int = 2, num_envs: int = 64, num_steps: int = 512,
                learner: dict[str, Any] | None = None, task_overrides: dict[str, Any] | None = None,
                env_groups: int = 1) -> dict[str, Any]:
    """End-to-end training samples/s at the defaults (all of collection and update), with its breakdown.

    Runs ``iterations`` full iterations in a temporary folder and reports the last one (the first
    carries start-up costs; with ``async_update`` in ``learner``, the last iteration's collection overlaps
    the update of the one before, as in a long run). Right after, bare ``mujoco.rollout`` on the same task gives
    ``raw_physics_samples_per_s``: this machine's speed in the same minutes (a shared VM drifts), so
    that ``train_vs_raw`` compares runs taken at different times.
    """
    import tempfile

    from biped.apps.train_settings import TrainSettings
    from biped.apps.training import build_runner

    settings = TrainSettings(algo=algo, total_samples=iterations * num_envs * num_steps, num_envs=num_envs,
                             learner={"num_steps": num_steps, **(learner or {})}, checkpoint_every=10**6,
                             task={"reference_dataset": None, **(task_overrides or {})}, env_groups=env_groups)
    with tempfile.TemporaryDirectory() as folder:
        runner, env = build_runner(settings, Path(folder), progress=False)
        try:
            summary = runner.train()
            raw = raw_rollout_rate(env.task, 300)
        finally:
            env.task.close()
    last = summary["last"]
    rate = last["perf/samples_per_s"]
    return {
        "algo": algo,
        "num_envs": num_envs,
        "num_steps": num_steps,
        "samples_per_s": rate,
        "env_share": last["perf/env_share"],
        "physics_share": last["perf/env_physics_share"],
        "task_share": last["perf/env_task_share"],
        "reset_share": last["perf/env_reset_share"],
        "inference_share": last["perf/inference_share"],
        "update_share": last["perf/update_share"],
        "raw_physics_samples_per_s": raw,
        "train_vs_raw": rate / raw,
        # the env step inside training (physics, task code, resets) and its physics alone, against bare rollout
        "env_vs_raw": rate / last["perf/env_share"] / raw,
        # with groups, the env's physics timer holds the main thread's wait for physics, not physics
        "physics_vs_raw": rate / last["perf/env_physics_share"] / raw if env_groups == 1 else float("nan"),
        "update_s_per_1k_samples": 1000.0 * last["perf/update_share"] / rate,
    }
