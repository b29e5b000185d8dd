"""The stress conditions: names, valid task configs, a tiny paired run, and the CLI's outputs and errors."""

import json
import math

import pytest

from biped.apps.cli import main
from biped.core.constants import MODELS_DIR
from biped.eval.push_response import SUPPORTS
from biped.eval.rollout import evaluation_config
from biped.eval.stress import (
    PUSH_INTERVAL_STEPS,
    Condition,
    resolve_conditions,
    run_stress,
    sized_condition,
    stress_conditions,
)
from biped.viz.stress import write_stress_report

V1 = MODELS_DIR / "policies" / "omni-v1"


def test_every_condition_is_a_valid_task_config_and_nominal_comes_first():
    conditions = stress_conditions()
    assert next(iter(conditions)) == "nominal" and len(conditions) >= 20
    for c in conditions.values():
        cfg = evaluation_config({}, 2, 1, 0, 100, c.task)
        if c.name == "nominal":
            assert not cfg.domain_randomization.enabled and cfg.terrain.kind == "flat"
        elif "push" in c.name:
            assert cfg.domain_randomization.pushes()
    assert [c.name for c in resolve_conditions(["kp_0.8", "nominal"])] == ["nominal", "kp_0.8"]
    with pytest.raises(ValueError, match="unknown condition"):
        resolve_conditions(["lava"])
    own = Condition("stiff", "stiffer contacts", {"physics_dt": 0.002, "contact_timeconst": 0.004})
    assert resolve_conditions([own, "kp_0.8", "kp_0.8"]) == [conditions["nominal"], own, conditions["kp_0.8"]]


def test_pushes_come_at_a_random_phase_unless_the_condition_says_at_the_switch():
    pushed = {n: c for n, c in stress_conditions().items() if c.task.get("domain_randomization", {}).get(
        "push_interval_steps")}
    assert {"push_100", "push_150", "push_150_side", "push_200", "push_100_at_switch", "push_150_at_switch",
            "push_150_side_at_switch", "push_200_at_switch", "combined"} == set(pushed)
    for name, c in pushed.items():
        dr = evaluation_config({}, 1, 1, 0, 100, c.task).domain_randomization
        assert dr.push_interval_steps == PUSH_INTERVAL_STEPS
        assert dr.push_phase == ("switch" if name.endswith("_at_switch") else "random")
        assert ("switch" in c.description) == name.endswith("_at_switch")


def test_the_terrain_conditions_are_the_planes_and_squares_they_name():
    conditions = stress_conditions()
    for deg in (5, 8):
        for way, direction in (("up", 0.0), ("down", math.pi), ("across", math.pi / 2)):
            terrain = evaluation_config({}, 1, 1, 0, 100, conditions[f"slope_{way}_{deg}deg"].task).terrain
            assert terrain.kind == "slope" and tuple(terrain.slope_deg) == (deg, deg)
            assert terrain.slope_direction == pytest.approx(direction)
    for name, height in (("steps_2cm", 0.02), ("steps_4cm", 0.04)):
        terrain = evaluation_config({}, 1, 1, 0, 100, conditions[name].task).terrain
        assert terrain.kind == "steps" and terrain.step_height == height and terrain.step_height_min is None


def test_push_sizing_relabels_only_the_conditions_that_push():
    conditions = stress_conditions()
    sized = {n: sized_condition(c, 0.5, 1.0) for n, c in conditions.items()}
    assert sized["push_100"].task["domain_randomization"]["push_force"] == (50.0, 50.0)
    assert "50.0 N for this robot" in sized["push_100"].description
    for name in ("friction_0.3", "obs_latency_20ms", "kp_0.8", "slope_up_5deg", "steps_4cm"):  # none relabelled
        assert sized[name] == conditions[name]


def test_a_smaller_robot_gets_smaller_squares_and_the_same_slopes():
    conditions = stress_conditions()
    sized = {n: sized_condition(c, 1.0, 0.5) for n, c in conditions.items()}
    steps = evaluation_config({}, 1, 1, 0, 100, sized["steps_4cm"].task).terrain
    assert (steps.step_height, steps.tile) == (0.02, 0.5) and "2.0 cm for this robot" in sized["steps_4cm"].description
    rough = evaluation_config({}, 1, 1, 0, 100, sized["rough_2cm"].task).terrain
    assert (rough.rough_height, rough.rough_tile) == (0.01, 0.125)
    assert evaluation_config({}, 1, 1, 0, 100, sized["steps_2cm"].task).terrain.step_height == 0.01
    for name in ("slope_up_8deg", "push_100", "nominal"):  # angles and forces are not lengths
        assert sized[name] == conditions[name]


