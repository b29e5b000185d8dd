"""The GPU path: where CUDA exists, both learners train, checkpoint, resume and export on it with no code change.

Skipped, saying so, on machines without CUDA (this project's CI and its 2-core development VM).
"""

from __future__ import annotations

import numpy as np
import pytest
import torch

from learning.checkpoint import latest_checkpoint
from learning.export import export_onnx, verify_onnx
from learning.ppo import PPO, PPOConfig, pick_device
from learning.runner import Runner, RunnerConfig
from learning.sac import SAC, SACConfig
from tests.learning.toy_env import PointTargetEnv

pytestmark = pytest.mark.skipif(not torch.cuda.is_available(), reason="no CUDA device on this machine")


def _learner(kind: str, env: PointTargetEnv):
    if kind == "ppo":
        return PPO(env.obs_dim, env.action_dim, env.num_envs, PPOConfig(num_steps=16, epochs=1, num_minibatches=2))
    return SAC(env.obs_dim, env.action_dim, env.num_envs,
               SACConfig(num_steps=16, batch_size=64, warmup_steps=16, replay_capacity=4096))


def _tensors(state, prefix=""):
    """Every tensor of a (nested) state dict, by path, on the CPU."""
    if isinstance(state, torch.Tensor):
        return {prefix: state.detach().cpu()}
    if isinstance(state, dict):
        return {k: v for key, value in state.items() for k, v in _tensors(value, f"{prefix}/{key}").items()}
    return {}


@pytest.mark.parametrize("kind", ["ppo", "sac"])
def test_learner_trains_on_cuda_by_default_checkpoints_and_exports(kind, tmp_path):
    assert pick_device().type == "cuda"  # the default, with no flag
    env = PointTargetEnv(16, seed=0)
    runner = Runner(env, _learner(kind, env), [], RunnerConfig(2 * 16 * 16, checkpoint_every=1, progress=False),
                    tmp_path / "run", {})
    runner.train()
    module = runner.learner.model if kind == "ppo" else runner.learner.actor
    assert all(p.device.type == "cuda" for p in module.parameters())
    # the checkpoint (read on the CPU) restores the same tensors into a fresh learner on the GPU
    fresh_env = PointTargetEnv(16, seed=0)
    fresh = Runner(fresh_env, _learner(kind, fresh_env), [], RunnerConfig(3 * 16 * 16, progress=False),
                   tmp_path / "run", {})
    fresh.load(latest_checkpoint(tmp_path / "run"))
    a, b = _tensors(runner.learner.state_dict()), _tensors(fresh.learner.state_dict())
    assert a.keys() == b.keys()
    for key in a:
        assert torch.equal(a[key], b[key]), key
    fresh.train()  # the resume continues on the GPU
    policy = fresh.learner.export_policy()
    path = export_onnx(policy, env.obs_dim, tmp_path / "policy.onnx")
    assert verify_onnx(policy, path, env.obs_dim) <= 1e-5
    assert np.isfinite(fresh.learner.act(fresh_env.reset())).all()
