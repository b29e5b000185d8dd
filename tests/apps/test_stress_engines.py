"""``biped stress --engine pybullet --baseline DIR`` with DIR the same policy's MuJoCo run: sim2sim.md and its flags."""

import json
from pathlib import Path

import pytest

import biped.eval.stress
from biped.apps.cli import main

pytest.importorskip("pybullet", reason="PyBullet is the optional extra: pip install -e '.[sim2sim]'")

DATA = Path(__file__).parents[2] / "docs" / "data" / "sim2sim" / "omni-v2"


def test_a_second_engines_run_beside_mujocos_writes_the_comparison(tmp_path, monkeypatch):
    recorded = json.loads((DATA / "pybullet" / "metrics.json").read_text())  # a committed run stands in for one
    monkeypatch.setattr(biped.eval.stress, "run_stress",  # what biped stress imports when it runs
                        lambda *a, **k: {**recorded, "nominal_analyses": None})
    out = tmp_path / "out"
    args = ["stress", "--policy", "models/policies/omni-v2", "--engine", "pybullet", "--episodes", "4",
            "--baseline", str(DATA / "mujoco"), "--out", str(out), "--no-figures"]
    assert main(args) == 0
    text = (out / "sim2sim.md").read_text()
    assert "each cell: mujoco / pybullet" in text
    assert "walks in MuJoCo, falls in pybullet under slope_down_5deg" in text
    assert json.loads((out / "metrics.json").read_text())["sim2sim_flags"] == [
        line[2:] for line in text.splitlines() if line.startswith("- walks in MuJoCo")]
