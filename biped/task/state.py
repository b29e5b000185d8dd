"""The task's per-step state: everything the observation and the rewards read, computed from the simulator."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from biped.core.frames import heading_velocity, yaw_from_matrix
from biped.core.gait import GaitConfig, foot_height_targets, stance_mask
from biped.task.path import footstep_targets


@dataclass
class TaskState:
    """Batched quantities the observation and the rewards are computed from (all ``(N, ...)``).

    Frames: ``world``; ``heading`` is the world frame turned by the trunk yaw; ``trunk`` the pelvis.
    """

    p_world_trunk: np.ndarray  # (N, 3) [m]
    R_world_trunk: np.ndarray  # (N, 3, 3)
    quat_wxyz: np.ndarray  # (N, 4)
    yaw: np.ndarray  # (N,) [rad]
    v_world_trunk: np.ndarray  # (N, 3) [m/s]
    w_trunk: np.ndarray  # (N, 3) angular velocity in the trunk frame [rad/s]
    q: np.ndarray  # (N, 10) [rad]
    qd: np.ndarray  # (N, 10) [rad/s]
    q_target: np.ndarray  # (N, 10) [rad]
    command: np.ndarray  # (N, 3) (vx, vy [m/s], ωz [rad/s]) in the heading frame
    p_world_ref: np.ndarray  # (N, 2) reference pelvis path [m]
    yaw_ref: np.ndarray  # (N,) reference heading [rad]
    gait_time: np.ndarray  # (N,) policy steps into the gait
    footsteps: np.ndarray  # (N, 3, 3) previous, next, next-but-one targets (x, y, θ) in the world
    footstep_sides: np.ndarray  # (N, 3) 0 left, 1 right
    footstep_path: np.ndarray  # (N, 3, 2) reference pelvis position at those touch-downs [m]
    v_heading: np.ndarray  # (N, 2) trunk (vx, vy) in the heading frame [m/s]
    wz: np.ndarray  # (N,) world yaw rate [rad/s]
    foot_height_target: np.ndarray  # (N, 2) periodic gait function targets (left, right) [m]
    stance: np.ndarray  # (N, 2) bool, feet the gait function puts in stance
    ground_z: np.ndarray  # (N,) ground height under the trunk [m] (``biped.model.terrain``)

    @property
    def v_trunk(self) -> np.ndarray:
        """``(N, 3)`` trunk linear velocity in the trunk frame [m/s]: the actor's and the critic's velocity input."""
        return np.einsum("nji,nj->ni", self.R_world_trunk, self.v_world_trunk)

    @property
    def trunk_height(self) -> np.ndarray:
        """``(N,)`` trunk height above the ground under it [m]: what the height input and fall detection read."""
        return self.p_world_trunk[:, 2] - self.ground_z

    def tracking_abs_err(self) -> np.ndarray:
        """``(N, 3)`` |vx − vx_cmd|, |vy − vy_cmd| [m/s], |ωz − ωz_cmd| [rad/s] in the heading frame."""
        return np.abs(np.concatenate([self.v_heading, self.wz[:, None]], axis=1) - self.command)


def compute_state(
    qpos: np.ndarray,
    qvel: np.ndarray,
    q_target: np.ndarray,
    command: np.ndarray,
    p_world_ref: np.ndarray,
    yaw_ref: np.ndarray,
    gait_time: np.ndarray,
    gait: GaitConfig,
    p_path_sole: tuple[float, float],
    ground_z: np.ndarray | None = None,
) -> TaskState:
    """The :class:`TaskState` of ``N`` robots from MuJoCo ``qpos`` ``(N, 7 + J)``, ``qvel`` ``(N, 6 + J)``, task arrays.

    Held joints' columns after the legs' (``(N, 7 + J + H)``, :mod:`biped.core.held_joints`) are left out.

    ``p_path_sole``: the left sole centre in the path frame at the standing pose (x, y) [m] (the robot's).
    ``ground_z``: ``(N,)`` ground height under each trunk [m] (None: flat ground at 0).
    Every array is a copy or a view of one: the state stays valid after the simulator and the task move on.
    """
    legs = q_target.shape[1]
    qpos, qvel = np.array(qpos[:, : 7 + legs]), np.array(qvel[:, : 6 + legs])  # the fields below are views of them
    quat = qpos[:, 3:7]
    R = Rotation.from_quat(quat, scalar_first=True).as_matrix()
    footsteps, sides, path = footstep_targets(p_world_ref, yaw_ref, command, gait_time, gait, p_path_sole)
    velocity = heading_velocity(R, qvel[:, 0:3], qvel[:, 3:6])
    return TaskState(
        p_world_trunk=qpos[:, 0:3],
        R_world_trunk=R,
        quat_wxyz=quat,
        yaw=yaw_from_matrix(R),
        v_world_trunk=qvel[:, 0:3],
        w_trunk=qvel[:, 3:6],
        q=qpos[:, 7:],
        qd=qvel[:, 6:],
        q_target=q_target.copy(),
        command=command.copy(),
        p_world_ref=p_world_ref.copy(),
        yaw_ref=yaw_ref.copy(),
        gait_time=gait_time.copy(),
        footsteps=footsteps,
        footstep_sides=sides,
        footstep_path=path,
        v_heading=velocity[:, :2],
        wz=velocity[:, 2],
        foot_height_target=foot_height_targets(gait_time, gait),
        stance=stance_mask(gait_time, gait),
        ground_z=np.zeros(len(qpos)) if ground_z is None else np.array(ground_z, dtype=np.float64),
    )
