"""A MuJoCo scene from a robot's working URDF alone, checked against Pinocchio and stood under its PD.

For a robot that comes as a CAD export (a URDF, STL meshes where present) :func:`build_scene` makes what
the toolkit needs from the working URDF (:mod:`biped.core.robot_urdf`: the toolkit's names, merged joints
fixed), with MuJoCo's own URDF import and :class:`mujoco.MjSpec` edits:

* a free joint on the trunk (every link's mass kept: fixed links are not fused away);
* a floor, a light, and a sole box per foot (the config's sole size) where the sole frame is; the foot
  link's own shapes give way to it; every other link's shapes collide with the floor (not with each
  other) and carry a ``<body>_floor_contact`` sensor, since their touching the floor ends an episode.
  With ``link_collisions = "boxes"`` (the default) a mesh shape collides as the box around it (MuJoCo's
  ``fitaabb``): the floor contact of a mesh costs MuJoCo more than a box's, and a fall needs no more;
* position actuators on the leg joints, in toolkit order, with the config's gains by role and the URDF's
  effort limits as force ranges; with ``other_joints = "hold"`` the other joints are held at the standing
  pose by PD with the gains of the hip pitch (``biped model`` only: the task needs ``"merge"``);
* sole sites, the IMU site and the sensors the task reads (IMU, foot touch, foot poses, joint torques).

:func:`check_scene` compares it with Pinocchio (mass, CoM and sole poses over random poses) and
:func:`stand_test` holds the stand under the PD gains; each failure is one line naming the robot.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import TYPE_CHECKING

import mujoco
import numpy as np
import pinocchio as pin

from biped.core.constants import ARMATURE, SOLE_FRICTION
from biped.core.periods import MODEL_PHYSICS_DT
from biped.core.robot_config import RobotConfigError
from biped.core.robot_urdf import foot_link_name
from biped.model.stand import hold_stand
from biped.model.stand_gains import SUGGESTED_MARGIN, stand_stiffness

if TYPE_CHECKING:
    from biped.core.robots import Robot

__all__ = ["MAX_STAND_SCALE", "SceneCheck", "build_scene", "check_scene", "scene_spec", "stand_scale", "stand_state",
           "stand_test"]

_MUJOCO_EXTENSION = ('<mujoco><compiler discardvisual="false" fusestatic="false" strippath="false" '
                     'meshdir="{meshdir}"/></mujoco>')
#: MuJoCo's URDF import puts a link's <collision> shapes in geom group 0 and its <visual> ones in group 1.
_URDF_COLLISION_GROUP = 0
_FOOT_CONTACT = 4  # collision bit of the floor's partners (soles and links); no link collides with another
#: The foot force sensors' MuJoCo contact-sensor parameters: the force only, reduced to the net force (world frame).
_NET_FORCE_DATA = 1 << mujoco.mjtConDataField.mjCONDATA_FORCE.value
_NET_FORCE = 3


@dataclass(frozen=True)
class SceneCheck:
    """Largest differences between the MuJoCo scene and Pinocchio over the poses tried."""

    mass_error: float  # [kg]
    com_error: float  # [m]
    sole_error: float  # [m]
    poses: int


def _foot_subtree(ms: mujoco.MjSpec, side: str) -> set[str]:
    """Names of the foot link and every body below it (the foot's own collision shapes give way to the sole)."""
    names, stack = set(), [ms.body(foot_link_name(side))]
    while stack:
        body = stack.pop()
        names.add(body.name)
        stack.extend(body.bodies)
    return names


def scene_spec(robot: Robot) -> mujoco.MjSpec:
    """The MuJoCo scene of a URDF robot as an editable spec (see the module docstring).

    Raises:
        RobotConfigError: MuJoCo cannot load the working URDF (one line).
    """
    ms = _urdf_spec(robot)
    colliding = _collisions(ms, robot.config.link_collisions == "boxes")
    _floor_and_soles(ms, robot)
    _actuators(ms, robot)
    _sensors(ms, robot, colliding)
    return ms


def _urdf_spec(robot: Robot) -> mujoco.MjSpec:
    """The working URDF as a spec: its visuals kept, its inertials only, the model period, a free trunk."""
    cfg = robot.config
    # MuJoCo's URDF extension, read while parsing: keep the visual shapes (meshes), every link as a body (the
    # sole and IMU frames carry sites) and the mesh paths as written (relative to the URDF's folder)
    extension = _MUJOCO_EXTENSION.format(meshdir=robot.scene_urdf.parent)
    text = re.sub(r"(<robot\b[^>]*>)", r"\1" + extension, robot.scene_urdf.read_text(), count=1)
    try:
        ms = mujoco.MjSpec.from_string(text)
    except ValueError as err:
        raise RobotConfigError(f"{cfg.path}: MuJoCo cannot load {cfg.urdf.name} ({str(err).splitlines()[0]})") from None
    ms.compiler.inertiafromgeom = mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_FALSE  # the URDF's inertials only
    ms.option.timestep = MODEL_PHYSICS_DT
    ms.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    ms.body("trunk").add_freejoint()
    return ms


def _collisions(ms: mujoco.MjSpec, boxes: bool) -> list[str]:
    """The sole boxes and every other link's shapes touch the floor, nothing touches itself; the bodies that do.

    ``boxes``: a collision mesh becomes the box fitted around it (its touching the ground ends an episode).
    """
    feet = _foot_subtree(ms, "left") | _foot_subtree(ms, "right")
    colliding = []
    ms.compiler.fitaabb = True  # a box given a mesh is fitted around it (MuJoCo's mesh-fitted primitives)
    for geom in ms.geoms:
        body = geom.parent.name
        shape = geom.group == _URDF_COLLISION_GROUP and body not in feet  # visuals (group 1) are drawn only
        geom.contype, geom.conaffinity = 0, _FOOT_CONTACT if shape else 0
        if shape and boxes and geom.type == mujoco.mjtGeom.mjGEOM_MESH:
            geom.type = mujoco.mjtGeom.mjGEOM_BOX
        if shape and body not in colliding:
            colliding.append(body)
    return colliding


def _floor_and_soles(ms: mujoco.MjSpec, robot: Robot) -> None:
    """The floor plane, a light, each sole's contact box and site, and the IMU's site."""
    world = ms.worldbody
    world.add_geom(type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 0.05], name="floor",
                   contype=_FOOT_CONTACT, conaffinity=0, rgba=[0.8, 0.8, 0.8, 1], friction=list(SOLE_FRICTION))
    world.add_light(pos=[0, 0, 3], dir=[0, 0, -1])
    half = [robot.spec.sole_size[0] / 2, robot.spec.sole_size[1] / 2]
    for side in ("left", "right"):
        sole = ms.body(f"{side}_foot")
        sole.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[half[0], half[1], 0.005], pos=[0, 0, 0.005],
                      name=f"{side}_sole_geom", contype=0, conaffinity=_FOOT_CONTACT, friction=list(SOLE_FRICTION))
        sole.add_site(name=f"{side}_foot", pos=[0, 0, 0])
    imu_body = ms.body("imu") if robot.config.imu else ms.body("trunk")
    imu_body.add_site(name="imu", pos=[0, 0, 0])


