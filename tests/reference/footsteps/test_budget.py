"""The time budget of reference.footsteps.plan() holds for any input, however far the goal (issue #14 item 10).

Before the fix, the direct step construction (the fast path) walked the whole way to any goal on the free
plane ten times over, without looking at the clock: 0.14 s per 1,000 m, so a goal 10^6 m away took minutes
and 10^9 m days, whatever ``time_budget_s`` said.
"""

from __future__ import annotations

import math
import signal
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import replace

import numpy as np
import pytest

from reference.footsteps import (
    DEFAULT_CONFIG,
    FootstepPlan,
    GridMap,
    PlanningError,
    PlanningTimeout,
    check_plan,
    plan,
    plan_many,
)
from reference.footsteps.ara import _KEY_OFFSET, _AraStar, _key_range, _pose_range
from reference.footsteps.heuristic import _Heuristic

BUDGET = 0.3
CFG = replace(DEFAULT_CONFIG, time_budget_s=BUDGET)
# A correctness property of the budget, not a speed benchmark: slack for the step running at the deadline.
SLACK = 3.0
# A call still running after this long will not honour its budget: fail it rather than hang the suite.
WATCHDOG_S = 10.0
RANGE = _pose_range(CFG)  # about 20,971 m at the default lattice_xy


@contextmanager
def _watchdog(seconds: float) -> Iterator[None]:
    """Fail the test (SIGALRM interrupts the pure-Python step loops) if the block runs past ``seconds``."""
    if not hasattr(signal, "setitimer") or threading.current_thread() is not threading.main_thread():
        yield
        return

    def fire(signum: int, frame: object) -> None:
        pytest.fail(f"plan() still running after {seconds:g} s with a {BUDGET:g} s budget", pytrace=False)

    previous = signal.signal(signal.SIGALRM, fire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        signal.signal(signal.SIGALRM, previous)


def _timed_plan(start, goal, grid=None, cfg=CFG) -> tuple[float, FootstepPlan | ValueError]:
    """Return the CPU time [s] this thread spent in one plan() call and its plan or its (ValueError) exception.

    The planner stops at a wall-clock deadline, and a thread never gets more CPU than wall time, so its CPU
    time is within the budget (plus the last step) however busy the machine is; the pre-fix planner's
    minutes of work show as minutes of CPU all the same.
    """
    with _watchdog(WATCHDOG_S):
        t = time.thread_time()
        try:
            out: FootstepPlan | ValueError = plan(start, goal, grid, cfg)
        except ValueError as exc:  # PlanningError included
            out = exc
        return time.thread_time() - t, out


def _walled_map() -> GridMap:
    occ = np.zeros((150, 200), bool)  # 4 m x 3 m at 0.02 m, a box in the middle
    occ[45:105, 80:110] = True
    return GridMap.from_array(occ, 0.02)


@pytest.mark.parametrize(
    ("start", "goal", "grid", "cfg"),
    [
        ((0.0, 0.0, 0.0), (1e6, 0.0, 0.0), None, CFG),
        ((0.0, 0.0, 0.0), (1e9, 0.0, 0.0), None, CFG),
        ((0.0, 0.0, 0.0), (-7e5, 7e5, 2.0), None, CFG),
        ((1e6, 0.0, 0.0), (1e6 + 1.0, 0.0, 0.0), None, CFG),  # a short walk, but far from the origin
        ((0.0, 0.0, 0.0), (1e300, -1e300, 0.0), None, CFG),
        # Within the planner's range, but far beyond what the budget can walk (or only just walkable).
        ((0.0, 0.0, 0.0), (2e4, 0.0, 0.0), None, CFG),
        ((-2e4, 0.0, 0.0), (2e4, 0.0, 0.0), None, CFG),
        ((-2e4, -2e4, 0.0), (2e4, 2e4, 1.0), None, CFG),
        ((0.0, 0.0, 0.0), (2e4, 0.0, 0.0), None, replace(CFG, fast_path=False)),
        ((0.5, 1.5, 0.0), (1e6, 1.5, 0.0), GridMap.empty(4.0, 3.0, 0.02), CFG),
        ((0.5, 1.5, 0.0), (1e9, 1.5, 0.0), _walled_map(), CFG),
    ],
    ids=[
        "1e6m",
        "1e9m",
        "1e6m-diagonal",
        "start-1e6m",
        "1e300m",
        "2e4m",
        "4e4m-across-origin",
        "5.7e4m-diagonal",
        "2e4m-ara",
        "1e6m-empty-map",
        "1e9m-obstacle-map",
    ],
)
def test_far_goal_returns_or_raises_within_the_budget(start, goal, grid, cfg):
    elapsed, out = _timed_plan(start, goal, grid, cfg)
    assert elapsed <= SLACK * cfg.time_budget_s, f"{elapsed:.2f} s for a {cfg.time_budget_s:g} s budget: {out}"
    if isinstance(out, FootstepPlan):
        assert check_plan(out, grid, cfg) == []
    else:
        assert "\n" not in str(out)
        assert isinstance(out, PlanningError) or "must be" in str(out) or "outside the planner's range" in str(out)


@pytest.mark.parametrize("goal", [(1e6, 0.0, 0.0), (1e9, 0.0, 0.0), (0.0, -1e6, 0.0), (RANGE + 0.01, 0.0, 0.0)])
def test_goal_beyond_the_planner_range_is_a_one_line_value_error(goal):
    elapsed, out = _timed_plan((0.0, 0.0, 0.0), goal)
    assert isinstance(out, ValueError) and not isinstance(out, PlanningError)
    assert str(out).startswith("goal ") and "outside the planner's range" in str(out) and "\n" not in str(out)
    assert f"{RANGE:.1f} m" in str(out)
    assert elapsed <= SLACK * BUDGET


def test_start_beyond_the_planner_range_names_the_start():
    _, out = _timed_plan((0.0, -(RANGE + 0.01), 0.0), (0.0, -RANGE, 0.0))
    assert isinstance(out, ValueError) and str(out).startswith("start ") and "outside" in str(out)


def test_walk_too_long_for_the_budget_times_out_within_it():
    cfg = replace(CFG, time_budget_s=0.1)
    # 59 km: about 330,000 steps, far more than the direct construction can place in 0.1 s.
    elapsed, out = _timed_plan((-20900.0, -20900.0, 0.0), (20900.0, 20900.0, 0.0), cfg=cfg)
    assert isinstance(out, PlanningTimeout), out
    assert "within the 0.1 s budget (0 expansions" in str(out) and "\n" not in str(out)
    assert elapsed <= SLACK * cfg.time_budget_s


def test_an_expansion_budget_stops_the_search_at_it_and_gives_one_plan():
    cfg = replace(CFG, fast_path=False, time_budget_s=120.0, max_expansions=200)
    first, again = plan((0.0, 0.0, 0.0), (2.0, 0.5, 0.3), None, cfg), plan((0.0, 0.0, 0.0), (2.0, 0.5, 0.3), None, cfg)
    assert 0 < first.expansions <= 200 and (first.steps, first.cost) == (again.steps, again.cost)
    with pytest.raises(PlanningTimeout, match=r"within the 120 s and 5 expansion budget \(5 expansions"):
        plan((0.0, 0.0, 0.0), (2.0, 0.5, 0.3), None, replace(cfg, max_expansions=5))


def test_search_at_the_edge_of_the_range_is_valid():
    cfg = replace(CFG, fast_path=False, time_budget_s=5.0, epsilon_final=CFG.epsilon_initial)  # first solution
    for start, goal in (
        ((RANGE - 1.0, RANGE - 0.5, 0.0), (RANGE, RANGE, 0.0)),
        ((-RANGE + 1.0, -RANGE + 0.5, math.pi), (-RANGE, -RANGE, math.pi)),
    ):
        p = plan(start, goal, None, cfg)
        assert p.expansions > 0 and check_plan(p, None, cfg) == []


def test_lattice_keys_are_unique_across_the_key_range():
    # Successors of every expanded state lie within _key_range: their keys must decode to their own cells.
    search = _AraStar((0.0, 0.0, 0.0), (1.0, 0.0, 0.0), None, CFG, _Heuristic((1.0, 0.0, 0.0), CFG, None))
    lim = _key_range(CFG)
    assert search.expand_limit < lim and RANGE + CFG.hip_offset <= search.expand_limit
    keys = set()
    for x in (-lim, -lim + CFG.lattice_xy, 0.0, lim - CFG.lattice_xy, lim):
        for y in (-lim, -lim + CFG.lattice_xy, 0.0, lim - CFG.lattice_xy, lim):
            for sign in (1, -1):
                k = search._key(x, y, 3.0, sign)
                assert k < 1 << 63  # fits the int64 keys of the vectorised expansion
                assert (k >> 40) - _KEY_OFFSET == math.floor(x / CFG.lattice_xy + 0.5)
                assert ((k >> 19) & ((1 << 21) - 1)) - _KEY_OFFSET == math.floor(y / CFG.lattice_xy + 0.5)
                keys.add(k)
    assert len(keys) == 5 * 5 * 2


BAD_POSES = [
    (0.0, math.nan, 0.0),
    (math.inf, 0.0, 0.0),
    (0.0, 0.0, -math.inf),
    (1.0, 2.0),
    (1.0, 2.0, 3.0, 4.0),
    np.zeros((2, 3)),
    "abc",
    None,
    {"x": 1.0},
    [1.0, [2.0, 3.0]],
    ("1", "2", "3"),
    (1j, 0.0, 0.0),
    (True, False, True),
    object(),
]


@pytest.mark.parametrize("bad", BAD_POSES, ids=[f"bad{i}" for i in range(len(BAD_POSES))])
@pytest.mark.parametrize("name", ["start", "goal"])
def test_malformed_pose_is_a_one_line_value_error_naming_it(name, bad):
    args = {"start": (0.0, 0.0, 0.0), "goal": (1.0, 0.0, 0.0), name: bad}
    with pytest.raises(ValueError) as info:
        plan(args["start"], args["goal"])
    msg = str(info.value)
    assert not isinstance(info.value, PlanningError)
    assert msg.startswith(f"{name} must be a finite (x, y, theta) pose") and "\n" not in msg


def test_plan_many_names_the_malformed_or_out_of_range_goal():
    with pytest.raises(ValueError, match=r"^goal 1 \(nan, .*goal must be a finite") as info:
        plan_many(np.array([[1.0, 0.0, 0.0], [np.nan, 0.0, 0.0]]))
    assert "\n" not in str(info.value)
    with pytest.raises(ValueError, match=r"^goal 1 .*outside the planner's range"):
        plan_many(np.array([[1.0, 0.0, 0.0], [1e7, 0.0, 0.0]]))
