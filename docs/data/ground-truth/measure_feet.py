"""Each foot's sensed load standing still against its static share: ``python docs/data/ground-truth/measure_feet.py``.

Prints ``feet.json``: the built-in robot, the kid robot and a URDF robot with sphere feet (the test's helpers,
``tests/task/test_foot_sensing.py``), each after 1.5 s holding the stand.
"""

from __future__ import annotations

import json
import sys
import tempfile
from pathlib import Path

import mujoco
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[3]))
from tests.task import test_foot_sensing as helpers  # noqa: E402


class _Folders:
    """What ``_robots`` asks of pytest's ``tmp_path_factory``."""

    def mktemp(self, name: str) -> Path:
        return Path(tempfile.mkdtemp(prefix=name))


def main() -> None:
    """Print the loads as JSON."""
    out = {}
    for name, task in helpers._robots(_Folders()).items():
        info = helpers._stand_still(task)
        model = task.sim.models[0]
        data = mujoco.MjData(model)
        data.qpos[:], data.qvel[:] = task.sim.qpos[0], task.sim.qvel[0]
        mujoco.mj_forward(model, data)
        weight = float(model.body_subtreemass[1]) * helpers.GRAVITY
        p_left, p_right = info["sole_pos"][0, 0, :2], info["sole_pos"][0, 1, :2]
        along = p_left - p_right
        share = float(np.dot(data.subtree_com[1, :2] - p_right, along) / np.dot(along, along))
        out[name] = {"weight_N": weight, "sensed_N": info["sole_force"][0].tolist(),
                     "static_share_N": [weight * share, weight * (1.0 - share)]}
        task.close()
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
