"""Training runs: the walking task meets the learners, with checkpoints and exact resume (``biped train``).

This module sits above both ``biped.task`` and ``learning``: it is where the two meet (only ``biped.apps``
imports ``learning``). The command line is :mod:`biped.apps.train`, which loads this module only to run.
"""

from __future__ import annotations

import dataclasses
import json
import shutil
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from biped.apps.train_defaults import tuned_defaults
from biped.apps.train_settings import TrainSettings
from biped.core.io import read_json, save_json, sha256_file
from biped.core.memory import check_memory
from biped.core.robots import UNNAMED_ROBOT, check_same_robot, file_hashes, get_robot
from biped.core.validate import check_values
from biped.eval.machine import record_machine
from biped.task.config import TaskConfig, config_from_dict, config_to_dict
from biped.task.vec_env import TaskEnv
from biped.task.walking import OmniWalkTask
from learning.checkpoint import latest_checkpoint, remove_temporaries
from learning.curriculum import CurriculumConfig
from learning.export import export_onnx, verify_onnx
from learning.init_state import InitStateConfig
from learning.interrupts import DeferredSignals
from learning.ppo import check_device
from learning.registry import (
    CURRICULUM,
    AlgorithmSpec,
    ablate,
    build,
    derived_defaults,
    get_algorithm,
    learner_config,
    learner_config_class,
)
from learning.run_lock import RunLock
from learning.runner import Runner, RunnerConfig
from learning.sac import SACConfig


def _configs(settings: TrainSettings) -> tuple[AlgorithmSpec, dict[str, Any], TaskConfig]:
    """The algorithm spec, the learner overrides and the task config that ``settings`` ask for (all checked)."""
    spec, ablation_overrides = ablate(get_algorithm(settings.algo), settings.ablations)
    check_values(learner_config_class(spec), settings.learner, owner="learner")
    for key, flag in (("num_envs", "--envs"), ("seed", "--seed")):
        if key in settings.task:
            raise ValueError(f"task.{key}: a run sets it with {flag} (TrainSettings.{key}), not in the task config")
    check_device(settings.device)
    # Training draws starts from the reference dataset (generated on first use, ~30 s) unless told otherwise.
    task_cfg = config_from_dict({"reference_dataset": "default", **settings.task, "num_envs": settings.num_envs,
                                 "seed": settings.seed})
    learner = {**derived_defaults(spec, settings.num_envs), **tuned_defaults(settings.algo), **ablation_overrides,
               **settings.learner}
    return spec, learner, task_cfg


#: the initial-state agent's settings before runs recorded their parts (#19 added per-cell credit and a floor)
_INIT_STATE_BEFORE_PARTS = {"credit": "shared", "min_entropy": 0.0}

#: the episode-level parts whose settings a run may override (``--parts``), and their config classes
PART_CONFIGS: dict[str, type] = {"curriculum": CurriculumConfig, "init_state": InitStateConfig}


def part_configs(spec: AlgorithmSpec, settings: TrainSettings) -> dict[str, Any]:
    """The configs of ``spec``'s parts: the registry's defaults, seeded from the run's seed, with ``settings.parts``.

    An override for a part the algorithm lacks, or an unknown key or a bad value in one, is a one-line error.
    """
    if not isinstance(settings.parts, dict):
        raise ValueError(f"parts must be an object of part name → settings, got {settings.parts!r}")
    for name, values in settings.parts.items():
        if name not in PART_CONFIGS:
            raise ValueError(f"parts: unknown part '{name}' (known: {', '.join(PART_CONFIGS)})")
        if name not in spec.parts:
            raise ValueError(f"parts.{name}: {spec.name} has no {name} part "
                             f"(its parts: {', '.join(spec.parts) or 'none'})")
        if not isinstance(values, dict):
            raise ValueError(f"parts.{name} must be an object of settings, got {values!r}")
        check_values(PART_CONFIGS[name], values, owner=f"parts.{name}")
    defaults = {"curriculum": dataclasses.asdict(dataclasses.replace(CURRICULUM, seed=settings.seed)),
                "init_state": {"seed": settings.seed + 1}}
    configs = {}
    for name in spec.parts:
        values = {**defaults[name], **settings.parts.get(name, {})}
        configs[name] = PART_CONFIGS[name](**{k: tuple(v) if isinstance(v, list) else v for k, v in values.items()})
    return configs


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
    parts_now = {name: dataclasses.asdict(cfg) for name, cfg in part_configs(spec, settings).items()}
    saved_parts = saved_config.get("parts", {}) if isinstance(saved_config.get("parts"), dict) else {}
    parts = {name: changed for name in parts_now
             if isinstance(saved_parts.get(name), dict)
             and (changed := _differing(saved_parts[name], parts_now[name]))}
    if "parts" not in saved_config and "init_state" in parts_now:
        # a run from before the parts were recorded had the initial-state agent of Eq. 9 as written, unfloored
        parts["init_state"] = _differing(_INIT_STATE_BEFORE_PARTS, parts_now["init_state"])
    pinned = dataclasses.replace(
        settings, learner={**settings.learner, **learner}, task={**settings.task, **task},
        parts={**settings.parts, **{n: {**settings.parts.get(n, {}), **v} for n, v in parts.items()}})
    return pinned, ([f"learner.{k}" for k in learner] + [f"task.{k}" for k in task]
                    + [f"parts.{n}.{k}" for n, v in parts.items() for k in v])


