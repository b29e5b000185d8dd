r"""A robot's state between PyBullet and MuJoCo's layout: the trunk frame against PyBullet's base inertial frame.

MuJoCo's free joint holds the trunk frame's origin ``p_world_trunk`` and orientation (wxyz), its velocity is
the origin's world velocity and the trunk-frame angular velocity. PyBullet's base pose is its inertial
frame's (``T_world_com = T_world_trunk T_trunk_com``, xyzw) and its velocity the CoM's linear and the world
angular velocity:

.. math::

    v_{world,trunk} = v_{world,com} + \omega_{world} \times (p_{world,trunk} - p_{world,com}), \qquad
    \omega_{trunk} = R_{world,trunk}^\top \omega_{world}.

Joints are the same numbers in both (the working URDF's axes and zeros, checked by the tests).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
from scipy.spatial.transform import Rotation


@dataclass(frozen=True)
class BaseFrame:
    """The trunk's inertial frame in the trunk frame, as PyBullet holds it.

    Attributes:
        p_trunk_com: ``(3,)`` the CoM in the trunk frame [m].
        R_trunk_com: the inertial frame's orientation in the trunk frame.
        R_com_trunk: ``(3, 3)`` its inverse as a matrix.
    """

    p_trunk_com: np.ndarray
    R_trunk_com: Rotation
    R_com_trunk: np.ndarray

    @classmethod
    def from_dynamics_info(cls, info: tuple) -> BaseFrame:
        """From ``getDynamicsInfo(body, -1)`` (its local inertial position and xyzw orientation)."""
        R = Rotation.from_quat(info[4])
        return cls(np.array(info[3], dtype=np.float64), R, R.inv().as_matrix())


def to_pybullet(frame: BaseFrame, qpos: np.ndarray, qvel: np.ndarray) -> tuple[list, list, list, list]:
    """``(p_world_com, quat_xyzw, v_world_com, w_world)`` of PyBullet's base from MuJoCo ``qpos``, ``qvel``."""
    R_world_trunk = Rotation.from_quat(qpos[3:7], scalar_first=True)
    p_world_com = qpos[:3] + R_world_trunk.apply(frame.p_trunk_com)
    w_world = R_world_trunk.apply(qvel[3:6])
    v_world_com = qvel[:3] + np.cross(w_world, p_world_com - qpos[:3])
    quat = (R_world_trunk * frame.R_trunk_com).as_quat()
    return list(p_world_com), list(quat), list(v_world_com), list(w_world)


def from_pybullet(frame: BaseFrame, p_world_com: tuple, R_world_com: np.ndarray, v_world_com: tuple,
                  w_world: tuple, out_qpos: np.ndarray, out_qvel: np.ndarray) -> None:
    """Write the trunk's MuJoCo ``qpos[:7]``, ``qvel[:6]`` from PyBullet's base pose and velocity.

    ``R_world_com`` ``(3, 3)``: the base orientation as a matrix (``pybullet.getMatrixFromQuaternion``: on the
    physics step's path, where a ``Rotation`` per call would cost more than the step); the quaternion is
    MuJoCo's own conversion (``mju_mat2Quat``, wxyz).
    """
    R_world_trunk = R_world_com @ frame.R_com_trunk
    p_com = np.asarray(p_world_com, dtype=np.float64)
    p_world_trunk = p_com - R_world_trunk @ frame.p_trunk_com
    w = np.asarray(w_world, dtype=np.float64)
    r = p_world_trunk - p_com
    out_qpos[:3] = p_world_trunk
    mujoco.mju_mat2Quat(out_qpos[3:7], R_world_trunk.reshape(9))
    out_qvel[:3] = np.asarray(v_world_com) + (w[1] * r[2] - w[2] * r[1], w[2] * r[0] - w[0] * r[2],
                                              w[0] * r[1] - w[1] * r[0])
    out_qvel[3:6] = R_world_trunk.T @ w
