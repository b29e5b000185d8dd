"""The fast path: footsteps built directly (no search), each swing foot reaching for its goal pose."""

from __future__ import annotations

import math
import time

import numpy as np

from biped.core.frames import wrap_angle
from reference.footsteps.config import (
    PlannerConfig,
    _compose,
    _feet_at,
    _prepared,
    _relative,
    _soles_overlap,
    _soles_overlap_np,
    _step_cost,
)
from reference.footsteps.grid import GridMap
from reference.footsteps.heuristic import _Heuristic
from reference.footsteps.plans import Footstep, Pose, Side


def _steps_left(stance: tuple[float, float, float], goal_foot: tuple[float, float, float], sign: int,
                hip_offset: float, dx_range: tuple[float, float], lat_cap: float) -> float:
    r"""Steps still to walk, at least 1: the remaining midpoint travel in the stance frame on an ellipse.

    .. math::

        n = \max\Big(1, \big\|\big(\tfrac{m_x}{d_x},\ \tfrac{m_y - h}{c_y}\big)\big\|\Big)

    with ``m`` the goal midpoint in the stance frame, ``d_x`` the forward (or backward) step limit, ``h`` the
    hip offset and ``c_y`` the average lateral midpoint travel per step; a turn spread over ``n`` steps.
    """
    dx_lo, dx_hi = dx_range
    gx = goal_foot[0] - sign * hip_offset * math.sin(goal_foot[2])
    gy = goal_foot[1] + sign * hip_offset * math.cos(goal_foot[2])
    m = _relative(stance, (gx, gy, 0.0), 1)
    lx = m[0] / (dx_hi if m[0] >= 0 else -dx_lo) if dx_hi > 0 and dx_lo < 0 else 0.0
    ly = (m[1] - hip_offset) / lat_cap
    return max(1.0, math.hypot(lx, ly))


def _clear_of_stance(d: tuple[float, float, float], cfg: PlannerConfig) -> tuple[float, float, float] | None:
    """The step ``d`` (dx, dy, dtheta) moved off the stance sole, or None where no candidate clears it.

    Pushes outward first, then gives up some of the turn, on a 9 x 5 grid of (dy up to dy_max, share of the
    turn kept), the cheapest clear candidate by (outward push / dy range + turn given up); dtheta = 0 at
    dy_min never overlaps.
    """
    dys = np.linspace(d[1], cfg.dy_max, 9)
    scales = np.array([1.0, 0.75, 0.5, 0.25, 0.0])
    gy, gs = np.meshgrid(dys, scales, indexing="ij")
    gt = gs * d[2]
    bad = _soles_overlap_np(np.full(gy.shape, d[0]), gy, gt, cfg)
    score = (gy - d[1]) / (cfg.dy_max - cfg.dy_min) + (1.0 - gs)
    score[bad] = np.inf
    k = np.unravel_index(int(np.argmin(score)), score.shape)
    if not np.isfinite(score[k]):
        return None
    return d[0], float(gy[k]), float(gt[k])


