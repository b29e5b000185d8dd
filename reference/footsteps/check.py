"""Plan checking and cost: every constraint a plan must meet, and its summed step cost."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from biped.core.frames import wrap_angle
from reference.footsteps.config import (
    DEFAULT_CONFIG,
    PlannerConfig,
    _feet_at,
    _prepared,
    _relative,
    _sign,
    _soles_overlap,
    _step_cost,
)
from reference.footsteps.grid import GridMap
from reference.footsteps.plans import Footstep, FootstepPlan


def plan_cost(steps: Sequence[Footstep], config: PlannerConfig = DEFAULT_CONFIG) -> float:
    """Return the summed step cost of a footstep sequence (steps[2:] relative to their predecessors)."""
    total = 0.0
    for i in range(2, len(steps)):
        sign = _sign(steps[i].side)
        d = _relative(
            (steps[i - 1].x, steps[i - 1].y, steps[i - 1].theta),
            (steps[i].x, steps[i].y, steps[i].theta),
            sign,
        )
        total += _step_cost(d, config)
    return total


def check_plan(
    plan: FootstepPlan, grid: GridMap | None = None, config: PlannerConfig = DEFAULT_CONFIG
) -> list[str]:
    """Return every constraint violation of a plan (an empty list means the plan is valid).

    Checks: the two initial feet stand at ``start`` +/- half the separation; sides alternate; every step
    is within the displacement bounds relative to the previous foot; the soles never overlap (with the
    clearance); the last two feet stand at the goal within tolerance; every sole is free on ``grid``.

    Args:
        plan: The plan to check.
        grid: Occupancy grid, or None for an unbounded free plane.
        config: Limits to check against.

    Returns:
        Human-readable violations, one string each.

    """
    out: list[str] = []
    steps = plan.steps
    if len(steps) < 2:
        return [f"plan has {len(steps)} footsteps; it needs at least the two initial feet"]
    h = config.hip_offset
    start_feet = _feet_at(plan.start, h)
    goal_feet = _feet_at(plan.goal, h)
    if steps[0].side == steps[1].side:
        out.append(f"initial feet are both {steps[0].side}")
    for i in (0, 1):
        ref = start_feet[_sign(steps[i].side)]
        if (
            math.hypot(steps[i].x - ref[0], steps[i].y - ref[1]) > 1e-6
            or abs(wrap_angle(steps[i].theta - ref[2])) > 1e-6
        ):
            out.append(f"step {i}: initial {steps[i].side} foot is not at start +/- foot_separation/2")
    prep = _prepared(config)
    for i in range(2, len(steps)):
        prev, cur = steps[i - 1], steps[i]
        if cur.side == prev.side:
            out.append(f"step {i}: {cur.side} foot follows a {prev.side} foot; feet must alternate")
            continue
        d = _relative((prev.x, prev.y, prev.theta), (cur.x, cur.y, cur.theta), _sign(cur.side))
        for name, v, lo, hi in (
            ("dx", d[0], config.dx_min, config.dx_max),
            ("dy", d[1], config.dy_min, config.dy_max),
            ("dtheta", d[2], config.dtheta_min, config.dtheta_max),
        ):
            if not lo - 1e-9 <= v <= hi + 1e-9:
                out.append(f"step {i}: {name}={v:.4f} outside [{lo}, {hi}]")
        if _soles_overlap(d[0], d[1], d[2], prep.hl, prep.hw):
            out.append(f"step {i}: soles overlap (closer than {config.sole_clearance} m)")
    for s in steps[-2:]:
        g = goal_feet[_sign(s.side)]
        err_xy = math.hypot(s.x - g[0], s.y - g[1])
        err_th = abs(wrap_angle(s.theta - g[2]))
        if err_xy > config.goal_tolerance_xy + 1e-9 or err_th > config.goal_tolerance_theta + 1e-9:
            out.append(f"final {s.side} foot misses its goal pose by {err_xy:.3f} m, {err_th:.3f} rad")
    if steps[-1].side == steps[-2].side:
        out.append("the last two feet are on the same side")
    if grid is not None:
        arr = plan.as_array()
        free = grid.soles_free(arr[:, 0], arr[:, 1], arr[:, 2], config.sole_length, config.sole_width)
        for i in np.flatnonzero(~free):
            out.append(f"step {int(i)}: sole collides with an obstacle or leaves the map")
    return out
