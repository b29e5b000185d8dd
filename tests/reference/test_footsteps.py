"""Tests of reference.footsteps (footstep planner stand-in for ROS footstep_planner)."""

from __future__ import annotations

import json
import math
import time
from dataclasses import replace

import numpy as np
import pytest
from PIL import Image

from reference.footsteps import (
    DEFAULT_CONFIG,
    Footstep,
    FootstepPlan,
    GoalInCollision,
    GridMap,
    PlannerConfig,
    PlanningError,
    PlanningTimeout,
    Unreachable,
    check_plan,
    load_plan,
    plan,
    plan_cost,
    plan_many,
    sample_goals,
)

CFG = DEFAULT_CONFIG
# Obstacle searches: stop at the first ARA* solution or soon after, so the suite stays fast.
QUICK = replace(CFG, time_budget_s=0.3)


def _box(occ: np.ndarray, res: float, x0: float, x1: float, y0: float, y1: float) -> None:
    occ[round(y0 / res) : round(y1 / res), round(x0 / res) : round(x1 / res)] = True


def _local(stance: Footstep, foot: Footstep) -> tuple[float, float, float]:
    """Swing foot in the stance frame, mirrored for a right swing foot (written independently)."""
    rot = np.array(
        [[math.cos(stance.theta), math.sin(stance.theta)], [-math.sin(stance.theta), math.cos(stance.theta)]]
    )
    dx, dy = rot @ np.array([foot.x - stance.x, foot.y - stance.y])
    dth = math.atan2(math.sin(foot.theta - stance.theta), math.cos(foot.theta - stance.theta))
    sign = 1.0 if foot.side == "left" else -1.0
    return float(dx), float(sign * dy), float(sign * dth)


def _sole_points(step: Footstep, length: float, width: float, n: int = 25) -> np.ndarray:
    u, v = np.meshgrid(np.linspace(-length / 2, length / 2, n), np.linspace(-width / 2, width / 2, n))
    c, s = math.cos(step.theta), math.sin(step.theta)
    return np.stack([step.x + c * u.ravel() - s * v.ravel(), step.y + s * u.ravel() + c * v.ravel()], axis=1)


def _inside(points: np.ndarray, step: Footstep, length: float, width: float) -> np.ndarray:
    c, s = math.cos(step.theta), math.sin(step.theta)
    d = points - np.array([step.x, step.y])
    u = c * d[:, 0] + s * d[:, 1]
    v = -s * d[:, 0] + c * d[:, 1]
    return (np.abs(u) <= length / 2) & (np.abs(v) <= width / 2)


def _raw_free(grid: GridMap, step: Footstep) -> bool:
    """Dense, dilation-free check that no point of the sole lies on an occupied cell or off the map."""
    pts = _sole_points(step, CFG.sole_length, CFG.sole_width, n=41)
    return not grid.occupied(pts[:, 0], pts[:, 1]).any()


def _lower_bound(start, goal, cfg=CFG) -> float:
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


# --------------------------------------------------------------------------------------------------
# Empty plane: optimality, limits, speed
# --------------------------------------------------------------------------------------------------


def test_straight_3m_is_near_the_straight_line_bound():
    p = plan((0.0, 0.0, 0.0), (3.0, 0.0, 0.0))
    assert check_plan(p) == []
    # A straight walk advances the midpoint by at most dx_max per step, plus one squaring-up step.
    assert p.num_steps <= math.ceil(3.0 / CFG.dx_max) + 2
    ideal = CFG.distance_weight * 3.0 + CFG.step_cost * (math.ceil(3.0 / CFG.dx_max) + 1)
    assert p.cost <= ideal + 1e-9
    lb = _lower_bound((0, 0, 0), (3, 0, 0))
    assert lb <= p.cost
    # The bound credits steps with the diagonal 0.253 m midpoint shift instead of 0.18 m, so even the ideal
    # straight walk sits ~15 % above it; 1.2 leaves room for nothing worse than one extra step.
    assert p.cost <= 1.2 * lb
    assert 1.0 <= p.epsilon <= 1.2
    assert p.steps[-1].x == pytest.approx(3.0) and p.steps[-2].x == pytest.approx(3.0)


