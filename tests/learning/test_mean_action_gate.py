"""Mean-action envs (``mean_action_envs`` of both learners): the last envs act with the mean action, PPO leaves
them out of its update, the runner marks their episodes and the curriculum's gate reads only those."""

import numpy as np
import pytest
import torch

from learning.curriculum import CurriculumConfig
from learning.parts import CurriculumPart
from learning.ppo import PPO, PPOConfig
from learning.runner import Runner, RunnerConfig
from learning.sac import SAC, SACConfig
from tests.learning.toy_env import PointTargetEnv

SMALL_SAC = dict(hidden=(32, 32), batch_size=64, num_steps=8, replay_capacity=4096, warmup_steps=1,
                 utd_ratio=2.0, n_step=1)


@pytest.mark.parametrize("groups", [[slice(None)], [slice(0, 3), slice(3, 5)]])
def test_sac_mean_action_envs_act_with_the_mean_and_the_rest_explore(groups):
    sac = SAC(2, 1, 5, SACConfig(**SMALL_SAC, mean_action_envs=2), seed=0)
    sac.total_steps = 1  # past the warm-up
    obs = np.random.default_rng(0).standard_normal((5, 2)).astype(np.float32)
    actions = np.concatenate([sac.act(obs[g], g) for g in groups])
    np.testing.assert_allclose(actions[3:], sac.act_inference(obs[3:]), rtol=1e-6)
    assert not np.allclose(actions[:3], sac.act_inference(obs[:3]), atol=1e-3)
    assert sac.mean_action_envs == 2


def test_ppo_mean_action_envs_act_with_the_mean_and_are_left_out_of_the_update():
    ppo = PPO(2, 1, 4, PPOConfig(num_steps=4, num_minibatches=2, epochs=1, hidden=(8,), mean_action_envs=1), seed=0)
    obs = np.random.default_rng(0).standard_normal((4, 2)).astype(np.float32)
    actions = ppo.act(obs)
    np.testing.assert_allclose(actions[3:], ppo.act_inference(obs[3:]), rtol=1e-6)
    assert not np.allclose(actions[:3], ppo.act_inference(obs[:3]), atol=1e-3)
    sizes = [len(b.obs) for b in ppo.storage.minibatches(2, 1, torch.Generator().manual_seed(0), 3)]
    assert sizes == [6, 6]  # 4 steps × 3 learning envs, in two minibatches
    with pytest.raises(ValueError, match="mean_action_envs"):
        PPO(2, 1, 1, PPOConfig(num_steps=4, mean_action_envs=1))
    with pytest.raises(ValueError, match="SACConfig.mean_action_envs"):
        SAC(2, 1, 2, SACConfig(**SMALL_SAC, mean_action_envs=2))


class _Recorder:
    name = "recorder"

    def __init__(self):
        self.episodes = []

    def request(self, env_ids):
        return {}

    def on_episodes(self, episodes):
        self.episodes.append(episodes)

    def update(self):
        return {}

    def state_dict(self):
        return {}

    def load_state_dict(self, state):
        pass


def test_runner_marks_mean_action_episodes_and_logs_them_apart(tmp_path):
    env = PointTargetEnv(4, seed=0, episode_steps=5)
    sac = SAC(2, 1, 4, SACConfig(**SMALL_SAC, mean_action_envs=1), seed=0)
    recorder = _Recorder()
    runner = Runner(env, sac, [recorder], RunnerConfig(4 * 8 * 2, progress=False), tmp_path, {})
    row = runner.train()["last"]
    marked = np.concatenate([e["mean_action"] for e in recorder.episodes])
    ids = np.concatenate([e["env_ids"] for e in recorder.episodes])
    np.testing.assert_array_equal(marked, ids == 3)
    # the second round (steps 9-16) ends episodes at steps 10 and 15: two per env
    assert row["episode_mean_action/count"] == 2.0 and row["episode/count"] == 8.0


def test_the_curriculum_gate_reads_only_mean_action_episodes_when_there_are_any():
    part = CurriculumPart(CurriculumConfig(num_levels=3, window=4, min_episodes=2, seed=0))
    levels = np.zeros(4, dtype=np.int64)
    part.on_episodes({"level": levels, "completed": np.array([0, 0, 1, 1]),
                      "mean_action": np.array([False, False, True, True])})
    assert part.curriculum.completion_rate(0) == 1.0 and part.curriculum.episodes[0] == 2
    part.on_episodes({"level": levels, "completed": np.array([0, 0, 1, 1])})  # no marks: every episode counts
    assert part.curriculum.episodes[0] == 6 and part.curriculum.completion_rate(0) == 0.5