def _actuators(ms: mujoco.MjSpec, robot: Robot) -> None:
    """The toolkit's PD actuators on the leg joints, and servos on the held joints (merged ones are fixed)."""
    cfg, spec = robot.config, robot.spec
    legs = {j.name: j for j in spec.joints}
    for joint in list(ms.joints):
        if joint.type == mujoco.mjtJoint.mjJNT_FREE:
            continue
        joint.armature = ARMATURE
        if joint.name in legs:
            joint.stiffness = [legs[joint.name].stiffness, 0.0, 0.0]
    for j in spec.joints:
        ms.add_actuator(name=j.name, target=j.name, trntype=mujoco.mjtTrn.mjTRN_JOINT,
                        gaintype=mujoco.mjtGain.mjGAIN_FIXED, biastype=mujoco.mjtBias.mjBIAS_AFFINE,
                        gainprm=[j.kp] + [0] * 9, biasprm=[0, -j.kp, -j.kd] + [0] * 7,
                        ctrlrange=[j.lower, j.upper], ctrllimited=1, forcerange=[-j.peak_torque, j.peak_torque],
                        forcelimited=1)
    if cfg.other_joints == "hold":  # a servo at the hip pitch's gains, within the joint's URDF effort
        kp, kd = cfg.kp["hip_pitch"], cfg.kd["hip_pitch"]
        for name in robot.held.names:
            effort = float(np.abs(ms.joint(name).actfrcrange).max())
            ms.add_actuator(name=f"hold_{name}", target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT,
                            gaintype=mujoco.mjtGain.mjGAIN_FIXED, biastype=mujoco.mjtBias.mjBIAS_AFFINE,
                            gainprm=[kp] + [0] * 9, biasprm=[0, -kp, -kd] + [0] * 7,
                            forcerange=[-effort, effort], forcelimited=int(effort > 0))


