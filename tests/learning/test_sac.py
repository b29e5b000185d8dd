"""The entropy-regularised actor-critic (Eq. 7-8): squashed log-prob, soft target, ϑ tuning, determinism,
exact resume through the runner (replay pools and ϑ included), learnability, ONNX export."""

import math

import numpy as np
import pytest
import torch

from learning.checkpoint import latest_checkpoint
from learning.export import export_onnx, verify_onnx
from learning.replay import HeteroReplay, UniformReplay
from learning.runner import Runner, RunnerConfig
from learning.sac import (
    SAC,
    SACConfig,
    alpha_loss,
    soft_q_target,
)
from learning.squashed_gaussian import squashed_gaussian_sample
from tests.learning.toy_env import PointTargetEnv, evaluate

SMALL = dict(hidden=(32, 32), batch_size=64, num_steps=8, replay_capacity=4096, warmup_steps=8, utd_ratio=2.0,
             n_step=1)


def _fill_round(sac, rng, obs_dim):
    for _ in range(sac.cfg.num_steps):
        obs = rng.standard_normal((sac.num_envs, obs_dim)).astype(np.float32)
        sac.act(obs)
        sac.process_step(rng.standard_normal(sac.num_envs), np.zeros(sac.num_envs, bool),
                         np.zeros(sac.num_envs, bool), {"final_obs": obs + 0.1})


# -- the soft target (Eq. 7) ---------------------------------------------------------------------------
def test_soft_target_terminated_vs_time_out_by_hand():
    r = torch.tensor([1.0, 1.0, 0.5])
    terminated = torch.tensor([1.0, 0.0, 0.0])  # a fall, a time-out, a running step
    q1, q2 = torch.tensor([2.0, 3.0, -1.0]), torch.tensor([4.0, 1.0, 0.0])
    logp = torch.tensor([0.5, 0.5, -2.0])
    y = soft_q_target(r, terminated, q1, q2, logp, 0.1, 0.9)
    expected = [1.0, 1.0 + 0.9 * (1.0 - 0.05), 0.5 + 0.9 * (-1.0 + 0.2)]
    np.testing.assert_allclose(y.numpy(), expected, rtol=1e-6)


def _target_and_soft_values(sac, stored):
    """``sac.soft_target`` of the stored rows at zero noise, and each row's soft value min Q' − ϑ log π' by hand."""
    batch = {k: torch.from_numpy(v.copy()) for k, v in stored.items()}
    batch["next_obs"] = sac.normalizer(batch["next_obs"])
    noise = torch.zeros(len(batch["reward"]), sac.action_dim)
    y = sac.soft_target(batch, noise)
    with torch.no_grad():
        mu, log_std = sac.actor(batch["next_obs"])
        a, logp = squashed_gaussian_sample(mu, log_std, noise)
        q1, q2 = sac.critic_target(batch["next_obs"], a)
    return y, [min(x1, x2) - sac.alpha * lp for x1, x2, lp in zip(q1.tolist(), q2.tolist(), logp.tolist(), strict=True)]


def test_time_outs_are_stored_and_bootstrapped_terminations_are_not():
    sac = SAC(2, 1, 2, SACConfig(**{**SMALL, "num_steps": 1, "replay": "uniform"}), seed=0)
    obs = np.array([[0.1, 0.2], [0.3, 0.4]], np.float32)
    sac.act(obs)
    final = np.array([[1.0, 1.0], [2.0, 2.0]], np.float32)
    sac.process_step(np.array([1.0, 2.0]), np.array([True, False]), np.array([False, True]), {"final_obs": final})
    stored = sac.replay.buffer.view()
    np.testing.assert_array_equal(stored["done"], [1.0, 0.0])
    np.testing.assert_array_equal(stored["time_out"], [0.0, 1.0])
    np.testing.assert_array_equal(stored["next_obs"], final)  # the pre-reset observation, not the reset one
    y, soft_v = _target_and_soft_values(sac, stored)
    assert y[0].item() == pytest.approx(1.0)  # fall: no bootstrap
    assert y[1].item() == pytest.approx(2.0 + sac.cfg.gamma * soft_v[1], rel=1e-5)  # time-out: bootstrapped


