r"""The robot's left/right mirror: the reflection of observations and actions through the sagittal plane.

The robot and its gait are symmetric: each right joint is its left twin reflected, up to the sign
:math:`s_j` the model gives (:mod:`biped.core.leg_mirror`: +1 where the vendor mirrored the axis, -1 where
both legs share it), so a mirrored joint state is the other leg's times :math:`s_j`; the right foot's gait
is the left's half a period later. Reflecting ``y`` maps, per observation block,

==========================  ===========================================================================
``trunk_rpy``               (roll, pitch, yaw error) → (−roll, pitch, −yaw error)
``trunk_lin_vel``           (vx, vy, vz) → (vx, −vy, vz); ``trunk_target_pos`` and ``command`` alike,
                            with the command's ωz negated
``trunk_ang_vel``           (ωx, ωy, ωz) → (−ωx, ωy, −ωz)
joints, targets, actions    left ↔ right, times :math:`s_j`
``footsteps``               each (x, y, θ) → (x, −y, −θ)
``phase``                   (sin, cos) → (−sin, −cos): half a period later
``foot_height_targets``     left ↔ right (no sign)
``NAME@-k`` (the past)      as ``NAME`` (``biped.task.history``)
the critic's blocks         ``true_lin_vel``, ``push_force`` as ``trunk_lin_vel``; ``true_ang_vel`` as
                            ``trunk_ang_vel``; ``model_params`` keep all but the CoM offset's y;
                            ``ground_lateral`` left ↔ right (``biped.task.privileged``)
==========================  ===========================================================================

:func:`mirror_maps` builds the maps as index permutations with signs, :math:`(M x)_i = s_i \, x_{p_i}`,
from the observation layout (sizes are derived from it). Each map is an involution; the learner's
symmetry loss (``learning``) reads them without knowing what they mean.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from biped.task.history import past_block

#: Sign of each component of a block under the mirror (blocks of joints are swapped instead).
_SIGNS: dict[str, tuple[float, ...]] = {
    "trunk_rpy": (-1.0, 1.0, -1.0),
    "trunk_lin_vel": (1.0, -1.0, 1.0),
    "trunk_ang_vel": (-1.0, 1.0, -1.0),
    "trunk_target_pos": (1.0, -1.0, 1.0),
    "command": (1.0, -1.0, -1.0),
    "phase": (-1.0, -1.0),
    "true_lin_vel": (1.0, -1.0, 1.0),
    "true_ang_vel": (-1.0, 1.0, -1.0),
    "push_force": (1.0, -1.0, 1.0),
    "model_params": (1.0, 1.0, 1.0, 1.0, 1.0, -1.0, 1.0, 1.0),  # friction, mass, kp, strength; CoM (x, y, z); contact
    "ground_sagittal": (1.0, 1.0),
    "obs_delay": (1.0,),
}
#: Blocks of one entry per leg joint, left leg first: swapped, times the joints' mirror signs.
_JOINTS = ("joint_pos", "joint_vel", "joint_targets")
#: Blocks of one entry per foot (or foot side), left first: swapped.
_SWAPPED = ("foot_height_targets", "ground_lateral")


def swap_halves(n: int) -> np.ndarray:
    """Index permutation of ``n`` (even) entries, left half first: the halves exchanged."""
    if n % 2:
        raise ValueError(f"mirror: a block of left and right halves needs an even size, got {n}")
    return np.concatenate([np.arange(n // 2, n), np.arange(n // 2)])


def mirror_maps(obs_layout: Mapping[str, slice], joint_signs: Sequence[float]) -> tuple[np.ndarray, np.ndarray,
                                                                                     np.ndarray, np.ndarray]:
    """``(obs_index, obs_sign, action_index, action_sign)`` of the mirror, for an observation layout.

    Args:
        obs_layout: The observation's blocks.
        joint_signs: :math:`s_j` per leg role, the left leg's order (``RobotModelFacts.mirror.signs``); the
            actions are one per leg joint, both legs.

    Raises:
        ValueError: A block the mirror does not know, or a joint block of another size (one line).
    """
    leg_signs = np.asarray(joint_signs, dtype=float)
    joint_sign = np.tile(leg_signs, 2)
    size = max(s.stop for s in obs_layout.values())
    index, sign = np.arange(size), np.ones(size)
    for full_name, block in obs_layout.items():
        name = past_block(full_name)  # a past report's block is mirrored as the current one
        width = block.stop - block.start
        if name in _SIGNS:
            sign[block] = _SIGNS[name]
        elif name in _JOINTS:
            if width != len(joint_sign):
                raise ValueError(f"mirror: block '{full_name}' has {width} entries, the legs {len(joint_sign)} joints")
            index[block] = block.start + swap_halves(width)
            sign[block] = joint_sign
        elif name in _SWAPPED:
            index[block] = block.start + swap_halves(width)
        elif name == "footsteps":
            sign[block] = np.tile([1.0, -1.0, -1.0], width // 3)
        else:
            raise ValueError(f"mirror: no reflection known for observation block '{full_name}'")
    return index, sign, swap_halves(len(joint_sign)), joint_sign
