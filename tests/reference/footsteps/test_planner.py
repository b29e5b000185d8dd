"""Tests of reference.footsteps.plan on the empty plane and round obstacles: optimality, step limits, failures."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from reference.footsteps import (
    Footstep,
    GoalInCollision,
    GridMap,
    PlanningError,
    PlanningTimeout,
    Unreachable,
    check_plan,
    plan,
    plan_cost,
    plan_many,
    sample_goals,
)
from tests.reference.footsteps.geometry import (
    CFG,
    QUICK,
    fill_box,
    in_stance_frame,
    inside,
    lower_bound,
    raw_free,
    sole_points,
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
    lb = lower_bound((0, 0, 0), (3, 0, 0))
    assert lb <= p.cost
    # The bound credits steps with the diagonal 0.253 m midpoint shift instead of 0.18 m, so even the ideal
    # straight walk sits ~15 % above it; 1.2 leaves room for nothing worse than one extra step.
    assert p.cost <= 1.2 * lb
    assert 1.0 <= p.epsilon <= 1.2
    assert p.steps[-1].x == pytest.approx(3.0) and p.steps[-2].x == pytest.approx(3.0)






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
        dx, dy, dth = in_stance_frame(prev, cur)
        assert -0.12 - 1e-9 <= dx <= 0.18 + 1e-9
        assert 0.13 - 1e-9 <= dy <= 0.30 + 1e-9
        assert abs(dth) <= 0.35 + 1e-9
        # No overlap, with the 1 cm clearance: grow one sole by 1 cm and sample the other densely.
        assert not inside(sole_points(cur, length, width), prev, length + 0.02, width + 0.02).any()
        assert not inside(sole_points(prev, length, width), cur, length + 0.02, width + 0.02).any()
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
        assert p.cost >= lower_bound((0, 0, 0), g) - 1e-9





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
    assert p.cost >= lower_bound((0, 0, 0), goal) - 1e-9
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
    fill_box(occ, res, 1.6, 2.2, 0.9, 2.1)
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
    assert all(raw_free(box_map, s) for s in p.steps)
    beside = [s for s in p.steps if 1.5 < s.x < 2.3]
    assert beside and all(abs(s.y - 1.5) > 0.6 for s in beside)  # passes beside the box, not over it
    # Still a reasonable walk: the detour round a 1.2 m box costs little more than the straight bound.
    assert p.cost <= 1.6 * lower_bound(start, goal)


def test_wall_with_gap_goes_through_the_gap():
    res = 0.02
    occ = np.zeros((150, 200), bool)
    fill_box(occ, res, 1.9, 2.1, 0.0, 1.2)
    fill_box(occ, res, 1.9, 2.1, 1.8, 3.0)
    grid = GridMap.from_array(occ, res)
    p = plan((0.5, 0.5, 0.0), (3.5, 2.5, 0.0), grid, QUICK)
    assert check_plan(p, grid, QUICK) == []
    assert all(raw_free(grid, s) for s in p.steps)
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
    fill_box(occ, res, 2.2, 4.0, 0.2, 2.8)  # a 0.7 m thick walled room around the goal
    occ[round(0.9 / res) : round(2.1 / res), round(2.9 / res) : round(3.3 / res)] = False
    return GridMap.from_array(occ, res)


ENCLOSED_START, ENCLOSED_GOAL = (0.5, 1.5, 0.0), (3.1, 1.5, math.pi / 2)


def test_goal_enclosed_by_walls_is_unreachable(walled_room):
    # Proven from map connectivity (before any search), not by burning the budget.
    with pytest.raises(Unreachable, match="unreachable .*map connectivity") as info:
        plan(ENCLOSED_START, ENCLOSED_GOAL, walled_room)
    assert "\n" not in str(info.value)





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
