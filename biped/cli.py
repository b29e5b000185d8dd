"""The ``biped`` command line. Each subcommand is registered once in ``_COMMANDS``; heavy imports are lazy."""

from __future__ import annotations

import argparse
import json
import statistics
import sys
from collections.abc import Callable
from dataclasses import asdict, dataclass

from biped.argtypes import json_object_arg
from biped.constants import DEFAULT_POLICY, LEG_JOINT_KINDS


@dataclass(frozen=True)
class _Command:
    help: str
    add_arguments: Callable[[argparse.ArgumentParser], None]
    run: Callable[[argparse.Namespace], int]


# ------------------------------------------------------------------------------------------- model


def _model_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--seconds", type=float, default=10.0, help="stand duration [s] (default 10)")
    parser.add_argument("--paper-gains", action="store_true", help="also stand with the paper's kp 80 / kd 5")
    parser.add_argument("--json", action="store_true", help="print one JSON object instead of text")


def _model_run(args: argparse.Namespace) -> int:
    from biped.modelcheck import damping_table, robot_facts, stand_test
    from biped.robot import PAPER_KD, PAPER_KP, default_spec

    spec = default_spec()
    facts = robot_facts()
    stand = stand_test(spec, args.seconds)
    paper = None
    if args.paper_gains:
        paper_spec = default_spec({k: PAPER_KP for k in LEG_JOINT_KINDS}, {k: PAPER_KD for k in LEG_JOINT_KINDS})
        paper = stand_test(paper_spec, args.seconds)
    if args.json:
        out = {
            "facts": {**asdict(facts), "p_world_com_stand": facts.p_world_com_stand.tolist()},
            "stand": asdict(stand),
            "stand_paper_gains": asdict(paper) if paper else None,
            "damping": damping_table(),
        }
        print(json.dumps(out))
        return 0 if stand.stood else 1
    print(f"robot: {facts.total_mass:.3f} kg, {facts.standing_height:.3f} m tall (straight legs), "
          f"{facts.actuated_dof} actuated leg joints (+10 locked upper-body joints)")
    print(f"stand pose: trunk at {facts.stand_trunk_height:.4f} m, CoM at "
          f"({facts.p_world_com_stand[0]:+.4f}, {facts.p_world_com_stand[1]:+.4f}, {facts.p_world_com_stand[2]:.4f}) m")
    print(f"{'joint':<20}{'range [rad]':>18}{'torque [Nm]':>13}{'vel [rad/s]':>13}{'kp':>7}{'kd':>6}")
    for j in spec.joints:
        print(f"{j.name:<20}{j.lower:>+8.3f} .. {j.upper:<+7.3f}{j.peak_torque:>13.1f}{j.max_velocity:>13.2f}"
              f"{j.kp:>7.0f}{j.kd:>6.0f}")
    for label, result in (("default gains", stand), ("paper gains kp 80 / kd 5", paper)):
        if result is None:
            continue
        if result.stood:
            print(f"stand {result.seconds:.0f} s ({label}): stood; drift {100 * result.drift_xy:.2f} cm horizontal, "
                  f"{100 * result.drift_z:+.2f} cm vertical, {100 * result.late_drift:.3f} cm in the last half, "
                  f"tilt {result.tilt * 180 / 3.141592653589793:.2f} deg")
        else:
            print(f"stand {result.seconds:.0f} s ({label}): FELL at {result.fell_at:.2f} s")
    return 0 if stand.stood else 1


# ------------------------------------------------------------------------------------------- bench

_BENCHES = ("env", "train", "footsteps", "walk")


def _bench_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("target", choices=_BENCHES, help="what to measure")
    parser.add_argument("--envs", type=int, nargs="+", default=[64, 256], help="env counts (default 64 256)")
    parser.add_argument("--steps", type=int, default=150, help="policy steps per measurement round")
    parser.add_argument("--rounds", type=int, default=5,
                        help="env: interleaved raw/env pairs; train: runs (medians reported)")
    parser.add_argument("--threads", type=int, default=None, help="rollout threads (default: all cores)")
    parser.add_argument("--algo", default="ppo", help="train: algorithm (default ppo)")
    parser.add_argument("--iterations", type=int, default=2, help="train: iterations; the last is reported")
    parser.add_argument("--task", type=json_object_arg, default={}, metavar="JSON",
                        help='env/train: task config overrides, e.g. {"physics_dt": 0.002} for 500 Hz physics')
    parser.add_argument("--json", action="store_true", help="print one JSON object")