def test_n_step_transitions_reach_the_replay_late_and_bootstrap_with_their_discount():
    sac = SAC(2, 1, 2, SACConfig(**{**SMALL, "num_steps": 4, "n_step": 3, "replay": "uniform"}), seed=0)
    assert sac.replay.fields["discount"] == ()
    rewards, falls = [np.array([1.0, 1.0]), np.array([2.0, 2.0]), np.array([4.0, 4.0])], [False, True, False]
    for t in range(3):
        obs = np.full((2, 2), float(t), np.float32)
        sac.act(obs)
        sac.process_step(rewards[t], np.array([False, falls[t]]), np.zeros(2, bool), {"final_obs": obs + 0.5})
        assert sac.replay.buffer.size == (0 if t < 2 else 2)  # a window is complete n − 1 steps later
    stored = sac.replay.buffer.view()
    g = sac.cfg.gamma
    np.testing.assert_allclose(stored["reward"], [1 + 2 * g + 4 * g * g, 1 + 2 * g])
    np.testing.assert_allclose(stored["discount"], [g**3, g**2], rtol=1e-6)
    y, soft_v = _target_and_soft_values(sac, stored)
    assert y[0].item() == pytest.approx(stored["reward"][0] + g**3 * soft_v[0], rel=1e-5)
    assert y[1].item() == pytest.approx(stored["reward"][1])  # the fall in its window: no bootstrap


def test_n_step_state_is_checkpointed_and_a_different_n_is_refused():
    one = SAC(2, 1, 2, SACConfig(**SMALL), seed=0)
    assert one.state_dict()["nstep"] is None
    old = {k: v for k, v in one.state_dict().items() if k != "nstep"}  # a checkpoint from before n-step
    SAC(2, 1, 2, SACConfig(**SMALL), seed=1).load_state_dict(old)
    three = SAC(2, 1, 2, SACConfig(**{**SMALL, "n_step": 3}), seed=0)
    with pytest.raises(ValueError, match="n_step differs"):
        three.load_state_dict(one.state_dict())


# -- ϑ (Eq. 8) ----------------------------------------------------------------------------------------
@pytest.mark.parametrize(("log_std", "direction"), [(-5.0, +1), (0.0, -1)])
def test_alpha_rises_below_target_entropy_and_falls_above(log_std, direction):
    sac = SAC(4, 3, 8, SACConfig(**{**SMALL, "warmup_steps": 0, "utd_ratio": 64 / (8 * 8)}), seed=0)
    assert sac.gradient_steps == 1
    # σ(s) = e^log_std, μ(s) = 0 everywhere. Squashed entropy per dimension: −3.58 at log σ = −5, and its
    # maximum, 0.67, at log σ = 0 (a wider Gaussian piles tanh's mass at ±1 and has *less* entropy).
    with torch.no_grad():
        sac.actor.log_std.weight.zero_()
        sac.actor.log_std.bias.fill_(log_std)
        sac.actor.mu.weight.zero_()
        sac.actor.mu.bias.zero_()
    _fill_round(sac, np.random.default_rng(0), 4)
    before = sac.alpha
    stats = sac.update()
    assert (stats["policy/entropy"] - sac.target_entropy) * direction < -2.0
    assert (sac.alpha - before) * direction > 0
    # Adam's first step moves log ϑ by the learning rate, in the direction of −(H − H̄).
    assert math.log(sac.alpha / before) == pytest.approx(direction * sac.cfg.alpha_learning_rate, rel=1e-3)


def test_alpha_loss_gradient_is_entropy_excess():
    log_alpha = torch.tensor(0.3, requires_grad=True)
    logp = torch.tensor([-1.0, -3.0])  # entropy estimate 2
    alpha_loss(log_alpha, logp, target_entropy=-1.0).backward()
    assert log_alpha.grad.item() == pytest.approx(2.0 - (-1.0))


def test_fixed_alpha_stays_fixed_and_uniform_replay_switch():
    sac = SAC(4, 2, 8, SACConfig(**{**SMALL, "fixed_alpha": 0.05, "replay": "uniform"}), seed=0)
    assert isinstance(sac.replay, UniformReplay)
    _fill_round(sac, np.random.default_rng(0), 4)
    stats = sac.update()
    assert sac.alpha == pytest.approx(0.05) and math.isnan(stats["loss/alpha"])
    assert stats["replay/size"] == 64 and stats["replay/memory_bytes"] > 0
    hetero = SAC(4, 2, 8, SACConfig(**SMALL), seed=0)
    assert isinstance(hetero.replay, HeteroReplay) and hetero.replay.config.max_round_size == 64
    _fill_round(hetero, np.random.default_rng(0), 4)
    stats = hetero.update()
    expected = {"loss/q", "loss/actor", "loss/alpha", "policy/entropy", "policy/alpha", "replay/low_size",
                "replay/high_size", "replay/phi", "replay/memory_bytes"}
    assert expected <= set(stats) and all(np.isfinite(stats[k]) for k in expected)
    assert stats["replay/low_size"] + stats["replay/high_size"] == 64


