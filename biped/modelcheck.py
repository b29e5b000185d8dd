"""Measurements that justify the model's choices: the robot's facts, the 10 s stand, passive damping.

``biped model`` prints all of them; docs/robot.md records the figures.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from biped.constants import MJCF_SCENE_PATH
from biped.modelgen import STRAIGHT_TRUNK_HEIGHT
from biped.robot import TABLE1, TABLE1_PASSIVE_SCALE, RobotSpec, default_spec


def load_scene(spec: RobotSpec | None = None, drop_sensors: tuple[str, ...] = ()) -> mujoco.MjModel:
    """Load the MuJoCo scene; with ``spec``, override its PD gains (the files hold the defaults).

    ``drop_sensors`` names sensors to leave out of the compiled model (an unknown name is a one-line error).
    """
    if drop_sensors:
        mj_spec = mujoco.MjSpec.from_file(str(MJCF_SCENE_PATH))
        by_name = {s.name: s for s in mj_spec.sensors}
        for name in drop_sensors:
            if name not in by_name:
                raise ValueError(f"{MJCF_SCENE_PATH}: no sensor named '{name}' to drop")
            mj_spec.delete(by_name[name])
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


@dataclass(frozen=True)
class RobotFacts:
    """What the model is, read back from the compiled MuJoCo model."""

    total_mass: float  # [kg]
    standing_height: float  # head top with straight legs [m]
    actuated_dof: int
    stand_trunk_height: float  # [m]
    p_world_com_stand: np.ndarray  # [m]


def robot_facts() -> RobotFacts:
    """Mass, straight-leg height, DoF and the stand CoM, measured on the compiled MuJoCo model."""
    model = load_scene()
    data = mujoco.MjData(model)
    # straight legs: all joints at 0, soles on the floor
    data.qpos[:] = 0.0
    data.qpos[2] = STRAIGHT_TRUNK_HEIGHT
    data.qpos[3] = 1.0
    mujoco.mj_forward(model, data)
    head = model.geom("head_geom")
    height = float(data.geom_xpos[head.id][2] + model.geom_size[head.id][0])
    mujoco.mj_resetDataKeyframe(model, data, model.key("stand").id)
    mujoco.mj_forward(model, data)
    return RobotFacts(
        total_mass=float(model.body_subtreemass[1]),
        standing_height=height,
        actuated_dof=model.nu,
        stand_trunk_height=float(data.qpos[2]),
        p_world_com_stand=data.subtree_com[1].copy(),
    )


@dataclass(frozen=True)
class StandResult:
    """Outcome of holding the ``stand`` keyframe under PD with constant targets.

    Attributes:
        seconds: simulated time [s].
        fell_at: time the trunk dropped below 0.5 m or tilted past 45° [s], or None.
        drift_xy: horizontal trunk displacement over the run [m].
        drift_z: vertical trunk displacement [m].
        late_drift: trunk displacement over the second half of the run [m] (settled or not).
        tilt: final trunk tilt from upright [rad].

    """

    seconds: float
    fell_at: float | None
    drift_xy: float
    drift_z: float
    late_drift: float
    tilt: float

    @property
    def stood(self) -> bool:
        """True if the robot never fell."""
        return self.fell_at is None


def _tilt(quat_wxyz: np.ndarray) -> float:
    """Angle between the trunk z axis and the world z axis [rad]."""
    w, x, y, _ = quat_wxyz
    z_world_trunk_z = 1.0 - 2.0 * (x * x + y * y)
    return float(np.arccos(np.clip(z_world_trunk_z, -1.0, 1.0)))


def stand_test(spec: RobotSpec | None = None, seconds: float = 10.0) -> StandResult:
    """Hold the ``stand`` keyframe's targets for ``seconds`` and report drift or the fall time."""
    model = load_scene(spec or default_spec())
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("stand").id)
    start = data.qpos[:3].copy()
    steps = round(seconds / model.opt.timestep)
    half = start
    fell_at = None
    for step in range(steps):
        mujoco.mj_step(model, data)
        if step == steps // 2:
            half = data.qpos[:3].copy()
        if data.qpos[2] < 0.5 or _tilt(data.qpos[3:7]) > np.pi / 4:
            fell_at = float(data.time)
            break
    return StandResult(
        seconds=seconds,
        fell_at=fell_at,
        drift_xy=float(np.linalg.norm(data.qpos[:2] - start[:2])),
        drift_z=float(data.qpos[2] - start[2]),
        late_drift=float(np.linalg.norm(data.qpos[:3] - half)),
        tilt=_tilt(data.qpos[3:7]),
    )


def passive_speed(joint: str, damping: float, seconds: float = 0.3) -> float:
    """Speed [rad/s] a joint reaches under its peak torque with a given passive damping [N·m·s/rad].

    The robot floats without gravity and without actuators, so only the joint's inertia, its passive
    damping and the applied peak torque act; this measures what Table 1's damping would allow.
    """
    model = load_scene()
    model.opt.gravity[:] = 0.0
    model.actuator_gainprm[:, 0] = 0.0
    model.actuator_biasprm[:, :3] = 0.0
    jid = model.joint(joint).id
    dof = model.jnt_dofadr[jid]
    model.dof_damping[dof] = damping
    model.jnt_range[jid] = [-1e3, 1e3]  # measure the speed, not the limit
    model.jnt_limited[jid] = 0
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("stand").id)
    data.qpos[2] += 1.0  # off the floor
    data.ctrl[:] = 0.0
    peak = {j.name: j.peak_torque for j in default_spec().joints}[joint]
    data.qfrc_applied[dof] = peak
    for _ in range(round(seconds / model.opt.timestep)):
        mujoco.mj_step(model, data)
    return float(abs(data.qvel[dof]))


def damping_table(side: str = "left") -> list[dict[str, float | str]]:
    """Per joint kind: Table 1 velocity limit and the speed reached under peak torque, raw vs read."""
    rows = []
    spec = {j.kind: j for j in default_spec().joints if j.side == side}
    for kind, row in TABLE1.items():
        joint = f"{side}_{kind}"
        rows.append(
            {
                "joint": joint,
                "table1_velocity": spec[kind].max_velocity,
                "speed_raw_damping": passive_speed(joint, row.damping),
                "speed_read_damping": passive_speed(joint, row.damping * TABLE1_PASSIVE_SCALE),
            }
        )
    return rows
