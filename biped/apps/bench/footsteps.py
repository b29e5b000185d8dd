"""Benchmark of reference.footsteps: fast path, 800 sampled goals, and an ARA* search round an obstacle.

    biped bench footsteps [--json]                       # table with targets and pass/fail (or JSON)
    python -m biped.apps.bench.footsteps [--json]        # the same, without the CLI

Takes about 5 s on one core (the ARA* case uses its full 1 s default budget, twice).
"""

from __future__ import annotations

import argparse
import math
import platform
import statistics
import sys
import time
from dataclasses import replace

import numpy as np

from biped.core.io import json_text
from reference.footsteps import (
    DEFAULT_CONFIG,
    GridMap,
    check_plan,
    plan,
    plan_many,
    sample_goals,
)

TARGET_STRAIGHT_MS = 50.0
TARGET_GOALS_S = 30.0


def _obstacle_map() -> GridMap:
    """4 m x 3 m room at 2 cm with a 0.6 m x 1.2 m box across the straight line from start to goal."""
    res = 0.02
    occ = np.zeros((150, 200), bool)
    occ[round(0.9 / res) : round(2.1 / res), round(1.6 / res) : round(2.2 / res)] = True
    return GridMap.from_array(occ, res)


def run(json_out: bool = False) -> dict:
    """Measure the planner and print a table (or JSON when ``json_out``); return the figures."""
    out: dict = {"python": platform.python_version(), "numpy": np.__version__}

    # (a) 3 m straight, on an unbounded plane and on an empty map; median of 20 runs.
    plan((0, 0, 0), (3, 0, 0))  # warm the per-config caches once
    times = []
    for _ in range(20):
        t = time.perf_counter()
        p = plan((0, 0, 0), (3, 0, 0))
        times.append(time.perf_counter() - t)
    assert not check_plan(p)
    out["straight_3m_ms"] = 1e3 * statistics.median(times)
    out["straight_3m_steps"] = p.num_steps
    empty = GridMap.empty(5.0, 2.0, 0.02, (-1.0, -1.0, 0.0))
    times = []
    for _ in range(20):
        t = time.perf_counter()
        p = plan((0, 0, 0), (3, 0, 0), empty)
        times.append(time.perf_counter() - t)
    assert not check_plan(p, empty)
    out["straight_3m_empty_map_ms"] = 1e3 * statistics.median(times)

    # (b) 800 goals from sample_goals(seed=0).
    goals = sample_goals(800, seed=0)
    t = time.perf_counter()
    plans = plan_many(goals)
    out["goals_800_s"] = time.perf_counter() - t
    out["goals_800_fast_path"] = sum(q.expansions == 0 for q in plans)
    out["goals_800_invalid"] = sum(bool(check_plan(q)) for q in plans)
    out["goals_800_mean_steps"] = float(np.mean([q.num_steps for q in plans]))
    out["goals_800_max_epsilon"] = float(max(q.epsilon for q in plans))

    # (c) ARA* round a box: first solution, then the anytime loop for the default budget.
    grid = _obstacle_map()
    start, goal = (0.5, 1.5, 0.0), (3.5, 1.5, 0.0)
    first = plan(start, goal, grid, replace(DEFAULT_CONFIG, epsilon_final=DEFAULT_CONFIG.epsilon_initial))
    full = plan(start, goal, grid)
    assert not check_plan(first, grid) and not check_plan(full, grid)
    out["obstacle_first_s"] = first.planning_time_s
    out["obstacle_first_expansions"] = first.expansions
    out["obstacle_first_epsilon"] = first.epsilon
    out["obstacle_first_cost"] = first.cost
    out["obstacle_s"] = full.planning_time_s
    out["obstacle_expansions"] = full.expansions
    out["obstacle_epsilon"] = full.epsilon
    out["obstacle_cost"] = full.cost
    out["obstacle_steps"] = full.num_steps
    out["obstacle_budget_s"] = DEFAULT_CONFIG.time_budget_s

    out["pass_straight"] = out["straight_3m_ms"] < TARGET_STRAIGHT_MS
    out["pass_goals"] = out["goals_800_s"] < TARGET_GOALS_S and out["goals_800_invalid"] == 0
    if json_out:
        print(json_text(out, indent=1))
    else:
        _table(out)
    return out


def _table(r: dict) -> None:
    ok = {True: "PASS", False: "FAIL"}
    rows = [
        (
            "3 m straight, no map (median of 20)",
            f"{r['straight_3m_ms']:.2f} ms",
            f"< {TARGET_STRAIGHT_MS:g} ms",
            ok[r["pass_straight"]],
        ),
        ("3 m straight, empty 2 cm map", f"{r['straight_3m_empty_map_ms']:.2f} ms", "", ""),
        (
            "800 goals, sample_goals(seed=0)",
            f"{r['goals_800_s']:.2f} s",
            f"< {TARGET_GOALS_S:g} s",
            ok[r["pass_goals"]],
        ),
        ("  fast path / invalid plans", f"{r['goals_800_fast_path']} / {r['goals_800_invalid']}", "", ""),
        (
            "  mean steps, max epsilon",
            f"{r['goals_800_mean_steps']:.1f}, {r['goals_800_max_epsilon']:.2f}",
            "",
            "",
        ),
        (
            "box map, ARA* first solution",
            f"{r['obstacle_first_s'] * 1e3:.0f} ms, {r['obstacle_first_expansions']} exp, "
            f"eps {r['obstacle_first_epsilon']:.2f}, cost {r['obstacle_first_cost']:.2f}",
            "",
            "",
        ),
        (
            f"box map, ARA* {r['obstacle_budget_s']:g} s budget",
            f"{r['obstacle_s']:.2f} s, {r['obstacle_expansions']} exp, eps {r['obstacle_epsilon']:.2f}, "
            f"cost {r['obstacle_cost']:.2f}",
            "",
            "",
        ),
    ]
    w = max(len(a) for a, *_ in rows)
    v = max(len(b) for _, b, *_ in rows)
    print(f"{'case':<{w}}  {'measured':<{v}}  {'target':<9} result")
    for a, b, c, d in rows:
        print(f"{a:<{w}}  {b:<{v}}  {c:<9} {d}".rstrip())
    assert math.isfinite(r["obstacle_epsilon"])


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print the figures as JSON")
    result = run(json_out=parser.parse_args().json)
    sys.exit(0 if result["pass_straight"] and result["pass_goals"] else 1)