def test_config_validation_names_the_field():
    for kwargs, field in [({"num_steps": 0}, "num_steps"), ({"gamma": 1.5}, "gamma"), ({"tau": 0.0}, "tau"),
                          ({"replay": "prioritised"}, "replay"), ({"fixed_alpha": -1.0}, "fixed_alpha"),
                          ({"batch_size": 2.5}, "batch_size"), ({"utd_ratio": 0}, "utd_ratio"),
                          ({"replay_baseline_rule": "median"}, "replay_baseline_rule"),
                          ({"critic_dtype": "float16"}, "critic_dtype"), ({"n_step": 0}, "n_step"),
                          ({"n_step": 9, "num_steps": 8}, "n_step")]:
        with pytest.raises(ValueError, match=f"SACConfig.{field}") as err:
            SACConfig(**kwargs)
        assert "\n" not in str(err.value)
    cfg = SACConfig()
    assert cfg.gamma == 0.98 and cfg.learning_rate == 3e-4 and cfg.hidden == (256, 256)
    assert cfg.gradient_steps(64) == round(cfg.utd_ratio * 512 * 64 / cfg.batch_size)


def test_bf16_critics_stay_close_to_float32_and_targets_follow():
    fp32 = SAC(55, 10, 4, SACConfig(**SMALL, critic_dtype="float32"), seed=0)
    bf16 = SAC(55, 10, 4, SACConfig(**SMALL, critic_dtype="bfloat16"), seed=0)
    assert fp32.critic.hidden_dtype is None and bf16.critic.hidden_dtype is torch.bfloat16
    assert bf16.critic_target.hidden_dtype is torch.bfloat16  # the target is a copy of the critic
    obs, action = torch.randn(256, 55), torch.rand(256, 10) * 2 - 1
    with torch.no_grad():
        q_exact, q_mixed = fp32.critic(obs, action), bf16.critic(obs, action)  # same seed: same weights
    for exact, mixed in zip(q_exact, q_mixed, strict=True):
        assert mixed.dtype == torch.float32
        assert (mixed - exact).abs().max().item() < 0.02 * exact.abs().max().item() + 1e-3


# -- determinism and resume ---------------------------------------------------------------------------
def _runner(path, seed=0, rounds=2, num_envs=4, n_step=1):
    env = PointTargetEnv(num_envs, seed=seed)
    sac = SAC(env.obs_dim, env.action_dim, env.num_envs, SACConfig(**{**SMALL, "n_step": n_step}), seed=seed)
    total = rounds * SMALL["num_steps"] * num_envs
    return Runner(env, sac, [], RunnerConfig(total, checkpoint_every=1, keep_checkpoints=10, progress=False), path,
                  {"seed": seed})


def _weights(runner):
    sac = runner.learner
    parts = [p.detach().flatten() for m in (sac.actor, sac.critic, sac.critic_target) for p in m.parameters()]
    return torch.cat([*parts, sac.log_alpha.detach().reshape(1), sac.normalizer.mean.float()])


def test_determinism_same_seed_same_weights(tmp_path):
    a, b, c = _runner(tmp_path / "a", seed=1), _runner(tmp_path / "b", seed=1), _runner(tmp_path / "c", seed=2)
    for r in (a, b, c):
        r.train()
    assert a.learner.updates == 2
    assert torch.equal(_weights(a), _weights(b))
    assert not torch.equal(_weights(a), _weights(c))


def _replay_arrays(sac):
    state = sac.replay.state_dict()
    return [state[pool]["data"][k] for pool in ("low", "high") for k in sorted(state[pool]["data"])]


@pytest.mark.parametrize("n_step", [1, 3])
def test_resume_is_bit_identical_including_replay_and_alpha(tmp_path, n_step):
    straight = _runner(tmp_path / "straight", rounds=4, n_step=n_step)
    straight.train()
    first = _runner(tmp_path / "resumed", rounds=2, n_step=n_step)
    first.train()
    second = _runner(tmp_path / "resumed", rounds=4, n_step=n_step)  # a new process would build these anew
    second.load(latest_checkpoint(tmp_path / "resumed"))
    second.train()
    assert torch.equal(_weights(straight), _weights(second))
    assert straight.learner.alpha == second.learner.alpha != SACConfig().init_alpha
    for x, y in zip(_replay_arrays(straight.learner), _replay_arrays(second.learner), strict=True):
        np.testing.assert_array_equal(x, y)
    assert straight.learner.rng.random() == second.learner.rng.random()
    assert torch.equal(torch.randn(3, generator=straight.learner.generator),
                       torch.randn(3, generator=second.learner.generator))


