"""The walking envelope: constant-command footsteps by hand, the search on a known feasible set, a real probe."""

import json
import math

import numpy as np
import pytest

from biped.core.robots import BUILTIN_ROBOT, get_robot
from reference.envelope import EnvelopeConfig, Probe, _corner_factors, _largest, command_footsteps, measure_envelope
from reference.footsteps import planner_config

PLANNER = planner_config(BUILTIN_ROBOT)  # foot separation 0.16 m, soles 0.11 m wide, 0.01 m apart at least


def _poses(steps):
    return [(s.side, round(s.x, 9), round(s.y, 9), round(s.theta, 9)) for s in steps]


def test_a_straight_walk_steps_half_a_stride_per_step_and_squares_up():
    # 0.5 m/s, steps of 0.3 s: the midpoint advances 0.15 m a step; the left foot first, the left foot last
    steps = command_footsteps((0.5, 0.0, 0.0), 1, PLANNER, 0.3)
    assert _poses(steps) == [("left", 0.0, 0.08, 0.0), ("right", 0.0, -0.08, 0.0), ("left", 0.15, 0.08, 0.0),
                             ("right", 0.3, -0.08, 0.0), ("left", 0.3, 0.08, 0.0)]


def test_a_sideways_walk_widens_its_stance_and_leads_with_the_foot_toward_the_motion():
    # 0.2 m/s right: the inner step would be 0.16 - 0.06 = 0.10 m < 0.12 m, so the stance widens to 0.18 m
    steps = command_footsteps((0.0, -0.2, 0.0), 1, PLANNER, 0.3)
    assert steps[0].side == "right" and steps[0].y == pytest.approx(-0.08)  # the stand: the planner's 0.16 m
    assert steps[2].side == "right" and steps[2].y == pytest.approx(-0.06 - 0.09)
    assert steps[3].side == "left" and steps[3].y == pytest.approx(-0.12 + 0.09)
    inner = steps[2].y - steps[3].y  # the soles' centres after the left foot follows
    assert abs(inner) == pytest.approx(0.12)


def test_a_curved_walk_follows_the_commands_arc():
    vx, vy, wz, period = 0.3, 0.1, 0.6, 0.3
    steps = command_footsteps((vx, vy, wz), 2, PLANNER, period)
    # the midpoint of the last two feet is the arc's end, integrated by small steps here
    t_end = 4 * period
    dt = 1e-5
    ts = np.arange(0.0, t_end, dt) + dt / 2
    x = np.sum(vx * np.cos(wz * ts) - vy * np.sin(wz * ts)) * dt
    y = np.sum(vx * np.sin(wz * ts) + vy * np.cos(wz * ts)) * dt
    last, squared = steps[-2], steps[-1]
    assert ((last.x + squared.x) / 2, (last.y + squared.y) / 2) == pytest.approx((x, y), abs=1e-6)
    assert last.theta == squared.theta == pytest.approx(wz * t_end)
    assert math.hypot(last.x - squared.x, last.y - squared.y) == pytest.approx(0.16)
    assert [s.side for s in steps] == ["left", "right", "left", "right", "left", "right", "left"]


def _fake(limit):
    """A probe feasible up to ``limit`` (a speed, or a (vx, vy, wz) test)."""

    def probe(command):
        command = np.atleast_1d(np.asarray(command, dtype=float))
        ok = limit(command) if callable(limit) else bool(command[0] <= limit)
        return Probe(tuple(command.tolist()), ok, () if ok else ("too fast",), (0.0,) * 3, {})

    return probe


def test_the_search_stops_at_the_first_infeasible_grid_speed_and_bisects_to_the_edge():
    speed, probes = _largest(lambda s: _fake(0.37)(s), 0.05, 1.0, 4)
    # grid 0.05 .. 0.40 (fails), then 0.375 (no), 0.3625, 0.36875, 0.371875 (no): 0.36875
    assert speed == pytest.approx(0.36875) and len(probes) == 8 + 4
    # a hole in the feasible set ends the envelope there, though faster speeds pass again
    holed = _fake(lambda c: not 0.2 < c[0] < 0.3)
    assert _largest(lambda s: holed(s), 0.05, 1.0, 0)[0] == pytest.approx(0.2)
    assert _largest(lambda s: _fake(5.0)(s), 0.25, 1.0, 3)[0] == pytest.approx(1.0)  # the largest probed


