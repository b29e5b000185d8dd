"""The critic kinds (learning/critics.py): their layers, CrossQ's joint pass, and SAC with each kind:
no target network for batchnorm critics, the actor's delay, determinism and an exact resume."""

import numpy as np
import pytest
import torch
from torch import nn

from learning.checkpoint import latest_checkpoint
from learning.critics import TwinQ, critic_mlp
from learning.runner import Runner, RunnerConfig
from learning.sac import SAC, SACConfig
from tests.learning.toy_env import PointTargetEnv

SMALL = dict(hidden=(32, 32), batch_size=64, num_steps=8, replay_capacity=4096, warmup_steps=8, utd_ratio=2.0,
             n_step=1)


def test_each_kind_has_its_layers_and_a_bad_kind_is_one_line():
    kinds = {kind: [type(m) for m in critic_mlp(5, (8, 8), kind, dropout=0.1)] for kind in ("mlp", "layernorm",
                                                                                            "batchnorm")}
    assert kinds["mlp"] == [nn.Linear, nn.ReLU, nn.Linear, nn.ReLU, nn.Linear]
    assert kinds["layernorm"] == [nn.Linear, nn.Dropout, nn.LayerNorm, nn.ReLU] * 2 + [nn.Linear]
    assert kinds["batchnorm"] == [nn.BatchNorm1d] + [nn.Linear, nn.BatchNorm1d, nn.ReLU] * 2 + [nn.Linear]
    with pytest.raises(ValueError, match="critic kind") as err:
        critic_mlp(5, (8,), "groupnorm")
    assert "\n" not in str(err.value)
    with pytest.raises(ValueError, match="SACConfig.critic"):
        SACConfig(critic="groupnorm")


def test_joint_pass_normalises_both_halves_together_and_detaches_the_next_one():
    torch.manual_seed(0)
    q = TwinQ(3, 1, (16,), kind="batchnorm")
    obs, act = torch.randn(8, 3), torch.rand(8, 1)
    next_obs, next_act = torch.randn(8, 3) + 5.0, torch.rand(8, 1)  # far away: alone it would normalise differently
    (q1, q2), (n1, n2) = q.joint(obs, act, next_obs, next_act)
    assert not n1.requires_grad and not n2.requires_grad and q1.requires_grad
    both = q(torch.cat([obs, next_obs]), torch.cat([act, next_act]))[0]
    torch.testing.assert_close(torch.cat([q1, n1]), both)
    assert not torch.allclose(q1, q(obs, act)[0])  # a batch of the current half alone has other statistics
    assert not q.has_target and TwinQ(3, 1, (16,)).has_target


def _runner(path, rounds, **cfg):
    env = PointTargetEnv(4, seed=0)
    sac = SAC(env.obs_dim, env.action_dim, env.num_envs, SACConfig(**{**SMALL, **cfg}), seed=0)
    total = rounds * SMALL["num_steps"] * env.num_envs
    return Runner(env, sac, [], RunnerConfig(total, checkpoint_every=1, keep_checkpoints=10, progress=False), path, {})


def _weights(sac):
    return torch.cat([p.detach().flatten() for m in (sac.actor, sac.critic) for p in m.parameters()]
                     + [b.detach().flatten().float() for b in sac.critic.buffers()])


@pytest.mark.parametrize("kind", ["batchnorm", "layernorm"])
def test_sac_with_each_critic_kind_resumes_bit_identically(tmp_path, kind):
    cfg = dict(critic=kind, critic_dropout=0.01 if kind == "layernorm" else 0.0, actor_delay=3, adam_beta1=0.5)
    straight = _runner(tmp_path / "straight", 4, **cfg)
    straight.train()
    first = _runner(tmp_path / "resumed", 2, **cfg)
    first.train()
    second = _runner(tmp_path / "resumed", 4, **cfg)
    second.load(latest_checkpoint(tmp_path / "resumed"))
    second.train()
    assert torch.equal(_weights(straight.learner), _weights(second.learner))
    assert (straight.learner.critic_target is None) == (kind == "batchnorm")
    if kind == "batchnorm":  # the running statistics moved during training
        assert not torch.equal(straight.learner.critic.q1[0].running_mean, torch.zeros(3))


def test_actor_steps_once_per_delay_and_its_statistics_average_its_own_steps():
    sac = SAC(2, 1, 4, SACConfig(**{**SMALL, "actor_delay": 3}), seed=0)
    assert sac.gradient_steps == 1  # round(2 · 8 · 4 / 64)
    rng = np.random.default_rng(0)
    for _ in range(SMALL["num_steps"]):
        obs = rng.standard_normal((4, 2)).astype(np.float32)
        sac.act(obs)
        sac.process_step(rng.standard_normal(4), np.zeros(4, bool), np.zeros(4, bool), {"final_obs": obs + 0.1})
    sac.replay.end_round(obs_scale=None)
    actor_before = [p.detach().clone() for p in sac.actor.parameters()]
    critic_before = [p.detach().clone() for p in sac.critic.parameters()]
    stats = [sac._gradient_step(i) for i in (1, 2)]  # neither is a multiple of 3: critics only
    assert all("loss/actor" not in s for s in stats)
    assert all(torch.equal(a, b) for a, b in zip(actor_before, sac.actor.parameters(), strict=True))
    assert not all(torch.equal(a, b) for a, b in zip(critic_before, sac.critic.parameters(), strict=True))
    assert "loss/actor" in sac._gradient_step(3)
