r"""Angles and frames: the only definitions of angle wrapping, yaw, roll/pitch, tilt and the heading frame.

The heading frame is the world frame turned by the trunk's yaw ``ψ`` about z; commands are given in
it. Rotation matrices follow ZYX (yaw-pitch-roll) Euler angles,

.. math::

    ψ = \operatorname{atan2}(R_{10}, R_{00}), \quad
    θ = \arcsin(-R_{20}), \quad
    φ = \operatorname{atan2}(R_{21}, R_{22}),

and the tilt is the angle between the trunk's z axis and the world's, :math:`\arccos R_{22}`, which for
a unit quaternion ``(w, x, y, z)`` is :math:`\arccos(1 - 2(x^2 + y^2))`.

A heading-frame command ``(vx, vy, ωz)`` held for ``τ`` seconds moves a body along an arc; in the start
heading frame the displacement is exactly

.. math::

    Δp = \begin{pmatrix} v_x S - v_y C \\ v_y S + v_x C \end{pmatrix}, \quad
    S = \frac{\sin ωτ}{ω} = τ\,\mathrm{sinc}\frac{ωτ}{π}, \quad
    C = \frac{1 - \cos ωτ}{ω} = τ \frac{ωτ}{2}\,\mathrm{sinc}^2\frac{ωτ}{2π}, \quad Δψ = ωτ,

which needs no special case at ω = 0 (:func:`path_displacement`).
"""

from __future__ import annotations

import math
from typing import TypeVar

import numpy as np

_TWO_PI = 2.0 * math.pi
Angle = TypeVar("Angle", float, np.ndarray)


def wrap_angle(angle: Angle) -> Angle:
    """Wrap angles [rad] to ``[-π, π)``: a float stays a float, an array an array."""
    return (angle + math.pi) % _TWO_PI - math.pi


def mean_angle(a: float, b: float) -> float:
    """The angle [rad] halfway between two angles, by the direction of the sum of their unit vectors."""
    return math.atan2(math.sin(a) + math.sin(b), math.cos(a) + math.cos(b))


def yaw_from_matrix(R: np.ndarray) -> np.ndarray:
    """Yaw ψ [rad] of rotation matrices ``(..., 3, 3)`` (ZYX convention)."""
    return np.arctan2(R[..., 1, 0], R[..., 0, 0])


def roll_pitch_yaw(R: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """ZYX Euler angles ``(φ, θ, ψ)`` [rad] of rotation matrices ``(..., 3, 3)``."""
    roll = np.arctan2(R[..., 2, 1], R[..., 2, 2])
    pitch = np.arcsin(np.clip(-R[..., 2, 0], -1.0, 1.0))
    return roll, pitch, yaw_from_matrix(R)


def tilt_from_quat(quat_wxyz: np.ndarray) -> np.ndarray:
    """Angle [rad] between the body z axis and the world z axis, for unit quaternions ``(..., 4)`` (wxyz)."""
    q = np.asarray(quat_wxyz, dtype=np.float64)
    z_world_body_z = 1.0 - 2.0 * (q[..., 1] ** 2 + q[..., 2] ** 2)
    return np.arccos(np.clip(z_world_body_z, -1.0, 1.0))


def rotate2d(yaw: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """Rotate 2-D vectors ``(..., 2)`` by angles ``yaw`` [rad] (broadcast over the leading axes)."""
    c, s = np.cos(yaw), np.sin(yaw)
    return np.stack([c * xy[..., 0] - s * xy[..., 1], s * xy[..., 0] + c * xy[..., 1]], axis=-1)


def heading_velocity(R_world_trunk: np.ndarray, v_world: np.ndarray, w_trunk: np.ndarray) -> np.ndarray:
    """``(N, 3)``: trunk (vx, vy) in the heading frame [m/s] and the world yaw rate ωz [rad/s].

    Args:
        R_world_trunk: ``(N, 3, 3)`` trunk orientations.
        v_world: ``(N, 2+)`` trunk linear velocity in the world frame [m/s] (MuJoCo's ``qvel[0:3]``).
        w_trunk: ``(N, 3)`` trunk angular velocity in the trunk frame [rad/s] (MuJoCo's ``qvel[3:6]``).
    """
    v_heading = rotate2d(-yaw_from_matrix(R_world_trunk), v_world[:, :2])
    wz = np.einsum("nj,nj->n", R_world_trunk[:, 2, :], w_trunk)  # world z of the trunk-frame ω
    return np.concatenate([v_heading, wz[:, None]], axis=1)


def path_displacement(command: np.ndarray, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pose change after ``tau`` [s] at a constant heading-frame command (the module's exact arc).

    ``command`` is ``(N, 3)``, ``tau`` ``(N,)`` or ``(N, K)``. Returns ``(dp_heading (..., 2), dyaw (...))``:
    the displacement in the start heading frame [m] and the heading change [rad].
    """
    extra = (None,) * (np.ndim(tau) - 1)
    vx, vy, wz = (command[(slice(None), i, *extra)] for i in range(3))
    dyaw = wz * tau
    sin_term = tau * np.sinc(dyaw / np.pi)
    cos_term = tau * 0.5 * dyaw * np.sinc(dyaw / (2.0 * np.pi)) ** 2
    return np.stack([vx * sin_term - vy * cos_term, vy * sin_term + vx * cos_term], axis=-1), dyaw
