"""Signals along a sampled walk: finite-difference free-flyer states."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.spatial.transform import Rotation

__all__ = ["finite_difference_states", "second_difference_matrix"]


def second_difference_matrix(n: int, dt: float) -> sp.csr_matrix:
    """``(n, n)`` three-point second difference at period ``dt`` [s]; the edge rows copy their neighbour.

    The one stencil of the accelerations: :func:`finite_difference_states` applies it to positions, the ZMP
    QP (``reference.walk.zmp_qp``) to CoM offsets.
    """
    if n < 3:
        raise ValueError(f"second_difference_matrix needs n >= 3 samples, got {n}")
    rows = np.repeat(np.arange(1, n - 1), 3)
    cols = (np.arange(1, n - 1)[:, None] + np.array([-1, 0, 1])).ravel()
    vals = np.tile([1.0, -2.0, 1.0], n - 2)
    rows = np.concatenate([rows, [0, 0, 0, n - 1, n - 1, n - 1]])
    cols = np.concatenate([cols, [0, 1, 2, n - 3, n - 2, n - 1]])
    vals = np.concatenate([vals, [1.0, -2.0, 1.0, 1.0, -2.0, 1.0]])
    return sp.csr_matrix((vals / dt**2, (rows, cols)), shape=(n, n))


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
    p_ddot = second_difference_matrix(len(q), dt) @ q[:, :3]
    R_dot = np.gradient(R, dt, axis=0)
    W = np.einsum("nji,njk->nik", R, R_dot)  # R^T Ṙ = [ω]x, body frame
    omega = 0.5 * np.stack(
        [W[:, 2, 1] - W[:, 1, 2], W[:, 0, 2] - W[:, 2, 0], W[:, 1, 0] - W[:, 0, 1]], axis=1
    )
    v_lin = np.einsum("nji,nj->ni", R, p_dot)
    a_lin = np.einsum("nji,nj->ni", R, p_ddot) - np.cross(omega, v_lin)
    v = np.concatenate([v_lin, omega, np.gradient(q[:, 7:], dt, axis=0)], axis=1)
    a = np.concatenate([a_lin, np.gradient(omega, dt, axis=0), second_difference_matrix(len(q), dt) @ q[:, 7:]], axis=1)
    return v, a
