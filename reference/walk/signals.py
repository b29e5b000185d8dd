"""Signals along a sampled walk: finite-difference free-flyer states and the LIPM inverse smoother.

The smoother turns a ZMP error into the CoM shift that removes it (what each correction pass applies).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.signal import lfilter
from scipy.spatial.transform import Rotation

__all__ = ["finite_difference_states", "lipm_smoother"]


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


def lipm_smoother(x: np.ndarray, omega: float, dt: float) -> np.ndarray:
    """Convolve ``x`` ``(T, d)`` with the LIPM inverse kernel ``(ω/2) exp(−ω|t|)`` (unit DC gain).

    ``δ = K * z`` is the bounded CoM offset whose LIPM ZMP ``δ − δ̈/ω²`` equals ``z``; a CoM shifted by
    ``K * (−e)`` therefore moves the ZMP by ``−e``. Implemented as a forward and a backward first-order
    recursion, with the signal padded by its edge values over 6 time constants.
    """
    a = math.exp(-omega * dt)
    pad = int(math.ceil(6.0 / (omega * dt)))
    xp = np.concatenate([np.repeat(x[:1], pad, axis=0), x, np.repeat(x[-1:], pad, axis=0)])
    forward = lfilter([1.0], [1.0, -a], xp, axis=0, zi=xp[:1] * (1.0 / (1.0 - a)) * a)[0]
    backward = lfilter([1.0], [1.0, -a], xp[::-1], axis=0, zi=xp[-1:] * (1.0 / (1.0 - a)) * a)[0][::-1]
    y = (forward + backward - xp) * (1.0 - a) / (1.0 + a)
    return y[pad : pad + len(x)]
