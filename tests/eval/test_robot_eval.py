"""Evaluation on another robot: scenarios sized for it, policies refused for the wrong robot, pushes scaled."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from biped.core.robots import BUILTIN_ROBOT, get_robot
from biped.eval.policy import resolve_policy
from biped.eval.scenarios import get_scenario
from biped.eval.stress import resolve_conditions, sized_condition


def test_scenarios_are_sized_by_the_robots_speed_scale():
    from biped.task.config import command_range

    v = math.sqrt(0.5)
    low, high = get_scenario("omni", robot=get_robot("kid_biped")).command_range  # the kid's measured envelope box
    np.testing.assert_allclose(low, command_range(get_robot("kid_biped"))[0])
    np.testing.assert_allclose(high, command_range(get_robot("kid_biped"))[1])
    kid = get_robot("kid_biped")
    np.testing.assert_allclose(get_scenario("steer", robot=kid).schedule()[0], [0.5 * v, 0.1 * v, 0.1])
    builtin = get_scenario("steer", robot=get_robot(BUILTIN_ROBOT)).schedule()[0]
    np.testing.assert_allclose(builtin, [0.5, 0.1, 0.1])  # the built-in robot's
    draws = get_scenario("omni", seed=3, robot=kid).commands(np.arange(50), np.zeros(50), np.zeros(50))
    assert np.all(np.abs(draws[:, :2]) <= high[:2]) and np.abs(draws[:, 2]).max() > 0.5 * v  # ωz keeps ±0.5


def _policy_folder(tmp_path, task_robot, recorded=None):
    (tmp_path / "policy.onnx").write_bytes(b"")
    config = {"task": {"robot": task_robot}}
    if recorded is not None:
        config["robot"] = recorded
    (tmp_path / "config.json").write_text(json.dumps(config))
    return tmp_path


def test_a_policy_for_another_robot_is_refused_in_one_line(tmp_path):
    kid = get_robot("kid_biped")
    folder = _policy_folder(tmp_path, "kid_biped", {"name": "kid_biped", "hash": kid.content_hash})
    path, task, robot = resolve_policy(folder)
    assert task["robot"] == "kid_biped" and path.name == "policy.onnx" and robot is kid
    assert resolve_policy(folder, kid)[1] == task
    with pytest.raises(ValueError, match="made for robot 'kid_biped', not 'mou_biped'") as err:
        resolve_policy(folder, get_robot("mou_biped"))
    assert "\n" not in str(err.value)
    stale = _policy_folder(tmp_path, "kid_biped", {"name": "kid_biped", "hash": "f" * 64})
    with pytest.raises(ValueError, match="other model files"):
        resolve_policy(stale)


def test_stress_pushes_follow_the_robots_mass_and_speed():
    push = next(c for c in resolve_conditions(["push_100"]) if c.name == "push_100")
    assert sized_condition(push, 1.0, 1.0) is push and sized_condition(push, 1.0, 0.5) is push
    kid = sized_condition(push, 0.25, 0.5)
    assert kid.task["domain_randomization"]["push_force"] == (25.0, 25.0)
    assert "25.0 N" in kid.description and push.task["domain_randomization"]["push_force"] == (100.0, 100.0)
