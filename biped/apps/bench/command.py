"""``biped bench``: throughput against the targets, measured in one run (ratios, never a pass/fail test)."""

from __future__ import annotations

import argparse
import statistics
from typing import Any

from biped.apps.args import add_robot_argument, json_object_arg, number_arg, robot_or_builtin
from biped.core.io import json_text
from biped.core.validate import AT_LEAST_ONE
from learning.registry import ALGORITHMS, get_algorithm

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
    parser.add_argument("--algo", nargs="+", choices=list(ALGORITHMS), default=["ppo", "ours"],
                        help="train: algorithms (default ppo ours)")
    parser.add_argument("--async-update", action="store_true",
                        help="train: also measure each PPO-based algorithm with --async-update (as ALGO/async; "
                             "at least 3 iterations, the last reported)")
    parser.add_argument("--env-groups", type=number_arg(int, AT_LEAST_ONE), default=None, metavar="G",
                        help="train: also measure each algorithm with --env-groups G (as ALGO/gG)")
    parser.add_argument("--iterations", type=number_arg(int, AT_LEAST_ONE), default=2,
                        help="train: iterations; the last is reported")
    parser.add_argument("--task", type=json_object_arg, default={}, metavar="JSON",
                        help='env/train: task config overrides, e.g. {"physics_dt": 0.002} for 500 Hz physics')
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    add_robot_argument(parser, "the robot to measure (walk: its walk generator; env, train: its task)")


#: What ``bench train`` reports as the median over rounds, per algorithm.
_TRAIN_MEDIANS = ("samples_per_s", "train_vs_raw", "env_vs_raw", "physics_vs_raw", "raw_physics_samples_per_s",
                  "env_share", "physics_share", "task_share", "reset_share", "inference_share", "update_share",
                  "update_s_per_1k_samples")


def _run_train(args: argparse.Namespace) -> int:
    from biped.apps.bench.env import bench_train

    num_envs = args.envs[0] if args.envs != [64, 256] else 64
    variants = {algo: (algo, {}, 1) for algo in args.algo}  # name: (algorithm, learner overrides, env groups)
    for algo in args.algo:
        if args.async_update and get_algorithm(algo).learner == "ppo":
            variants[f"{algo}/async"] = (algo, {"async_update": True}, 1)
        if args.env_groups and args.env_groups > 1:
            variants[f"{algo}/g{args.env_groups}"] = (algo, {}, args.env_groups)
    runs: dict[str, list[dict]] = {name: [] for name in variants}
    task = {"robot": robot_or_builtin(None).ref, **args.task, **({"robot": args.robot.ref} if args.robot else {})}
    for _ in range(args.rounds):  # interleaved, so that a drifting machine hits every variant alike
        for name, (algo, learner, groups) in variants.items():
            # an async update reaches its steady state (collection beside the update before) at iteration 3
            iterations = max(args.iterations, 3) if learner.get("async_update") else args.iterations
            runs[name].append(bench_train(algo, iterations, num_envs, learner=learner, task_overrides=task,
                                          env_groups=groups))
    result: dict[str, Any] = {"num_envs": num_envs, "rounds": args.rounds, "per_algo": {}}
    for algo, rows in runs.items():
        entry = {key: statistics.median(r[key] for r in rows) for key in _TRAIN_MEDIANS}
        entry.update(num_steps=rows[0]["num_steps"], samples_per_s_min=min(r["samples_per_s"] for r in rows),
                     samples_per_s_max=max(r["samples_per_s"] for r in rows))
        result["per_algo"][algo] = entry
    if "ppo" in runs and "ours" in runs:
        result["ours_vs_ppo"] = result["per_algo"]["ours"]["samples_per_s"] / result["per_algo"]["ppo"]["samples_per_s"]
    for name in runs:  # each variant against its plain twin, pair by pair (same round, same minutes)
        if "/" in name:
            base = name.split("/")[0]
            pairs = [a["samples_per_s"] / b["samples_per_s"] for a, b in zip(runs[name], runs[base], strict=True)]
            result["per_algo"][name]["vs_plain"] = statistics.median(pairs)
    if args.json:
        print(json_text(result))
        return 0
    print(f"train: {num_envs} envs, medians of {args.rounds} interleaved rounds; raw = bare mujoco.rollout right after")
    print(f"{'algo':>10}{'samples/s':>11}{'(min-max)':>14}{'train/raw':>11}{'env/raw':>9}{'phys/raw':>10}"
          f"{'physics':>9}{'task':>7}{'reset':>7}{'infer':>7}{'update':>8}{'upd s/1k':>10}")
    for algo, e in result["per_algo"].items():
        print(f"{algo:>10}{e['samples_per_s']:>11.0f}{e['samples_per_s_min']:>7.0f}-{e['samples_per_s_max']:<6.0f}"
              f"{e['train_vs_raw']:>11.2f}{e['env_vs_raw']:>9.2f}{e['physics_vs_raw']:>10.2f}"
              f"{e['physics_share']:>9.1%}{e['task_share']:>7.1%}{e['reset_share']:>7.1%}"
              f"{e['inference_share']:>7.1%}{e['update_share']:>8.1%}{e['update_s_per_1k_samples']:>10.3f}")
    if "ours_vs_ppo" in result:
        print(f"ours vs ppo samples/s: {result['ours_vs_ppo']:.2f}")
    for name, e in result["per_algo"].items():
        if "vs_plain" in e:
            print(f"{name} vs {name.split('/')[0]} samples/s (median of same-round pairs): {e['vs_plain']:.2f}")
    print("targets (ppo at the defaults): train/raw >= 0.6; ours vs ppo >= 0.8")
    return 0


def run(args: argparse.Namespace) -> int:
    """Run the chosen benchmark and print its ratios (exit 1 if the footstep targets are missed)."""
    from biped.apps.bench.env import bench_env
    from biped.apps.bench.footsteps import run as bench_footsteps
    from biped.apps.bench.walk import run as bench_walk

    if args.target == "train":
        return _run_train(args)
    if args.target == "footsteps":
        result = bench_footsteps(json_out=args.json)
        return 0 if result["pass_straight"] and result["pass_goals"] else 1
    if args.target == "walk":
        bench_walk(json_out=args.json, robot=robot_or_builtin(args.robot))
        return 0
    task = {"robot": robot_or_builtin(None).ref, **args.task, **({"robot": args.robot.ref} if args.robot else {})}
    result = bench_env(tuple(args.envs), args.steps, args.rounds, args.threads, task)
    if args.json:
        print(json_text(result))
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
