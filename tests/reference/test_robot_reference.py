"""Reference walks for the kid-size robot: configs sized for it, flat feet with ankle roll, a dataset of its own."""

from __future__ import annotations

import math

import numpy as np
import pytest

from biped.core.robots import BUILTIN_ROBOT, get_robot
from reference.dataset import load_dataset
from reference.footsteps import PlannerConfig, goal_box, planner_config
from reference.generate import generate_dataset
from reference.walk import WalkConfig, walk_config


def test_configs_are_the_builtin_ones_sized_for_the_robot():
    assert walk_config(BUILTIN_ROBOT) == WalkConfig(robot=get_robot(BUILTIN_ROBOT))
    assert planner_config(BUILTIN_ROBOT) == PlannerConfig()
    kid, mou = get_robot("kid_biped"), get_robot(BUILTIN_ROBOT)
    w = walk_config("kid_biped")
    assert w.robot is kid and w.gait.swing_height == pytest.approx(0.035)
    # the CoM height keeps the built-in robot's ratio to the standing CoM (0.67 m of 0.689 m)
    assert w.com_height == pytest.approx(0.67 * kid.dims.stand_com_height / mou.dims.stand_com_height)
    p = planner_config("kid_biped")
    assert (p.sole_length, p.sole_width) == (0.12, 0.065) and p.foot_separation == pytest.approx(0.09)
    assert p.dx_max == pytest.approx(0.09) and p.dy_min == pytest.approx(0.075)  # 0.18 and 0.15 halved
    low, high = goal_box(get_robot("kid_biped"))
    assert high == pytest.approx((0.5, 0.5, math.pi / 2)) and low == pytest.approx((0.0, -0.5, -math.pi / 2))


@pytest.fixture(scope="module")
def kid_dataset(tmp_path_factory):
    out = tmp_path_factory.mktemp("kid-reference")
    return generate_dataset(3, seed=1, out_dir=out, robot="kid_biped", workers=1, progress=False)


def test_kid_dataset_is_its_own_and_feasible(kid_dataset):
    meta = kid_dataset.meta
    assert meta["robot"] == "kid_biped" and meta["robot_hash"] == get_robot("kid_biped").content_hash
    assert kid_dataset["q"].shape[1] == 12 and kid_dataset["torque_ff"].shape[1] == 12
    stats = meta["validation"]
    assert stats["zmp_inside"] > 0.99 and stats["contact_feasible"] > 0.95
    assert stats["foot_tilt_max"] < 1e-3  # with ankle roll the soles stay flat: the foot tasks are hard
    assert load_dataset(kid_dataset.path).n_trajectories == kid_dataset.n_trajectories
    q, _ = kid_dataset.state(np.array([0]), np.array([0]))
    assert q.shape == (1, 7 + 12)


def test_a_dataset_too_large_for_the_memory_is_refused_before_any_walk(tmp_path):
    from reference.generate import generate_dataset

    with pytest.raises(MemoryError, match="a dataset of 1,000,000,000 walks needs about") as err:
        generate_dataset(n_goals=10**9, out_dir=tmp_path / "ds", progress=False, workers=1, robot=BUILTIN_ROBOT)
    assert "\n" not in str(err.value) and not (tmp_path / "ds").exists()
    for bad in (0, 2.5, True):
        with pytest.raises(ValueError, match="n_goals must be an int >= 1"):
            generate_dataset(n_goals=bad, out_dir=tmp_path / "ds", progress=False, workers=1, robot=BUILTIN_ROBOT)
