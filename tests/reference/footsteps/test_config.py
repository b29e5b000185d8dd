"""Tests of reference.footsteps.PlannerConfig: one-line errors naming the field, the action set."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from reference.footsteps import (
    PlannerConfig,
    check_plan,
    plan,
)
from tests.reference.footsteps.geometry import CFG

# --------------------------------------------------------------------------------------------------
# Configuration
# --------------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("changes", "field"),
    [
        ({"dx_max": -0.2}, "dx_max"),
        ({"dx_min": 0.05}, "dx_min"),
        ({"dy_max": 0.125}, "dy_max"),
        ({"dy_min": 0.10}, "dy_min"),
        ({"foot_separation": 0.35}, "foot_separation"),
        ({"dtheta_max": 2.0}, "dtheta_max"),
        ({"epsilon_final": 0.5}, "epsilon_final"),
        ({"epsilon_initial": 0.9}, "epsilon_initial"),
        ({"time_budget_s": 0.0}, "time_budget_s"),
        ({"max_expansions": -1}, "max_expansions"),
        ({"max_expansions": 10.0}, "max_expansions"),
        ({"max_expansions": True}, "max_expansions"),
        ({"lattice_theta_bins": 2.5}, "lattice_theta_bins"),
        ({"sole_width": "wide"}, "sole_width"),
        ({"step_cost": float("nan")}, "step_cost"),
        ({"fast_path": 1}, "fast_path"),
        ({"actions": ((0.3, 0.16, 0.0),)}, "actions"),
        ({"actions": ((0.0, 0.13, 0.35),)}, "actions"),
    ],
)
def test_bad_config_names_the_field(changes, field):
    with pytest.raises(ValueError, match=rf"PlannerConfig\.{field}") as info:
        PlannerConfig(**changes)
    assert "\n" not in str(info.value)


def test_default_action_set():
    acts = CFG.action_set()
    assert 30 <= len(acts) <= 60
    assert (acts[:, 0] >= CFG.dx_min).all() and (acts[:, 0] <= CFG.dx_max).all()
    assert (acts[:, 1] >= CFG.dy_min).all() and (acts[:, 1] <= CFG.dy_max).all()
    assert (np.abs(acts[:, 2]) <= CFG.dtheta_max).all()
    assert len(np.unique(acts, axis=0)) == len(acts)
    assert {CFG.dx_max, CFG.dx_min} <= set(acts[:, 0]) and {CFG.dy_min, CFG.dy_max} <= set(acts[:, 1])
    assert (acts[:, 2] > 0).any() and (acts[:, 2] < 0).any()


def test_custom_action_set_is_used():
    acts = ((0.1, 0.16, 0.0), (0.0, 0.16, 0.0), (0.0, 0.26, 0.0), (0.0, 0.15, 0.0))
    cfg = replace(CFG, actions=acts, fast_path=False, time_budget_s=0.5)
    assert np.allclose(cfg.action_set(), acts)
    p = plan((0, 0, 0), (0.4, 0.0, 0.0), config=cfg)
    assert check_plan(p, config=cfg) == []
