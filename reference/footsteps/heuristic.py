r"""The search heuristic: a lower bound on the cost to go from the last placed foot to the goal.

With ``d`` the distance of the virtual midpoint to the goal midpoint and ``Δθ`` the heading error,

.. math::

    h = w_d\, d + w_θ |Δθ| + c_{step} \max\left(\frac{d}{s_{max}}, \frac{|Δθ|}{θ_{max}}\right),

where ``s_max`` is the largest virtual-midpoint shift of one step and ``θ_max`` the largest turn. On maps
with obstacles ``d`` is raised to the 8-connected grid distance round them, scaled down by the octile
over-estimate and one cell diagonal so that it stays a lower bound.
"""

from __future__ import annotations

import math

import numpy as np

from biped.core.frames import wrap_angle
from reference.footsteps.config import PlannerConfig, _prepared
from reference.footsteps.grid import GridMap
from reference.footsteps.plans import Pose

# Octile (8-connected) grid distances over-estimate Euclidean ones by at most this factor (at 22.5 deg).
_OCTILE_OVERESTIMATE = math.sqrt(4.0 - 2.0 * math.sqrt(2.0))


class _Heuristic:
    """Admissible-ish cost-to-go of the last placed foot (vectorised).

    Uses the virtual midpoint (foot shifted inward by the hip offset): distance and heading to the goal,
    both weighted as in the step cost, plus the step constant times a lower bound on the remaining number
    of steps (distance over the largest midpoint shift per step, heading error over the largest turn).
    """

    def __init__(self, goal: Pose, cfg: PlannerConfig, grid: GridMap | None) -> None:
        prep = _prepared(cfg)
        self.gx, self.gy, self.gth = goal
        self.h = cfg.hip_offset
        self.wd = cfg.distance_weight
        self.wt = cfg.turn_weight
        self.ws = cfg.step_cost
        self.inv_shift = 1.0 / prep.max_shift
        self.inv_turn = 1.0 / max(cfg.dtheta_max, -cfg.dtheta_min)
        self.field: np.ndarray | None = None
        if grid is not None and cfg.grid_heuristic and not grid.is_empty:
            passage = 0.5 * cfg.sole_length - grid.resolution
            self.field, self.cell = grid._distance_field((goal[0], goal[1]), passage)
            self.ox, self.oy = grid.origin[0], grid.origin[1]

    def __call__(
        self, x: np.ndarray, y: np.ndarray, c: np.ndarray, s: np.ndarray, th: np.ndarray, sign: int
    ) -> np.ndarray:
        mx = x + (sign * self.h) * s
        my = y - (sign * self.h) * c
        d = np.hypot(mx - self.gx, my - self.gy)
        if self.field is not None:
            ix = np.floor((mx - self.ox) / self.cell).astype(np.intp)
            iy = np.floor((my - self.oy) / self.cell).astype(np.intp)
            rows, cols = self.field.shape
            inside = (ix >= 0) & (iy >= 0) & (ix < cols) & (iy < rows)
            f = np.full(d.shape, -np.inf)
            f[inside] = self.field[iy[inside], ix[inside]]
            # Both the state and the goal sit anywhere inside their cells; inf (cut off from the goal on
            # the raw grid, e.g. straddling a thin obstacle) falls back to the straight line.
            f = np.where(np.isfinite(f), f / _OCTILE_OVERESTIMATE - self.cell * math.sqrt(2.0), -np.inf)
            d = np.maximum(d, f)
        dth = np.abs(wrap_angle(th - self.gth))
        return self.wd * d + self.wt * dth + self.ws * np.maximum(d * self.inv_shift, dth * self.inv_turn)

    def scalar(self, foot: tuple[float, float, float], sign: int) -> float:
        th = np.array([foot[2]])
        return float(self(np.array([foot[0]]), np.array([foot[1]]), np.cos(th), np.sin(th), th, sign)[0])
