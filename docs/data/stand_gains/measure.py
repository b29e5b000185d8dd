"""The kid robot's stand against its ankle pitch stiffness, in multiples of the inverted-pendulum need.

    python docs/data/stand_gains/measure.py   # writes docs/data/stand_gains/kid_ankle_pitch.json

Each copy of the kid robot differs from it only in ``gains.kp.ankle_pitch``; MuJoCo stands it for 5 s.
"""

import json
import tempfile
from pathlib import Path

from biped.core.robot_config import RobotConfigError
from biped.core.robots import get_robot
from biped.model.from_urdf import build_scene, stand_test
from biped.model.stand_gains import copy_with_gains, stand_stiffness

FACTORS = (0.6, 0.8, 0.95, 1.1, 1.3)


def main() -> None:
    """Stand each copy and write the table."""
    needed = {r.role: r.needed_kp for r in stand_stiffness(get_robot("kid_biped"))}["ankle_pitch"]
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for factor in FACTORS:
            robot = copy_with_gains(get_robot("kid_biped"), Path(tmp) / f"kid{int(factor * 100)}",
                                    {"ankle_pitch": round(factor * needed, 3)})
            try:
                result = {"stood": True, **stand_test(robot, build_scene(robot), 5.0)}
            except RobotConfigError as err:
                result = {"stood": False, "message": str(err).split(": ", 1)[1]}
            rows.append({"factor": factor, "kp": round(factor * needed, 3), **result})
    out = Path(__file__).with_name("kid_ankle_pitch.json")
    out.write_text(json.dumps({"needed_kp": needed, "seconds": 5.0, "rows": rows}, indent=1) + "\n")
    for r in rows:
        print(r)


if __name__ == "__main__":
    main()
