"""Gains that stand: the inverted-pendulum stiffness against MuJoCo's stand, by hand and on both sides of it."""

import json

import pytest

from biped.apps.cli import main
from biped.core.constants import GRAVITY
from biped.core.robot_config import RobotConfigError
from biped.core.robots import get_robot
from biped.model.from_urdf import build_scene, stand_test
from biped.model.stand_gains import SUGGESTED_MARGIN, copy_with_gains, stand_stiffness


def _kid_with_ankle_kp(tmp_path, kp):
    """A copy of the kid robot whose ankle pitch kp is ``kp`` (its own name, so its own cache)."""
    return copy_with_gains(get_robot("kid_biped"), tmp_path / f"kid{kp:.3f}".replace(".", "_"), {"ankle_pitch": kp})


def test_the_needed_stiffness_is_the_pendulum_of_the_mass_above():
    kid = get_robot("kid_biped")
    rows = {r.role: r for r in stand_stiffness(kid)}
    assert set(rows) == {"hip_roll", "hip_pitch", "ankle_pitch", "ankle_roll"}  # no yaw, no knee
    for r in rows.values():
        assert r.needed_kp == pytest.approx(r.mass_above * GRAVITY * r.height / 2)
        assert r.margin == pytest.approx(r.kp / r.needed_kp) and r.suggested_kp == pytest.approx(
            SUGGESTED_MARGIN * r.needed_kp)
    # the ankles carry all but the feet; the hips all but the legs, over a shorter lever
    assert rows["ankle_pitch"].mass_above > rows["hip_pitch"].mass_above
    assert 0.8 * kid.facts.total_mass < rows["ankle_pitch"].mass_above < kid.facts.total_mass  # feet: 0.8 of 7.05 kg
    assert rows["ankle_pitch"].height == pytest.approx(kid.dims.stand_com_height, abs=0.03)


def test_mujoco_stands_above_the_margin_and_falls_below_it(tmp_path):
    needed = {r.role: r.needed_kp for r in stand_stiffness(get_robot("kid_biped"))}["ankle_pitch"]
    strong = _kid_with_ankle_kp(tmp_path, round(1.3 * needed, 3))
    assert stand_test(strong, build_scene(strong), 3.0)["tilt_rad"] < 0.1
    weak = _kid_with_ankle_kp(tmp_path, round(0.8 * needed, 3))
    with pytest.raises(RobotConfigError, match="it sagged most at") as err:
        stand_test(weak, build_scene(weak), 5.0)
    message = str(err.value)
    assert "ankle_pitch kp" in message and "holds 0.80x the tilt" in message and "\n" not in message
    assert f"try {SUGGESTED_MARGIN * needed:.3g}" in message


def test_biped_model_reports_each_tilting_joints_margin(capsys):
    assert main(["model", "--robot", "kid_biped", "--seconds", "0.2", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)["stand_stiffness"]
    assert [r["role"] for r in rows] == ["hip_roll", "hip_pitch", "ankle_pitch", "ankle_roll"]
    assert all(r["margin"] > 1.0 for r in rows)  # the shipped kid stands
    assert main(["model", "--robot", "kid_biped", "--seconds", "0.2"]) == 0
    assert "stand margin (2 kp over m g h" in capsys.readouterr().out


def test_the_measured_stand_scale_is_where_mujoco_stops_falling():
    from biped.model.from_urdf import _fall_time, stand_scale, stand_state

    kid = get_robot("kid_biped")
    model = build_scene(kid)
    scale = stand_scale(kid, model)
    assert 0.2 < scale < 1.0  # the shipped kid stands, with a margin
    qpos, ctrl = stand_state(kid, model)
    assert _fall_time(model, qpos, ctrl, 3.0, scale)[0] is None
    assert _fall_time(model, qpos, ctrl, 3.0, 0.95 * scale)[0] is not None  # the bisection's bracket: 1/256 wide
    assert model.actuator_gainprm[0, 0] == kid.spec.joints[0].kp  # scaled on a copy
    assert stand_scale(kid, model) == scale  # deterministic


def test_biped_model_reports_the_measured_stand_scale(capsys):
    assert main(["model", "--robot", "kid_biped", "--seconds", "0.2", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert 0.2 < out["stand_scale"] < 1.0
