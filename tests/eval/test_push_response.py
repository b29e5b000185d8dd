import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from biped.core.constants import MODELS_DIR
from biped.core.robots import BUILTIN_ROBOT, get_robot
from biped.eval.capturability import capture_model, largest_push
from biped.eval.push_response import (
    DIRECTIONS,
    SUPPORTS,
    push_response,
    push_sides,
    push_starts,
    sideways_support,
    within_bound,
)
from biped.eval.trace import Trace

DT = 0.02


def _trace(push_force, yaw=0.0, fall_times=(), record=True, contact=None, gait_time=None):
    T = len(push_force)
    qpos = np.zeros((T, 17))
    qpos[:, 3:7] = Rotation.from_euler("z", yaw).as_quat(scalar_first=True)
    return Trace(name="hand", kind="policy", dt=DT, qpos=qpos, qvel=np.zeros((T, 16)), command=np.zeros((T, 3)),
                 gait_time=np.zeros(T) if gait_time is None else np.asarray(gait_time, dtype=float),
                 contact=np.ones((T, 2), dtype=bool) if contact is None else np.asarray(contact, dtype=bool),
                 segment=np.zeros(T, dtype=np.int64),
                 fall_times=list(fall_times), push_force=np.asarray(push_force, dtype=float) if record else None,
                 robot=get_robot(BUILTIN_ROBOT))


def _pushes(forces, every=150, length=5):
    """A force history with each of ``forces`` acting ``length`` steps, one every ``every`` steps from step 10."""
    f = np.zeros((10 + every * len(forces), 3))
    for k, force in enumerate(forces):
        f[10 + every * k : 10 + every * k + length] = force
    return f


def test_a_push_starts_where_a_force_begins_to_act():
    f = np.zeros((6, 3))
    f[[1, 2, 4]] = [1.0, 0.0, 0.0]
    np.testing.assert_array_equal(push_starts(f), [1, 4])


def test_directions_are_told_in_the_heading_frame():
    # facing world +y: a world +x push comes from its left and pushes it to its right; -x to its left
    trace = _trace(_pushes([[100, 0, 0], [-100, 0, 0], [0, 100, 0], [0, -100, 0], [70, 80, 0]]), yaw=math.pi / 2)
    direction, fell, support = push_sides(trace)
    assert [DIRECTIONS[d] for d in direction] == ["right", "left", "front", "back", "front"]
    assert not fell.any()
    assert [SUPPORTS[k] if k >= 0 else None for k in support] == ["double", "double", None, None, None]
    on_edges = _trace(_pushes([[1, 1, 0], [-1, 1, 0], [-1, -1, 0], [1, -1, 0]]))  # 45°, 135°, -135°, -45°
    assert [DIRECTIONS[d] for d in push_sides(on_edges)[0]] == ["left", "back", "right", "front"]


def test_a_fall_within_the_window_is_the_pushs():
    starts = 10 + 150 * np.arange(3)  # the pushes start at 0.2, 3.2 and 6.2 s
    trace = _trace(_pushes([[0, 100, 0]] * 3), fall_times=[starts[0] * DT + 1.0, starts[1] * DT + 2.5])
    _, fell, _ = push_sides(trace)
    np.testing.assert_array_equal(fell, [True, False, False])
    close = np.zeros((200, 3))
    close[[10, 60]] = [0.0, 100.0, 0.0]  # two pushes 1 s apart, a fall 0.5 s after the second: the second's
    _, fell, _ = push_sides(_trace(close, fall_times=[60 * DT + 0.5]))
    np.testing.assert_array_equal(fell, [False, True])


def test_left_against_right_by_fishers_exact_test():
    # three pushes to the left, all followed by a fall; three to the right, none: p = 2 / C(6, 3) = 0.1
    left = _trace(_pushes([[0, 150, 0]] * 3), fall_times=[(10 + 150 * k) * DT + 0.5 for k in range(3)])
    right = _trace(_pushes([[0, -150, 0]] * 3))
    response = push_response([left, right])
    assert response["left"] == {"pushes": 3, "followed_by_fall": 3}
    assert response["right"] == {"pushes": 3, "followed_by_fall": 0}
    assert response["front"]["pushes"] == response["back"]["pushes"] == 0
    assert response["left_right_p"] == pytest.approx(0.1)
    assert math.isnan(push_response([left])["left_right_p"])  # no push to the right: no test
    assert push_response([_trace(np.zeros((5, 3)), record=False)]) is None
    with pytest.raises(ValueError, match="no push forces"):
        push_sides(_trace(np.zeros((5, 3)), record=False))


