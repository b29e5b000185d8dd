"""What a fall is: the one definition used by the task's terminations, the replays and the model checks.

A robot has fallen when its trunk is lower than ``min_trunk_height`` or tilted beyond ``max_tilt``
(:func:`biped.core.frames.tilt_from_quat`). The task also ends an episode when a non-foot body touches
the floor; that is a contact event of the simulator, checked by the task on top of this.
"""

from __future__ import annotations

import numpy as np

from biped.core.frames import tilt_from_quat

#: A trunk below this height has fallen [m].
FALL_MIN_TRUNK_HEIGHT = 0.45
#: A trunk tilted beyond this angle from upright has fallen [rad] (about 46°).
FALL_MAX_TILT = 0.8


def is_fallen(
    trunk_height: np.ndarray | float,
    quat_wxyz: np.ndarray,
    min_trunk_height: float = FALL_MIN_TRUNK_HEIGHT,
    max_tilt: float = FALL_MAX_TILT,
) -> np.ndarray:
    """Bool ``(...)``: trunk heights ``(...)`` [m] below ``min_trunk_height`` or tilts beyond ``max_tilt`` [rad]."""
    return (np.asarray(trunk_height) < min_trunk_height) | (tilt_from_quat(quat_wxyz) > max_tilt)


def fall_reason(trunk_height: float, min_trunk_height: float = FALL_MIN_TRUNK_HEIGHT) -> str:
    """``"height"`` if a fallen robot's trunk is too low, else ``"tilt"``."""
    return "height" if trunk_height < min_trunk_height else "tilt"
