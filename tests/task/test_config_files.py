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


def test_the_kid_trains_on_the_next_policys_task_at_its_size():
    from biped.core.robots import get_robot
    from biped.model.terrain import TerrainConfig
    from biped.task.config import push_force_scale

    folder = FILES[0].parent
    kid, big = (json.loads((folder / name).read_text()) for name in ("kid-v2-task.json", "omni-v3-task.json"))
    robot = get_robot(kid["robot"])
    s = robot.dims.length_scale
    force = kid["domain_randomization"]["push_force"]
    assert force[1] == pytest.approx(big["domain_randomization"]["push_force"][1] * push_force_scale(robot), rel=1e-3)
    terrain = config_from_dict({**kid, "reference_dataset": None}).terrain
    assert terrain.step_height == pytest.approx(big["terrain"]["step_height"] * s)
    built_in = TerrainConfig()
    assert (terrain.tile, terrain.rough_height, terrain.rough_tile) == pytest.approx(
        (built_in.tile * s, built_in.rough_height * s, built_in.rough_tile * s))
    assert tuple(terrain.slope_deg) == tuple(big["terrain"]["slope_deg"])  # angles are not lengths
    for key in ("observation_history", "critic_observation", "command_resample_steps", "reward_scales"):
        assert kid[key] == big[key]
