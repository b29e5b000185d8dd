"""The task files under configs/: each is a valid task config, and builds a task that steps."""

import json
from pathlib import Path

import numpy as np
import pytest

from biped.task.config import config_from_dict
from biped.task.walking import OmniWalkTask

FILES = sorted((Path(__file__).resolve().parents[2] / "configs").glob("*.json"))


def test_there_are_task_files():
    assert {"omni-v2-task.json", "omni-v3-task.json"} <= {f.name for f in FILES}


@pytest.mark.parametrize("path", FILES, ids=[f.name for f in FILES])
def test_a_shipped_task_file_builds_a_task_that_steps(path):
    values = json.loads(path.read_text())
    cfg = config_from_dict({**values, "num_envs": 2, "nthread": 1, "reference_dataset": None})
    task = OmniWalkTask(cfg)
    try:
        obs = task.step(np.zeros((2, task.action_dim)))[0]
        assert obs.shape == (2, task.obs_dim) and np.isfinite(obs).all()
        assert task.actor_obs_dim <= task.obs_dim
    finally:
        task.close()
