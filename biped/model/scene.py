"""A robot's MuJoCo scene (robot, floor, the task's sensors), with a spec's PD gains and sensors left out.

The scene is the config's MJCF where it names one (the built-in robot's ``scene.xml``), else it is built
from the working URDF (:mod:`biped.model.from_urdf`).
"""

from __future__ import annotations

import mujoco
import numpy as np

from biped.core.constants import SIDES
from biped.core.robot import RobotSpec
from biped.core.robots import Robot
from biped.model.terrain import TerrainConfig, add_terrain

__all__ = ["COP_SENSOR", "add_cop_sensors", "ground_reach", "load_scene", "non_foot_bodies", "scene_spec",
           "set_physics"]

#: Suffix of the scene sensors that report a body's contact with the floor.
FLOOR_CONTACT = "_floor_contact"
#: Suffix of each foot's centre-of-pressure sensor, ``{side}_foot_cop`` (world frame [m]; zeros without contact).
COP_SENSOR = "_foot_cop"
#: MuJoCo's contact-sensor reduction to the net force (``intprm[1]``; the XML's ``reduce="netforce"``).
NETFORCE = 3


def ground_reach(robot: Robot) -> float:
    r"""How far [m] a sole can be from the trunk's ground point: :math:`l_{leg} + y_{hip} + \tfrac12 |sole|`.

    Sizes the terrain's tile patches (``biped.model.terrain``).
    """
    dims = robot.dims
    return float(dims.leg_length + dims.hip_lateral + 0.5 * np.hypot(*dims.sole_size))


def scene_spec(robot: Robot, terrain: TerrainConfig | None = None) -> mujoco.MjSpec:
    """The scene as an editable :class:`mujoco.MjSpec`, with ``terrain``'s tiles if it needs them."""
    if robot.config.mjcf is not None:
        ms = mujoco.MjSpec.from_file(str(robot.config.mjcf))
    else:
        from biped.model.from_urdf import scene_spec as from_urdf  # local: from_urdf is the heavier path

        ms = from_urdf(robot)
    add_cop_sensors(ms)
    if terrain is not None and terrain.kind != "flat":
        add_terrain(ms, terrain, tuple(robot.foot_bodies.values()), ground_reach(robot))
    return ms


def add_cop_sensors(ms: mujoco.MjSpec) -> None:
    """Each foot's centre of pressure: its force sensor's contacts reduced to their net force, at their point.

    MuJoCo's ``netforce`` reduction reports the contacts' force-weighted centroid, the foot's CoP on the
    ground it stands on (world frame [m]; zeros when the foot touches nothing).
    """
    sensors = {s.name: s for s in ms.sensors}
    pos = 1 << int(mujoco.mjtConDataField.mjCONDATA_POS)
    for side in SIDES:
        force = sensors[f"{side}_foot_force"]
        ms.add_sensor(name=f"{side}{COP_SENSOR}", type=mujoco.mjtSensor.mjSENS_CONTACT, objtype=force.objtype,
                      objname=force.objname, reftype=force.reftype, refname=force.refname, intprm=[pos, NETFORCE, 1])


def non_foot_bodies(model: mujoco.MjModel) -> tuple[str, ...]:
    """Bodies with a ``<body>_floor_contact`` sensor: their floor contact ends an episode."""
    names = [model.sensor(i).name for i in range(model.nsensor)]
    return tuple(n[: -len(FLOOR_CONTACT)] for n in names if n.endswith(FLOOR_CONTACT))


def _check_joint_order(robot: Robot, model: mujoco.MjModel) -> None:
    """Refuse a scene whose ``qpos[7:]`` is not the leg joints in toolkit order, then the held ones, and no other.

    Every layer reads the legs' state as a prefix of the physics state (:mod:`biped.core.held_joints`).
    """
    names = (*robot.spec.joint_names, *robot.held.names)
    for i, name in enumerate(names):
        jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
        if jid < 0 or model.jnt_qposadr[jid] != 7 + i or model.jnt_dofadr[jid] != 6 + i:
            raise ValueError(f"{robot.name}: the scene's joint {i} is not '{name}' (qpos[7:] must hold the leg "
                             "joints in toolkit order, then the held ones)")
    n = len(names)
    if (model.nq, model.nv, model.nu) != (7 + n, 6 + n, n):
        raise ValueError(f"{robot.name}: the scene has {model.nq} positions, {model.nv} velocities and {model.nu} "
                         f"actuators for {robot.spec.num_joints} leg joints and {len(robot.held)} held ones")


def load_scene(spec: RobotSpec | None = None, drop_sensors: tuple[str, ...] = (),
               terrain: TerrainConfig | None = None, *, robot: Robot) -> mujoco.MjModel:
    """Compile ``robot``'s scene; with ``spec``, set its PD gains.

    ``drop_sensors`` names sensors to leave out of the compiled model (an unknown name is a one-line error).
    """
    mj_spec = scene_spec(robot, terrain)
    by_name = {s.name: s for s in mj_spec.sensors}
    for name in drop_sensors:
        if name not in by_name:
            raise ValueError(f"{robot.name}: no sensor named '{name}' to drop")
        mj_spec.delete(by_name[name])
    model = mj_spec.compile()
    _check_joint_order(robot, model)
    if spec is not None:
        for i, joint in enumerate(spec.joints):
            if model.actuator(i).name != joint.name:
                raise ValueError(f"{robot.name}: actuator {i} is '{model.actuator(i).name}', the spec's joint "
                                 f"'{joint.name}' (another robot's spec?)")
            model.actuator_gainprm[i, 0] = joint.kp
            model.actuator_biasprm[i, 1] = -joint.kp
            model.actuator_biasprm[i, 2] = -joint.kd
    return model


def set_physics(model: mujoco.MjModel, iterations: int | None = None, timestep: float | None = None,
                contact_timeconst: float | None = None, friction_cone: str | None = None) -> None:
    """Set a compiled model's solver options in place (None leaves the model's own).

    Args:
        model: The model.
        iterations: The solver's iterations.
        timestep: The physics step [s].
        contact_timeconst: Every geom's contact time constant [s] (``solref[0]``; the damping ratio stays), so
            that every contact gets it whatever the pair's mix.
        friction_cone: ``"pyramidal"`` or ``"elliptic"`` (``mujoco.mjtCone``).
    """
    if iterations is not None:
        model.opt.iterations = iterations
    if timestep is not None:
        model.opt.timestep = timestep
    if contact_timeconst is not None:
        model.geom_solref[:, 0] = contact_timeconst
    if friction_cone is not None:
        cones = {"pyramidal": mujoco.mjtCone.mjCONE_PYRAMIDAL, "elliptic": mujoco.mjtCone.mjCONE_ELLIPTIC}
        if friction_cone not in cones:
            raise ValueError(f"friction_cone must be one of {tuple(cones)}, got {friction_cone!r}")
        model.opt.cone = cones[friction_cone]
