"""Kinematics and centroidal dynamics with Pinocchio, and the MuJoCo ↔ Pinocchio state conversion.

Conventions (docs/conventions.md): world frame x forward, y left, z up; SI units. MuJoCo's free joint
stores ``qpos = [p_world_trunk (3), quat_wxyz (4), joints]`` and ``qvel = [v_world_trunk (3, world
frame), ω_trunk (3, trunk frame), joint rates]``. Pinocchio's free flyer stores ``q = [p (3), quat_xyzw
(4), joints]`` and ``v = [v_trunk (3, trunk frame), ω_trunk (3, trunk frame), joint rates]``. The two
converters below are the only place where that difference is handled.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin
from scipy.spatial.transform import Rotation

from biped.core.constants import FOOT_FRAMES, REQUIRED_URDF_FRAMES, SIDES
from biped.core.zmp import zmp_from_centroidal

# ------------------------------------------------------------------------------- state conversion


def mujoco_to_pinocchio(qpos: np.ndarray, qvel: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray | None]:
    """Convert MuJoCo free-joint states to Pinocchio free-flyer states (batched over leading axes).

    Args:
        qpos: ``(..., 7 + n)`` MuJoCo positions, quaternion wxyz.
        qvel: ``(..., 6 + n)`` MuJoCo velocities, linear part in the world frame, or None.

    Returns:
        ``(q, v)`` with the quaternion xyzw and the linear velocity in the trunk frame (v None if qvel is).

    """
    qpos = np.asarray(qpos, dtype=np.float64)
    q = qpos.copy()
    q[..., 3:7] = qpos[..., [4, 5, 6, 3]]
    if qvel is None:
        return q, None
    qvel = np.asarray(qvel, dtype=np.float64)
    v = qvel.copy()
    R_world_trunk = Rotation.from_quat(q[..., 3:7].reshape(-1, 4)).as_matrix()
    v_world = qvel[..., 0:3].reshape(-1, 3)
    v[..., 0:3] = np.einsum("nji,nj->ni", R_world_trunk, v_world).reshape(qvel[..., 0:3].shape)
    return q, v


def pinocchio_to_mujoco(q: np.ndarray, v: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray | None]:
    """Inverse of :func:`mujoco_to_pinocchio` (batched over leading axes)."""
    q = np.asarray(q, dtype=np.float64)
    qpos = q.copy()
    qpos[..., 3:7] = q[..., [6, 3, 4, 5]]
    if v is None:
        return qpos, None
    v = np.asarray(v, dtype=np.float64)
    qvel = v.copy()
    R_world_trunk = Rotation.from_quat(q[..., 3:7].reshape(-1, 4)).as_matrix()
    v_trunk = v[..., 0:3].reshape(-1, 3)
    qvel[..., 0:3] = np.einsum("nij,nj->ni", R_world_trunk, v_trunk).reshape(v[..., 0:3].shape)
    return qpos, qvel


# --------------------------------------------------------------------------------- the model itself


@dataclass(frozen=True)
class CentroidalState:
    """Centroidal quantities in the world frame at the CoM.

    Attributes:
        p_world_com: CoM position [m].
        v_world_com: CoM velocity [m/s].
        h_linear: linear momentum [kg·m/s]; ``h_angular`` angular momentum about the CoM [kg·m^2/s].
        dh_linear: rate of linear momentum [N]; ``dh_angular`` its angular part [N·m].

    """

    p_world_com: np.ndarray
    v_world_com: np.ndarray
    h_linear: np.ndarray
    h_angular: np.ndarray
    dh_linear: np.ndarray
    dh_angular: np.ndarray


@dataclass(frozen=True)
class CentroidalTrajectory:
    """Centroidal quantities along a trajectory (``T`` samples), world frame, at the CoM.

    Attributes:
        p_world_com: ``(T, 3)`` CoM [m].
        v_world_com: ``(T, 3)`` CoM velocity [m/s].
        dh_linear: ``(T, 3)`` rate of linear momentum [N]; ``dh_angular`` ``(T, 3)`` its angular part [N·m].
        T_world_feet: ``(T, 2, 4, 4)`` sole poses ``T_world_left``, ``T_world_right``, or None.

    """

    p_world_com: np.ndarray
    v_world_com: np.ndarray
    dh_linear: np.ndarray
    dh_angular: np.ndarray
    T_world_feet: np.ndarray | None = None


class RobotKinematics:
    """Pinocchio model of the robot (URDF + free-flyer root) with the quantities the toolkit needs.

    Joint vectors use the toolkit order (``joint_names``, a robot's ``spec.joint_names``; ``Robot.kinematics()``
    builds one); configurations are Pinocchio's
    ``[p, quat_xyzw, joints]`` unless a method says otherwise.
    """

    def __init__(self, urdf_path: Path | str, joint_names: tuple[str, ...]) -> None:
        path = Path(urdf_path)
        if not path.is_file():
            raise FileNotFoundError(f"{path}: URDF file not found")
        try:
            self.model = pin.buildModelFromUrdf(str(path), pin.JointModelFreeFlyer())
        except (RuntimeError, ValueError) as err:
            first = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
            raise ValueError(f"{path}: cannot parse URDF ({first})") from None
        for frame in REQUIRED_URDF_FRAMES:
            if not self.model.existFrame(frame):
                raise ValueError(
                    f"{path}: missing frame '{frame}' (placo's HumanoidRobot needs {', '.join(REQUIRED_URDF_FRAMES)})"
                )
        missing = [n for n in joint_names if not self.model.existJointName(n)]
        if missing:
            raise ValueError(f"{path}: missing joint(s) {', '.join(missing)}")
        self.data = self.model.createData()
        self.path = path
        self.joint_names = joint_names
        self.mass = float(pin.computeTotalMass(self.model))
        # Pinocchio's own joint order may differ from ours: permute through these indices.
        self._idx_q = np.array([self.model.joints[self.model.getJointId(n)].idx_q for n in joint_names])
        self._idx_v = np.array([self.model.joints[self.model.getJointId(n)].idx_v for n in joint_names])
        self.foot_frame_ids = {side: self.model.getFrameId(name) for side, name in FOOT_FRAMES.items()}

    # -- configuration helpers ------------------------------------------------------------------------
    def configuration(self, p_world_trunk: np.ndarray, quat_xyzw: np.ndarray, joints: np.ndarray) -> np.ndarray:
        """Assemble a Pinocchio configuration from a base pose and joint positions in toolkit order."""
        q = pin.neutral(self.model)
        q[0:3] = p_world_trunk
        q[3:7] = quat_xyzw
        q[self._idx_q] = joints
        return q

    def joint_positions(self, q: np.ndarray) -> np.ndarray:
        """Joint positions in toolkit order from a Pinocchio configuration."""
        return np.asarray(q)[..., self._idx_q]

    def joint_velocities(self, v: np.ndarray) -> np.ndarray:
        """Joint velocities in toolkit order from a Pinocchio velocity."""
        return np.asarray(v)[..., self._idx_v]

    def from_mujoco(self, qpos: np.ndarray, qvel: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray | None]:
        """MuJoCo ``(qpos, qvel)`` with joints in toolkit order → Pinocchio ``(q, v)`` in Pinocchio order."""
        q_std, v_std = mujoco_to_pinocchio(qpos, qvel)
        q = np.zeros(q_std.shape[:-1] + (self.model.nq,))
        q[..., :7] = q_std[..., :7]
        q[..., self._idx_q] = q_std[..., 7:]
        if v_std is None:
            return q, None
        v = np.zeros(v_std.shape[:-1] + (self.model.nv,))
        v[..., :6] = v_std[..., :6]
        v[..., self._idx_v] = v_std[..., 6:]
        return q, v

    # -- kinematics -----------------------------------------------------------------------------------
    def frame_pose(self, q: np.ndarray, frame: str) -> np.ndarray:
        """``T_world_frame`` (4×4) of a frame at configuration ``q``."""
        pin.framesForwardKinematics(self.model, self.data, q)
        return self.data.oMf[self.model.getFrameId(frame)].homogeneous.copy()

    def foot_poses(self, q: np.ndarray) -> dict[str, np.ndarray]:
        """``{"left": T_world_left, "right": T_world_right}`` sole-centre poses (4×4)."""
        pin.framesForwardKinematics(self.model, self.data, q)
        return {side: self.data.oMf[fid].homogeneous.copy() for side, fid in self.foot_frame_ids.items()}

    def com(self, q: np.ndarray) -> np.ndarray:
        """CoM position ``p_world_com`` [m]."""
        return pin.centerOfMass(self.model, self.data, q).copy()

    def centroidal(self, q: np.ndarray, v: np.ndarray, a: np.ndarray | None = None) -> CentroidalState:
        """CoM, CoM velocity, centroidal momentum and its rate (zero acceleration if ``a`` is None)."""
        a = np.zeros(self.model.nv) if a is None else a
        pin.computeCentroidalMomentumTimeVariation(self.model, self.data, q, v, a)
        pin.centerOfMass(self.model, self.data, q, v)
        return CentroidalState(
            p_world_com=self.data.com[0].copy(),
            v_world_com=self.data.vcom[0].copy(),
            h_linear=self.data.hg.linear.copy(),
            h_angular=self.data.hg.angular.copy(),
            dh_linear=self.data.dhg.linear.copy(),
            dh_angular=self.data.dhg.angular.copy(),
        )

    def zmp(self, q: np.ndarray, v: np.ndarray, a: np.ndarray, ground_z: float = 0.0) -> np.ndarray:
        """Full-body ZMP ``p_world_zmp`` (x, y) [m] from centroidal dynamics (see :func:`zmp_from_centroidal`)."""
        c = self.centroidal(q, v, a)
        return zmp_from_centroidal(c.p_world_com, c.dh_linear, c.dh_angular, self.mass, ground_z)

    def centroidal_trajectory(
        self, q: np.ndarray, v: np.ndarray, a: np.ndarray, feet: bool = False
    ) -> CentroidalTrajectory:
        """Centroidal quantities (and sole poses) along Pinocchio states ``(T, nq)``, ``(T, nv)``, ``(T, nv)``.

        The one loop over a trajectory: one ``computeCentroidalMomentumTimeVariation`` per sample (it runs
        the forward kinematics that the sole poses need).
        """
        model, data = self.model, self.data
        T = len(q)
        com, h_lin, dh_lin, dh_ang = (np.empty((T, 3)) for _ in range(4))
        T_feet = np.empty((T, 2, 4, 4)) if feet else None
        frame_ids = [self.foot_frame_ids[side] for side in SIDES]
        for t in range(T):
            pin.computeCentroidalMomentumTimeVariation(model, data, q[t], v[t], a[t])
            com[t] = data.com[0]
            h_lin[t] = data.hg.linear
            dh_lin[t] = data.dhg.linear
            dh_ang[t] = data.dhg.angular
            if T_feet is not None:
                pin.updateFramePlacements(model, data)
                for s, fid in enumerate(frame_ids):
                    T_feet[t, s] = data.oMf[fid].homogeneous
        return CentroidalTrajectory(com, h_lin / self.mass, dh_lin, dh_ang, T_feet)

    def zmp_trajectory(self, q: np.ndarray, v: np.ndarray, a: np.ndarray, ground_z: float = 0.0) -> np.ndarray:
        """Full-body ZMP ``(T, 2)`` along a trajectory of Pinocchio states ``(T, nq)``, ``(T, nv)``, ``(T, nv)``."""
        c = self.centroidal_trajectory(q, v, a)
        return zmp_from_centroidal(c.p_world_com, c.dh_linear, c.dh_angular, self.mass, ground_z)
