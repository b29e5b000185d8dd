"""An asymmetric critic: the actor reads a prefix of the observation, the critic all of it, the export the prefix."""

import numpy as np
import pytest
import torch

from learning.export import export_onnx, verify_onnx
from learning.networks import check_actor_obs_dim
from learning.ppo import PPO, PPOConfig
from learning.sac import SAC
from learning.sac_config import SACConfig

OBS, ACTOR, ACT = 9, 5, 3


def _obs(seed):
    return np.random.default_rng(seed).normal(size=(4, OBS)).astype(np.float32)


def _with_other_privileged(obs, seed):
    out = obs.copy()
    out[:, ACTOR:] = np.random.default_rng(seed).normal(size=(len(obs), OBS - ACTOR)) * 5.0
    return out


def test_ppos_actor_ignores_the_critics_blocks_and_its_critic_reads_them(tmp_path):
    ppo = PPO(OBS, ACT, 4, PPOConfig(num_steps=4, num_minibatches=1), seed=0, device="cpu", actor_obs_dim=ACTOR)
    for s in range(3):
        ppo.model.normalizer.update(torch.as_tensor(_obs(s)))
    obs, other = _obs(10), _with_other_privileged(_obs(10), 11)
    np.testing.assert_array_equal(ppo.act_inference(obs), ppo.act_inference(other))
    with torch.no_grad():
        v, v_other = (ppo.model.critic(ppo.model.normalizer(torch.as_tensor(x))) for x in (obs, other))
    assert not torch.allclose(v, v_other)
    policy = ppo.export_policy()
    with torch.no_grad():  # the exported policy takes the actor's prefix alone, raw
        np.testing.assert_allclose(policy(torch.as_tensor(obs[:, :ACTOR])).numpy(), ppo.act_inference(obs), atol=1e-6)
    path = export_onnx(policy, ACTOR, tmp_path / "policy.onnx")
    assert verify_onnx(policy, path, ACTOR) < 1e-5


def test_sacs_actor_ignores_the_critics_blocks_and_its_critics_read_them():
    sac = SAC(OBS, ACT, 4, SACConfig(batch_size=8, warmup_steps=0), seed=0, device="cpu", actor_obs_dim=ACTOR)
    obs, other = _obs(20), _with_other_privileged(_obs(20), 21)
    np.testing.assert_array_equal(sac.act_inference(obs), sac.act_inference(other))
    action = torch.zeros(4, ACT)
    with torch.no_grad():
        q, q_other = (sac.critic(sac.normalizer(torch.as_tensor(x)), action)[0] for x in (obs, other))
    assert not torch.allclose(q, q_other)
    policy = sac.export_policy()
    with torch.no_grad():
        np.testing.assert_allclose(policy(torch.as_tensor(obs[:, :ACTOR])).numpy(), sac.act_inference(obs), atol=1e-6)


def test_no_prefix_is_the_whole_observation_and_a_bad_one_is_one_line():
    assert check_actor_obs_dim(None, OBS) == OBS and check_actor_obs_dim(ACTOR, OBS) == ACTOR
    for bad in (0, OBS + 1, 2.5, True):
        with pytest.raises(ValueError, match="actor_obs_dim must be an integer in"):
            check_actor_obs_dim(bad, OBS)
    # without a prefix the checkpoint's keys are those of before: the actor is the same module
    plain = PPO(OBS, ACT, 4, PPOConfig(num_steps=4, num_minibatches=1), seed=0, device="cpu")
    prefixed = PPO(OBS, ACT, 4, PPOConfig(num_steps=4, num_minibatches=1), seed=0, device="cpu", actor_obs_dim=OBS)
    assert plain.state_dict()["model"].keys() == prefixed.state_dict()["model"].keys()
