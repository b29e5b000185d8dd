"""Measurements that justify the built-in robot's design: its facts, the 10 s stand, passive damping.

``biped model`` prints all of them; docs/robot.md records the figures.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from biped.core.robot import RobotSpec
from biped.core.robots import get_robot
from biped.model.mou_biped import ROBOT_NAME, STRAIGHT_TRUNK_HEIGHT, TABLE1, TABLE1_PASSIVE_SCALE, design_spec
from biped.model.scene import load_scene
from biped.model.stand import StandResult, hold_stand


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
    model = load_scene(robot=get_robot(ROBOT_NAME))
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


def stand_test(spec: RobotSpec | None = None, seconds: float = 10.0) -> StandResult:
    """Hold the ``stand`` keyframe's targets for ``seconds`` and report drift or the fall time."""
    model = load_scene(spec or design_spec(), robot=get_robot(ROBOT_NAME))
    key = model.key("stand")
    return hold_stand(model, key.qpos, key.ctrl, seconds)[0]


def passive_speed(joint: str, damping: float, seconds: float = 0.3) -> float:
    """Speed [rad/s] a joint reaches under its peak torque with a given passive damping [N·m·s/rad].

    The robot floats without gravity and without actuators, so only the joint's inertia, its passive
    damping and the applied peak torque act; this measures what Table 1's damping would allow.
    """
    model = load_scene(robot=get_robot(ROBOT_NAME))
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
    peak = {j.name: j.peak_torque for j in design_spec().joints}[joint]
    data.qfrc_applied[dof] = peak
    for _ in range(round(seconds / model.opt.timestep)):
        mujoco.mj_step(model, data)
    return float(abs(data.qvel[dof]))


def damping_table(side: str = "left") -> list[dict[str, float | str]]:
    """Per joint kind: Table 1 velocity limit and the speed reached under peak torque, raw vs read."""
    rows = []
    spec = {j.kind: j for j in design_spec().joints if j.side == side}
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
