"""A curriculum level sets the commands of standing starts only: a reference start keeps its walk's command."""

from __future__ import annotations

import numpy as np
import pytest

from biped.task.config import default_config
from biped.task.vec_env import TaskEnv
from biped.task.walking import OmniWalkTask
from reference.generate import generate_dataset


@pytest.fixture(scope="module")
def env(tmp_path_factory):
    data = tmp_path_factory.mktemp("kid-levels")
    generate_dataset(2, seed=2, out_dir=data, robot="kid_biped", workers=1, progress=False)
    task = OmniWalkTask(default_config(robot="kid_biped", num_envs=4, nthread=1, reference_dataset=str(data),
                                       dataset_reset_fraction=1.0))
    yield TaskEnv(task)
    task.close()


def test_a_reference_start_keeps_its_walks_command_under_a_level(env):
    n = env.num_envs
    walking = next(k for k, label in enumerate(env.bank.labels) if not label.startswith("stand")
                   and "empty" not in label)
    starts = np.array([walking, walking, 0, 0])  # two starts from a walk's cell, two standing
    env.set_reset_request(lambda ids: {"start_index": starts[ids], "level": np.zeros(len(ids), dtype=np.int64)})
    env.task.rng = np.random.default_rng(0)
    init = env._initial_states(np.arange(n))
    assert init.reference_rows().tolist() == [True, True, False, False]
    env.task.rng = np.random.default_rng(0)
    reference = env.bank.initial_states(starts)
    np.testing.assert_allclose(init.command[:2], reference.command[:2])  # the walks' own commands
    # level 0 commands the first sixth of the range on every axis (speeds and turning rate)
    assert np.all(np.abs(init.command[2:]) <= np.asarray(env.task.cfg.command_high) / env.num_levels + 1e-12)


def test_default_resets_from_the_dataset_keep_their_command_too(env):
    env.set_reset_request(lambda ids: {"level": np.full(len(ids), 5, dtype=np.int64)})
    env.task.rng = np.random.default_rng(1)
    init = env._initial_states(np.arange(env.num_envs))
    assert init.reference_rows().all()  # dataset_reset_fraction 1: every default reset is a reference state
    env.task.rng = np.random.default_rng(1)
    np.testing.assert_allclose(init.command, env.task.default_initial_states(env.num_envs).command)


def test_a_command_switch_mid_episode_stays_in_the_episodes_level_box(env):
    n = env.num_envs
    levels = np.array([0, 0, 2, -1])  # the last env has no level (an algorithm without a curriculum)
    env._level[:] = levels
    env.task.rng = np.random.default_rng(3)
    commands = np.concatenate([env._resampled_commands(np.arange(n)) for _ in range(200)]).reshape(200, n, 3)
    high = np.asarray(env.task.cfg.command_high)
    assert np.all(np.abs(commands[:, :2]) <= high / env.num_levels + 1e-12)  # level 0: a sixth of the range
    assert np.all(np.abs(commands[:, 2]) <= 3 * high / env.num_levels + 1e-12)  # level 2: half
    assert np.abs(commands[:, 3]).max(axis=0).min() > 0.8 * high.min()  # no level: the whole range
    assert env.task.command_sampler == env._resampled_commands  # what the task's resampling calls
