"""Command sampling: uniform in the configured range, or by curriculum level (§4.5).

Commands are ``(vx [m/s], vy [m/s], ωz [rad/s])`` in the heading frame; the range is
``TaskConfig.command_low`` / ``command_high`` (defaults :data:`biped.task.config.COMMAND_LOW` / ``HIGH``).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


def sample_commands(rng: np.random.Generator, n: int, low: Sequence[float], high: Sequence[float]) -> np.ndarray:
    """``(n, 3)`` commands uniform in ``[low, high]``."""
    return rng.uniform(low, high, size=(n, 3))


def level_commands(
    rng: np.random.Generator, levels: np.ndarray, num_levels: int, low: Sequence[float], high: Sequence[float]
) -> np.ndarray:
    """Commands for curriculum levels: level ``l`` of ``L`` turns at |ωz| in ``[l, l+1) · ωmax / L``.

    Difficulty is the turning-rate magnitude; vx, vy stay uniform in their ranges and the turn's sign
    is random. Level 0 walks (nearly) straight; level L−1 turns at up to the command range's limit.

    Raises:
        ValueError: A level outside ``[0, num_levels)`` (one line).
    """
    levels = np.asarray(levels)
    if np.any((levels < 0) | (levels >= num_levels)):
        raise ValueError(f"level_commands: levels must be in [0, {num_levels - 1}], got {levels}")
    commands = sample_commands(rng, len(levels), low, high)
    wz_max = max(abs(low[2]), abs(high[2]))
    magnitude = (levels + rng.uniform(size=len(levels))) * wz_max / num_levels
    sign = np.where(rng.uniform(size=len(levels)) < 0.5, -1.0, 1.0)
    commands[:, 2] = np.clip(sign * magnitude, low[2], high[2])
    return commands
