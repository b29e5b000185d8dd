"""The task's world: one model per robot where the ground or the randomization needs it, a seed's draw order."""

import numpy as np
import pytest

from biped.core.periods import CONTROL_DT
from biped.core.robots import BUILTIN_ROBOT
from biped.task.config import default_config
from biped.task.world import build_world


def _world(seed: int = 0, **overrides):
    cfg = default_config(BUILTIN_ROBOT, num_envs=3, nthread=1, reference_dataset=None, **overrides)
    return build_world(cfg, cfg.robot.spec, np.random.default_rng(seed))


def test_flat_ground_without_randomization_shares_one_model_and_steps_at_the_task_rate():
    base, models, terrain, pushes, sim = _world()
    assert len(models) == 3 and all(m is base for m in models)  # nothing to make one robot's model differ
    assert not terrain.needs_own_models() and not pushes.enabled
    assert round(CONTROL_DT / base.opt.timestep) == 5  # 0.004 s physics: 5 steps per policy step
    sim.close()


def test_uneven_ground_gives_every_robot_its_own_model_drawn_in_the_seeds_order():
    terrain = {"kind": "mixed", "slope_deg": [0.0, 8.0], "step_height": 0.03}
    base, models, ground, _, sim = _world(seed=4, terrain=terrain)
    sim.close()
    assert len({id(m) for m in models}) == 3 and all(m is not base for m in models)
    again = _world(seed=4, terrain=terrain)
    again[-1].close()
    other = _world(seed=5, terrain=terrain)
    other[-1].close()
    # the ground is drawn from the task's generator: the same seed, the same ground; another seed, another
    for a, b in zip(models, again[1], strict=True):
        np.testing.assert_array_equal(a.geom_pos, b.geom_pos)
    assert any(not np.array_equal(a.geom_pos, b.geom_pos) for a, b in zip(models, other[1], strict=True))


def test_a_timestep_that_does_not_divide_the_policy_period_is_one_line_naming_the_key():
    with pytest.raises(ValueError, match=r"^TaskConfig\.physics_dt 0\.003 s does not divide"):
        _world(physics_dt=0.003)
