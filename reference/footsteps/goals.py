"""Goal sampling: uniform goal midpoint poses for datasets and benchmarks."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from biped.core.robots import Robot

#: The built-in robot's goal box: (x [m], y [m], θ [rad]) lower and upper corners (see :func:`sample_goals`).
GOAL_LOW = (0.0, -1.0, -math.pi / 2)
GOAL_HIGH = (1.0, 1.0, math.pi / 2)


def goal_box(robot: Robot) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """``(low, high)`` goal corners for ``robot``: the distances scale with its leg (``length_scale``)."""
    s = robot.dims.length_scale
    return ((GOAL_LOW[0] * s, GOAL_LOW[1] * s, GOAL_LOW[2]), (GOAL_HIGH[0] * s, GOAL_HIGH[1] * s, GOAL_HIGH[2]))


def sample_goals(
    n: int = 800,
    low: Sequence[float] = GOAL_LOW,
    high: Sequence[float] = GOAL_HIGH,
    seed: int | None = 0,
) -> np.ndarray:
    """Draw goal midpoint poses uniformly from a box.

    The default box reads Mou et al. (2023) with a forward range: the paper's goals span (0, -1, -pi/2) to
    (0, 1, pi/2), which taken literally never walks forward; see ``docs/footsteps.md``.

    Args:
        n: Number of goals.
        low: Lower corner (x [m], y [m], theta [rad]).
        high: Upper corner (x [m], y [m], theta [rad]).
        seed: Seed of ``numpy.random.default_rng``.

    Returns:
        ``(n, 3)`` array of (x [m], y [m], theta [rad]).

    """
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0:
        raise ValueError(f"n must be an int >= 0, got {n!r}")
    lo = np.asarray(low, dtype=np.float64).reshape(-1)
    hi = np.asarray(high, dtype=np.float64).reshape(-1)
    if lo.shape != (3,) or hi.shape != (3,) or not (np.isfinite(lo).all() and np.isfinite(hi).all()):
        raise ValueError(f"low and high must be finite (x, y, theta) triples, got {low!r} and {high!r}")
    if (lo > hi).any():
        raise ValueError(f"low must be <= high componentwise, got {low!r} and {high!r}")
    return np.random.default_rng(seed).uniform(lo, hi, size=(int(n), 3))
