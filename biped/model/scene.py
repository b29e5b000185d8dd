"""Loading a robot's MuJoCo scene (robot + floor), with a spec's PD gains and optional sensors left out."""

from __future__ import annotations

import mujoco

from biped.core.robot import RobotSpec
from biped.model.robots import Robot, get_robot
from biped.model.terrain import TerrainConfig


def load_scene(spec: RobotSpec | None = None, drop_sensors: tuple[str, ...] = (),
               terrain: TerrainConfig | None = None, robot: Robot | str | None = None) -> mujoco.MjModel:
    """Load ``robot``'s scene (the built-in robot by default); with ``spec``, set its PD gains.

    ``drop_sensors`` names sensors to leave out of the compiled model (an unknown name is a one-line error);
    ``terrain`` adds the heightfield of ``biped.model.terrain`` (flat: nothing).
    """
    robot = get_robot(robot)
    mj_spec = robot.scene_spec(terrain if terrain is not None and terrain.kind != "flat" else None)
    by_name = {s.name: s for s in mj_spec.sensors}
    for name in drop_sensors:
        if name not in by_name:
            raise ValueError(f"{robot.name}: no sensor named '{name}' to drop")
        mj_spec.delete(by_name[name])
    model = mj_spec.compile()
    if spec is not None:
        for i, joint in enumerate(spec.joints):
            if model.actuator(i).name != joint.name:
                raise ValueError(f"{robot.name}: actuator {i} is '{model.actuator(i).name}', the spec's joint "
                                 f"'{joint.name}' (another robot's spec?)")
            model.actuator_gainprm[i, 0] = joint.kp
            model.actuator_biasprm[i, 1] = -joint.kp
            model.actuator_biasprm[i, 2] = -joint.kd
    return model