def _sensors(ms: mujoco.MjSpec, robot: Robot, colliding: list[str]) -> None:
    """The IMU, the feet's net forces and poses, the joint torques, and each colliding body's floor contact."""
    kinds = mujoco.mjtSensor
    sensors = [("imu_quat", kinds.mjSENS_FRAMEQUAT, "imu"), ("imu_gyro", kinds.mjSENS_GYRO, "imu"),
               ("imu_vel", kinds.mjSENS_VELOCIMETER, "imu"), ("imu_acc", kinds.mjSENS_ACCELEROMETER, "imu")]
    for name, kind, site in sensors:
        s = ms.add_sensor(name=name, type=kind, objname=site)
        s.objtype = mujoco.mjtObj.mjOBJ_SITE
    for side in ("left", "right"):  # the net force between the foot's subtree and the ground (biped.task.readout)
        ms.add_sensor(name=f"{side}_foot_force", type=mujoco.mjtSensor.mjSENS_CONTACT,
                      objtype=mujoco.mjtObj.mjOBJ_XBODY, objname=foot_link_name(side),
                      reftype=mujoco.mjtObj.mjOBJ_BODY, refname="world", intprm=[_NET_FORCE_DATA, _NET_FORCE, 1])
    for side in ("left", "right"):
        for suffix, kind in (("pos", mujoco.mjtSensor.mjSENS_FRAMEPOS), ("quat", mujoco.mjtSensor.mjSENS_FRAMEQUAT)):
            s = ms.add_sensor(name=f"{side}_foot_{suffix}", type=kind, objname=f"{side}_foot")
            s.objtype = mujoco.mjtObj.mjOBJ_SITE
    for j in robot.spec.joints:
        s = ms.add_sensor(name=f"{j.name}_torque", type=mujoco.mjtSensor.mjSENS_ACTUATORFRC, objname=j.name)
        s.objtype = mujoco.mjtObj.mjOBJ_ACTUATOR
    for body in colliding:  # the scene sensors: a non-foot body on the floor ends an episode
        ms.add_sensor(name=f"{body}_floor_contact", type=mujoco.mjtSensor.mjSENS_CONTACT,
                      objtype=mujoco.mjtObj.mjOBJ_BODY, objname=body, reftype=mujoco.mjtObj.mjOBJ_BODY,
                      refname="world", intprm=[1, 0, 1])