@pytest.mark.bench
def test_straight_3m_under_50ms():
    best = min(_timed(lambda: plan((0, 0, 0), (3, 0, 0))) for _ in range(5))
    assert best < 0.050


def _timed(fn) -> float:
    t = time.perf_counter()
    fn()
    return time.perf_counter() - t


def test_hand_check_one_plan():
    p = plan((0.2, -0.1, 0.3), (1.1, 0.6, 1.2))
    assert check_plan(p) == []
    length, width = CFG.sole_length, CFG.sole_width
    # The first two feet stand at start +/- 0.08 m, side by side.
    left0 = next(s for s in p.steps[:2] if s.side == "left")
    assert left0.x == pytest.approx(0.2 - 0.08 * math.sin(0.3))
    assert left0.y == pytest.approx(-0.1 + 0.08 * math.cos(0.3))
    for prev, cur in zip(p.steps[1:], p.steps[2:], strict=False):
        assert cur.side != prev.side
        dx, dy, dth = _local(prev, cur)
        assert -0.12 - 1e-9 <= dx <= 0.18 + 1e-9
        assert 0.13 - 1e-9 <= dy <= 0.30 + 1e-9
        assert abs(dth) <= 0.35 + 1e-9
        # No overlap, with the 1 cm clearance: grow one sole by 1 cm and sample the other densely.
        assert not _inside(_sole_points(cur, length, width), prev, length + 0.02, width + 0.02).any()
        assert not _inside(_sole_points(prev, length, width), cur, length + 0.02, width + 0.02).any()
    for foot in p.steps[-2:]:
        sign = 1 if foot.side == "left" else -1
        assert foot.x == pytest.approx(1.1 - sign * 0.08 * math.sin(1.2), abs=0.05)
        assert foot.y == pytest.approx(0.6 + sign * 0.08 * math.cos(1.2), abs=0.05)
        assert foot.theta == pytest.approx(1.2, abs=0.1)
    assert p.cost == pytest.approx(plan_cost(p.steps))


def test_many_random_goals_are_valid():
    goals = sample_goals(200, seed=1)
    plans = plan_many(goals)
    assert len(plans) == 200
    for g, p in zip(goals, plans, strict=True):
        assert check_plan(p) == []
        assert p.goal == pytest.approx(tuple(g))
        assert p.cost >= _lower_bound((0, 0, 0), g) - 1e-9


@pytest.mark.bench
def test_many_random_goals_are_fast():
    goals = sample_goals(200, seed=1)
    assert _timed(lambda: plan_many(goals)) < 30.0 * 200 / 800


@pytest.mark.parametrize(
    "goal", [(0.0, 0.0, math.pi / 2), (0.0, -0.8, 0.0), (-0.5, 0.0, 0.0), (0.0, 0.0, math.pi)]
)
def test_turn_sidestep_and_backward(goal):
    p = plan((0, 0, 0), goal)
    assert check_plan(p) == []
    assert p.num_steps <= 16


def test_ara_star_on_empty_plane_is_valid_and_bounded():
    cfg = replace(CFG, fast_path=False, time_budget_s=0.5)
    goal = (0.5, 0.25, 0.4)
    p = plan((0, 0, 0), goal, config=cfg)
    assert check_plan(p, config=cfg) == []
    assert p.expansions > 0
    assert 1.0 <= p.epsilon <= cfg.epsilon_initial
    assert p.cost >= _lower_bound((0, 0, 0), goal) - 1e-9
    # Anytime: the bound reached is at least as good as a first-solution-only search.
    first = plan((0, 0, 0), goal, config=replace(cfg, epsilon_final=cfg.epsilon_initial))
    assert p.cost <= first.cost + 1e-9
    assert p.epsilon <= first.epsilon + 1e-9


