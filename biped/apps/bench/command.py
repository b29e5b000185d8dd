"""``biped bench``: throughput against the targets, measured in one run (ratios, never a pass/fail test)."""

from __future__ import annotations

import argparse
import json
import statistics

from biped.apps.args import json_object_arg, number_arg
from biped.apps.bench.env import bench_env, bench_train
from biped.apps.bench.footsteps import run as bench_footsteps
from biped.apps.bench.walk import run as bench_walk
from biped.core.validate import AT_LEAST_ONE

_BENCHES = ("env", "train", "footsteps", "walk")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``biped bench``."""
    parser.add_argument("target", choices=_BENCHES, help="what to measure")
    parser.add_argument("--envs", type=number_arg(int, AT_LEAST_ONE), nargs="+", default=[64, 256],
                        help="env counts (default 64 256)")
    parser.add_argument("--steps", type=number_arg(int, AT_LEAST_ONE), default=150,
                        help="policy steps per measurement round")
    parser.add_argument("--rounds", type=number_arg(int, AT_LEAST_ONE), default=5,
                        help="env: interleaved raw/env pairs; train: runs (medians reported)")
    parser.add_argument("--threads", type=number_arg(int, AT_LEAST_ONE), default=None,
                        help="rollout threads (default: all cores)")
    parser.add_argument("--algo", default="ppo", help="train: algorithm (default ppo)")
    parser.add_argument("--iterations", type=number_arg(int, AT_LEAST_ONE), default=2,
                        help="train: iterations; the last is reported")
    parser.add_argument("--task", type=json_object_arg, default={}, metavar="JSON",
                        help='env/train: task config overrides, e.g. {"physics_dt": 0.002} for 500 Hz physics')
    parser.add_argument("--json", action="store_true", help="print one JSON object")


def _run_train(args: argparse.Namespace) -> int:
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


def run(args: argparse.Namespace) -> int:
    """Run the chosen benchmark and print its ratios (exit 1 if the footstep targets are missed)."""
    if args.target == "train":
        return _run_train(args)
    if args.target == "footsteps":
        result = bench_footsteps(json_out=args.json)
        return 0 if result["pass_straight"] and result["pass_goals"] else 1
    if args.target == "walk":
        bench_walk(json_out=args.json)
        return 0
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
