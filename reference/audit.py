r"""Audit of stored walks: the full-body ZMP recomputed from the stored q(t) alone, at the stored rate.

Everything here reads the stored arrays of one walk (``ReferenceDataset.trajectory`` or a
:class:`~reference.walk.WalkTrajectory` turned into a dict) and nothing of the generator: the free-flyer
velocities and accelerations by finite differences of the stored configurations
(:func:`reference.walk.signals.finite_difference_states`, at the stored period), the rate of centroidal
momentum with Pinocchio, the ZMP with :func:`biped.core.zmp.zmp_from_centroidal`, and the support polygon
from the stored soles (``feet_pos``, ``feet_yaw``) and contacts. These are the figures the dataset's targets
are stated in (docs/reference.md, "Targets"):

.. math::

    d_k = \operatorname{sd}\big(z^{\text{full}}_k,\; \operatorname{hull}(\text{soles in contact at } k)\big),
    \qquad e_k = \lVert z^{\text{stored}}_k - z^{\text{full}}_k \rVert

with :math:`d_k > 0` inside.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from biped.core.kinematics import RobotKinematics
from biped.core.support import support_margins
from biped.core.zmp import zmp_from_centroidal
from reference.walk.signals import finite_difference_states

__all__ = ["WalkAudit", "audit_summary", "audit_walk", "footprint_poses", "pinocchio_states"]


@dataclass(frozen=True)
class WalkAudit:
    """Per-sample figures of one stored walk.

    Attributes:
        zmp: ``(T, 2)`` full-body ZMP recomputed from the stored q(t) [m].
        distance: ``(T,)`` its signed distance to the support polygon (> 0 inside) [m].
        stored_error: ``(T,)`` distance between the stored ``zmp`` and the recomputed one [m].
        velocity_ratio: ``(T,)`` largest ``|q̇_j| / q̇_max,j`` of the stored joint velocities [-].
    """

    zmp: np.ndarray
    distance: np.ndarray
    stored_error: np.ndarray
    velocity_ratio: np.ndarray


def footprint_poses(feet_pos: np.ndarray, feet_yaw: np.ndarray) -> np.ndarray:
    """``(T, 2, 4, 4)`` flat sole poses ``T_world_sole`` from stored sole centres and yaws."""
    T = np.zeros(feet_pos.shape[:-1] + (4, 4))
    c, s = np.cos(feet_yaw), np.sin(feet_yaw)
    T[..., 0, 0], T[..., 0, 1], T[..., 1, 0], T[..., 1, 1] = c, -s, s, c
    T[..., 2, 2] = T[..., 3, 3] = 1.0
    T[..., :3, 3] = feet_pos
    return T


def pinocchio_states(
    kin: RobotKinematics, walk: Mapping[str, np.ndarray], dt: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pinocchio ``(q, v, a)`` of a stored walk: configurations assembled, then finite differences at ``dt``."""
    base_pos = np.asarray(walk["base_pos"], dtype=np.float64)
    quat = np.asarray(walk["base_quat"], dtype=np.float64)
    quat = quat / np.linalg.norm(quat, axis=1, keepdims=True)  # float32 storage
    joints = np.asarray(walk["q"], dtype=np.float64)
    q = np.stack([kin.configuration(p, r, j) for p, r, j in zip(base_pos, quat, joints, strict=True)])
    v, a = finite_difference_states(q, dt)
    return q, v, a


def audit_walk(
    kin: RobotKinematics,
    walk: Mapping[str, np.ndarray],
    dt: float,
    sole_size: tuple[float, float],
    max_velocity: np.ndarray,
    ground_z: float = 0.0,
) -> WalkAudit:
    """Recompute the full-body ZMP of one stored walk and check it (see the module docstring).

    Args:
        kin: The robot's Pinocchio model.
        walk: Stored arrays of one walk: ``base_pos``, ``base_quat`` (xyzw), ``q``, ``qd``, ``feet_pos``,
            ``feet_yaw``, ``contact``, ``zmp``.
        dt: Stored sample period [s].
        sole_size: Sole length and width [m].
        max_velocity: ``(n_joints,)`` joint velocity limits, toolkit order [rad/s].
        ground_z: Floor height [m].
    """
    q, v, a = pinocchio_states(kin, walk, dt)
    c = kin.centroidal_trajectory(q, v, a)
    zmp = zmp_from_centroidal(c.p_world_com, c.dh_linear, c.dh_angular, kin.mass, ground_z)
    T_feet = footprint_poses(np.asarray(walk["feet_pos"], np.float64), np.asarray(walk["feet_yaw"], np.float64))
    distance = support_margins(zmp, T_feet, np.asarray(walk["contact"], bool), sole_size)
    stored_error = np.linalg.norm(np.asarray(walk["zmp"], np.float64) - zmp, axis=1)
    ratio = (np.abs(np.asarray(walk["qd"], np.float64)) / np.asarray(max_velocity)).max(axis=1)
    return WalkAudit(zmp, distance, stored_error, ratio)


def audit_summary(audits: Sequence[WalkAudit]) -> dict[str, float]:
    """The dataset figures of docs/reference.md's targets over many audited walks (JSON-ready)."""
    d = np.concatenate([a.distance for a in audits])
    e = np.concatenate([a.stored_error for a in audits])
    r = np.concatenate([a.velocity_ratio for a in audits])
    return {
        "samples": int(len(d)),
        "zmp_inside": float(np.mean(d > 0.0)),
        "zmp_margin_p5": float(np.percentile(d, 5)),
        "zmp_outside_max": float(max(0.0, -d.min())),
        "stored_zmp_error_rms": float(np.sqrt(np.mean(e**2))),
        "stored_zmp_error_max": float(e.max()),
        "stored_zmp_error_over_5cm": int(np.sum(e > 0.05)),
        "velocity_ratio_max": float(r.max()),
        "velocity_ratio_p99": float(np.percentile(r, 99)),
    }
