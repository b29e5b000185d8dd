"""The stance foot's load in single support against Newton: ``python docs/data/ground-truth/measure_single_support.py``.

Prints ``single_support.json``: for each shipped policy, 8 robots × 500 steps of ``omni``-like random commands
on flat ground; over each single-support step (the other foot reads nothing all step) the error
``|f_stance − m (g + Δv̄_z / T)| / (m g)``, with the CoM's vertical velocity ``v̄_z`` before and after the step.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import mujoco
import numpy as np

from biped.core.constants import GRAVITY
from biped.eval.policy import OnnxPolicy, resolve_policy
from biped.eval.rollout import evaluation_config
from biped.task.walking import OmniWalkTask

sys.path.insert(0, str(Path(__file__).resolve().parents[3]))
from tests.task.test_foot_sensing import com_vz  # noqa: E402

POLICIES = ("models/policies/omni-v2", "models/policies/kid-omni-v1")


def measure(policy: str, robots: int = 8, steps: int = 500) -> dict[str, float]:
    """The error's statistics for one policy."""
    onnx, train_cfg = resolve_policy(policy)
    task = OmniWalkTask(evaluation_config(train_cfg, robots, 1, 0, 600, {}))
    act = OnnxPolicy(onnx)
    model = task.model
    data = mujoco.MjData(model)
    mass, period = float(model.body_subtreemass[1]), task.spec.control_dt
    obs, errors = task.reset(), []
    for k in range(steps):
        before = com_vz(model, data, task.sim.qpos, task.sim.qvel)
        obs, _, terminated, truncated, info = task.step(act(obs))
        if k < 20:  # the start settles
            continue
        need = mass * (GRAVITY + (com_vz(model, data, task.sim.qpos, task.sim.qvel) - before) / period)
        load = info["sole_force"]
        single = (load.min(axis=1) == 0.0) & ~(terminated | truncated)
        errors += list(np.abs(load.max(axis=1) - need)[single] / (mass * GRAVITY))
    task.close()
    e = np.array(errors)
    return {"single_support_steps": len(e), "median": float(np.median(e)), "p95": float(np.percentile(e, 95)),
            "p99": float(np.percentile(e, 99)), "share_within_5pct": float(np.mean(e < 0.05))}


if __name__ == "__main__":
    print(json.dumps({p: measure(p) for p in POLICIES}, indent=1))