def build_scene(robot: Robot) -> mujoco.MjModel:
    """Compile the MuJoCo scene of a URDF robot (see the module docstring).

    Raises:
        RobotConfigError: MuJoCo cannot load or compile it (one line).
    """
    try:
        return scene_spec(robot).compile()
    except ValueError as err:
        raise RobotConfigError(f"{robot.config.path}: MuJoCo cannot compile the scene "
                               f"({str(err).splitlines()[0]})") from None


def stand_state(robot: Robot, model: mujoco.MjModel) -> tuple[np.ndarray, np.ndarray]:
    """``(qpos, ctrl)`` of the standing pose with the soles on the floor."""
    qpos = model.qpos0.copy()
    qpos[2] = robot.dims.stand_trunk_height
    qpos[3:7] = [1, 0, 0, 0]
    pose = dict(robot.spec.nominal_pose)
    if robot.config.other_joints == "hold":
        pose.update({n: robot.config.stand.get(n, 0.0) for n in robot.facts.other_joints})
    for name, value in pose.items():
        jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
        if jid >= 0:
            qpos[model.jnt_qposadr[jid]] = value
    ctrl = np.array([qpos[model.jnt_qposadr[model.actuator_trnid[a, 0]]] for a in range(model.nu)])
    return qpos, ctrl


def check_scene(robot: Robot, model: mujoco.MjModel, poses: int = 20, seed: int = 0) -> SceneCheck:
    """Compare the scene with Pinocchio on the user's own URDF over ``poses`` random poses within the limits.

    The user's URDF is read under its own names (legs mapped by role, merged joints at their standing
    angle), so the check covers the working URDF's renaming and merging as well as MuJoCo's import.

    Raises:
        RobotConfigError: Mass, CoM or a sole pose disagree beyond 1e-6 (kg or m) (one line).
    """
    cfg = robot.config
    pm = pin.buildModelFromUrdf(str(cfg.urdf), pin.JointModelFreeFlyer())
    pd = pm.createData()
    to_toolkit = {joint: f"{side}_{role}" for side in ("left", "right") for role, joint in cfg.legs[side].items()}
    data = mujoco.MjData(model)
    rng = np.random.default_rng(seed)
    trunk = model.body("trunk").id
    mass_err = abs(float(model.body_subtreemass[trunk]) - float(pin.computeTotalMass(pm)))
    com_err = sole_err = 0.0
    for _ in range(poses):
        q = pin.neutral(pm)
        q[:3] = rng.uniform(-0.2, 0.2, 3)
        for jid in range(2, pm.njoints):
            iq, name = pm.joints[jid].idx_q, pm.names[jid]
            mj = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, to_toolkit.get(name, name))
            lo, hi = pm.lowerPositionLimit[iq], pm.upperPositionLimit[iq]
            q[iq] = rng.uniform(lo, hi) if mj >= 0 else cfg.stand.get(name, 0.0)
            if mj >= 0:
                data.qpos[model.jnt_qposadr[mj]] = q[iq]
        data.qpos[:3] = q[:3]
        data.qpos[3:7] = [1, 0, 0, 0]
        mujoco.mj_forward(model, data)
        pin.framesForwardKinematics(pm, pd, q)
        com = pin.centerOfMass(pm, pd, q)
        com_err = max(com_err, float(np.abs(data.subtree_com[trunk] - com).max()))
        for side in ("left", "right"):
            p = pd.oMf[pm.getFrameId(cfg.feet[side])].act(np.array(cfg.sole_offset[side]))
            sole_err = max(sole_err, float(np.abs(data.site(f"{side}_foot").xpos - p).max()))
    check = SceneCheck(mass_err, com_err, sole_err, poses)
    if max(mass_err, com_err, sole_err) > 1e-6:
        raise RobotConfigError(f"{cfg.path}: the MuJoCo scene disagrees with Pinocchio (mass {mass_err:.2g} kg, "
                               f"CoM {com_err:.2g} m, soles {sole_err:.2g} m)")
    return check


#: Largest gain scale :func:`stand_scale` tries; a robot that falls at it is called unable to stand by PD.
MAX_STAND_SCALE = 16.0


