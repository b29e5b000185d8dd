"""Signals along a sampled walk: finite-difference free-flyer states."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

__all__ = ["finite_difference_states"]


def _second_difference(x: np.ndarray, dt: float) -> np.ndarray:
    """Three-point second derivative along axis 0 (edges copy their neighbour)."""
    out = np.empty_like(x)
    out[1:-1] = (x[2:] - 2.0 * x[1:-1] + x[:-2]) / dt**2
    out[0], out[-1] = out[1], out[-2]
    return out


def finite_difference_states(q: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Pinocchio free-flyer velocities and accelerations ``(T, nv)`` from configurations ``(T, nq)``.

    ``v = [R^T ṗ, ω_trunk, q̇]`` (Pinocchio's local convention) by central differences and ``a = v̇`` by
    three-point second differences (``a_lin = R^T p̈ − ω × v_lin``).

    Args:
        q: ``(T, 7 + n)`` Pinocchio configurations (quaternion xyzw), ``T >= 3``.
        dt: Sample period [s].
    """
    R = Rotation.from_quat(q[:, 3:7]).as_matrix()
    p_dot = np.gradient(q[:, :3], dt, axis=0)
    p_ddot = _second_difference(q[:, :3], dt)
    R_dot = np.gradient(R, dt, axis=0)
    W = np.einsum("nji,njk->nik", R, R_dot)  # R^T Ṙ = [ω]x, body frame
    omega = 0.5 * np.stack(
        [W[:, 2, 1] - W[:, 1, 2], W[:, 0, 2] - W[:, 2, 0], W[:, 1, 0] - W[:, 0, 1]], axis=1
    )
    v_lin = np.einsum("nji,nj->ni", R, p_dot)
    a_lin = np.einsum("nji,nj->ni", R, p_ddot) - np.cross(omega, v_lin)
    v = np.concatenate([v_lin, omega, np.gradient(q[:, 7:], dt, axis=0)], axis=1)
    a = np.concatenate([a_lin, np.gradient(omega, dt, axis=0), _second_difference(q[:, 7:], dt)], axis=1)
    return v, a