def test_the_box_gives_up_on_the_axis_nearest_its_own_limit_until_every_corner_walks():
    # corners feasible iff |vy| + 0.1 |vx| <= 0.2: vy is at its own limit (0.2 of 0.2), vx at half of 1.0
    probe = _fake(lambda c: abs(c[1]) + 0.1 * abs(c[0]) <= 0.2 + 1e-12)
    low, high = np.array([-0.5, -0.2, -0.5]), np.array([0.5, 0.2, 0.5])
    factors, probes = _corner_factors(probe, low, high, np.array([1.0, 0.2, 1.5]), 0.05)
    assert factors[0] == 1.0 and factors[2] == 1.0 and factors[1] == pytest.approx(0.95**6)
    assert 0.2 * factors[1] + 0.05 <= 0.2 < 0.2 * factors[1] / 0.95 + 0.05 and probes[-1].feasible
    with pytest.raises(ValueError, match="no command box with feasible corners"):
        _corner_factors(_fake(lambda c: False), low, high, np.ones(3), 0.5)


def test_a_coarse_envelope_of_the_kid_robot_is_measured_from_real_walks():
    config = EnvelopeConfig(cycles=3, linear_step=0.3, linear_max=0.6, turn_step=0.5, turn_max=0.5, bisections=0)
    wanted = ((-0.35, -0.35, -0.5), (0.35, 0.35, 0.5))
    result = measure_envelope(get_robot("kid_biped"), wanted, config)
    assert result["in_place"]["feasible"] and result["in_place"]["walked"] == pytest.approx([0, 0, 0], abs=1e-3)
    # the kid's speed scale is 0.707: linear probes at 0.212 m/s, 0.424 m/s
    forward = result["probes"]["forward"]
    assert forward[0]["command"] == pytest.approx([0.3 * 0.7071, 0, 0], rel=1e-3) and forward[0]["feasible"]
    assert forward[0]["walked"][0] == pytest.approx(forward[0]["command"][0], rel=0.05)
    assert result["axes"]["turn_left"] == pytest.approx(0.5)
    box = result["box"]
    for lo, hi, w_lo, w_hi in zip(box["low"], box["high"], *wanted, strict=True):
        assert w_lo <= lo <= 0.0 <= hi <= w_hi
    assert all(p["feasible"] for p in result["probes"]["corners"][-8:])


@pytest.mark.parametrize("bad, words", [
    ({"cycles": 0}, "cycles must be an integer >= 1"), ({"linear_step": -0.1}, "linear_step must be a finite"),
    ({"turn_max": float("inf")}, "turn_max must be a finite"), ({"shrink": 1.0}, "shrink must lie strictly"),
    ({"min_zmp_inside": 1.5}, "min_zmp_inside must lie in"), ({"bisections": True}, "bisections must be an integer"),
])
def test_bad_settings_are_one_line(bad, words):
    with pytest.raises(ValueError, match=words):
        EnvelopeConfig(**bad)


def test_a_wanted_box_without_the_stand_is_refused_before_any_walk():
    with pytest.raises(ValueError, match="low <= 0 <= high"):
        measure_envelope(get_robot("kid_biped"), ((0.1, -0.1, -0.1), (0.5, 0.1, 0.1)))
    with pytest.raises(ValueError, match="low <= 0 <= high"):
        measure_envelope(get_robot("kid_biped"), ((0.0, 0.0), (0.1, 0.1)))


def test_the_cli_writes_the_envelope_and_prints_each_direction(tmp_path, capsys, monkeypatch):
    import functools

    import reference.envelope
    from biped.apps.cli import main

    coarse = functools.partial(EnvelopeConfig, cycles=2, linear_step=0.4, linear_max=0.4, turn_step=0.5,
                               turn_max=0.5, bisections=0)
    monkeypatch.setattr(reference.envelope, "EnvelopeConfig", coarse)
    assert main(["reference", "--envelope", "--robot", "kid_biped", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "robot kid_biped: the largest constant command" in out and "turn_left  0.500 rad/s" in out
    assert "command box (vx [m/s], vy [m/s], ωz [rad/s])" in out and str(tmp_path / "envelope.json") in out
    saved = json.loads((tmp_path / "envelope.json").read_text())
    assert saved["robot"] == "kid_biped" and saved["config"]["linear_step"] == 0.4
    assert set(saved["axes"]) == {"forward", "backward", "left", "right", "turn_left", "turn_right"}
