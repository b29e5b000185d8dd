"""Geometry the footstep tests check plans with, written independently of reference.footsteps."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from reference.footsteps import (
    DEFAULT_CONFIG,
    Footstep,
    GridMap,
)

CFG = DEFAULT_CONFIG
# Obstacle searches: stop at the first ARA* solution or soon after, so the suite stays fast.
QUICK = replace(CFG, time_budget_s=0.3)


def fill_box(occ: np.ndarray, res: float, x0: float, x1: float, y0: float, y1: float) -> None:
    occ[round(y0 / res) : round(y1 / res), round(x0 / res) : round(x1 / res)] = True


def in_stance_frame(stance: Footstep, foot: Footstep) -> tuple[float, float, float]:
    """Swing foot in the stance frame, mirrored for a right swing foot (written independently)."""
    rot = np.array(
        [[math.cos(stance.theta), math.sin(stance.theta)], [-math.sin(stance.theta), math.cos(stance.theta)]]
    )
    dx, dy = rot @ np.array([foot.x - stance.x, foot.y - stance.y])
    dth = math.atan2(math.sin(foot.theta - stance.theta), math.cos(foot.theta - stance.theta))
    sign = 1.0 if foot.side == "left" else -1.0
    return float(dx), float(sign * dy), float(sign * dth)


def sole_points(step: Footstep, length: float, width: float, n: int = 25) -> np.ndarray:
    u, v = np.meshgrid(np.linspace(-length / 2, length / 2, n), np.linspace(-width / 2, width / 2, n))
    c, s = math.cos(step.theta), math.sin(step.theta)
    return np.stack([step.x + c * u.ravel() - s * v.ravel(), step.y + s * u.ravel() + c * v.ravel()], axis=1)


def inside(points: np.ndarray, step: Footstep, length: float, width: float) -> np.ndarray:
    c, s = math.cos(step.theta), math.sin(step.theta)
    d = points - np.array([step.x, step.y])
    u = c * d[:, 0] + s * d[:, 1]
    v = -s * d[:, 0] + c * d[:, 1]
    return (np.abs(u) <= length / 2) & (np.abs(v) <= width / 2)


def raw_free(grid: GridMap, step: Footstep) -> bool:
    """Dense, dilation-free check that no point of the sole lies on an occupied cell or off the map."""
    pts = sole_points(step, CFG.sole_length, CFG.sole_width, n=41)
    return not grid.occupied(pts[:, 0], pts[:, 1]).any()


def lower_bound(start, goal, cfg=CFG) -> float:
    """Cost lower bound: weighted distance and turn plus the step constant times the fewest steps."""
    dist = math.dist(start[:2], goal[:2])
    turn = abs(math.atan2(math.sin(goal[2] - start[2]), math.cos(goal[2] - start[2])))
    # Largest midpoint travel of any in-bounds step (a forward-outward diagonal step, ~0.253 m).
    max_shift = math.hypot(
        cfg.dx_max + cfg.hip_offset * math.sin(cfg.dtheta_max), cfg.dy_max - cfg.foot_separation
    )
    return (
        cfg.distance_weight * dist
        + cfg.turn_weight * turn
        + cfg.step_cost * max(dist / (max_shift * 1.01), turn / cfg.dtheta_max)
    )
