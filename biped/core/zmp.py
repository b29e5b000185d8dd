"""The zero-moment point (ZMP) from the rate of centroidal momentum, on flat ground."""

from __future__ import annotations

import numpy as np

from biped.core.constants import GRAVITY


def zmp_from_centroidal(
    p_world_com: np.ndarray,
    dh_linear: np.ndarray,
    dh_angular: np.ndarray,
    mass: float,
    ground_z: float | np.ndarray = 0.0,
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
        ground_z: height of the plane [m] (a scalar or one per sample: :func:`support_ground_height`).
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


def support_ground_height(sole_ground_z: np.ndarray, contact: np.ndarray) -> np.ndarray:
    r"""The height ``z0`` [m] of the plane the ZMP lies in: the ground under the soles that carry the robot.

    .. math::

        z_0 = \frac{\sum_s c_s h_s}{\sum_s c_s}, \qquad (\text{both soles when neither is in contact})

    with ``h_s`` the ground height under sole ``s`` (``Terrain.height``) and ``c_s`` its contact, from
    ``(..., 2)`` arrays. On a slope this is the horizontal plane through the ground at the support: within
    the support it differs from the slope's own plane by :math:`\tan\theta` times the distance, which moves
    the ZMP by that times the horizontal share of the contact force (under 1 mm at 5° within a sole).
    """
    h = np.asarray(sole_ground_z, dtype=np.float64)
    c = np.asarray(contact, dtype=bool)
    none = ~c.any(axis=-1, keepdims=True)
    w = (c | none).astype(np.float64)
    return (w * h).sum(axis=-1) / w.sum(axis=-1)