def test_a_sideways_push_is_told_by_the_support_before_it():
    left, right, front = (DIRECTIONS.index(d) for d in ("left", "right", "front"))
    direction = np.array([left, left, right, right, left, right, front])
    # left foot up (right stance), left foot down (left stance), both, neither; by hand
    contact = np.array([[0, 1], [1, 0], [0, 1], [1, 0], [1, 1], [0, 0], [0, 1]], dtype=bool)
    got = [SUPPORTS[k] if k >= 0 else None for k in sideways_support(direction, contact)]
    assert got == ["swing_side", "stance_side", "stance_side", "swing_side", "double", "flight", None]


def test_falls_by_support_and_swing_against_stance():
    # a push to the left every 150 steps from step 10; the left foot in the air before the first three,
    # on the ground (right foot up) before the last three; every stance-side push followed by a fall
    f = _pushes([[0, 150, 0]] * 6)
    contact = np.ones((len(f), 2), dtype=bool)
    starts = 10 + 150 * np.arange(6)
    contact[starts[:3] - 1] = [False, True]
    contact[starts[3:] - 1] = [True, False]
    trace = _trace(f, contact=contact, fall_times=[s * DT + 0.5 for s in starts[3:]])
    sideways = push_response([trace])["sideways"]
    assert sideways["swing_side"] == {"pushes": 3, "followed_by_fall": 0}
    assert sideways["stance_side"] == {"pushes": 3, "followed_by_fall": 3}
    assert sideways["double"] == sideways["flight"] == {"pushes": 0, "followed_by_fall": 0}
    assert sideways["swing_stance_p"] == pytest.approx(0.1)  # 2 / C(6, 3), as left against right above
    forward = push_response([_trace(_pushes([[150, 0, 0]] * 2))])["sideways"]
    assert sum(forward[s]["pushes"] for s in SUPPORTS) == 0 and math.isnan(forward["swing_stance_p"])


def test_each_push_is_judged_by_the_bound_on_the_gaits_clock():
    # two pushes 150 steps apart (samples 10 and 160), the clock at the start of its first half before the
    # first (the left foot carries) and of its second half before the second (the right carries); both at
    # 0 s since the clock's touchdown, 0.1 s long (5 samples)
    robot = get_robot(BUILTIN_ROBOT)
    model = capture_model(robot, robot.gait)
    stance, swing, front = (largest_push(model, case, 0.1, 0.0) for case in ("stance_side", "swing_side", "front"))
    clock = np.zeros(10 + 150 * 2)
    clock[159] = robot.gait.half_steps
    between = (stance + swing) / 2  # beyond the bound toward the stance foot, within it toward the swing foot

    def judged(force, yaw=0.0):
        return within_bound(_trace(_pushes([force] * 2), yaw=yaw, gait_time=clock), model).tolist()

    assert judged([0, between, 0]) == [False, True]  # to the left: toward the left foot, then toward the swing foot
    assert judged([0, -between, 0]) == [True, False]
    assert judged([0, stance - 5, 0]) == [True, True]
    assert judged([between, 0, 0], yaw=math.pi / 2) == [True, False]  # world +x is the heading's right
    assert judged([front - 5, 0, 0]) == [True, True] and judged([front + 5, 0, 0]) == [False, False]
    fell = _trace(_pushes([[0, between, 0]] * 2), gait_time=clock, fall_times=[10 * DT + 0.5])
    bound = push_response([fell])["bound"]
    assert bound["beyond"] == {"pushes": 1, "followed_by_fall": 1}
    assert bound["within"] == {"pushes": 1, "followed_by_fall": 0}


def test_a_stress_rollout_counts_every_push_it_received():
    from biped.eval.evaluate import evaluate_policy
    from biped.eval.stress import stress_conditions

    metrics, analyses, _ = evaluate_policy(MODELS_DIR / "policies" / "omni-v2", "omni", episodes=2, steps=460,
                                           conditions=stress_conditions()["push_100"].task)
    response = metrics["push_response"]
    assert metrics["pushes"] >= 2  # one per 3 s window after the first, per robot
    assert sum(response[d]["pushes"] for d in DIRECTIONS) == metrics["pushes"]
    assert all(len(push_starts(a.trace.push_force)) == a.trace.pushes for a in analyses)
    assert sum(response[d]["followed_by_fall"] for d in DIRECTIONS) <= metrics["falls"]
    sideways = sum(response["sideways"][s]["pushes"] for s in SUPPORTS)
    assert sideways == response["left"]["pushes"] + response["right"]["pushes"]
    assert response["bound"]["within"]["pushes"] + response["bound"]["beyond"]["pushes"] == metrics["pushes"]
