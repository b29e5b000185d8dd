"""Benchmark of reference walk generation (placo WPG + IK + full-body ZMP + correction).

Prints the ratio of generated gait time to the time it took, on one core: wall clock and process CPU time
(the CPU figure is the one that does not depend on what else runs on a shared machine), and the ZMP
inside shares before and after the correction.

    biped bench walk [--json]                                          # text (or JSON)
    python -m biped.apps.bench.walk [--goals 12] [--repeats 3] [--json]   # the same, with the sizes, no CLI
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from biped.core.io import json_text
from biped.core.robots import Robot
from reference.footsteps import goal_box, plan, planner_config, sample_goals
from reference.walk import WalkGenerator, walk_config


def run(*, robot: Robot, json_out: bool = False, goals: int = 12, repeats: int = 3, seed: int = 0) -> dict:
    """Time the walk generator on ``goals`` planned walks (``sample_goals(goals, seed)``), ``repeats`` times.

    Args:
        json_out: Print one JSON object instead of text.
        goals: Number of plans.
        repeats: Timed passes over the plans (the best pass is reported, the first one warms up caches).
        seed: Goal seed.
        robot: The robot (its walk and planner configs and goal box).

    Returns:
        Ratios (gait seconds per wall / CPU second), the typical plan's figures and the ZMP shares.
    """
    config = walk_config(robot)
    t0 = time.perf_counter()
    generator = WalkGenerator(config)
    setup_s = time.perf_counter() - t0
    pcfg = planner_config(robot)
    plans = [plan((0.0, 0.0, 0.0), g, None, pcfg) for g in sample_goals(goals, *goal_box(robot), seed=seed)]
    generator.generate(plans[0])  # warm-up
    walks, best_wall, best_cpu = _best_pass(generator, plans, repeats)
    gait_s = sum(w.duration for w in walks)
    n = np.array([w.validation.samples for w in walks], dtype=float)

    def share(name: str) -> float:
        return float(np.sum(n * [getattr(w.validation, name) for w in walks]) / n.sum())

    result = {
        "config": config.short(),
        "setup_s": setup_s,
        "plans": goals,
        "gait_s": gait_s,
        "realtime_ratio_wall": gait_s / best_wall,
        "realtime_ratio_cpu": gait_s / best_cpu,
        "typical_plan": _typical_plan(generator, plans, max(repeats, 3)),
        "zmp_inside": {
            "planned": share("zmp_planned_inside"),
            "lipm_before": share("zmp_lipm_inside_before"),
            "lipm_after": share("zmp_lipm_inside"),
            "full_body_before": share("zmp_inside_before"),
            "full_body_after": share("zmp_inside"),
        },
        "landing_error_max_m": max(w.validation.landing_error_max for w in walks),
        "landing_yaw_error_max_rad": max(w.validation.landing_yaw_error_max for w in walks),
    }
    if json_out:
        print(json_text(result))
    else:
        _print_result(result, config.ik_rate)
    return result


def _best_pass(generator: WalkGenerator, plans: list, repeats: int) -> tuple[list, float, float]:
    """The walks of the plans, and the best wall and CPU time [s] of ``repeats`` passes over them."""
    best_wall = best_cpu = float("inf")
    walks = []
    for _ in range(repeats):
        w0, c0 = time.perf_counter(), time.process_time()
        walks = [generator.generate(p) for p in plans]
        best_wall = min(best_wall, time.perf_counter() - w0)
        best_cpu = min(best_cpu, time.process_time() - c0)
    return walks, best_wall, best_cpu


def _typical_plan(generator: WalkGenerator, plans: list, repeats: int) -> dict:
    """The plan of median step count, generated ``repeats`` times: its figures at its best time."""
    order = np.argsort([p.num_steps for p in plans])
    typical = plans[int(order[len(order) // 2])]
    tw, tc = [], []
    for _ in range(repeats):
        w0, c0 = time.perf_counter(), time.process_time()
        walk = generator.generate(typical)
        tw.append(time.perf_counter() - w0)
        tc.append(time.process_time() - c0)
    return {"steps": typical.num_steps, "goal": [float(v) for v in typical.goal], "gait_s": walk.duration,
            "realtime_ratio_wall": walk.duration / min(tw), "realtime_ratio_cpu": walk.duration / max(min(tc), 1e-9)}


def _print_result(result: dict, ik_rate: float) -> None:
    """The benchmark's result as five lines of text."""
    z, t = result["zmp_inside"], result["typical_plan"]
    print(f"walk generation: {result['plans']} plans, {result['gait_s']:.1f} s of gait at {ik_rate:g} Hz IK")
    print(f"  {result['realtime_ratio_cpu']:.0f}x real time per core (CPU time), "
          f"{result['realtime_ratio_wall']:.0f}x wall clock")
    print(f"  typical plan ({t['steps']} steps, {t['gait_s']:.2f} s): {t['realtime_ratio_cpu']:.0f}x CPU, "
          f"{t['realtime_ratio_wall']:.0f}x wall")
    print(f"  ZMP inside support polygon: planned {z['planned']:.3f}; LIPM (point mass) "
          f"{z['lipm_before']:.3f} -> {z['lipm_after']:.3f}; full body {z['full_body_before']:.3f} -> "
          f"{z['full_body_after']:.3f}")
    print(f"  landing error max {1000 * result['landing_error_max_m']:.2f} mm, "
          f"yaw {result['landing_yaw_error_max_rad']:.4f} rad")

if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--goals", type=int, default=12)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", action="store_true")
    a = parser.parse_args()
    run(json_out=a.json, goals=a.goals, repeats=a.repeats, seed=a.seed)
