"""The G1's stand under three sets of PD gains: falls, per-joint margins, and the measured stand scale.

    python docs/data/unitree_g1/stand.py   # writes docs/data/unitree_g1/stand.json

The sets: servo-like gains (ankles 40 N·m/rad, as a position servo would run them), gains whose every
tilting joint has its own margin above 2.5 (hip pitch 200, knee and ankles 300), and the config's.
Each copy of ``models/unitree_g1`` differs from it only in ``gains.kp``.
"""

import tempfile
from pathlib import Path

from biped.core.io import save_json
from biped.core.robot_config import RobotConfigError
from biped.core.robots import get_robot
from biped.model.from_urdf import build_scene, stand_scale, stand_test
from biped.model.stand_gains import copy_with_gains, stand_stiffness

SETS = {
    "servo": {"hip_yaw": 100, "hip_roll": 100, "hip_pitch": 100, "knee_pitch": 150, "ankle_pitch": 40,
              "ankle_roll": 40},
    "each_joint_margin": {"hip_yaw": 100, "hip_roll": 100, "hip_pitch": 200, "knee_pitch": 300, "ankle_pitch": 300,
                          "ankle_roll": 300},
    "config": None,
}


def main() -> None:
    """Write ``stand.json`` beside this file."""
    g1 = get_robot("unitree_g1")
    rows = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name, kp in SETS.items():
            robot = g1 if kp is None else copy_with_gains(g1, Path(tmp) / f"g1_{name}", kp)
            model = build_scene(robot)
            try:
                stand = stand_test(robot, model, 3.0)
                fell = None
            except RobotConfigError as err:
                stand, fell = None, str(err).split(": ", 1)[1]
            rows[name] = {"kp": dict(robot.config.kp), "stand": stand, "fell": fell,
                          "joint_margins": {r.role: r.margin for r in stand_stiffness(robot)},
                          "stand_scale": stand_scale(robot, model)}
    dims = g1.dims
    save_json(Path(__file__).with_name("stand.json"), {
        "robot": "unitree_g1", "total_mass_kg": g1.facts.total_mass, "leg_length_m": dims.leg_length,
        "stand_trunk_height_m": dims.stand_trunk_height, "sole_size_m": list(dims.sole_size),
        "mirror_signs": list(g1.facts.mirror.signs), "roles": list(g1.config.roles), "sets": rows})


if __name__ == "__main__":
    main()
