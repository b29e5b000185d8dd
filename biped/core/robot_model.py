"""A robot config checked against its URDF with Pinocchio, and the :class:`RobotSpec` it gives.

:func:`check_robot_model` reads the robot's own facts from the model files (joint limits, efforts,
velocities and damping from the URDF, passive stiffness from the MJCF where there is one, masses and
inertias) and refuses, in one line each, what the toolkit cannot use: a trunk that is not the URDF's root,
a missing foot frame, a leg whose joints are not the chain from the trunk to its foot in role order, a
joint that is not revolute, a moving body without mass or inertia, a joint without effort or velocity
limit, and a standing pose outside the limits. :func:`spec_from_robot` then builds the spec every other
module reads (joints in toolkit order, PD gains by role, sole size, standing pose, total mass).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from biped.core.leg_mirror import LegMirror, leg_mirror
from biped.core.robot import JointSpec, RobotSpec
from biped.core.robot_config import RobotConfig, RobotConfigError
from biped.core.robot_legs import load_urdf_model

__all__ = ["JointFacts", "RobotModelFacts", "check_robot_model", "spec_from_robot"]


@dataclass(frozen=True)
class JointFacts:
    """One leg joint as the model files give it (SI units)."""

    name: str
    side: str
    role: str
    lower: float
    upper: float
    effort: float
    velocity: float
    damping: float
    stiffness: float


@dataclass(frozen=True)
class RobotModelFacts:
    """What :func:`check_robot_model` read.

    Attributes:
        joints: The leg joints in toolkit order.
        other_joints: Movable joints that are not leg joints (held or merged, ``RobotConfig.other_joints``).
        total_mass: [kg].
        body_masses: Mass of each moving body by its joint's name (fixed links merged into it) [kg].
        mirror: The legs' left/right mirror (:mod:`biped.core.leg_mirror`).
    """

    joints: tuple[JointFacts, ...]
    other_joints: tuple[str, ...]
    total_mass: float
    body_masses: dict[str, float]
    mirror: LegMirror



def _fail(cfg: RobotConfig, why: str) -> None:
    raise RobotConfigError(f"{cfg.path}: {why}")


def _mjcf_stiffness(cfg: RobotConfig) -> dict[str, float]:
    if cfg.mjcf is None:
        return {}
    import mujoco  # local: only this reads the MJCF

    try:
        m = mujoco.MjModel.from_xml_path(str(cfg.mjcf))
    except ValueError as err:
        _fail(cfg, f"cannot load the MJCF {cfg.mjcf} ({str(err).splitlines()[0]})")
    return {m.joint(i).name: float(m.jnt_stiffness[i]) for i in range(m.njnt)}


def check_robot_model(cfg: RobotConfig) -> RobotModelFacts:
    """Check ``cfg`` against its URDF (see the module docstring) and return the facts it read.

    Raises:
        RobotConfigError: One line naming the config file and what is wrong.
    """
    import pinocchio as pin

    try:
        model = load_urdf_model(cfg.urdf)
    except ValueError as err:
        _fail(cfg, str(err))
    frames = {model.frames[i].name for i in range(model.nframes)}
    if cfg.imu is not None and cfg.imu not in frames:
        _fail(cfg, f"the IMU frame '{cfg.imu}' is not in {cfg.urdf.name}")
    names = list(model.names)
    stiffness = _mjcf_stiffness(cfg)
    joints = []
    for side in ("left", "right"):  # the chains' roles and joint types were read by load_robot (robot_legs)
        leg = cfg.legs[side]
        for role, joint in leg.items():
            jid = model.getJointId(joint)
            iq, iv = model.joints[jid].idx_q, model.joints[jid].idx_v
            lower, upper = float(model.lowerPositionLimit[iq]), float(model.upperPositionLimit[iq])
            effort, velocity = float(model.effortLimit[iv]), float(model.velocityLimit[iv])
            if not (math.isfinite(lower) and math.isfinite(upper) and lower < upper):
                _fail(cfg, f"joint '{joint}' has no position limits in {cfg.urdf.name} ({lower}, {upper})")
            if not (math.isfinite(effort) and effort > 0 and math.isfinite(velocity) and velocity > 0):
                _fail(cfg, f"joint '{joint}' needs effort and velocity limits in {cfg.urdf.name}, "
                           f"got effort={effort}, velocity={velocity}")
            q = cfg.stand.get(joint, 0.0)
            if not lower <= q <= upper:
                _fail(cfg, f"the standing pose puts '{joint}' at {q:.4g} rad, outside its limits "
                           f"[{lower:.4g}, {upper:.4g}]")
            joints.append(JointFacts(joint, side, role, lower, upper, effort, velocity,
                                     float(model.damping[iv]), stiffness.get(joint, 0.0)))
    leg_joints = {j.name for j in joints}
    unknown = sorted(set(cfg.stand) - set(names))
    if unknown:
        _fail(cfg, f"stand names joint(s) {', '.join(unknown)} that {cfg.urdf.name} does not have")
    masses = {}
    for jid in range(1, model.njoints):
        inertia = model.inertias[jid]
        eig = np.linalg.eigvalsh(inertia.inertia)
        if not inertia.mass > 0 or not np.all(eig > 0):
            child = next((f.name for f in model.frames if f.parentJoint == jid and f.type == pin.FrameType.BODY),
                         names[jid])
            _fail(cfg, f"link '{child}' (moved by '{names[jid]}') has zero or missing mass or inertia "
                       f"(mass {inertia.mass:.3g} kg, inertia eigenvalues {eig.min():.3g} .. {eig.max():.3g})")
        masses[names[jid]] = float(inertia.mass)
    others = tuple(n for n in names[2:] if n not in leg_joints)
    mirror = leg_mirror(model, cfg.legs, cfg.stand)
    return RobotModelFacts(tuple(joints), others, float(pin.computeTotalMass(model)), masses, mirror)


def spec_from_robot(cfg: RobotConfig, facts: RobotModelFacts | None = None, **overrides: object) -> RobotSpec:
    """The :class:`RobotSpec` of a robot: its leg joints in toolkit order with the config's gains by role.

    ``overrides`` go to :class:`RobotSpec` (e.g. ``standing_height``, ``physics_dt``).
    """
    facts = facts or check_robot_model(cfg)
    joints = tuple(
        JointSpec(name=j.name, kind=j.role, side=j.side, lower=j.lower, upper=j.upper, peak_torque=j.effort,
                  max_velocity=j.velocity, stiffness=j.stiffness, damping=j.damping, kp=cfg.kp[j.role],
                  kd=cfg.kd[j.role])
        for j in facts.joints
    )
    pose = {j.name: float(cfg.stand.get(j.name, 0.0)) for j in facts.joints}
    return RobotSpec(joints=joints, total_mass=facts.total_mass, sole_size=cfg.sole_size, nominal_pose=pose,
                     **overrides)  # type: ignore[arg-type]