def build_runner(settings: TrainSettings, out_dir: Path, progress: bool) -> tuple[Runner, TaskEnv]:
    """The runner (learner, parts, the task as its env) that ``settings`` ask for, and the env."""
    spec, learner_overrides, task_cfg = _configs(settings)
    part_cfgs = part_configs(spec, settings)
    num_levels = part_cfgs["curriculum"].num_levels if "curriculum" in part_cfgs else CURRICULUM.num_levels
    env = TaskEnv(OmniWalkTask(task_cfg), num_levels=num_levels)
    learner_cfg = learner_config(spec, learner_overrides)
    if getattr(learner_cfg, "symmetry_coef", 0.0) > 0 and env.mirror is None:
        raise ValueError(f"learner.symmetry_coef > 0 needs a mirror-symmetric robot: {env.mirror_refusal}")
    if isinstance(learner_cfg, SACConfig):  # the replay, and its copy while a checkpoint is written
        check_memory(2 * learner_cfg.replay_bytes(env.obs_dim, env.action_dim),
                     f"a replay of {learner_cfg.replay_capacity:,} transitions")
    learner, parts = build(spec, env.obs_dim, env.action_dim, env.num_envs, settings.seed, learner_overrides,
                           settings.device, part_options=part_cfgs, num_initial_states=env.num_initial_states,
                           mirror=env.mirror, actor_obs_dim=env.actor_obs_dim)
    robot = env.task.robot
    config = {
        "settings": dataclasses.asdict(settings),
        # what a resume, an evaluation and a shipped policy check they are given the same robot by
        "robot": {"name": robot.name, "hash": robot.content_hash, "config": str(robot.config.path),
                  "files": file_hashes(robot.config)},
        "task": config_to_dict(task_cfg),
        "algorithm": spec.name,
        "learner": dataclasses.asdict(learner_cfg),
        "parts": {name: dataclasses.asdict(cfg) for name, cfg in part_cfgs.items()},
        # what critic_dtype "auto" became on this machine (it depends on the CPU)
        "critic_hidden_dtype": str(learner.critic_hidden_dtype or "float32").removeprefix("torch."),
        "start_bank": env.bank.labels,
        "obs_layout": {k: [v.start, v.stop] for k, v in env.task.obs_layout.items()},
    }
    runner_cfg = RunnerConfig(settings.total_samples, settings.checkpoint_every, settings.keep_checkpoints, progress,
                              settings.env_groups, settings.max_wall_time)
    return Runner(env, learner, parts, runner_cfg, out_dir, config), env


def read_run_config(run_dir: Path | str) -> dict[str, Any]:
    """A run folder's ``config.json``, checked: a JSON object whose ``settings`` are valid :class:`TrainSettings`.

    Settings the file lacks (options added since the run started) take today's defaults; unknown ones are
    refused. Errors are one line naming the file.
    """
    path = Path(run_dir) / "config.json"
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no run there (config.json missing)")
    config = read_json(path)
    if not isinstance(config, dict) or not isinstance(config.get("settings"), dict):
        raise ValueError(f"{path}: not a run config (no 'settings' object)")
    for key in ("task", "learner"):
        if not isinstance(config.get(key, {}), dict):
            raise ValueError(f"{path}: '{key}' must be an object")
    try:
        check_values(TrainSettings, config["settings"], owner="settings")
    except ValueError as err:
        raise ValueError(f"{path}: {err}") from None
    return config


def _report(message: str) -> None:
    print(message, file=sys.stderr)


def _clear_logs(out_dir: Path) -> None:
    """Forget the logs of a start that never reached its first checkpoint (it is started over)."""
    (out_dir / "metrics.csv").unlink(missing_ok=True)
    shutil.rmtree(out_dir / "tb", ignore_errors=True)


def _finish(runner: Runner, env: TaskEnv, out_dir: Path, summary: dict[str, Any]) -> dict[str, Any]:
    """Export ``policy.onnx`` and write ``summary.json`` atomically, with Ctrl-C deferred until both exist."""
    with DeferredSignals():  # a stop request here waits for the few seconds the export takes
        policy = runner.learner.export_policy()
        onnx_path = export_onnx(policy, env.actor_obs_dim, out_dir / "policy.onnx")
        summary["onnx_max_abs_diff"] = verify_onnx(policy, onnx_path, env.actor_obs_dim)
        summary["files_sha256"] = {"policy.onnx": sha256_file(onnx_path)}  # what resolve_policy checks
        save_json(out_dir / "summary.json", summary)
    return summary


def _run_and_finish(runner: Runner, env: TaskEnv, out_dir: Path, before: Callable[[], None]) -> dict[str, Any]:
    """``before()`` (loading, reports), write ``config.json``, record the machine, train, export; closes the env.

    A run whose budget is already spent (a resume of a finished run) trains nothing, so records no start.
    """
    try:
        before()
        save_json(out_dir / "config.json", runner.config)
        if runner.cfg.budget_spent(runner.samples, runner.wall_time) is None:
            record_machine(out_dir, env.task)
        summary = runner.train()
    finally:
        env.task.close()
    return _finish(runner, env, out_dir, summary)