def test_a_training_runs_randomization_is_not_carried_into_a_condition():
    trained = {"domain_randomization": {"enabled": True}, "terrain": {"kind": "rough"}, "observation": "measurable"}
    cfg = evaluation_config(trained, 1, 1, 0, 100, stress_conditions()["kp_0.8"].task)
    assert cfg.observation == "measurable" and cfg.terrain.kind == "flat"
    assert cfg.domain_randomization.kp_scale == (0.8, 0.8) and not cfg.domain_randomization.pushes()


def test_tiny_stress_run_pairs_conditions_and_writes_its_outputs(tmp_path):
    out = run_stress(V1, ["nominal", "push_100_at_switch"], episodes=2, steps=160)
    rows = {r["name"]: r for r in out["conditions"]}
    assert set(rows) == {"nominal", "push_100_at_switch"} and rows["nominal"]["falls"] == 0
    # the second command window starts at step 150: each robot, up until then, gets its one push there
    assert rows["nominal"]["pushes"] == 0 and rows["push_100_at_switch"]["pushes"] == 2
    assert out["scenario"]["round_steps"] == 160  # continuous episodes
    report = write_stress_report(tmp_path, out, []).read_text()
    sideways = rows["push_100_at_switch"]["push_response"]["sideways"]
    table = report.split("## Sideways pushes, by the support before them")[1]
    line = next(ln for ln in table.splitlines() if ln.startswith("| `push_100_at_switch` |"))
    assert line.split("|")[1:-2] == [" `push_100_at_switch` "] + [
        f" {sideways[s]['followed_by_fall']} / {sideways[s]['pushes']} " for s in SUPPORTS]
    bound = rows["push_100_at_switch"]["push_response"]["bound"]
    table = report.split("## Pushes by the capturability bound")[1]
    line = next(ln for ln in table.splitlines() if ln.startswith("| `push_100_at_switch` |"))
    assert line.split("|")[2:4] == [f" {bound[g]['followed_by_fall']} / {bound[g]['pushes']} "
                                    for g in ("within", "beyond")]
    code = main(["stress", "--policy", str(V1), "--conditions", "nominal,kp_1.2", "--episodes", "2", "--steps", "30",
                 "--out", str(tmp_path / "a"), "--no-figures"])
    assert code == 0
    saved = json.loads((tmp_path / "a" / "metrics.json").read_text())
    assert saved["schema"] == "biped-stress/1" and [r["name"] for r in saved["conditions"]] == ["nominal", "kp_1.2"]
    assert "| `kp_1.2` |" in (tmp_path / "a" / "report.md").read_text()


def test_bad_stress_arguments_are_one_line_errors(tmp_path, capsys):
    assert main(["stress", "--conditions", "nominal,lava", "--out", str(tmp_path)]) == 2
    assert main(["stress", "--baseline", str(tmp_path / "missing")]) == 2
    (tmp_path / "metrics.json").write_text('{"schema": "biped-analyze/1"}')
    assert main(["stress", "--baseline", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 3 and "unknown condition(s) lava" in err[0] and "no stress metrics.json" in err[1]
    assert "schema biped-stress/1" in err[2]


@pytest.mark.parametrize(("conditions", "message"), [
    ([{"foo": 1}], "conditions[0] has no name"),
    ([{"name": "nominal", "falls": "many", "episodes_with_fall": 0, "speed_gain": {}}], "no usable 'falls'"),
    ([{"name": "nominal", "falls": 0, "episodes_with_fall": 0}], "no usable 'speed_gain'"),
])
def test_a_crafted_baseline_is_refused_before_the_run(conditions, message, tmp_path, capsys):
    bad = {"schema": "biped-stress/1", "policy": "p", "episodes": 2, "steps": 30, "conditions": conditions}
    (tmp_path / "metrics.json").write_text(json.dumps(bad))
    assert main(["stress", "--baseline", str(tmp_path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0] and not (tmp_path / "out").exists()
