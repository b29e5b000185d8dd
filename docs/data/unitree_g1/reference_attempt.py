"""Why the G1's reference walks were rejected with the built-in robot's gait, scaled (python this file).

Six sampled goals, each walk's validation, with the gait its ``[walk]`` replaced.
"""

from __future__ import annotations

from pathlib import Path

from friction_probe import sized_walk_config

from biped.core.io import save_json
from biped.core.robots import get_robot
from reference import footsteps
from reference.walk import WalkGenerator

ROBOT = "unitree_g1"


def main() -> None:
    """Write ``reference_attempt.json`` beside this file."""
    config, pcfg = sized_walk_config(ROBOT), footsteps.planner_config(ROBOT)
    generator = WalkGenerator(config)
    rows = []
    for goal in footsteps.sample_goals(6, *footsteps.goal_box(get_robot(ROBOT)), seed=0):
        walk = generator.generate(footsteps.plan((0.0, 0.0, 0.0), goal, None, pcfg))
        v = walk.validation
        rows.append({"goal": [float(x) for x in goal], "contact_feasible": v.contact_feasible,
                     "friction_use_max": v.friction_use_max, "zmp_inside": v.zmp_inside,
                     "zmp_inside_before": v.zmp_inside_before, "torque_ratio_max": v.torque_ratio_max,
                     "failures": v.failures(length_scale=get_robot(ROBOT).dims.length_scale)})
    save_json(Path(__file__).with_name("reference_attempt.json"), {"robot": ROBOT, "walks": rows})


if __name__ == "__main__":
    main()
