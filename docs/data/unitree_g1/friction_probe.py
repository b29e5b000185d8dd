"""What binds the G1's rejected reference walks: friction, not the CoM's acceleration (python this file).

Three sampled goals: each walk's share of samples whose contact forces realise it at the model's friction
and at 3x it, the CoM's horizontal acceleration (its finite differences, in g), how many of the infeasible
samples are in single support and the median wrench the contacts leave unsupplied there (the contact-wrench
QP's residual, against its tolerances); the kid robot's walks beside it. Then the G1's walks with a lower
CoM and a lower swing: the share realised and what each walk still fails. Writes ``friction_probe.json``.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

import reference.walk.generator as walk_generator
from biped.core.gait import GaitConfig
from biped.core.io import save_json
from biped.core.robots import BUILTIN_ROBOT, get_robot
from reference import footsteps
from reference.dynamics.contact_wrench import ContactWrenches
from reference.walk import WalkConfig, WalkGenerator, WalkTrajectory, walk_config

ROBOTS = ("unitree_g1", "kid_biped")


def sized_walk_config(robot: str) -> WalkConfig:
    """The walk config scaled from the built-in robot, ignoring the robot's own ``[walk]`` (what it replaced)."""
    target, builtin = get_robot(robot), get_robot(BUILTIN_ROBOT)
    config = walk_config(robot)
    com = WalkConfig.com_height / builtin.dims.stand_com_height * target.dims.stand_com_height
    swing = GaitConfig.swing_height * target.dims.length_scale
    return dataclasses.replace(config, com_height=com, gait=dataclasses.replace(config.gait, swing_height=swing))


def solved_walk(generator: WalkGenerator, plan: object) -> tuple[WalkTrajectory, ContactWrenches]:
    """A walk and the generator's contact-wrench solution of it (the last one it solves, of the walk it returns)."""
    solved = []
    real = walk_generator.contact_wrenches
    walk_generator.contact_wrenches = lambda *args, **kwargs: solved.append(real(*args, **kwargs)) or solved[-1]
    try:
        walk = generator.generate(plan)
    finally:
        walk_generator.contact_wrenches = real
    return walk, solved[-1]


def _walk_row(generator: WalkGenerator, plan: object) -> dict[str, object]:
    walk, wrenches = solved_walk(generator, plan)
    a_xy = np.linalg.norm(np.gradient(walk.com_vel, walk.dt, axis=0)[:, :2], axis=1) / 9.81
    bad = ~wrenches.feasible
    residual = np.abs(wrenches.residual[bad])
    return {"contact_feasible": float(walk.validation.contact_feasible), "com_accel_xy_max_g": float(a_xy.max()),
            "com_accel_xy_p95_g": float(np.percentile(a_xy, 95)),
            "infeasible_in_single_support": float((~walk.contact[bad].all(axis=1)).mean()) if bad.any() else 0.0,
            "infeasible_residual_median_N_Nm": np.median(residual, axis=0).tolist() if bad.any() else None,
            "force_tol_N": float(wrenches.force_tol), "moment_tol_Nm": float(wrenches.moment_tol)}


def _gait_trials() -> dict[str, object]:
    """The G1's walks with the CoM at 0.9x its sized height and the swing at half its height, alone and together."""
    robot = "unitree_g1"
    pcfg, base = footsteps.planner_config(robot), sized_walk_config(robot)
    plans = [footsteps.plan((0.0, 0.0, 0.0), goal, None, pcfg)
             for goal in footsteps.sample_goals(3, *footsteps.goal_box(get_robot(robot)), seed=0)]
    low_swing = dataclasses.replace(base.gait, swing_height=0.5 * base.gait.swing_height)
    trials = {"sized": {}, "com 0.9x": {"com_height": 0.9 * base.com_height}, "swing 0.5x": {"gait": low_swing},
              "com 0.9x, swing 0.5x": {"com_height": 0.9 * base.com_height, "gait": low_swing}}
    scale = get_robot(robot).dims.length_scale
    out = {}
    for name, overrides in trials.items():
        generator = WalkGenerator(dataclasses.replace(base, **overrides))
        walks = [generator.generate(p).validation for p in plans]
        out[name] = [{"contact_feasible": float(v.contact_feasible), "failures": v.failures(length_scale=scale)}
                     for v in walks]
    return out


def main() -> None:
    """Write ``friction_probe.json`` beside this file."""
    out = {}
    for robot in ROBOTS:
        pcfg = footsteps.planner_config(robot)
        plans = [footsteps.plan((0.0, 0.0, 0.0), goal, None, pcfg)
                 for goal in footsteps.sample_goals(3, *footsteps.goal_box(get_robot(robot)), seed=0)]
        rows = {}
        for label, scale in (("model friction", 1.0), ("3x friction", 3.0)):
            generator = WalkGenerator(sized_walk_config(robot))
            friction = generator.wrench_config.friction * scale
            generator.wrench_config = dataclasses.replace(generator.wrench_config, friction=friction)
            rows[label] = {"friction": friction, "walks": [_walk_row(generator, p) for p in plans]}
        out[robot] = rows
    out["unitree_g1 gait"] = _gait_trials()
    save_json(Path(__file__).with_name("friction_probe.json"), out)


if __name__ == "__main__":
    main()