def _bench_train(args: argparse.Namespace) -> int:
    from biped.bench import bench_train

    num_envs = args.envs[0] if args.envs != [64, 256] else 64
    runs = [bench_train(args.algo, args.iterations, num_envs, task_overrides=args.task) for _ in range(args.rounds)]
    rates = sorted(r["samples_per_s"] for r in runs)
    result = {**sorted(runs, key=lambda r: r["samples_per_s"])[len(runs) // 2], "rounds": len(runs),
              "samples_per_s_min": rates[0], "samples_per_s_max": rates[-1],
              "train_vs_raw_median": statistics.median(r["train_vs_raw"] for r in runs)}
    if args.json:
        print(json.dumps(result))
        return 0
    print(f"train {result['algo']}: {result['num_envs']} envs x {result['num_steps']} steps per update, "
          f"median of {len(runs)} runs")
    print(f"end-to-end {result['samples_per_s']:.0f} samples/s (min-max {rates[0]:.0f}-{rates[-1]:.0f}; physics "
          f"{result['physics_share']:.1%}, inference {result['inference_share']:.1%}, "
          f"update {result['update_share']:.1%})")
    print(f"machine speed: bare mujoco.rollout {result['raw_physics_samples_per_s']:.0f} samples/s right after; "
          f"training runs at {result['train_vs_raw_median']:.2f} of it (median)")
    print("target (ppo at the defaults): >= 8000 samples/s")
    return 0


def _bench_run(args: argparse.Namespace) -> int:
    if args.target == "train":
        return _bench_train(args)
    if args.target == "footsteps":
        from benchmarks.bench_footsteps import run

        result = run(json_out=args.json)
        return 0 if result["pass_straight"] and result["pass_goals"] else 1
    if args.target == "walk":
        from benchmarks.bench_walk import run as run_walk

        run_walk(json_out=args.json)
        return 0
    from biped.bench import bench_env

    result = bench_env(tuple(args.envs), args.steps, args.rounds, args.threads, args.task)
    if args.json:
        print(json.dumps(result))
        return 0
    print("env step vs raw mujoco.rollout (same model, threads, substeps; medians of interleaved pairs)")
    print(f"{'envs':>6}{'raw [samples/s]':>18}{'env [samples/s]':>18}{'ratio':>8}{'(min-max)':>12}"
          f"{'physics':>9}{'task':>7}{'reset':>7}{'mem/env':>10}")
    for entry in result["per_num_envs"].values():
        shares = entry["time_shares"]
        print(f"{entry['num_envs']:>6}{entry['raw_samples_per_s']:>18.0f}{entry['env_samples_per_s']:>18.0f}"
              f"{entry['ratio']:>8.3f}{entry['ratio_min']:>6.2f}-{entry['ratio_max']:<5.2f}{shares['physics']:>9.1%}{shares['task']:>7.1%}{shares['reset']:>7.1%}"
              f"{entry['memory_per_env_bytes'] / 1024:>8.1f}kB")
    print("target: ratio >= 0.8")
    return 0


# --------------------------------------------------------------------------------------- reference


def _reference_arguments(parser: argparse.ArgumentParser) -> None:
    from reference.dataset import add_reference_arguments

    add_reference_arguments(parser)


def _reference_run(args: argparse.Namespace) -> int:
    from reference.dataset import run_reference

    return run_reference(args)


# ---------------------------------------------------------------------------------- analyze, demo


def _analyze_arguments(parser: argparse.ArgumentParser) -> None:
    from biped.analysis import add_analyze_arguments

    add_analyze_arguments(parser)


def _analyze_run(args: argparse.Namespace) -> int:
    from biped.analysis import run_analyze

    return run_analyze(args)


def _demo_arguments(parser: argparse.ArgumentParser) -> None:
    from biped.demo import add_demo_arguments

    add_demo_arguments(parser)


def _demo_run(args: argparse.Namespace) -> int:
    from biped.demo import run_demo

    return run_demo(args)


# ------------------------------------------------------------------------------------------- train


def _train_arguments(parser: argparse.ArgumentParser) -> None:
    from learning.registry import ALGORITHMS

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


def _train_run(args: argparse.Namespace) -> int:
    from biped.training import TrainSettings, default_train_settings, train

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


# -------------------------------------------------------------------------------------------- ship


def _ship_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("run", help="finished training run folder")
    parser.add_argument("--out", default=str(DEFAULT_POLICY.parent),
                        help=f"policy folder to write (default {DEFAULT_POLICY.parent.name}, the shipped one)")


def _ship_run(args: argparse.Namespace) -> int:
    from biped.training import ship_policy

    for path in ship_policy(args.run, args.out):
        print(f"{path} ({path.stat().st_size / 1e6:.2f} MB)")
    return 0


# -------------------------------------------------------------------------------------------- play


def _play_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--policy", default=str(DEFAULT_POLICY),
                        help="policy.onnx, or a run / policy folder (default: the shipped omni-v1 policy)")
    parser.add_argument("--video", default="runs/play.mp4", help="output MP4 (default runs/play.mp4)")
    parser.add_argument("--steps", type=int, default=500, help="policy steps (default 500 = 10 s)")
    parser.add_argument("--command", type=float, nargs=3, default=None, metavar=("VX", "VY", "WZ"),
                        help="fixed command (default: sampled)")
    parser.add_argument("--seed", type=int, default=0)


