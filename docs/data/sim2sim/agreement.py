"""Where the two engines must agree, measured: the numbers of docs/analysis.md (*Second engine*).

    python docs/data/sim2sim/agreement.py   # writes docs/data/sim2sim/agreement.json

For both robots at the task's 4 ms step: the stand held 2 s (trunk height, joint angles, each sole's load
against MuJoCo's and m g / 2), a scripted joint trajectory in the air (servo torques against MuJoCo's at
PyBullet's own 2 ms step and at MuJoCo's 4 ms), and the stand without the implicit step (PyBullet's own
explicit PD) and with one PyBullet step per MuJoCo step (``SPLIT = 1``): how long it stands, up to 5 s.
tests/sim/test_pybullet_agreement.py holds the tolerances.
"""

import copy
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

import biped.sim.pybullet_world as pybullet_world
from biped.core.constants import GRAVITY
from biped.core.falls import is_fallen
from biped.core.io import save_json
from biped.core.robots import Robot, get_robot
from biped.model.from_urdf import stand_state
from biped.model.scene import load_scene
from biped.sim.batched import BatchedSim
from biped.sim.pybullet_sim import PyBulletSim
from biped.task.readout import SensorReadout

HERE = Path(__file__).parent
Simulator = BatchedSim | PyBulletSim
DT, SUBSTEPS = 0.004, 5


def _scene(name: str) -> tuple[Robot, mujoco.MjModel]:
    robot = get_robot(name)
    model = load_scene(robot.spec, drop_sensors=("imu_acc",), robot=robot)
    model.opt.timestep = DT
    return robot, model


def _stand(robot: Robot, model: mujoco.MjModel, sim: Simulator, steps: int) -> dict[str, Any]:
    qpos, ctrl = stand_state(robot, model)
    sim.set_qpos_qvel(np.array([0]), qpos[None], np.zeros((1, sim.nv)))
    readout, rows = SensorReadout(model, robot.spec), []
    for k in range(steps):
        rows.append(readout.read(sim.step(ctrl[None]).sensordata, 5.0).sole_force[0])
        if is_fallen(sim.qpos[:, 2], sim.qpos[:, 3:7], 0.6 * qpos[2])[0]:
            return {"stood_s": (k + 1) * 0.02, "fell": True}
    return {"stood_s": steps * 0.02, "fell": False, "trunk_height": float(sim.qpos[0, 2]),
            "q": sim.qpos[0, 7:].tolist(), "sole_force": np.mean(rows[-10:], axis=0).tolist()}


def _trajectory(robot: Robot, model: mujoco.MjModel, sim: Simulator) -> np.ndarray:
    readout = SensorReadout(model, robot.spec)
    nominal, lower, upper = robot.spec.nominal_q(), robot.spec.array("lower"), robot.spec.array("upper")
    phase = np.linspace(0.0, np.pi, len(nominal))
    amplitude = np.minimum(0.3, 0.5 * np.minimum(nominal - lower, upper - nominal))
    qpos = model.qpos0.copy()
    qpos[2], qpos[3], qpos[7:] = 10.0, 1.0, nominal
    sim.set_qpos_qvel(np.array([0]), qpos[None], np.zeros((1, sim.nv)))
    out = []
    for k in range(50):
        target = nominal + amplitude * np.sin(2 * np.pi * 2.0 * k * 0.02 + phase)
        out.append(readout.read(sim.step(target[None]).sensordata, 5.0).torque[0])
    return np.array(out)


def main() -> None:
    """Write ``agreement.json`` beside this file."""
    out = {}
    for name in ("mou_biped", "kid_biped"):
        robot, model = _scene(name)
        half_weight = 0.5 * robot.spec.total_mass * GRAVITY
        mj = _stand(robot, model, BatchedSim(model, 1, SUBSTEPS, 1), 100)
        pb = _stand(robot, model, PyBulletSim(model, 1, SUBSTEPS, robot.urdf), 100)
        row = {"stand": {"mujoco": mj, "pybullet": pb, "half_weight_N": half_weight}}
        if not pb["fell"]:
            row["stand"]["joint_diff_max_rad"] = float(np.abs(np.subtract(pb["q"], mj["q"])).max())
            row["stand"]["height_diff_m"] = pb["trunk_height"] - mj["trunk_height"]
            row["stand"]["sole_diff_over_weight"] = float(np.abs(np.subtract(pb["sole_force"], mj["sole_force"])).max()
                                                          / (2 * half_weight))
            row["stand"]["sum_over_weight"] = {k: float(np.sum(v["sole_force"]) / (2 * half_weight))
                                               for k, v in (("mujoco", mj), ("pybullet", pb))}
        peak = robot.spec.array("peak_torque")
        pb_torque = _trajectory(robot, model, PyBulletSim(model, 1, SUBSTEPS, robot.urdf))
        row["trajectory"] = {}
        for label, dt in (("mujoco_at_2ms", DT / pybullet_world.SPLIT), ("mujoco_at_4ms", DT)):
            fine = copy.copy(model)
            fine.opt.timestep = dt
            error = np.abs(pb_torque - _trajectory(robot, model, BatchedSim(fine, 1, round(0.02 / dt), 1))) / peak
            row["trajectory"][label] = {"max_over_peak": float(error.max()),
                                        "rms_over_peak": float(np.sqrt((error**2).mean()))}
        row["explicit_pd"] = _stand(robot, model, PyBulletSim(model, 1, SUBSTEPS, robot.urdf, implicit=False), 250)
        split = pybullet_world.SPLIT
        pybullet_world.SPLIT = 1
        row["split_1"] = _stand(robot, model, PyBulletSim(model, 1, SUBSTEPS, robot.urdf), 250)
        pybullet_world.SPLIT = split
        out[name] = row
    save_json(HERE / "agreement.json", out)


if __name__ == "__main__":
    main()
