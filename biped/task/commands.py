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


def level_box(level: np.ndarray, num_levels: int, low: Sequence[float], high: Sequence[float]
              ) -> tuple[np.ndarray, np.ndarray]:
    r"""The command box of curriculum levels: the range shrunk toward its point nearest zero.

    .. math::

        a = \mathrm{clip}(0, \mathrm{low}, \mathrm{high}), \qquad s_l = (l + 1) / L, \qquad
        [\mathrm{low}_l, \mathrm{high}_l] = a + s_l \, ([\mathrm{low}, \mathrm{high}] − a),

    per axis, so level 0 commands at most 1/L of the range (nearly standing, nearly straight), level L−1
    the whole range, and each level's box holds the ones below. Returns ``(n, 3)`` lows and highs.
    """
    low, high = np.asarray(low, dtype=np.float64), np.asarray(high, dtype=np.float64)
    anchor = np.clip(0.0, low, high)
    scale = (np.asarray(level, dtype=np.float64)[:, None] + 1.0) / num_levels
    return anchor + scale * (low - anchor), anchor + scale * (high - anchor)


def level_commands(
    rng: np.random.Generator, levels: np.ndarray, num_levels: int, low: Sequence[float], high: Sequence[float]
) -> np.ndarray:
    """``(n, 3)`` commands for curriculum levels: uniform in each level's :func:`level_box`.

    A level bounds what completing an episode asks for, in every axis: the turning rate the paper grades
    difficulty by (§4.5: |ωz| ≤ (l + 1)/L · ωmax) and the speeds with it. With the full speed range at
    level 0 the first level's gate would be omnidirectional walking itself (docs/method.md).

    Raises:
        ValueError: A level outside ``[0, num_levels)`` (one line).
    """
    levels = np.asarray(levels)
    if np.any((levels < 0) | (levels >= num_levels)):
        raise ValueError(f"level_commands: levels must be in [0, {num_levels - 1}], got {levels}")
    lo, hi = level_box(levels, num_levels, low, high)
    return rng.uniform(lo, hi)