def test_start_equals_goal_gives_just_the_stance_feet():
    p = plan((1.0, 2.0, 0.5), (1.0, 2.0, 0.5))
    assert len(p.steps) == 2 and p.cost == 0.0 and check_plan(p) == []


def test_as_array_columns():
    p = plan((0, 0, 0), (0.5, 0, 0))
    arr = p.as_array()
    assert arr.shape == (len(p.steps), 4)
    assert set(np.unique(arr[:, 3])) <= {0.0, 1.0}
    assert np.all(arr[1:, 3] != arr[:-1, 3])  # sides alternate along the whole list
    assert arr[0, 3] == (0.0 if p.steps[0].side == "left" else 1.0)


def test_check_plan_reports_violations():
    p = plan((0, 0, 0), (1.0, 0, 0))
    bad = list(p.steps)
    bad[4] = Footstep(bad[4].x + 0.3, bad[4].y, bad[4].theta, bad[4].side)
    msgs = check_plan(replace(p, steps=bad))
    assert any("step 4" in m and "dx" in m for m in msgs)
    same = list(p.steps)
    same[3] = Footstep(same[3].x, same[3].y, same[3].theta, same[2].side)
    assert any("alternate" in m for m in check_plan(replace(p, steps=same)))
    short = replace(p, steps=p.steps[:-1])
    assert any("goal" in m for m in check_plan(short))


# --------------------------------------------------------------------------------------------------
# Obstacles
# --------------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def box_map() -> GridMap:
    res = 0.02
    occ = np.zeros((150, 200), bool)  # 4 m x 3 m
    _box(occ, res, 1.6, 2.2, 0.9, 2.1)
    return GridMap.from_array(occ, res)


def test_box_in_the_way_is_walked_around(box_map):
    start, goal = (0.5, 1.5, 0.0), (3.5, 1.5, 0.0)
    straight = plan(start, goal)  # planned without the map: walks through the box
    assert check_plan(straight, box_map)
    # 3,000 expansions, not a time: the cost bound below must hold on any machine (a 1 s budget gave
    # 1,540 expansions and a plan 1.70x the bound on a slow one)
    cfg = replace(CFG, time_budget_s=120.0, max_expansions=3000)
    p = plan(start, goal, box_map, cfg)
    assert check_plan(p, box_map, cfg) == []
    assert 0 < p.expansions <= 3000 and 1.0 <= p.epsilon <= CFG.epsilon_initial
    assert all(_raw_free(box_map, s) for s in p.steps)
    beside = [s for s in p.steps if 1.5 < s.x < 2.3]
    assert beside and all(abs(s.y - 1.5) > 0.6 for s in beside)  # passes beside the box, not over it
    # Still a reasonable walk: the detour round a 1.2 m box costs little more than the straight bound.
    assert p.cost <= 1.6 * _lower_bound(start, goal)


def test_wall_with_gap_goes_through_the_gap():
    res = 0.02
    occ = np.zeros((150, 200), bool)
    _box(occ, res, 1.9, 2.1, 0.0, 1.2)
    _box(occ, res, 1.9, 2.1, 1.8, 3.0)
    grid = GridMap.from_array(occ, res)
    p = plan((0.5, 0.5, 0.0), (3.5, 2.5, 0.0), grid, QUICK)
    assert check_plan(p, grid, QUICK) == []
    assert all(_raw_free(grid, s) for s in p.steps)
    assert any(1.8 <= s.x <= 2.2 and 1.2 < s.y < 1.8 for s in p.steps)


def test_free_corridor_uses_the_fast_path(box_map):
    p = plan((0.5, 0.4, 0.0), (3.5, 0.4, 0.0), box_map)  # runs below the box
    assert p.expansions == 0 and check_plan(p, box_map) == []


def test_goal_inside_obstacle(box_map):
    with pytest.raises(GoalInCollision, match="goal") as info:
        plan((0.5, 1.5, 0.0), (1.9, 1.5, 0.0), box_map)
    assert "\n" not in str(info.value)