def _fall_time(model: mujoco.MjModel, qpos: np.ndarray, ctrl: np.ndarray, seconds: float,
               kp_scale: float = 1.0) -> tuple[float | None, mujoco.MjData]:
    """Hold ``qpos`` by PD with every stiffness times ``kp_scale``: when it falls [s] (None: it stands)."""
    # the toolkit's fall rule with the height scaled to this robot: trunk below 60 % of its stand height
    result, data = hold_stand(model, qpos, ctrl, seconds, kp_scale, min_trunk_height=0.6 * float(qpos[2]))
    return result.fell_at, data


def stand_scale(robot: Robot, model: mujoco.MjModel, seconds: float = 3.0, iterations: int = 8) -> float:
    r"""The smallest factor on every PD stiffness at which the robot stands ``seconds`` (bisection, MuJoCo).

    The measured counterpart of :mod:`biped.model.stand_gains`' per-joint margins, which treat each joint
    alone: a leg's pitch joints sag together, so a stand can fall with every joint above its own need. Its
    inverse is the stand's margin; ``inf`` when it falls even at :data:`MAX_STAND_SCALE`.
    """
    qpos, ctrl = stand_state(robot, model)
    lo, hi = 0.0, 1.0
    while _fall_time(model, qpos, ctrl, seconds, hi)[0] is not None:
        lo, hi = hi, 2 * hi
        if hi > MAX_STAND_SCALE:
            return math.inf
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if _fall_time(model, qpos, ctrl, seconds, mid)[0] is not None else (lo, mid)
    return hi


def _sag(robot: Robot, model: mujoco.MjModel, data: mujoco.MjData, qpos0: np.ndarray) -> str:
    """What a fall says: the leg joints that moved most from the stand, and the gains that would hold it."""
    moved = []  # (how far, the user's joint name)
    for name, theirs in zip(robot.spec.joint_names, robot.config.joint_names, strict=True):
        adr = model.jnt_qposadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)]
        moved.append((abs(float(data.qpos[adr] - qpos0[adr])), theirs))
    worst = ", ".join(f"{name} {math.degrees(d):.0f} deg" for d, name in sorted(moved, reverse=True)[:2])
    short = [r for r in stand_stiffness(robot) if r.margin < SUGGESTED_MARGIN]
    advice = "; ".join(f"{r.role} kp {r.kp:g} holds {r.margin:.2f}x the tilt, try {r.suggested_kp:.3g}" for r in short)
    if not short:  # every joint holds on its own: the legs' joints sag together
        scale = stand_scale(robot, model)
        advice = (f"every tilting joint holds its own tilt, but together they sag: it stands with every kp times "
                  f"{scale:.2f} (measured), try {SUGGESTED_MARGIN * scale:.2f}x" if math.isfinite(scale) else
                  f"it falls even with every kp times {MAX_STAND_SCALE:g}: check the standing pose and the masses")
    return f"it sagged most at {worst} ({advice}; biped model --robot prints each joint's margin)"


def stand_test(robot: Robot, model: mujoco.MjModel, seconds: float = 3.0) -> dict[str, float]:
    """Hold the standing pose under the PD gains for ``seconds``; the trunk's drop, tilt and drift (JSON-ready).

    Raises:
        RobotConfigError: It falls (``biped.core.falls`` relative to its own stand height) (one line).
    """
    qpos, ctrl = stand_state(robot, model)
    result, data = hold_stand(model, qpos, ctrl, seconds, min_trunk_height=0.6 * float(qpos[2]))
    if not result.stood:
        raise RobotConfigError(f"{robot.config.path}: the robot does not stand under its PD gains: it falls "
                               f"after {result.fell_at:.2f} s; {_sag(robot, model, data, qpos)}")
    return {"seconds": seconds, "drop_m": -result.drift_z, "tilt_rad": result.tilt, "drift_m": result.drift_xy}