def test_pending_transition_survives_a_state_dict_round_trip():
    rng = np.random.default_rng(0)
    a = SAC(2, 1, 3, SACConfig(**SMALL), seed=0)
    obs = rng.standard_normal((3, 2)).astype(np.float32)
    a.act(obs)
    b = SAC(2, 1, 3, SACConfig(**SMALL), seed=5)
    b.load_state_dict(a.state_dict())
    outcome = (np.ones(3), np.zeros(3, bool), np.zeros(3, bool), {"final_obs": obs})
    a.process_step(*outcome)
    b.process_step(*outcome)
    for k, v in a.replay.filter.view().items():
        np.testing.assert_array_equal(v, b.replay.filter.view()[k])


# -- learning and export ------------------------------------------------------------------------------
def test_learns_tiny_task_within_seconds(tmp_path):
    env = PointTargetEnv(16, seed=0)
    cfg = SACConfig(hidden=(64, 64), num_steps=25, batch_size=256, utd_ratio=16.0, learning_rate=1e-3,
                    replay_capacity=20_000, warmup_steps=25)
    sac = SAC(2, 1, 16, cfg, seed=0)
    runner = Runner(env, sac, [], RunnerConfig(16 * 25 * 24, checkpoint_every=1000, progress=False), tmp_path, {})
    first = evaluate(sac.act_inference)
    runner.train()
    last = evaluate(sac.act_inference)
    # an untrained policy loses about 0.7 per step (≈ −40); reaching the target and staying earns ≈ −3
    assert first < -20 and last > 0.25 * first + 2, (first, last)
    assert sac.alpha < SACConfig().init_alpha  # ϑ was tuned down as the policy sharpened


def test_onnx_export_matches_torch(tmp_path):
    sac = SAC(55, 10, 4, SACConfig(**SMALL), seed=0)
    sac.normalizer.update(torch.randn(500, 55) * 3 + 1)
    policy = sac.export_policy()
    path = export_onnx(policy, 55, tmp_path / "policy.onnx")
    assert verify_onnx(policy, path, 55, samples=1000) <= 1e-5
    obs = np.random.default_rng(0).standard_normal((7, 55)).astype(np.float32)
    with torch.no_grad():
        np.testing.assert_allclose(policy(torch.from_numpy(obs)).numpy(), sac.act_inference(obs), rtol=1e-6)
    assert next(sac.actor.parameters()).device == sac.device  # exporting leaves the learner where it was


#: The point task's mirror: x -> -x and target -> -target, action -> -action.
_POINT_MIRROR = (np.array([0, 1]), np.array([-1.0, -1.0]), np.array([0]), np.array([-1.0]))


def test_the_symmetry_loss_makes_sacs_policy_symmetric(tmp_path):
    def asymmetry(coef):
        env = PointTargetEnv(16, seed=0)
        cfg = SACConfig(hidden=(64, 64), num_steps=25, batch_size=256, utd_ratio=8.0, learning_rate=1e-3,
                        replay_capacity=20_000, warmup_steps=25, symmetry_coef=coef)
        sac = SAC(2, 1, 16, cfg, seed=0, mirror=_POINT_MIRROR)
        last = Runner(env, sac, [], RunnerConfig(16 * 25 * 12, checkpoint_every=1000, progress=False),
                      tmp_path / str(coef), {}).train()
        obs = np.random.default_rng(1).uniform(-1, 1, size=(256, 2)).astype(np.float32)
        return float(np.abs(sac.act_inference(obs) + sac.act_inference(-obs)).mean()), last

    (without, stats_without), (with_loss, stats) = asymmetry(0.0), asymmetry(10.0)
    assert with_loss < 0.3 * without, (with_loss, without)
    assert stats["last"]["loss/symmetry"] < 0.01 and "loss/symmetry" not in stats_without["last"]
    with pytest.raises(ValueError, match="SACConfig.symmetry_coef > 0 needs the env's mirror"):
        SAC(2, 1, 4, SACConfig(symmetry_coef=0.5))
    with pytest.raises(ValueError, match="symmetry_coef must be >= 0"):
        SACConfig(symmetry_coef=-1.0)
