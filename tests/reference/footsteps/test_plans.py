"""Tests of reference.footsteps plan files (JSON, NPZ): round trips and one-line errors."""

from __future__ import annotations

import json

import numpy as np
import pytest

from reference.footsteps import (
    Footstep,
    FootstepPlan,
    load_plan,
    plan,
)

# --------------------------------------------------------------------------------------------------
# Plan files
# --------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("suffix", [".json", ".npz"])
def test_plan_round_trip(tmp_path, suffix):
    p = plan((0, 0, 0), (0.7, -0.3, -0.6))
    path = tmp_path / f"plan{suffix}"
    p.save(path)
    back = load_plan(path)
    assert back.steps == p.steps
    assert back.start == p.start and back.goal == p.goal
    assert back.cost == p.cost and back.expansions == p.expansions and back.epsilon == p.epsilon
    assert back.planning_time_s == pytest.approx(p.planning_time_s)
    assert np.array_equal(back.as_array(), p.as_array())


def _one_line_error(path) -> str:
    with pytest.raises(ValueError) as info:
        load_plan(path)
    msg = str(info.value)
    assert "\n" not in msg and str(path) in msg
    return msg


def test_plan_file_errors(tmp_path):
    p = plan((0, 0, 0), (0.5, 0.0, 0.0))
    assert "no such" in _one_line_error(tmp_path / "missing.json")
    (tmp_path / "junk.json").write_text("{not json")
    assert "corrupt" in _one_line_error(tmp_path / "junk.json")
    (tmp_path / "junk.npz").write_bytes(b"\x00\x01garbage")
    assert "corrupt" in _one_line_error(tmp_path / "junk.npz")
    assert "suffix" in _one_line_error(tmp_path / "plan.txt")
    with pytest.raises(ValueError, match="suffix"):
        p.save(tmp_path / "plan.csv")

    p.save(tmp_path / "ok.json")
    doc = json.loads((tmp_path / "ok.json").read_text())
    del doc["goal"]
    (tmp_path / "nogoal.json").write_text(json.dumps(doc))
    assert "missing key 'goal'" in _one_line_error(tmp_path / "nogoal.json")
    doc = json.loads((tmp_path / "ok.json").read_text())
    doc["steps"] = doc["steps"][:1]
    (tmp_path / "short.json").write_text(json.dumps(doc))
    assert "shape" in _one_line_error(tmp_path / "short.json")

    np.savez(tmp_path / "nocost.npz", steps=p.as_array(), start=np.zeros(3), goal=np.zeros(3))
    assert "missing key 'cost'" in _one_line_error(tmp_path / "nocost.npz")
    arrays = {"start": np.zeros(3), "goal": np.zeros(3), "cost": 1.0, "expansions": 0, "epsilon": 1.0}
    np.savez(tmp_path / "shape.npz", steps=np.zeros((5, 3)), planning_time_s=0.0, **arrays)
    assert "shape" in _one_line_error(tmp_path / "shape.npz")


def test_plan_dataclass_fields():
    p = plan((0, 0, 0), (0.3, 0, 0))
    assert isinstance(p, FootstepPlan) and p.planning_time_s >= 0.0
    with pytest.raises(ValueError, match="side"):
        Footstep(0.0, 0.0, 0.0, "middle")  # type: ignore[arg-type]