def test_start_inside_obstacle_or_off_map(box_map):
    with pytest.raises(GoalInCollision, match="start"):
        plan((1.9, 1.5, 0.0), (3.5, 1.5, 0.0), box_map)
    with pytest.raises(GoalInCollision, match="off the map|leaves the map"):
        plan((0.5, 1.5, 0.0), (3.95, 1.5, 0.0), box_map)


@pytest.fixture(scope="module")
def walled_room() -> GridMap:
    res = 0.02
    occ = np.zeros((150, 200), bool)
    _box(occ, res, 2.2, 4.0, 0.2, 2.8)  # a 0.7 m thick walled room around the goal
    occ[round(0.9 / res) : round(2.1 / res), round(2.9 / res) : round(3.3 / res)] = False
    return GridMap.from_array(occ, res)


ENCLOSED_START, ENCLOSED_GOAL = (0.5, 1.5, 0.0), (3.1, 1.5, math.pi / 2)


def test_goal_enclosed_by_walls_is_unreachable(walled_room):
    # Proven from map connectivity (before any search), not by burning the budget.
    with pytest.raises(Unreachable, match="unreachable .*map connectivity") as info:
        plan(ENCLOSED_START, ENCLOSED_GOAL, walled_room)
    assert "\n" not in str(info.value)


@pytest.mark.bench
def test_goal_enclosed_by_walls_is_unreachable_fast(walled_room):
    t = time.perf_counter()
    with pytest.raises(Unreachable):
        plan(ENCLOSED_START, ENCLOSED_GOAL, walled_room)
    assert time.perf_counter() - t < 0.5


def test_open_list_exhausted_is_unreachable():
    res = 0.02
    occ = np.zeros((23, 60), bool)  # two small rooms split by a 0.5 m wall
    occ[:, 18:43] = True
    grid = GridMap.from_array(occ, res)
    cfg = replace(CFG, reachability_check=False, lattice_xy=0.03, lattice_theta_bins=32, time_budget_s=5.0)
    with pytest.raises(Unreachable, match="open list exhausted after [0-9]+ expansions"):
        plan((0.18, 0.23, 0.0), (1.02, 0.23, 0.0), grid, cfg)


def test_tiny_budget_times_out(box_map):
    cfg = replace(CFG, time_budget_s=1e-4)
    with pytest.raises(PlanningTimeout, match=r"0\.0001 s budget \([0-9]+ expansions") as info:
        plan((0.5, 1.5, 0.0), (3.5, 1.5, 0.0), box_map, cfg)
    assert isinstance(info.value, PlanningError) and isinstance(info.value, ValueError)


def test_plan_many_names_the_failing_goal(box_map):
    goals = np.array([[3.5, 0.4, 0.0], [1.9, 1.5, 0.0]])
    with pytest.raises(GoalInCollision, match="goal 1 "):
        plan_many(goals, box_map, start=(0.5, 0.4, 0.0))


def test_bad_start_pose():
    with pytest.raises(ValueError, match="start"):
        plan((0.0, np.nan, 0.0), (1.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="goal"):
        plan((0.0, 0.0, 0.0), (1.0, 0.0))


# --------------------------------------------------------------------------------------------------
# Configuration
# --------------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("changes", "field"),
    [
        ({"dx_max": -0.2}, "dx_max"),
        ({"dx_min": 0.05}, "dx_min"),
        ({"dy_max": 0.125}, "dy_max"),
        ({"dy_min": 0.10}, "dy_min"),
        ({"foot_separation": 0.35}, "foot_separation"),
        ({"dtheta_max": 2.0}, "dtheta_max"),
        ({"epsilon_final": 0.5}, "epsilon_final"),
        ({"epsilon_initial": 0.9}, "epsilon_initial"),
        ({"time_budget_s": 0.0}, "time_budget_s"),
        ({"max_expansions": -1}, "max_expansions"),
        ({"max_expansions": 10.0}, "max_expansions"),
        ({"max_expansions": True}, "max_expansions"),
        ({"lattice_theta_bins": 2.5}, "lattice_theta_bins"),
        ({"sole_width": "wide"}, "sole_width"),
        ({"step_cost": float("nan")}, "step_cost"),
        ({"fast_path": 1}, "fast_path"),
        ({"actions": ((0.3, 0.16, 0.0),)}, "actions"),
        ({"actions": ((0.0, 0.13, 0.35),)}, "actions"),
    ],
)
def test_bad_config_names_the_field(changes, field):
    with pytest.raises(ValueError, match=rf"PlannerConfig\.{field}") as info:
        PlannerConfig(**changes)
    assert "\n" not in str(info.value)


