"""Output assembly: the kept IK pass becomes a :class:`WalkTrajectory` with its phase, command and validation.

The generator hands over placo's plan at the IK rate (:class:`IKTargets`), its IK passes (:class:`IKPass`)
and the :class:`SupportSchedule`; everything here is array work at the IK rate, subsampled to the output
rate at the end.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from biped.core.frames import wrap_angle, yaw_from_matrix
from biped.core.robot import RobotSpec
from reference.dynamics.contact_wrench import ContactWrenches
from reference.walk.config import WalkConfig
from reference.walk.supports import SupportSchedule
from reference.walk.trajectory import WalkTrajectory, WalkValidation

__all__ = ["IKPass", "IKTargets", "assemble_walk"]


@dataclass(frozen=True)
class IKTargets:
    """placo's plan sampled at the IK rate (``n`` samples): the IK targets and the planned ZMP.

    Attributes:
        t: ``(n,)`` IK sample times [s].
        T_left: ``(n, 4, 4)`` left sole target ``T_world_left``.
        T_right: ``(n, 4, 4)`` right sole target ``T_world_right``.
        com: ``(n, 3)`` CoM of the LIPM plan, before any correction [m].
        R_trunk: ``(n, 3, 3)`` trunk orientation target.
        zmp_planned: ``(n_out, 2)`` ZMP of the LIPM plan at the output samples [m].
        angular_momentum: ``(n, 3)`` angular momentum target about the CoM (centroidal path), or None.
    """

    t: np.ndarray
    T_left: np.ndarray
    T_right: np.ndarray
    com: np.ndarray
    R_trunk: np.ndarray
    zmp_planned: np.ndarray
    angular_momentum: np.ndarray | None = None


@dataclass
class IKPass:
    """One IK pass at the IK rate, with the checks used to pick the best pass."""

    q: np.ndarray  # (n, nq) at the IK rate
    v: np.ndarray  # (n_out, nv), this and the next four at the output samples (differences at that rate)
    a: np.ndarray  # (n_out, nv)
    joints: np.ndarray  # (n_out, 10) joint positions, toolkit order
    qd: np.ndarray  # (n_out, 10) joint velocities, toolkit order
    feet: np.ndarray  # (n, 2, 4, 4) T_world_left, T_world_right at the IK rate
    com: np.ndarray  # (n_out, 3), this and below at the output samples
    com_vel: np.ndarray  # (n_out, 3)
    force: np.ndarray  # (n_out, 3) total contact force m c̈ + m g e_z [N]
    com_target: np.ndarray  # (n_out, 3)
    zmp: np.ndarray  # (n_out, 2) full body
    zmp_lipm: np.ndarray  # (n_out, 2) point mass
    distance: np.ndarray  # (2, n_out) signed distances of zmp, zmp_lipm
    landing_error: float
    landing_yaw_error: float

    @property
    def score(self) -> tuple[bool, float, float]:
        """Sort key: feet on their footsteps, then the full-body ZMP inside share, then its worst margin."""
        ok = self.landing_error <= 0.01 and self.landing_yaw_error <= 0.05
        return (ok, float(np.mean(self.distance[0] > 0.0)), float(np.min(self.distance[0])))


def assemble_walk(
    config: WalkConfig,
    spec: RobotSpec,
    schedule: SupportSchedule,
    targets: IKTargets,
    passes: Sequence[IKPass],
    best: IKPass,
    wrenches: ContactWrenches,
    start: object,
    goal: object,
) -> WalkTrajectory:
    """The walk of the kept pass at the output rate, with the plan quantities and the validation.

    Args:
        config: Walk parameters (output rate, gait).
        spec: Robot spec (joint position and velocity limits).
        schedule: The plan's support schedule.
        targets: placo's plan at the IK rate.
        passes: Every IK pass run, the uncorrected one first.
        best: The pass kept (one of ``passes``).
        wrenches: The contact forces and feed-forward torques of the kept pass (at the output samples).
        start: Start midpoint pose of the plan, or None.
        goal: Goal midpoint pose of the plan, or None.
    """
    out = schedule.out
    # -- per-sample plan quantities --------------------------------------------------------------------
    contact = np.array([p.contact for p in schedule.parts], dtype=bool)[schedule.part_idx]
    support = np.where(contact.all(axis=1), 0, np.where(contact[:, 0], 1, 2)).astype(np.int8)
    next_step = np.array([p.landing for p in schedule.parts], dtype=np.int64)[schedule.part_idx]
    phase = schedule.phase(config.gait)
    # -- base, feet, command ---------------------------------------------------------------------------
    q = best.q
    feet_pos = best.feet[:, :, :3, 3]
    feet_yaw = yaw_from_matrix(best.feet[:, :, :3, :3])
    trunk_yaw = yaw_from_matrix(Rotation.from_quat(q[:, 3:7]).as_matrix())
    command = _equivalent_command(schedule, trunk_yaw)
    validation = _validate(spec, schedule, targets, passes, best, wrenches)
    # per foot: its total force, and its CoP (the sole centre where it carries nothing)
    foot_force = wrenches.foot_wrench[:, :, :3]
    cop = np.where(wrenches.loaded[..., None], wrenches.cop, feet_pos[out][..., :2])
    feasible = wrenches.feasible & (best.distance[0] > 0.0)  # a state the robot can be in (torques: reported)
    return WalkTrajectory(
        dt=1.0 / config.output_rate,
        t=targets.t[out],
        q=best.joints,
        qd=best.qd,
        base_pos=q[out, 0:3],
        base_quat=q[out, 3:7],
        base_vel=best.v[:, 0:6],
        feet_pos=feet_pos[out],
        feet_yaw=feet_yaw[out],
        com=best.com,
        com_vel=best.com_vel,
        zmp_planned=targets.zmp_planned,
        zmp=best.zmp,
        zmp_lipm=best.zmp_lipm,
        contact=contact[out],
        support=support[out],
        phase=phase[out],
        command=command[out],
        next_step=next_step[out],
        foot_force=foot_force,
        cop=cop,
        torque_ff=wrenches.torques,
        feasible=feasible,
        footsteps=schedule.footsteps,
        footstep_sides=schedule.sides,
        start=_pose(start),
        goal=_pose(goal),
        validation=validation,
        robot=config.robot,
    )


def _equivalent_command(schedule: SupportSchedule, trunk_yaw: np.ndarray) -> np.ndarray:
    """``(n, 3)`` equivalent command: half the swing-foot displacement per half period, in the heading frame."""
    fs, t_half = schedule.footsteps, schedule.half_period
    command = np.zeros((len(schedule.part_idx), 3))
    for i, part in enumerate(schedule.parts):
        if part.kind == "end":
            continue
        k = part.landing
        sel = schedule.part_idx == i
        d_world = (fs[k, :2] - fs[k - 2, :2]) / (2.0 * t_half)
        c, s = np.cos(trunk_yaw[sel]), np.sin(trunk_yaw[sel])
        command[sel, 0] = c * d_world[0] + s * d_world[1]
        command[sel, 1] = -s * d_world[0] + c * d_world[1]
        command[sel, 2] = float(wrap_angle(fs[k, 2] - fs[k - 2, 2])) / (2.0 * t_half)
    return command


def _validate(
    spec: RobotSpec,
    schedule: SupportSchedule,
    targets: IKTargets,
    passes: Sequence[IKPass],
    best: IKPass,
    wrenches: ContactWrenches,
) -> WalkValidation:
    """The checks of the kept pass, with the uncorrected pass's figures beside (see :class:`WalkValidation`)."""
    first = passes[0]
    zmp_planned = targets.zmp_planned
    d_planned = schedule.distances(zmp_planned[None])[0]
    foot_res = max(
        float(np.linalg.norm(best.feet[:, 0, :3, 3] - targets.T_left[:, :3, 3], axis=1).max()),
        float(np.linalg.norm(best.feet[:, 1, :3, 3] - targets.T_right[:, :3, 3], axis=1).max()),
    )
    tilt = float(np.arccos(np.clip(best.feet[:, :, 2, 2], -1.0, 1.0)).max())  # sole normal vs +z
    com_res = float(np.linalg.norm(best.com - best.com_target, axis=1).max())
    trunk_res = float(
        (Rotation.from_matrix(targets.R_trunk).inv() * Rotation.from_quat(best.q[:, 3:7])).magnitude().max()
    )
    joints, lower, upper = best.joints, spec.array("lower"), spec.array("upper")
    limit_violation = float(np.maximum(np.maximum(lower - joints, joints - upper), 0.0).max())
    velocity_ratio = float((np.abs(best.qd) / spec.array("max_velocity")).max())

    def rms(err: np.ndarray) -> float:
        return float(np.sqrt(np.mean(np.sum(err**2, axis=1))))

    return WalkValidation(
        samples=len(schedule.out),
        zmp_planned_inside=float(np.mean(d_planned > 0.0)),
        zmp_lipm_inside_before=float(np.mean(first.distance[1] > 0.0)),
        zmp_lipm_inside=float(np.mean(best.distance[1] > 0.0)),
        zmp_inside_before=float(np.mean(first.distance[0] > 0.0)),
        zmp_inside=float(np.mean(best.distance[0] > 0.0)),
        zmp_margin_min=float(best.distance[0].min()),
        zmp_error_rms_before=rms(first.zmp - zmp_planned),
        zmp_error_rms=rms(best.zmp - zmp_planned),
        landing_error_max=best.landing_error,
        landing_yaw_error_max=best.landing_yaw_error,
        foot_position_residual_max=foot_res,
        foot_tilt_max=tilt,
        com_residual_max=com_res,
        trunk_orientation_residual_max=trunk_res,
        joint_limit_violation_max=limit_violation,
        velocity_ratio_max=velocity_ratio,
        correction_iterations=len(passes) - 1,
        contact_feasible=float(np.mean(wrenches.feasible)),
        friction_use_max=float(np.nanmax(wrenches.friction_use, initial=0.0)),
        cop_margin_min=float(np.nanmin(wrenches.cop_margin, initial=np.inf)),
        torque_ratio_max=float(wrenches.torque_ratio.max()),
        torque_within=float(np.mean(wrenches.torque_ratio <= 1.0)),
    )


def _pose(p: object) -> tuple[float, float, float] | None:
    if p is None:
        return None
    vals = [float(x) for x in p]  # type: ignore[attr-defined]
    return (vals[0], vals[1], vals[2])
