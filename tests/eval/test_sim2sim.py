"""The stress test in two engines side by side, and the hint it gives: walks in MuJoCo, falls in the second."""

import pytest

from biped.eval.hardware import second_engine_flags
from biped.eval.sim2sim import compare_engines
from biped.viz.sim2sim import write_sim2sim_report


def _row(name, falls, vx=0.1):
    return {"name": name, "episodes_with_fall": falls, "falls": falls, "vx_abs_err": vx, "vy_abs_err": 0.2,
            "wz_abs_err": 0.05, "zmp_margin_median": 0.001, "power_mean_W": 50.0,
            "peak_contact_force_over_weight": 2.0, "speed_gain": {"forward": 0.9}, "hardware_flags": ["a"] * falls}


def _result(engine, rows, **changes):
    return {"policy": "p", "robot": "mou_biped", "episodes": 4, "steps": 1800, "seed": 0, "engine": engine,
            "conditions": rows, **changes}


def test_walks_in_mujoco_falls_in_pybullet_is_a_flag():
    mujoco = [_row("nominal", 0), _row("kp_0.8", 0), _row("push_150", 2)]
    pybullet = [_row("nominal", 0), _row("kp_0.8", 3), _row("push_150", 4)]
    assert second_engine_flags(mujoco, pybullet, "pybullet") == [
        "walks in MuJoCo, falls in pybullet under kp_0.8 (3 episodes with a fall): the gait leans on MuJoCo's "
        "contact model"]
    assert second_engine_flags(mujoco, mujoco, "pybullet") == []


def test_the_comparison_pairs_conditions_by_name(tmp_path):
    reference = _result("mujoco", [_row("nominal", 0, 0.1), _row("kp_0.8", 0), _row("only_here", 0)])
    second = _result("pybullet", [_row("kp_0.8", 1), _row("nominal", 0, 0.3)])
    comparison = compare_engines(reference, second)
    assert [r["name"] for r in comparison["rows"]] == ["nominal", "kp_0.8"]
    assert comparison["rows"][0]["vx_abs_err"] == (0.1, 0.3)
    assert comparison["rows"][1]["hardware_flags"] == (0, 1)
    assert len(comparison["flags"]) == 1 and "kp_0.8" in comparison["flags"][0]
    text = write_sim2sim_report(tmp_path, comparison).read_text()
    assert "| `nominal` | 0 / 0 | 0 / 0 | 0.1 / 0.3 |" in text and "falls in pybullet under kp_0.8" in text


@pytest.mark.parametrize("changes", [{"seed": 1}, {"episodes": 5}, {"policy": "q"}, {"steps": 600}])
def test_two_different_tests_are_not_compared(changes):
    with pytest.raises(ValueError, match="not the same test"):
        compare_engines(_result("mujoco", []), _result("pybullet", [], **changes))


def test_the_mujoco_result_comes_first():
    with pytest.raises(ValueError, match="MuJoCo's result first"):
        compare_engines(_result("pybullet", []), _result("mujoco", []))
    legacy = _result("mujoco", [])
    del legacy["engine"]  # a stress result from before --engine is MuJoCo's
    assert compare_engines(legacy, _result("pybullet", []))["engines"] == ("mujoco", "pybullet")
