"""Planning entry points: :func:`plan` (fast path, then ARA*) and :func:`plan_many`."""

from __future__ import annotations

import math
import time
from collections.abc import Sequence

import numpy as np

from biped.core.frames import wrap_angle
from biped.core.io import one_line
from reference.footsteps.ara import _AraStar, _pose_range
from reference.footsteps.check import plan_cost
from reference.footsteps.config import DEFAULT_CONFIG, PlannerConfig, _feet_at, _prepared
from reference.footsteps.fast_path import _fast_path
from reference.footsteps.grid import GridMap
from reference.footsteps.heuristic import _Heuristic
from reference.footsteps.plans import (
    Footstep,
    FootstepPlan,
    GoalInCollision,
    PlanningTimeout,
    Pose,
    Unreachable,
)


def _brief(v: object, limit: int = 80) -> str:
    """Return ``repr(v)`` on one line, shortened to about ``limit`` characters."""
    text = " ".join(repr(v).split())
    return text if len(text) <= limit else text[: limit - 3] + "..."


#: The left (+1) and right (−1) sole poses (x [m], y [m], θ [rad]) of a stance, as ``_feet_at`` gives them.
Feet = dict[int, tuple[float, float, float]]


def _as_pose(v: Sequence[float] | np.ndarray, name: str, config: PlannerConfig) -> Pose:
    """Return ``v`` as an (x, y, theta) pose with theta wrapped.

    Raises:
        ValueError: One line naming ``name``: not three real numbers, not finite, or x or y outside the
            planner's range (see :func:`~reference.footsteps.ara._pose_range`).

    """
    what = f"{name} must be a finite (x, y, theta) pose"
    try:
        raw = np.asarray(v)
        if raw.dtype.kind not in "iufO":  # not bool, complex, strings, bytes, dates or records
            raise TypeError(f"elements of type {raw.dtype}")
        arr = raw.astype(np.float64).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{what}, got {_brief(v)} ({one_line(exc)})") from None
    if arr.shape != (3,) or not np.isfinite(arr).all():
        raise ValueError(f"{what}, got {_brief(v)}")
    limit = _pose_range(config)
    if max(abs(arr[0]), abs(arr[1])) > limit:
        raise ValueError(
            f"{name} {_brief(v)} lies outside the planner's range |x|, |y| <= {limit:.1f} m around the world "
            f"origin (where the search lattice keys of lattice_xy={config.lattice_xy:g} m stay unique)"
        )
    return (float(arr[0]), float(arr[1]), wrap_angle(float(arr[2])))


def _fmt(p: Pose) -> str:
    return f"({p[0]:.3f}, {p[1]:.3f}, {p[2]:.3f})"


def plan(
    start: Sequence[float] | np.ndarray,
    goal: Sequence[float] | np.ndarray,
    grid: GridMap | None = None,
    config: PlannerConfig = DEFAULT_CONFIG,
) -> FootstepPlan:
    """Plan alternating footsteps from a start to a goal midpoint pose.

    The feet start side by side at +/- ``foot_separation/2`` around ``start`` and end side by side at
    ``goal`` (the last search foot within the goal tolerance, the final squaring-up step exact). The direct
    fast path is tried first; if it is disabled, fails to converge, or collides, ARA* searches the action
    lattice until epsilon reaches ``epsilon_final`` or its budget (time, or ``max_expansions``) runs out.

    Args:
        start: Start midpoint pose (x [m], y [m], theta [rad]).
        goal: Goal midpoint pose (x [m], y [m], theta [rad]).
        grid: Occupancy grid, or None for an unbounded obstacle-free plane.
        config: Planner parameters.

    Returns:
        A plan satisfying :func:`check_plan`.

    Raises:
        GoalInCollision: Start or goal feet overlap an obstacle or leave the map.
        Unreachable: No footstep sequence connects start and goal.
        PlanningTimeout: The budget ran out before any solution was found (also when a goal is too far
            to reach within it: every stage of planning stops at the budget).
        ValueError: Malformed start or goal: not three finite real numbers, or x or y so far from the
            origin that search states would lose their unique lattice keys (about 21 km at the default
            ``lattice_xy``).

    """
    t0 = time.perf_counter()
    deadline = t0 + config.time_budget_s
    s = _as_pose(start, "start", config)
    g = _as_pose(goal, "goal", config)
    h = config.hip_offset
    start_feet = _feet_at(s, h)
    goal_feet = _feet_at(g, h)
    if grid is not None:
        _check_free(grid, config, (("start", s, start_feet), ("goal", g, goal_feet)))

    def result(steps: list[Footstep], cost: float, expansions: int, eps: float) -> FootstepPlan:
        return FootstepPlan(steps, s, g, float(cost), int(expansions), float(eps), time.perf_counter() - t0)

    if (
        math.dist(s[:2], g[:2]) <= config.goal_tolerance_xy
        and abs(wrap_angle(g[2] - s[2])) <= config.goal_tolerance_theta
    ):
        # Already there: just the two stance feet.
        return result([Footstep(*start_feet[1], "left"), Footstep(*start_feet[-1], "right")], 0.0, 0, 1.0)

    plain = _Heuristic(g, config, None)  # straight-line bounds: cheap, and all the fast path needs
    if config.fast_path:
        fast = _fast_path(s, g, grid, config, plain, deadline)
        if fast is not None:
            steps, cost = fast
            lower = plain.scalar(start_feet[1], 1)
            return result(steps, cost, 0, max(1.0, cost / lower) if lower > 0 else 1.0)
        if time.perf_counter() > deadline:  # e.g. a goal too far to walk to within the budget
            raise PlanningTimeout(
                f"no footstep plan from {_fmt(s)} to {_fmt(g)} within the {config.time_budget_s:g} s budget "
                f"(0 expansions: the direct step construction over {math.dist(s[:2], g[:2]):.6g} m used it up)"
            )

    if grid is not None and config.reachability_check and not grid.is_empty:
        _check_reachable(grid, config, s, g, start_feet, goal_feet)
    steps_best, expansions, proven = _anytime_search(s, g, grid, config, deadline)
    return result(steps_best, plan_cost(steps_best, config), expansions, max(1.0, proven))