def test_default_action_set():
    acts = CFG.action_set()
    assert 30 <= len(acts) <= 60
    assert (acts[:, 0] >= CFG.dx_min).all() and (acts[:, 0] <= CFG.dx_max).all()
    assert (acts[:, 1] >= CFG.dy_min).all() and (acts[:, 1] <= CFG.dy_max).all()
    assert (np.abs(acts[:, 2]) <= CFG.dtheta_max).all()
    assert len(np.unique(acts, axis=0)) == len(acts)
    assert {CFG.dx_max, CFG.dx_min} <= set(acts[:, 0]) and {CFG.dy_min, CFG.dy_max} <= set(acts[:, 1])
    assert (acts[:, 2] > 0).any() and (acts[:, 2] < 0).any()


def test_custom_action_set_is_used():
    acts = ((0.1, 0.16, 0.0), (0.0, 0.16, 0.0), (0.0, 0.26, 0.0), (0.0, 0.15, 0.0))
    cfg = replace(CFG, actions=acts, fast_path=False, time_budget_s=0.5)
    assert np.allclose(cfg.action_set(), acts)
    p = plan((0, 0, 0), (0.4, 0.0, 0.0), config=cfg)
    assert check_plan(p, config=cfg) == []


# --------------------------------------------------------------------------------------------------
# Grid maps
# --------------------------------------------------------------------------------------------------


def test_yaml_round_trip(tmp_path):
    rng = np.random.default_rng(3)
    occ = rng.random((37, 52)) < 0.2
    grid = GridMap.from_array(occ, 0.05, (-1.0, 2.5, 0.0))
    grid.save_yaml(tmp_path / "room.yaml")
    assert (tmp_path / "room.pgm").is_file()
    back = GridMap.from_yaml(tmp_path / "room.yaml")
    assert np.array_equal(back.occupancy, occ)
    assert back.resolution == pytest.approx(0.05)
    assert back.origin == pytest.approx((-1.0, 2.5, 0.0))


def test_yaml_image_orientation_and_relative_path(tmp_path, monkeypatch):
    img = np.full((40, 60), 254, np.uint8)  # 40 rows (y) x 60 columns (x)
    img[0:4, 50:54] = 0  # obstacle in the TOP-right corner of the image
    (tmp_path / "maps").mkdir()
    Image.fromarray(img, mode="L").save(tmp_path / "maps" / "corner.pgm")
    (tmp_path / "maps" / "corner.yaml").write_text(
        "image: corner.pgm\nresolution: 0.05\norigin: [-1.0, -1.0, 0.0]\nnegate: 0\n"
        "occupied_thresh: 0.65\nfree_thresh: 0.196\n"
    )
    monkeypatch.chdir(tmp_path)  # the image path must resolve against the YAML's folder
    grid = GridMap.from_yaml("maps/corner.yaml")
    assert grid.shape == (40, 60)
    # Image rows 0..3 are the top of the map: y in [-1 + 36*0.05, -1 + 40*0.05) = [0.8, 1.0).
    assert grid.occupied(-1.0 + 51 * 0.05, 0.9)
    assert not grid.occupied(-1.0 + 51 * 0.05, -0.9)  # the bottom-right corner is free
    assert grid.occupancy[38, 51] and not grid.occupancy[1, 51]
    assert not grid.soles_free(1.65, 0.85, 0.0) and grid.soles_free(0.0, 0.0, 0.0)