def _greedy(
    start_feet: dict[int, tuple[float, float, float]],
    goal_feet: dict[int, tuple[float, float, float]],
    first: int,
    cfg: PlannerConfig,
    max_steps: int,
    pace_turn: bool,
    scale: float = 1.0,
    deadline: float = math.inf,
) -> tuple[list[tuple[float, float, float]], float] | None:
    """Construct steps directly: each swing foot reaches for its goal pose, clipped to the limits.

    With ``pace_turn`` the turn is spread over the estimated number of remaining translation steps
    instead of being taken as early as possible (turning early makes a diagonal walk sideways, slowly).
    ``scale`` < 1 shrinks the limits toward the nominal stance (used to even out step lengths).
    Returns the swing-foot poses and their total cost, or None if it does not converge in ``max_steps``
    or before ``deadline`` (a :func:`time.perf_counter` time [s]).
    """
    h = cfg.hip_offset
    sep = cfg.foot_separation
    dx_lo, dx_hi = scale * cfg.dx_min, scale * cfg.dx_max
    dy_lo, dy_hi = sep - scale * (sep - cfg.dy_min), sep + scale * (cfg.dy_max - sep)
    th_lo, th_hi = scale * cfg.dtheta_min, scale * cfg.dtheta_max
    lat_cap = 0.5 * (dy_hi - dy_lo)  # average lateral midpoint travel per step [m]
    prep = _prepared(cfg)
    feet = dict(start_feet)
    out: list[tuple[float, float, float]] = []
    cost = 0.0
    sign = first
    at_goal = {
        s: math.dist(feet[s][:2], goal_feet[s][:2]) < 1e-9 and abs(wrap_angle(feet[s][2] - goal_feet[s][2])) < 1e-9
        for s in (1, -1)
    }
    perf = time.perf_counter
    for _ in range(max_steps):
        if perf() > deadline:
            return None
        stance = feet[-sign]
        want = _relative(stance, goal_feet[sign], sign)
        turn = want[2]
        if pace_turn:
            turn /= _steps_left(stance, goal_feet[sign], sign, h, (dx_lo, dx_hi), lat_cap)
        d = (
            min(max(want[0], dx_lo), dx_hi),
            min(max(want[1], dy_lo), dy_hi),
            min(max(turn, th_lo), th_hi),
        )
        exact = d == want
        if _soles_overlap(d[0], d[1], d[2], prep.hl, prep.hw):
            exact = False
            cleared = _clear_of_stance(d, cfg)
            if cleared is None:
                return None
            d = cleared
        new = goal_feet[sign] if exact else _compose(stance, d, sign)
        cost += _step_cost(d if not exact else want, cfg)
        feet[sign] = new
        out.append(new)
        at_goal[sign] = exact
        if at_goal[sign] and at_goal[-sign]:
            return out, cost
        sign = -sign
    return None


def _fast_path(
    start: Pose,
    goal: Pose,
    grid: GridMap | None,
    cfg: PlannerConfig,
    heur: _Heuristic,
    deadline: float = math.inf,
) -> tuple[list[Footstep], float] | None:
    """Return the cheapest collision-free direct construction (steps, cost), or None.

    Four variants (either first swing foot, eager or paced turning) at the full limits; the cheapest is
    then evened out: the limits are shrunk (bisection) as far as the step count and cost (+1 %) allow, so
    that a 3 m walk takes 17 equal steps rather than 16 maximal ones and a short one.

    Each construction takes time proportional to the number of steps, so all of them stop at ``deadline``
    (a :func:`time.perf_counter` time [s]): the best construction found by then is returned, not evened
    out any further, or None if there is none yet.
    """
    h = cfg.hip_offset
    start_feet = _feet_at(start, h)
    goal_feet = _feet_at(goal, h)
    lb = max(math.dist(start[:2], goal[:2]) * heur.inv_shift, abs(wrap_angle(goal[2] - start[2])) * heur.inv_turn)
    max_steps = int(3.0 * lb) + 12

    def build(first: int, poses: list[tuple[float, float, float]]) -> list[Footstep] | None:
        name: dict[int, Side] = {1: "left", -1: "right"}
        steps = [Footstep(*start_feet[first], name[first]), Footstep(*start_feet[-first], name[-first])]
        sign = first
        for pose in poses:
            steps.append(Footstep(pose[0], pose[1], pose[2], name[sign]))
            sign = -sign
        if grid is not None:
            arr = np.array([(s.x, s.y, s.theta) for s in steps[2:]])
            if not grid.soles_free(arr[:, 0], arr[:, 1], arr[:, 2], cfg.sole_length, cfg.sole_width).all():
                return None
        return steps

    best: tuple[list[Footstep], float, int, bool] | None = None
    for first, pace in ((1, False), (-1, False), (1, True), (-1, True)):
        res = _greedy(start_feet, goal_feet, first, cfg, max_steps, pace, deadline=deadline)
        if res is None or (best is not None and res[1] >= best[1]):
            continue
        steps = build(first, res[0])
        if steps is not None:
            best = (steps, res[1], first, pace)
    if best is None:
        return None
    steps, cost, first, pace = best
    n = len(steps) - 2
    lo, hi = 0.5, 1.0
    for _ in range(6):
        mid = 0.5 * (lo + hi)
        res = _greedy(start_feet, goal_feet, first, cfg, n, pace, mid, deadline)
        cand = build(first, res[0]) if res is not None and res[1] <= 1.01 * best[1] else None
        if cand is None or res is None:
            lo = mid
        else:
            hi = mid
            steps, cost = cand, res[1]
    return steps, cost