def _check_free(grid: GridMap, config: PlannerConfig, ends: Sequence[tuple[str, Pose, Feet]]) -> None:
    """Raise :class:`GoalInCollision` (one line) where a start or goal sole overlaps an obstacle or leaves the map."""
    for what, pose, feet in ends:
        arr = np.array([feet[1], feet[-1]])
        free = grid.soles_free(arr[:, 0], arr[:, 1], arr[:, 2], config.sole_length, config.sole_width)
        if not free.all():
            bad = " and ".join(n for n, ok in zip(("left", "right"), free.tolist(), strict=True) if not ok)
            raise GoalInCollision(f"{what} pose {_fmt(pose)}: {bad} foot overlaps an obstacle or leaves the map")


def _check_reachable(grid: GridMap, config: PlannerConfig, s: Pose, g: Pose, start_feet: Feet,
                     goal_feet: Feet) -> None:
    """Raise :class:`Unreachable` (one line) where a foot's start and goal lie in different free regions.

    Regions are the map's connected components for a sole that may jump the planner's largest foot travel.
    """
    prep = _prepared(config)
    lab = grid._foot_components(
        0.5 * (prep.jump + grid.resolution * math.sqrt(2.0)) + grid.resolution, 0.5 * config.sole_width
    )
    for sign, name in ((1, "left"), (-1, "right")):
        a = grid.world_to_cell(start_feet[sign][0], start_feet[sign][1])
        b = grid.world_to_cell(goal_feet[sign][0], goal_feet[sign][1])
        la, lb = int(lab[int(a[1]), int(a[0])]), int(lab[int(b[1]), int(b[0])])
        if la == 0 or la != lb:
            raise Unreachable(
                f"goal {_fmt(g)} unreachable from start {_fmt(s)}: the {name} foot cannot cross the "
                f"obstacles between them (map connectivity, max foot travel {prep.jump:.2f} m)"
            )


def _anytime_search(s: Pose, g: Pose, grid: GridMap | None, config: PlannerConfig,
                    deadline: float) -> tuple[list[Footstep], int, float]:
    """ARA*: search at ``epsilon_initial``, then lower epsilon until ``epsilon_final`` or the deadline.

    Returns the best path found, the expansions, and the best proven suboptimality bound of it.

    Raises:
        Unreachable: The open list ran out without a path (one line).
        PlanningTimeout: The budget ran out before any path was found (one line).
    """
    search = _AraStar(s, g, grid, config, _Heuristic(g, config, grid))
    eps = config.epsilon_initial
    search.seed(eps)
    proven = math.inf  # best proven bound of the incumbent
    steps_best: list[Footstep] | None = None
    cost_best = math.inf
    while True:
        finished = search.improve_path(eps, deadline)
        if math.isfinite(search.g_goal):
            if search.g_goal < cost_best:
                cost_best = search.g_goal
                steps_best = search.path()
            proven = min(eps if finished else proven, search.bound())
        if not finished:
            break
        if steps_best is None:
            raise Unreachable(
                f"goal {_fmt(g)} unreachable from start {_fmt(s)}: open list exhausted after "
                f"{search.expansions} expansions"
            )
        if eps <= config.epsilon_final + 1e-12 or proven <= config.epsilon_final + 1e-12:
            break
        eps = max(config.epsilon_final, eps - config.epsilon_step)
        search.reprioritise(eps)
    if steps_best is None:
        raise PlanningTimeout(
            f"no footstep plan from {_fmt(s)} to {_fmt(g)} within the {_budget(config)} "
            f"({search.expansions} expansions at epsilon={eps:g})"
        )
    return steps_best, search.expansions, proven


def _budget(config: PlannerConfig) -> str:
    extra = f" and {config.max_expansions} expansion" if config.max_expansions else ""
    return f"{config.time_budget_s:g} s{extra} budget"


def plan_many(
    goals: np.ndarray | Sequence[Sequence[float]],
    grid: GridMap | None = None,
    config: PlannerConfig = DEFAULT_CONFIG,
    start: Sequence[float] = (0.0, 0.0, 0.0),
) -> list[FootstepPlan]:
    """Plan from one start to each of many goals (sequentially).

    Args:
        goals: ``(n, 3)`` goal midpoint poses (x [m], y [m], theta [rad]).
        grid: Occupancy grid, or None for an unbounded free plane.
        config: Planner parameters.
        start: Common start midpoint pose.

    Returns:
        One plan per goal, in order.

    Raises:
        PlanningError: The first failing goal, with its index prefixed to the message.
        ValueError: A malformed goal (see :func:`plan`), with its index prefixed to the message.

    """
    arr = np.asarray(goals, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise ValueError(f"goals must have shape (n, 3), got {arr.shape}")
    out = []
    for i, goal in enumerate(arr):
        try:
            out.append(plan(start, goal, grid, config))
        except ValueError as exc:  # PlanningError included
            raise type(exc)(f"goal {i} {_fmt(tuple(goal))}: {exc}") from exc
    return out