def _remove_temporaries(out_dir: Path) -> None:
    for folder in (out_dir, out_dir / "checkpoints"):
        for tmp in remove_temporaries(folder):
            _report(f"{tmp}: removed (left by a writer that was killed)")


def train(settings: TrainSettings, out_dir: Path | str, progress: bool = True) -> dict[str, Any]:
    """Start a run in ``out_dir``; export ``policy.onnx`` at the end. Returns the runner's summary.

    Holds the folder's lock throughout (:class:`learning.run_lock.RunLock`). A folder that already holds
    a run is refused, unless that run stopped before its first checkpoint (then it is started over).
    """
    out_dir = Path(out_dir)
    with RunLock(out_dir):
        if (out_dir / "config.json").exists():
            if latest_checkpoint(out_dir) is not None:
                raise ValueError(f"{out_dir}: a run already exists there (use --resume, or another --out)")
            _report(f"train: {out_dir} holds a run that stopped before its first checkpoint; starting it over")
            _clear_logs(out_dir)
        _remove_temporaries(out_dir)
        runner, env = build_runner(settings, out_dir, progress)

        def start() -> None:
            if settings.init_from is not None:
                _check_init_robot(settings.init_from, env.task.robot)
                runner.init_from(settings.init_from)
            _report(f"train: {settings.algo}, {settings.total_samples:,} samples, into {out_dir} (metrics.csv, "
                    f"checkpoints/; curves: tensorboard --logdir {out_dir / 'tb'})")

        return _run_and_finish(runner, env, out_dir, start)


def _check_init_robot(init_from: str, robot: Any) -> None:  # noqa: ANN401 - a biped.core.robots.Robot
    """Refuse weights of a run or policy made for another robot (its ``config.json``, where there is one)."""
    path = Path(init_from)
    folder = path if path.is_dir() else path.parent
    for candidate in (folder / "config.json", folder.parent / "config.json"):
        if candidate.is_file():
            config = read_json(candidate)
            if isinstance(config, dict) and isinstance(config.get("task"), dict):
                recorded = config.get("robot") if isinstance(config.get("robot"), dict) else {}
                check_same_robot(f"--init-from {init_from}", config["task"].get("robot", UNNAMED_ROBOT),
                                 recorded.get("hash"), robot, recorded.get("files"))
            return


def resume(out_dir: Path | str, total_samples: int | None = None, device: str | None = None,
           progress: bool = True, max_wall_time: float | None = None) -> dict[str, Any]:
    """Continue the run in ``out_dir`` from its newest readable checkpoint, with the run's own settings.

    ``total_samples``, ``max_wall_time`` (None: the run's own budgets) and ``device`` are the only things a
    resume may change.
    A newer checkpoint that cannot be read (a crash while the disk filled up) is set aside and reported; a
    run without a checkpoint starts from the beginning. A finished run only re-exports its policy.
    """
    out_dir = Path(out_dir)
    with RunLock(out_dir):
        saved_config = read_run_config(out_dir)
        saved = {**saved_config["settings"]}
        if total_samples is not None:
            saved["total_samples"] = total_samples
        if device is not None:
            saved["device"] = device
        if max_wall_time is not None:
            saved["max_wall_time"] = max_wall_time
        settings, pinned = keep_saved_config(TrainSettings(**saved), saved_config)
        recorded = saved_config.get("robot", {})
        if isinstance(recorded, dict) and recorded:
            _, _, task_cfg = _configs(settings)
            check_same_robot(f"{out_dir}", recorded.get("name"), recorded.get("hash"), get_robot(task_cfg.robot),
                             recorded.get("files"))
        if pinned:
            _report(f"resume: keeping this run's {', '.join(pinned)} (today's defaults differ)")
        _remove_temporaries(out_dir)
        runner, env = build_runner(settings, out_dir, progress)

        def load() -> None:
            found = runner.resume()
            if found is None:
                _report(f"resume: {out_dir} has no checkpoint yet; starting the run from the beginning")
                _clear_logs(out_dir)
                if settings.init_from is not None:
                    _check_init_robot(settings.init_from, env.task.robot)
                    runner.init_from(settings.init_from)
                return
            for skipped in found[1]:
                _report(f"resume: skipped {skipped}; set aside as *.corrupt")
            _report(f"resume: continuing from {found[0]} ({runner.samples:,} of {settings.total_samples:,} "
                    f"samples; curves: tensorboard --logdir {out_dir / 'tb'})")

        return _run_and_finish(runner, env, out_dir, load)


def default_train_settings(**overrides: Any) -> TrainSettings:
    """``TrainSettings`` with overrides, every part checked (task, learner, ablations, device) before any work."""
    settings = TrainSettings(**overrides)
    spec, learner_overrides, _ = _configs(settings)
    learner_config(spec, learner_overrides)
    part_configs(spec, settings)
    return settings
