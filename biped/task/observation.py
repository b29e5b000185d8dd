"""The actor's observation: one function builds it block by block, and the layout is derived from the blocks.

The first ten blocks are the paper's 41-D state (§4.6); ``phase`` and ``foot_height_targets`` are the
goal ``g_t``; ``joint_targets`` is our addition (the policy outputs increments of it, Eq. 19).
Positions and headings are relative to the trunk, in its heading frame, and the height is above the ground
under the trunk; docs/task.md has the layout. ``biped.task.sensing`` turns these exact blocks into what the
sensors report (the preset's blocks, a velocity estimate, noise, latency).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from biped.core.frames import roll_pitch_yaw, rotate2d, wrap_angle
from biped.core.gait import GaitConfig, phase_features
from biped.core.robot import RobotSpec
from biped.task.state import TaskState


def observation_terms(
    s: TaskState, spec: RobotSpec, stand_trunk_height: float, gait: GaitConfig, include_joint_targets: bool = True
) -> dict[str, np.ndarray]:
    """The observation blocks ``{name: (N, width)}``, in order; ``stand_trunk_height`` [m] is the robot's."""
    roll, pitch, _ = roll_pitch_yaw(s.R_world_trunk)
    yaw_error = wrap_angle(s.yaw - s.yaw_ref)
    to_ref = rotate2d(-s.yaw, s.p_world_ref - s.p_world_trunk[:, :2])
    target_pos = np.concatenate([to_ref, (stand_trunk_height - s.trunk_height)[:, None]], axis=1)
    steps_xy = rotate2d(-s.yaw[:, None], s.footsteps[:, 1:, :2] - s.p_world_trunk[:, None, :2])
    steps_theta = wrap_angle(s.footsteps[:, 1:, 2] - s.yaw[:, None])
    footsteps = np.concatenate([steps_xy, steps_theta[..., None]], axis=-1).reshape(len(roll), 6)
    nominal = spec.nominal_q()
    terms = {
        "trunk_rpy": np.stack([roll, pitch, yaw_error], axis=1),
        "trunk_lin_vel": s.v_trunk,
        "trunk_ang_vel": s.w_trunk,
        "trunk_target_pos": target_pos,
        "joint_pos": s.q - nominal,
        "joint_vel": s.qd,
        "command": s.command,
        "footsteps": footsteps,
        "phase": phase_features(s.gait_time, gait),
        "foot_height_targets": s.foot_height_target,
    }
    if include_joint_targets:
        terms["joint_targets"] = s.q_target - nominal
    return terms


def observation_layout(terms: Mapping[str, np.ndarray]) -> dict[str, slice]:
    """Slices of each block in the flat observation, derived from the blocks themselves."""
    layout, start = {}, 0
    for name, block in terms.items():
        layout[name] = slice(start, start + block.shape[-1])
        start += block.shape[-1]
    return layout


def flatten(terms: Mapping[str, np.ndarray]) -> np.ndarray:
    """The flat ``(N, obs_dim)`` float32 observation of the blocks, in their order."""
    return np.concatenate(list(terms.values()), axis=1, dtype=np.float32)