def _play_run(args: argparse.Namespace) -> int:
    from biped.play import OnnxPolicy, render_video, resolve_policy, rollout_policy

    path, task_cfg = resolve_policy(args.policy)
    policy = OnnxPolicy(path)
    task, qpos, records = rollout_policy(policy, task_cfg, args.steps, args.command, args.seed)
    video = render_video(task.model, qpos, args.video, every=1)
    err = records["tracking_abs_err"].mean(axis=0)
    print(f"{video}: {args.steps} steps, falls {int(records['fell'].sum())}, mean |err| vx {err[0]:.3f} m/s, "
          f"vy {err[1]:.3f} m/s, wz {err[2]:.3f} rad/s")
    task.close()
    return 0


_COMMANDS: dict[str, _Command] = {
    "demo": _Command("the main job: plan, generate, validate, play and analyse a walk (runs/demo/)", _demo_arguments,
                     _demo_run),
    "model": _Command(
        "print the robot's facts and stand it in MuJoCo (model check)", _model_arguments, _model_run
    ),
    "reference": _Command("plan footsteps, generate and validate ZMP-feasible reference gaits (dataset)",
                          _reference_arguments, _reference_run),
    "train": _Command("train a policy (ppo, clppo, ...) with checkpoints and exact resume", _train_arguments,
                      _train_run),
    "ship": _Command("copy a run's policy (ONNX, weights, config, curves) into a small policy folder",
                     _ship_arguments, _ship_run),
    "play": _Command("run a policy in MuJoCo and render an MP4", _play_arguments, _play_run),
    "analyze": _Command("ZMP / COM / feet / tracking analysis of a policy or a reference dataset; --compare runs",
                        _analyze_arguments, _analyze_run),
    "bench": _Command("measure throughput against its targets (prints ratios)", _bench_arguments, _bench_run),
}


def build_parser() -> argparse.ArgumentParser:
    """Build the ``biped`` argument parser with every registered subcommand."""
    parser = argparse.ArgumentParser(prog="biped", description="Omnidirectional biped walking toolkit.")
    sub = parser.add_subparsers(dest="subcommand", metavar="COMMAND", required=True)
    for name, command in _COMMANDS.items():
        command.add_arguments(sub.add_parser(name, help=command.help, description=command.help))
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``biped`` console script."""
    args = build_parser().parse_args(argv)
    try:
        return _COMMANDS[args.subcommand].run(args)
    except (ValueError, FileNotFoundError, RuntimeError) as err:
        print(f"biped {args.subcommand}: error: {err}", file=sys.stderr)
        return 2


