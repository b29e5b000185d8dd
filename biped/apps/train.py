"""``biped train`` and ``biped ship``: the walking task meets the learners, with checkpoints and exact resume.

This module sits above both ``biped.task`` and ``learning``: it is where the two meet (only ``biped.apps``
imports ``learning``).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path
from typing import Any

from biped.apps.args import json_object_arg
from biped.core.constants import DEFAULT_POLICY
from biped.task.config import TaskConfig, config_from_dict, config_to_dict, default_config
from biped.task.vec_env import TaskEnv
from biped.task.walking import OmniWalkTask
from learning.export import export_onnx, verify_onnx
from learning.registry import ALGORITHMS, CURRICULUM, AlgorithmSpec, ablate, build, get_algorithm, learner_config
from learning.runner import Runner, RunnerConfig, latest_checkpoint, save_weights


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


def build_runner(settings: TrainSettings, out_dir: Path, progress: bool) -> tuple[Runner, TaskEnv]:
    """The runner (learner, parts, the task as its env) that ``settings`` ask for, and the env."""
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
    runner, env = build_runner(settings, out_dir, progress)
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


# ------------------------------------------------------------------------------------------- CLI


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``biped train``."""
    parser.add_argument("--algo", choices=list(ALGORITHMS), default="ppo",
                        help="algorithm: " + "; ".join(f"{k}: {v.description}" for k, v in ALGORITHMS.items()))
    parser.add_argument("--steps", type=int, default=5_000_000, help="total samples (env steps, all envs)")
    parser.add_argument("--envs", type=int, default=64, help="parallel robots (default 64, the paper's)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", default=None, help="run folder (default runs/<algo>-<seed>)")
    parser.add_argument("--resume", default=None, metavar="RUN", help="continue the run in this folder")
    parser.add_argument("--rollout", type=int, default=None, help="steps per env per update (default 512)")
    parser.add_argument("--task", type=json_object_arg, default={}, help="task config overrides (JSON or file)")
    parser.add_argument("--learner", type=json_object_arg, default={}, help="learner config overrides (JSON or file)")
    parser.add_argument("--init-from", default=None, metavar="RUN",
                        help="start from this run's (or checkpoint's) weights and optimiser: fine-tune a policy, "
                             "e.g. with other --task settings; counters and envs start fresh")
    parser.add_argument("--checkpoint-every", type=int, default=10, help="iterations between checkpoints")
    parser.add_argument("--no-replay", action="store_true", help="ablation (ours): a uniform replay buffer")
    parser.add_argument("--no-init-agent", action="store_true", help="ablation: no initial-state agent")
    parser.add_argument("--no-curriculum", action="store_true", help="ablation: no curriculum")
    parser.add_argument("--fixed-entropy", type=float, default=None, metavar="THETA",
                        help="ablation (ours): fixed entropy coefficient instead of tuning it (Eq. 8)")
    parser.add_argument("--device", default=None, help="torch device for the learner (default: cuda if available)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def run(args: argparse.Namespace) -> int:
    """Train or resume a run and print where its policy went."""
    learner = dict(args.learner)
    if args.rollout is not None:
        learner["num_steps"] = args.rollout
    if args.resume:
        out = args.resume
        settings = TrainSettings(total_samples=args.steps)
    else:
        out = args.out or f"runs/{args.algo}-{args.seed}"
        ablations = {name: True for name in ("no_replay", "no_init_agent", "no_curriculum") if getattr(args, name)}
        if args.fixed_entropy is not None:
            ablations["fixed_entropy"] = args.fixed_entropy
        settings = default_train_settings(algo=args.algo, total_samples=args.steps, num_envs=args.envs,
                                          seed=args.seed, task=args.task, learner=learner,
                                          checkpoint_every=args.checkpoint_every, device=args.device,
                                          ablations=ablations, init_from=args.init_from)
    summary = train(settings, out, resume=bool(args.resume), progress=not args.no_progress)
    last = summary["last"]
    print(f"{summary['reason']}: {summary['samples']} samples, {summary['iteration']} iterations in {out}")
    if last:
        print(f"last iteration: {last['perf/samples_per_s']:.0f} samples/s, episode length "
              f"{last['episode/length']:.1f}, velocity reward {last.get('reward/velocity_tracking', float('nan')):.3f}")
    print(f"policy: {out}/policy.onnx (onnxruntime vs torch max |diff| {summary['onnx_max_abs_diff']:.2e})")
    return 0


def add_ship_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``biped ship``."""
    parser.add_argument("run", help="finished training run folder")
    parser.add_argument("--out", default=str(DEFAULT_POLICY.parent),
                        help=f"policy folder to write (default {DEFAULT_POLICY.parent.name}, the shipped one)")


def run_ship(args: argparse.Namespace) -> int:
    """Copy a run's policy into a policy folder and list what was written."""
    for path in ship_policy(args.run, args.out):
        print(f"{path} ({path.stat().st_size / 1e6:.2f} MB)")
    return 0