def test_yaml_negate_and_unknown(tmp_path):
    img = np.full((10, 10), 205, np.uint8)  # map_server "unknown" grey
    img[:, :5] = 0
    Image.fromarray(img, mode="L").save(tmp_path / "m.png")
    (tmp_path / "m.yaml").write_text("image: m.png\nresolution: 0.1\norigin: [0, 0, 0]\nnegate: 1\n")
    negated = GridMap.from_yaml(tmp_path / "m.yaml")
    assert not negated.occupancy[:, :5].any()  # negate: black means free
    (tmp_path / "m.yaml").write_text("image: m.png\nresolution: 0.1\norigin: [0, 0, 0]\n")
    assert GridMap.from_yaml(tmp_path / "m.yaml").occupancy.all()  # black occupied, grey unknown
    lenient = GridMap.from_yaml(tmp_path / "m.yaml", unknown_is_occupied=False)
    assert lenient.occupancy[:, :5].all() and not lenient.occupancy[:, 5:].any()


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (None, "no such map file"),
        ("resolution: 0.05\norigin: [0, 0, 0]\n", "missing key 'image'"),
        ("image: nothere.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n", "not found"),
        ("image: a.pgm\nresolution: 0.05\norigin: [0, 0, 0.5]\n", "yaw must be 0"),
        ("image: [unclosed\n", "unreadable map YAML"),
    ],
)
def test_yaml_errors(tmp_path, text, message):
    Image.fromarray(np.full((4, 4), 254, np.uint8), mode="L").save(tmp_path / "a.pgm")
    path = tmp_path / "map.yaml"
    if text is not None:
        path.write_text(text)
    with pytest.raises(ValueError, match=message) as info:
        GridMap.from_yaml(path)
    assert str(path) in str(info.value) and "\n" not in str(info.value)


def test_gridmap_validation_and_queries():
    with pytest.raises(ValueError, match="yaw"):
        GridMap.from_array(np.zeros((3, 3), bool), 0.05, (0, 0, 0.1))
    with pytest.raises(ValueError, match="resolution"):
        GridMap.from_array(np.zeros((3, 3), bool), -1.0)
    with pytest.raises(ValueError, match="2D"):
        GridMap.from_array(np.zeros(3, bool), 0.05)
    grid = GridMap.empty(2.0, 1.0, 0.05, (1.0, 1.0, 0.0))
    assert grid.shape == (20, 40) and grid.is_empty
    assert grid.width_m == pytest.approx(2.0) and grid.height_m == pytest.approx(1.0)
    xs = np.array([[2.0, 0.5], [2.0, 2.95]])
    free = grid.soles_free(xs, np.full((2, 2), 1.5), np.zeros((2, 2)))
    assert free.shape == (2, 2)
    assert free.tolist() == [[True, False], [True, False]]  # off the map, and over the edge
    assert grid.occupied(0.0, 0.0) and not grid.occupied(2.0, 1.5)


def test_sole_check_is_conservative_near_obstacles():
    res = 0.05
    occ = np.zeros((40, 40), bool)
    occ[20, 20] = True  # one cell: x, y in [1.0, 1.05)
    grid = GridMap.from_array(occ, res)
    rng = np.random.default_rng(0)
    x = rng.uniform(0.7, 1.35, 3000)
    y = rng.uniform(0.7, 1.35, 3000)
    th = rng.uniform(-np.pi, np.pi, 3000)
    free = grid.soles_free(x, y, th)
    for i in np.flatnonzero(free):
        assert _raw_free(grid, Footstep(x[i], y[i], th[i], "left"))
    assert free.any() and not free.all()


