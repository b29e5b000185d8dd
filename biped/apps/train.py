"""``biped train``: the command line of :mod:`biped.apps.training` (loaded only to run, so ``--help`` is quick)."""

from __future__ import annotations

import argparse

from biped.apps.args import add_robot_argument, json_object_arg, number_arg
from biped.apps.train_settings import TrainSettings
from biped.core.validate import AT_LEAST_ONE, NON_NEGATIVE, POSITIVE
from learning.registry import ALGORITHMS, get_algorithm

#: Flags that shape a run: a resume keeps the run's own (``dest`` → flag).
RUN_FLAGS = {"algo": "--algo", "envs": "--envs", "seed": "--seed", "out": "--out", "rollout": "--rollout",
             "task": "--task", "learner": "--learner", "init_from": "--init-from",
             "checkpoint_every": "--checkpoint-every", "no_replay": "--no-replay", "no_init_agent": "--no-init-agent",
             "no_curriculum": "--no-curriculum", "fixed_entropy": "--fixed-entropy", "async_update": "--async-update",
             "env_groups": "--env-groups", "robot": "--robot", "parts": "--parts"}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``biped train`` (the run-shaping ones default to None, so a resume can tell them apart)."""
    parser.add_argument("--algo", choices=list(ALGORITHMS), default=None,
                        help="algorithm (default ppo): "
                             + "; ".join(f"{k}: {v.description}" for k, v in ALGORITHMS.items()))
    parser.add_argument("--steps", type=number_arg(int, AT_LEAST_ONE), default=None,
                        help=f"total samples (env steps, all envs); default {TrainSettings.total_samples:,}, or the "
                             "run's own target with --resume")
    parser.add_argument("--wall-time", type=number_arg(float, POSITIVE), default=None, metavar="SECONDS",
                        help="a training-time budget as well: stop at the first iteration whose summed wall time "
                             "(across resumes) reaches it, whichever of --steps and this comes first")
    parser.add_argument("--envs", type=number_arg(int, AT_LEAST_ONE), default=None,
                        help=f"parallel robots (default {TrainSettings.num_envs}, the paper's)")
    parser.add_argument("--seed", type=number_arg(int, NON_NEGATIVE), default=None, help="default 0")
    parser.add_argument("--out", default=None, help="run folder (default runs/<algo>-<seed>)")
    parser.add_argument("--resume", default=None, metavar="RUN",
                        help="continue the run in this folder with its own settings (only --steps, --wall-time, "
                             "--device and --no-progress may be given with it)")
    parser.add_argument("--rollout", type=number_arg(int, AT_LEAST_ONE), default=None,
                        help="steps per env per update (default 512)")
    parser.add_argument("--task", type=json_object_arg, default=None, help="task config overrides (JSON or file)")
    parser.add_argument("--learner", type=json_object_arg, default=None,
                        help="learner config overrides (JSON or file)")
    parser.add_argument("--parts", type=json_object_arg, default=None,
                        help='settings of the algorithm\'s parts (JSON or file), e.g. '
                             '\'{"init_state": {"min_entropy": 0.5}, "curriculum": {"threshold": 0.7}}\'')
    parser.add_argument("--init-from", default=None, metavar="RUN",
                        help="start from this run's (or checkpoint's) weights and optimiser: fine-tune a policy, "
                             "e.g. with other --task settings; counters and envs start fresh")
    parser.add_argument("--checkpoint-every", type=number_arg(int, AT_LEAST_ONE), default=None,
                        help="iterations between checkpoints (10)")
    parser.add_argument("--no-replay", action="store_true", help="ablation (ours): a uniform replay buffer")
    parser.add_argument("--no-init-agent", action="store_true", help="ablation: no initial-state agent")
    parser.add_argument("--no-curriculum", action="store_true", help="ablation: no curriculum")
    parser.add_argument("--fixed-entropy", type=number_arg(float, NON_NEGATIVE), default=None, metavar="THETA",
                        help="ablation (ours): fixed entropy coefficient instead of tuning it (Eq. 8)")
    parser.add_argument("--env-groups", type=number_arg(int, AT_LEAST_ONE), default=None, metavar="G",
                        help="step the robots in G groups as a pipeline, one group's physics in the background "
                             "while the policy acts for the next (default 1: all together)")
    parser.add_argument("--async-update", action="store_true",
                        help="PPO-based algorithms: learn in the background while the next rollout is collected "
                             "(one iteration of policy lag)")
    parser.add_argument("--device", default=None, help="torch device for the learner (default: cuda if available)")
    add_robot_argument(parser, "the robot to train (its size sets the task's defaults; a run records it)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def _given(args: argparse.Namespace, dest: str) -> bool:
    return getattr(args, dest) not in (None, False)


def run(args: argparse.Namespace) -> int:
    """Train or resume a run and print where its policy went."""
    from biped.apps.training import default_train_settings, resume, train
    from biped.core.robots import get_robot

    if args.resume:
        conflicting = [flag for dest, flag in RUN_FLAGS.items() if _given(args, dest)]
        if conflicting:
            raise ValueError(f"--resume {args.resume} continues the run with its own settings; "
                             f"{', '.join(conflicting)} cannot change it (start a new run with --out, or "
                             "fine-tune with --init-from)")
        out = args.resume
        summary = resume(out, args.steps, args.device, progress=not args.no_progress, max_wall_time=args.wall_time)
    else:
        algo, seed = args.algo or "ppo", 0 if args.seed is None else args.seed
        out = args.out or f"runs/{algo}-{seed}"
        learner = dict(args.learner or {})
        if args.rollout is not None:
            learner["num_steps"] = args.rollout
        if args.async_update:
            if get_algorithm(algo).learner != "ppo":
                raise ValueError(f"--async-update: only the PPO-based algorithms (ppo, clppo, mppo) have it, "
                                 f"not {algo}")
            learner["async_update"] = True
        ablations = {name: True for name in ("no_replay", "no_init_agent", "no_curriculum") if getattr(args, name)}
        if args.fixed_entropy is not None:
            ablations["fixed_entropy"] = args.fixed_entropy
        defaults = TrainSettings()
        task = dict(args.task or {})
        if args.robot is not None:
            if "robot" in task and get_robot(task["robot"]) != args.robot:
                raise ValueError(f"--robot {args.robot.ref} and --task's robot {task['robot']!r} disagree")
            task["robot"] = args.robot.ref
        settings = default_train_settings(
            algo=algo, total_samples=defaults.total_samples if args.steps is None else args.steps,
            num_envs=defaults.num_envs if args.envs is None else args.envs, seed=seed, task=task,
            learner=learner, device=args.device, ablations=ablations, init_from=args.init_from,
            parts=dict(args.parts or {}),
            checkpoint_every=defaults.checkpoint_every if args.checkpoint_every is None else args.checkpoint_every,
            env_groups=defaults.env_groups if args.env_groups is None else args.env_groups,
            max_wall_time=args.wall_time)
        summary = train(settings, out, progress=not args.no_progress)
    last = summary["last"]
    budget = " (wall-time budget spent)" if summary.get("budget") == "wall_time" else ""
    print(f"{summary['reason']}{budget}: {summary['samples']} samples, {summary['iteration']} iterations in {out}")
    if last:
        print(f"last iteration: {last['perf/samples_per_s']:.0f} samples/s, episode length "
              f"{last['episode/length']:.1f}, velocity reward {last.get('reward/velocity_tracking', float('nan')):.3f}")
    print(f"policy: {out}/policy.onnx (onnxruntime vs torch max |diff| {summary['onnx_max_abs_diff']:.2e})")
    return 0
