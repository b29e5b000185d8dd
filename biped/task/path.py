"""The reference pelvis path that a command integrates to, and the target footsteps on it (§4.2).

A heading-frame command ``(vx, vy, ωz)`` held for ``τ`` seconds moves the pelvis along an exact arc
(:func:`biped.core.frames.path_displacement`, the one definition, also the envelope's footsteps'). The target
footsteps are the sole poses on that path at the gait function's touch-down times, so a command and a
footstep sequence are two views of one plan.
"""

from __future__ import annotations

import numpy as np

from biped.core.frames import path_displacement, rotate2d, wrap_angle
from biped.core.gait import GaitConfig


def advance_path(
    p_world_ref: np.ndarray, yaw_ref: np.ndarray, command: np.ndarray, dt: float
) -> tuple[np.ndarray, np.ndarray]:
    """The reference pose ``(p (N, 2) [m], ψ (N,) [rad])`` one period ``dt`` [s] further along the commanded arc."""
    dp, dyaw = path_displacement(command, np.full(len(command), dt))
    return p_world_ref + rotate2d(yaw_ref, dp), wrap_angle(yaw_ref + dyaw)


def limit_path_lag(p_world_ref: np.ndarray, p_world_trunk: np.ndarray, max_lag: float) -> np.ndarray:
    """Reference positions ``(N, 2)`` pulled to within ``max_lag`` [m] of the trunk (no slow robot is left behind)."""
    lag = p_world_ref - p_world_trunk
    dist = np.linalg.norm(lag, axis=1)
    over = dist > max_lag
    if not over.any():
        return p_world_ref
    out = p_world_ref.copy()
    out[over] = p_world_trunk[over] + lag[over] * (max_lag / dist[over])[:, None]
    return out


def footstep_targets(
    p_world_ref: np.ndarray, yaw_ref: np.ndarray, command: np.ndarray, gait_time: np.ndarray, gait: GaitConfig,
    p_path_sole: tuple[float, float],
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Target sole poses on the reference path at the last and the next two touch-downs.

    Touch-downs happen at the end of each half period; the right foot lands at the end of the first
    half, the left at the end of the second (``biped.core.gait``). Returns ``(targets (N, 3, 3), sides
    (N, 3), path (N, 3, 2))``: (x, y, θ) in the world for the previous, the next and the next-but-one
    footstep, their sides (0 left, 1 right), and the reference pelvis position at each [m].
    ``p_path_sole`` is the left sole centre (x, y) in the path frame at the standing pose [m]; the right
    sole's is mirrored.
    """
    half = gait.half_steps
    in_half = np.mod(gait_time, half)
    first_half = np.mod(gait_time, gait.period_steps) < half
    next_side = np.where(first_half, 1, 0)  # the foot swinging now lands next
    taus = (half - in_half)[:, None] + half * np.array([-1.0, 0.0, 1.0])[None, :]
    sides = np.stack([1 - next_side, next_side, 1 - next_side], axis=1)
    dp, dyaw = path_displacement(command, taus * gait.dt)  # (N, 3, 2), (N, 3)
    path = p_world_ref[:, None, :] + rotate2d(yaw_ref[:, None], dp)
    yaw = yaw_ref[:, None] + dyaw
    forward, lateral = p_path_sole
    offsets = np.stack([np.full(sides.shape, forward), np.where(sides == 0, lateral, -lateral)], -1)
    targets = np.concatenate([path + rotate2d(yaw, offsets), wrap_angle(yaw)[..., None]], axis=-1)
    return targets, sides, path


def current_foot_targets(footsteps: np.ndarray, footstep_sides: np.ndarray) -> np.ndarray:
    """``(N, 2, 2)`` each foot's current target (x, y) [m]: left first, then right.

    The foot that swings now aims at the next footstep (slot 1), the other stays on the last one (slot 0).
    """
    left_slot = np.where(footstep_sides[:, 1] == 0, 1, 0)
    rows = np.arange(len(footsteps))
    return np.stack([footsteps[rows, left_slot, :2], footsteps[rows, 1 - left_slot, :2]], axis=1)
