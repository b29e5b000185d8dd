"""Kinematics, centroidal dynamics and ZMP with Pinocchio, and the MuJoCo ↔ Pinocchio state conversion.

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
from scipy.spatial import ConvexHull
from scipy.spatial.transform import Rotation

from biped.constants import FOOT_FRAMES, GRAVITY, JOINT_NAMES, REQUIRED_URDF_FRAMES, URDF_PATH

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


# ----------------------------------------------------------------------------------- ZMP, polygons


def zmp_from_centroidal(
    p_world_com: np.ndarray,
    dh_linear: np.ndarray,
    dh_angular: np.ndarray,
    mass: float,
    ground_z: float = 0.0,
    gravity: float = GRAVITY,
) -> np.ndarray:
    """ZMP on flat ground from the rate of centroidal momentum (batched over leading axes).

    With the contact force ``f = m c̈ + m g e_z = dh_linear + m g e_z`` and the rate of angular momentum
    about the CoM ``L̇ = dh_angular``, the point ``p`` on the plane ``z = ground_z`` where the contact
    moment has no horizontal component is::

        p_x = c_x - ((c_z - z0) f_x + L̇_y) / f_z
        p_y = c_y - ((c_z - z0) f_y - L̇_x) / f_z

    With ``L̇ = 0`` and ``c̈_z = 0`` this is the LIPM ZMP ``c - (c_z / g) c̈``.

    Args:
        p_world_com: ``(..., 3)`` CoM [m].
        dh_linear: ``(..., 3)`` rate of linear momentum m c̈ [N].
        dh_angular: ``(..., 3)`` rate of angular momentum about the CoM [N·m].
        mass: total mass [kg].
        ground_z: floor height [m].
        gravity: [m/s^2].

    Returns:
        ``(..., 2)`` ZMP x, y in the world frame [m].

    """
    c = np.asarray(p_world_com, dtype=np.float64)
    f = np.asarray(dh_linear, dtype=np.float64).copy()
    f[..., 2] += mass * gravity
    dL = np.asarray(dh_angular, dtype=np.float64)
    height = c[..., 2] - ground_z
    px = c[..., 0] - (height * f[..., 0] + dL[..., 1]) / f[..., 2]
    py = c[..., 1] - (height * f[..., 1] - dL[..., 0]) / f[..., 2]
    return np.stack([px, py], axis=-1)


def sole_corners(T_world_sole: np.ndarray, sole_size: tuple[float, float]) -> np.ndarray:
    """Return the 4 sole corners ``(4, 2)`` [m] (x, y in the world) of a sole frame ``T_world_sole`` (4×4)."""
    half_l, half_w = sole_size[0] / 2.0, sole_size[1] / 2.0
    local = np.array([[half_l, half_w, 0.0], [-half_l, half_w, 0.0], [-half_l, -half_w, 0.0], [half_l, -half_w, 0.0]])
    world = local @ T_world_sole[:3, :3].T + T_world_sole[:3, 3]
    return world[:, :2]


def support_polygon(
    T_world_left: np.ndarray,
    T_world_right: np.ndarray,
    left_contact: bool,
    right_contact: bool,
    sole_size: tuple[float, float],
) -> np.ndarray:
    """Support polygon ``(K, 2)``, counter-clockwise: the convex hull of the soles in contact.

    Returns an empty ``(0, 2)`` array when neither foot is in contact (flight).
    """
    corners = []
    if left_contact:
        corners.append(sole_corners(T_world_left, sole_size))
    if right_contact:
        corners.append(sole_corners(T_world_right, sole_size))
    if not corners:
        return np.zeros((0, 2))
    points = np.concatenate(corners)
    return points[ConvexHull(points).vertices]  # qhull returns 2-D vertices counter-clockwise


def polygon_signed_distance(p: np.ndarray, polygon: np.ndarray) -> float:
    """Signed distance [m] of point ``p`` (2,) to a convex CCW polygon: > 0 inside, < 0 outside.

    An empty polygon (flight phase) gives ``-inf``.
    """
    if len(polygon) == 0:
        return float("-inf")
    p = np.asarray(p, dtype=np.float64)
    a, b = polygon, np.roll(polygon, -1, axis=0)
    edge = b - a
    length = np.linalg.norm(edge, axis=1)
    # left-of-edge distance; inside a CCW polygon every one is >= 0
    cross = (edge[:, 0] * (p[1] - a[:, 1]) - edge[:, 1] * (p[0] - a[:, 0])) / length
    if np.all(cross >= 0.0):
        return float(cross.min())
    t = np.clip(np.einsum("ij,ij->i", p - a, edge) / length**2, 0.0, 1.0)
    nearest = a + t[:, None] * edge
    return -float(np.linalg.norm(nearest - p, axis=1).min())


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


class RobotKinematics:
    """Pinocchio model of the robot (URDF + free-flyer root) with the quantities the toolkit needs.

    Joint vectors use the toolkit order (``JOINT_NAMES``); configurations are Pinocchio's
    ``[p, quat_xyzw, joints]`` unless a method says otherwise.
    """

    def __init__(self, urdf_path: Path | str = URDF_PATH, joint_names: tuple[str, ...] = JOINT_NAMES) -> None:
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

    def zmp_trajectory(self, q: np.ndarray, v: np.ndarray, a: np.ndarray, ground_z: float = 0.0) -> np.ndarray:
        """Full-body ZMP ``(T, 2)`` along a trajectory of Pinocchio states ``(T, nq)``, ``(T, nv)``, ``(T, nv)``."""
        return np.array([self.zmp(q[t], v[t], a[t], ground_z) for t in range(len(q))])
