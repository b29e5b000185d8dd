"""The capturability bound: its closed forms against hand-computed values, its geometry, its CLI, bad input."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import pytest

from biped.apps.cli import main
from biped.core.robots import get_robot
from biped.eval.capturability import (
    CaptureModel,
    capture_model,
    captured,
    flywheel_gain,
    gait_icp,
    largest_push,
    lipm_omega,
    push_table,
    uncapturable_share,
)

#: omega = 4 1/s exactly: z_c = g / 16.
Z_OMEGA_4 = 9.81 / 16.0


def _model(**changes: object) -> CaptureModel:
    base = CaptureModel(mass=30.0, com_height=Z_OMEGA_4, step_time=0.3, double_support=0.0, sole_half=(0.1, 0.05),
                        step_reach=0.0, width=(0.12, 0.16, 0.16), flywheel=(0.0, 0.0))
    return dataclasses.replace(base, **changes)


def test_omega_is_the_lipm_rate():
    assert lipm_omega(Z_OMEGA_4) == pytest.approx(4.0)
    assert _model().omega == pytest.approx(4.0)


def test_the_flywheel_gain_by_hand():
    # tau 50 N m, I 0.5 kg m^2, 0.2 rad: T1 = sqrt(0.2 * 0.5 / 50) = 0.044721 s; delta = 50 / (30 * 9.81) =
    # 0.169895 m; (1 - exp(-4 * 0.044721))^2 = (1 - 0.836201)^2 = 0.163799^2 = 0.026830
    assert flywheel_gain(50.0, 0.5, 0.2, 30.0, 4.0) == pytest.approx(0.169895 * 0.026830, rel=1e-4)
    assert flywheel_gain(0.0, 0.5, 0.2, 30.0, 4.0) == 0.0


def test_the_in_place_gait_is_a_period_two_orbit():
    model = _model()
    # the ICP ends a step as far from the next sole as it started it from its own: xi(T) - d = -xi(0)
    for other in (0.16, -0.16):
        start, end = gait_icp(model, other, 0.0), gait_icp(model, other, model.step_time)
        assert end - other == pytest.approx(-start)
        assert start == pytest.approx(other / (math.exp(4.0 * 0.3) + 1.0))
    assert gait_icp(model, 0.0, 0.1) == 0.0


def test_the_sole_alone_holds_what_its_closed_form_says():
    # no reach: the steps land where the sole is, so only the sole holds the push. After tau the ICP is
    # r + (c - r) e^(w tau) - c <= r  <=>  F <= m w^2 r e^(w tau) / (e^(w tau) - 1) = 30*16*0.1*1.49182/0.49182
    model = _model()
    assert largest_push(model, "front", 0.1, 0.0, tol=0.01) == pytest.approx(145.60, abs=0.02)


def test_one_step_out_holds_what_its_closed_form_says():
    # toward the swing foot, no double support, every step W = 0.3 (the inner foot's steps undo the outer's,
    # so only the first counts): the ICP starts at W / (e^(wT) + 1), the CoP on the sole's edge r; the swing
    # foot lands W out at T. Captured iff xi(T) <= W + r, i.e.
    # (xi0 - r + c) e^(wT) - c e^(w(T - tau)) <= W   (c = F / (m w^2))
    model = _model(width=(0.30, 0.30, 0.30))
    r, big, small = 0.05, math.exp(4.0 * 0.3), math.exp(4.0 * 0.2)
    xi0 = 0.30 / (big + 1.0)
    c = (0.30 - (xi0 - r) * big) / (big - small)
    assert largest_push(model, "swing_side", 0.1, 0.0, tol=0.01) == pytest.approx(c * 30.0 * 16.0, abs=0.02)


def test_toward_the_stance_foot_is_harder_than_toward_the_swing_foot():
    robot = get_robot("mou_biped")
    table = push_table(capture_model(robot, robot.gait), 0.1, phases=6)
    for side, stance in zip(table["swing_side"], table["stance_side"], strict=True):
        assert stance < side
    stance = table["stance_side"]
    assert all(b > a for a, b in zip(stance, stance[1:], strict=False))  # later: the ICP has swung in


def test_the_geometry_of_the_built_in_robot():
    robot = get_robot("mou_biped")
    model = capture_model(robot, robot.gait)
    assert model.mass == pytest.approx(30.0) and model.com_height == pytest.approx(robot.dims.stand_com_height)
    assert (model.step_time, model.double_support) == pytest.approx((0.3, 0.06))  # 15 and 3 steps of 0.02 s
    assert model.sole_half == pytest.approx((0.11, 0.055))
    w_min, w_stand, w_max = model.width
    assert w_stand == pytest.approx(0.16) and w_min == pytest.approx(0.11 + 0.01)  # the sole and the clearance
    # both hip rolls out by 10 deg: each sole swings sideways by about (roll axis height) * sin(10 deg)
    assert 0.16 + 2 * 0.5 * math.sin(math.radians(10)) < w_max < 0.16 + 2 * 0.75 * math.sin(math.radians(10))
    leg, stand_knee = robot.dims.leg_length, 0.7  # the straight leg's reach at the bent stand's hip height
    assert model.step_reach == pytest.approx(2 * leg * math.sin(stand_knee / 2), rel=0.05)
    assert 0.0 < model.flywheel[1] < model.flywheel[0] < 0.05


def test_a_bigger_push_is_never_easier():
    model = dataclasses.replace(_model(width=(0.12, 0.16, 0.30)), double_support=0.06)
    for case in ("front", "swing_side", "stance_side"):
        results = [captured(model, case, f, 0.1, 0.09) for f in range(0, 600, 10)]
        assert results[0] and results == sorted(results, reverse=True)


def test_the_uncapturable_share():
    model = _model(width=(0.12, 0.16, 0.30), step_reach=0.4)
    assert uncapturable_share(model, 0.0, 0.1) == 0.0
    assert uncapturable_share(model, 5000.0, 0.1) == 1.0
    shares = [uncapturable_share(model, f, 0.1, directions=8, phases=3) for f in (100.0, 200.0, 300.0)]
    assert shares == sorted(shares)


@pytest.mark.parametrize("args", [("sideways", 10.0, 0.1, 0.0), ("front", float("nan"), 0.1, 0.0),
                                  ("front", 10.0, 0.0, 0.0), ("front", 10.0, 0.1, 0.3), ("front", -1.0, 0.1, 0.0)])
def test_bad_pushes_are_refused(args):
    with pytest.raises(ValueError):
        captured(_model(), *args)


@pytest.mark.parametrize("changes", [{"mass": 0.0}, {"com_height": float("nan")}, {"width": (0.2, 0.16, 0.3)},
                                     {"double_support": 0.3}, {"step_reach": -0.1}])
def test_bad_models_are_refused(changes):
    with pytest.raises(ValueError, match="CaptureModel"):
        _model(**changes)


def test_the_cli_prints_the_bound(capsys):
    assert main(["model", "--capture", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["robot"] == "mou_biped" and out["pushes_per_episode"] == 11
    assert out["stress_forces_n"] == [100.0, 150.0, 200.0]
    assert len(out["largest_push_n"]["stance_side"]) == len(out["largest_push_n"]["phase_s"]) == 10
    assert all(0.0 <= v <= 1.0 for v in out["uncapturable_share"].values())
    assert main(["model", "--capture", "--robot", "kid_biped", "--step-time", "0.2"]) == 0
    assert "a touchdown every 0.20 s" in capsys.readouterr().out
    with pytest.raises(SystemExit):
        main(["model", "--capture", "--step-time", "0"])
    assert main(["model", "--step-time", "0.2"]) == 2  # an option of --capture only: one line
    assert "--step-time is an option of --capture" in capsys.readouterr().err


@pytest.mark.parametrize("name", ["mou_biped", "kid_biped"])
def test_the_committed_tables_are_what_the_code_gives(name, capsys):
    # docs/analysis.md cites these files: a change to the bound or the robot must regenerate them
    # (biped model --capture --robot NAME --json > docs/data/capturability/NAME.json)
    committed = json.loads((Path(__file__).parents[2] / "docs/data/capturability" / f"{name}.json").read_text())
    assert main(["model", "--capture", "--robot", name, "--json"]) == 0
    assert json.loads(capsys.readouterr().out) == committed
