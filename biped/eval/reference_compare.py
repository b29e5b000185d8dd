"""The reference paths side by side: LIPM + ZMP QP against the centroidal optimisation, on the same plans.

For each optimizer (``WalkConfig.optimizer``) the same sampled goals are planned and generated, and each walk
(and the demo route) is replayed open loop in MuJoCo with PD only and with PD + feed-forward
(``biped.eval.replay.pd_replay``). ``biped reference --compare N`` prints and writes the result.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from biped.core.robots import Robot
from biped.eval.replay import pd_replay
from biped.eval.scenarios import default_route
from reference.footsteps import PlanningError, goal_box, plan, planner_config, sample_goals
from reference.walk import WalkGenerationError, WalkGenerator, walk_config
from reference.walk.config import OPTIMIZERS

__all__ = ["compare_optimizers"]


def _replays(walks: list[Any], feedforward: bool, robot: Robot) -> dict[str, float]:
    results = [pd_replay(w, feedforward=feedforward, robot=robot)[1] for w in walks]
    return {
        "fell": int(sum(r.fell for r in results)),
        "survived_s_mean": float(np.mean([r.survived_s for r in results])),
        "reference_s_mean": float(np.mean([r.reference_s for r in results])),
    }


def compare_optimizers(n_plans: int = 50, seed: int = 0, *, robot: Robot) -> dict[str, Any]:
    """Both optimizers on the first ``n_plans`` of ``sample_goals(n_plans, seed)`` and on the demo route (JSON-ready).

    For another robot the goals, the route and the configs are sized for it (``goal_box``, ``default_route``,
    ``walk_config``, ``planner_config``).

    Per optimizer: generation cost (CPU, real-time ratio, the centroidal solve time), the walks' ZMP and
    dynamic checks (means over walks), and the open-loop replays (PD, PD + feed-forward) of the walks and the
    route. Walks that fail to generate are counted, not compared.

    Raises:
        ValueError: ``n_plans`` is not a positive int (one line).
    """
    if isinstance(n_plans, bool) or not isinstance(n_plans, int) or n_plans < 1:
        raise ValueError(f"n_plans must be an int >= 1, got {n_plans!r}")
    goals = sample_goals(n_plans, *goal_box(robot), seed=seed)
    route_plan = default_route(robot=robot).plan
    pcfg = planner_config(robot)
    out: dict[str, Any] = {"plans": n_plans, "seed": seed, "robot": robot.ref}
    for optimizer in OPTIMIZERS:
        generator = WalkGenerator(walk_config(robot, optimizer=optimizer))
        walks, failed, solve_s = [], 0, []
        cpu0 = time.process_time()
        for goal in goals:
            try:
                walks.append(generator.generate(plan((0.0, 0.0, 0.0), goal, None, pcfg)))
            except (PlanningError, WalkGenerationError):
                failed += 1
                continue
            if generator.last_centroidal is not None:
                solve_s.append(generator.last_centroidal.solve_time_s + generator.last_centroidal.build_time_s)
        cpu = time.process_time() - cpu0
        if not walks:
            out[optimizer] = {"walks": 0, "failed": failed}
            continue
        gait = float(sum(w.duration for w in walks))
        v = [w.validation for w in walks]
        route = generator.generate(route_plan)
        entry: dict[str, Any] = {
            "walks": len(walks),
            "failed": failed,
            "gait_s": gait,
            "cpu_s": cpu,
            "realtime_per_core": gait / cpu if cpu > 0 else None,
            "zmp_inside_before": float(np.mean([x.zmp_inside_before for x in v])),
            "zmp_inside": float(np.mean([x.zmp_inside for x in v])),
            "qp_passes_mean": float(np.mean([x.correction_iterations for x in v])),
            "contact_feasible": float(np.mean([x.contact_feasible for x in v])),
            "torque_within": float(np.mean([x.torque_within for x in v])),
            "torque_ratio_max": float(max(x.torque_ratio_max for x in v)),
            "replay_pd": _replays(walks, False, robot),
            "replay_pd_ff": _replays(walks, True, robot),
            "route": {"reference_s": route.duration, "pd": _replays([route], False, robot),
                      "pd_ff": _replays([route], True, robot)},
        }
        if solve_s:
            entry["optimisation_s_mean"] = float(np.mean(solve_s))
            entry["optimisation_realtime"] = gait / float(np.sum(solve_s))
        out[optimizer] = entry
    return out