# --------------------------------------------------------------------------------------------------
# Plan files
# --------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("suffix", [".json", ".npz"])
def test_plan_round_trip(tmp_path, suffix):
    p = plan((0, 0, 0), (0.7, -0.3, -0.6))
    path = tmp_path / f"plan{suffix}"
    p.save(path)
    back = load_plan(path)
    assert back.steps == p.steps
    assert back.start == p.start and back.goal == p.goal
    assert back.cost == p.cost and back.expansions == p.expansions and back.epsilon == p.epsilon
    assert back.planning_time_s == pytest.approx(p.planning_time_s)
    assert np.array_equal(back.as_array(), p.as_array())


def _one_line_error(path) -> str:
    with pytest.raises(ValueError) as info:
        load_plan(path)
    msg = str(info.value)
    assert "\n" not in msg and str(path) in msg
    return msg


def test_plan_file_errors(tmp_path):
    p = plan((0, 0, 0), (0.5, 0.0, 0.0))
    assert "no such" in _one_line_error(tmp_path / "missing.json")
    (tmp_path / "junk.json").write_text("{not json")
    assert "corrupt" in _one_line_error(tmp_path / "junk.json")
    (tmp_path / "junk.npz").write_bytes(b"\x00\x01garbage")
    assert "corrupt" in _one_line_error(tmp_path / "junk.npz")
    assert "suffix" in _one_line_error(tmp_path / "plan.txt")
    with pytest.raises(ValueError, match="suffix"):
        p.save(tmp_path / "plan.csv")

    p.save(tmp_path / "ok.json")
    doc = json.loads((tmp_path / "ok.json").read_text())
    del doc["goal"]
    (tmp_path / "nogoal.json").write_text(json.dumps(doc))
    assert "missing key 'goal'" in _one_line_error(tmp_path / "nogoal.json")
    doc = json.loads((tmp_path / "ok.json").read_text())
    doc["steps"] = doc["steps"][:1]
    (tmp_path / "short.json").write_text(json.dumps(doc))
    assert "shape" in _one_line_error(tmp_path / "short.json")

    np.savez(tmp_path / "nocost.npz", steps=p.as_array(), start=np.zeros(3), goal=np.zeros(3))
    assert "missing key 'cost'" in _one_line_error(tmp_path / "nocost.npz")
    arrays = {"start": np.zeros(3), "goal": np.zeros(3), "cost": 1.0, "expansions": 0, "epsilon": 1.0}
    np.savez(tmp_path / "shape.npz", steps=np.zeros((5, 3)), planning_time_s=0.0, **arrays)
    assert "shape" in _one_line_error(tmp_path / "shape.npz")


def test_plan_dataclass_fields():
    p = plan((0, 0, 0), (0.3, 0, 0))
    assert isinstance(p, FootstepPlan) and p.planning_time_s >= 0.0
    with pytest.raises(ValueError, match="side"):
        Footstep(0.0, 0.0, 0.0, "middle")  # type: ignore[arg-type]


# --------------------------------------------------------------------------------------------------
# Goal sampling
# --------------------------------------------------------------------------------------------------


def test_sample_goals():
    g = sample_goals()
    assert g.shape == (800, 3)
    assert (g[:, 0] >= 0.0).all() and (g[:, 0] <= 1.0).all()
    assert (np.abs(g[:, 1]) <= 1.0).all() and (np.abs(g[:, 2]) <= math.pi / 2).all()
    assert np.array_equal(g, sample_goals(seed=0))
    assert not np.array_equal(g, sample_goals(seed=1))
    # The whole box is used, not a corner of it.
    assert g[:, 0].min() < 0.05 and g[:, 0].max() > 0.95 and g[:, 1].min() < -0.9 and g[:, 2].max() > 1.4
    literal = sample_goals(10, low=(0.0, -1.0, -math.pi / 2), high=(0.0, 1.0, math.pi / 2))
    assert (literal[:, 0] == 0.0).all()
    with pytest.raises(ValueError, match="low"):
        sample_goals(3, low=(1, 0, 0), high=(0, 0, 0))
    with pytest.raises(ValueError, match="n"):
        sample_goals(-1)
