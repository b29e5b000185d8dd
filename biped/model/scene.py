"""Loading the MuJoCo scene (robot + floor), with the spec's PD gains and optional sensors left out."""

from __future__ import annotations

import mujoco

from biped.core.constants import MJCF_SCENE_PATH
from biped.core.robot import RobotSpec
from biped.model.terrain import TerrainConfig, add_terrain


def load_scene(spec: RobotSpec | None = None, drop_sensors: tuple[str, ...] = (),
               terrain: TerrainConfig | None = None) -> mujoco.MjModel:
    """Load the MuJoCo scene; with ``spec``, override its PD gains (the files hold the defaults).

    ``drop_sensors`` names sensors to leave out of the compiled model (an unknown name is a one-line error);
    ``terrain`` adds the heightfield of ``biped.sim.terrain`` (flat: nothing).
    """
    if drop_sensors or (terrain is not None and terrain.kind != "flat"):
        mj_spec = mujoco.MjSpec.from_file(str(MJCF_SCENE_PATH))
        by_name = {s.name: s for s in mj_spec.sensors}
        for name in drop_sensors:
            if name not in by_name:
                raise ValueError(f"{MJCF_SCENE_PATH}: no sensor named '{name}' to drop")
            mj_spec.delete(by_name[name])
        if terrain is not None:
            add_terrain(mj_spec, terrain)
        model = mj_spec.compile()
    else:
        model = mujoco.MjModel.from_xml_path(str(MJCF_SCENE_PATH))
    if spec is not None:
        for i, joint in enumerate(spec.joints):
            assert model.actuator(i).name == joint.name
            model.actuator_gainprm[i, 0] = joint.kp
            model.actuator_biasprm[i, 1] = -joint.kp
            model.actuator_biasprm[i, 2] = -joint.kd
    return model
