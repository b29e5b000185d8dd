"""The learning stack: GAE and bootstrapping by hand, PPO loss pieces, determinism, resume, checkpoints."""

import math

import numpy as np
import pytest
import torch

from learning.checkpoint import CheckpointError, latest_checkpoint, load_checkpoint
from learning.export import export_onnx, verify_onnx
from learning.networks import RunningNormalizer, critic_hidden_dtype, forward_mixed, mlp, native_bf16_matmul
from learning.ppo import (
    ASYNC_STATS,
    PPO,
    PPOConfig,
    clipped_surrogate_loss,
    clipped_value_loss,
    gaussian_kl,
    gaussian_log_prob_from_noise,
)
from learning.runner import Runner, RunnerConfig
from learning.storage import gae
from learning.symmetry import symmetry_loss
from tests.learning.toy_env import PointTargetEnv, evaluate


def test_gae_by_hand():
    gamma, lam = 0.9, 0.8
    rewards = torch.tensor([[1.0], [2.0], [3.0]])
    values = torch.tensor([[0.5], [0.4], [0.3]])
    dones = torch.tensor([[0.0], [1.0], [0.0]])
    last = torch.tensor([0.2])
    adv, ret = gae(rewards, values, dones, last, gamma, lam)
    d2 = 3.0 + 0.9 * 0.2 - 0.3  # no done after step 2
    a2 = d2
    d1 = 2.0 - 0.4  # episode ended after step 1: no bootstrap, no carry
    a1 = d1
    d0 = 1.0 + 0.9 * 0.4 - 0.5
    a0 = d0 + 0.9 * 0.8 * a1
    np.testing.assert_allclose(adv[:, 0].numpy(), [a0, a1, a2], rtol=1e-6)
    np.testing.assert_allclose(ret[:, 0].numpy(), [a0 + 0.5, a1 + 0.4, a2 + 0.3], rtol=1e-6)


def test_time_out_bootstrapping():
    ppo = PPO(2, 1, 3, PPOConfig(num_steps=4, gamma=0.9), seed=0)
    obs = np.zeros((3, 2), dtype=np.float32)
    ppo.act(obs)
    final = np.array([[0.3, -0.2], [1.0, 1.0], [0.5, 0.5]], dtype=np.float32)
    rewards = np.array([1.0, 1.0, 1.0])
    terminated = np.array([False, True, False])
    truncated = np.array([True, False, False])
    ppo.process_step(rewards, terminated, truncated, {"final_obs": final})
    with torch.no_grad():
        v_final = ppo.model.critic(ppo.model.normalizer(torch.from_numpy(final)))
    stored = ppo.storage.rewards[0]
    assert stored[0].item() == pytest.approx(1.0 + 0.9 * v_final[0].item(), rel=1e-6)  # time-out: bootstrapped
    assert stored[1].item() == pytest.approx(1.0) and stored[2].item() == pytest.approx(1.0)  # fall / running
    assert ppo.storage.dones[0].tolist() == [1.0, 1.0, 0.0]


def test_ppo_loss_pieces_by_hand():
    old = torch.log(torch.tensor([0.5, 0.5]))
    new = torch.log(torch.tensor([0.75, 0.25]))  # ratios 1.5 and 0.5
    adv = torch.tensor([1.0, 1.0])
    # min(1.5*1, 1.2*1) = 1.2 ; min(0.5, 0.8) = 0.5 -> loss = -(1.2 + 0.5)/2
    assert clipped_surrogate_loss(new, old, adv, 0.2).item() == pytest.approx(-0.85)
    adv = torch.tensor([-1.0, -1.0])  # min(-1.5, -1.2) = -1.5 ; min(-0.5, -0.8) = -0.8
    assert clipped_surrogate_loss(new, old, adv, 0.2).item() == pytest.approx(1.15)
    # importance-weighted (a lagged update): -(0.5 * -1.5 + 1.0 * -0.8) / 2
    assert clipped_surrogate_loss(new, old, adv, 0.2, torch.tensor([0.5, 1.0])).item() == pytest.approx(0.775)
    v, v_old, ret = torch.tensor([2.0]), torch.tensor([1.0]), torch.tensor([3.0])
    # unclipped (2-3)^2 = 1 ; clipped 1.2 -> (1.2-3)^2 = 3.24 ; max = 3.24
    assert clipped_value_loss(v, v_old, ret, 0.2).item() == pytest.approx(3.24)
    mu0, s0, mu1, s1 = torch.tensor([[0.0, 1.0]]), torch.tensor([[1.0, 0.5]]), torch.tensor([[0.5, 1.0]]), torch.tensor(
        [[2.0, 0.5]])
    expected = torch.distributions.kl_divergence(torch.distributions.Normal(mu0, s0),
                                                 torch.distributions.Normal(mu1, s1)).sum()
    assert gaussian_kl(mu0, s0, mu1, s1).item() == pytest.approx(expected.item(), rel=1e-6)


def test_log_prob_from_noise_matches_normal():
    mean, log_std = torch.tensor([[0.3, -1.0, 2.0]]), torch.tensor([-2.0, 0.0, 0.5])
    noise = torch.tensor([[1.5, -0.2, 0.0]])
    std = log_std.exp()
    expected = torch.distributions.Normal(mean, std).log_prob(mean + std * noise).sum(-1)
    # by hand: -0.5 * (2.25 + 0.04 + 0) - (-2 + 0 + 0.5) - 1.5 * log(2π)
    by_hand = -0.5 * 2.29 + 1.5 - 1.5 * math.log(2 * math.pi)
    assert gaussian_log_prob_from_noise(noise, log_std).item() == pytest.approx(by_hand, abs=1e-6)
    assert gaussian_log_prob_from_noise(noise, log_std).item() == pytest.approx(expected.item(), abs=1e-5)


def test_mixed_precision_critic_keeps_float32_outputs():
    torch.manual_seed(0)
    net, x = mlp(55, (256, 256), 1), torch.randn(512, 55)
    exact = net(x)
    assert torch.equal(forward_mixed(net, x, None), exact)
    mixed = forward_mixed(net, x, torch.bfloat16)
    assert mixed.dtype == torch.float32
    # bf16 hidden layers: a few parts per thousand of the output scale, not bf16's rounding of the output itself
    assert (mixed - exact).abs().max().item() < 0.02 * exact.abs().max().item() + 1e-3
    mixed.sum().backward()
    assert all(p.grad is not None and p.grad.dtype == torch.float32 for p in net.parameters())
    assert critic_hidden_dtype("float32", torch.device("cpu")) is None
    assert critic_hidden_dtype("bfloat16", torch.device("cpu")) is torch.bfloat16
    expected_auto = torch.bfloat16 if native_bf16_matmul() else None
    assert critic_hidden_dtype("auto", torch.device("cpu")) is expected_auto
    assert critic_hidden_dtype("auto", torch.device("cuda")) is None


def test_running_normalizer_matches_numpy():
    rng = np.random.default_rng(0)
    data = rng.normal(3.0, 2.0, size=(1000, 4))
    norm = RunningNormalizer(4)
    for chunk in np.array_split(data, 7):
        norm.update(torch.from_numpy(chunk))
    np.testing.assert_allclose(norm.mean.numpy(), data.mean(0), rtol=1e-6)
    np.testing.assert_allclose(norm.var.numpy(), data.var(0), rtol=1e-5)


def _runner(tmp_path, seed=0, total=4 * 16 * 8, num_envs=16, async_update=False):
    env = PointTargetEnv(num_envs, seed=seed)
    cfg = PPOConfig(num_steps=16, epochs=2, num_minibatches=2, async_update=async_update)
    ppo = PPO(env.obs_dim, env.action_dim, env.num_envs, cfg, seed=seed)
    return Runner(env, ppo, [], RunnerConfig(total, checkpoint_every=1, keep_checkpoints=10, progress=False), tmp_path,
                  {"seed": seed})


def _weights(runner):
    return torch.cat([p.detach().flatten() for p in runner.learner.model.parameters()])


def test_determinism_same_seed_same_weights(tmp_path):
    a = _runner(tmp_path / "a", seed=1, total=2 * 16 * 16)
    a.train()
    b = _runner(tmp_path / "b", seed=1, total=2 * 16 * 16)
    b.train()
    c = _runner(tmp_path / "c", seed=2, total=2 * 16 * 16)
    c.train()
    assert torch.equal(_weights(a), _weights(b))
    assert not torch.equal(_weights(a), _weights(c))


def test_resume_is_bit_identical(tmp_path):
    straight = _runner(tmp_path / "straight", total=4 * 16 * 16)
    straight.train()
    first = _runner(tmp_path / "resumed", total=2 * 16 * 16)
    first.train()
    second = _runner(tmp_path / "resumed", total=4 * 16 * 16)  # a new process would build these objects anew
    second.load(latest_checkpoint(tmp_path / "resumed"))
    second.train()
    assert torch.equal(_weights(straight), _weights(second))


def test_budgets_by_hand():
    cfg = RunnerConfig(1000, max_wall_time=60.0)
    assert cfg.budget_spent(999, 59.9) is None
    assert cfg.budget_spent(1000, 0.0) == "samples" and cfg.budget_spent(1000, 61.0) == "samples"
    assert cfg.budget_spent(10, 60.0) == "wall_time"
    assert RunnerConfig(1000).budget_spent(10, 1e9) is None  # no wall-time budget
    for bad in (0.0, -1.0, math.inf, math.nan, True, "60"):
        with pytest.raises(ValueError, match="RunnerConfig.max_wall_time"):
            RunnerConfig(1000, max_wall_time=bad)


def test_a_wall_time_budget_ends_the_run_at_an_iteration_and_a_larger_one_continues_it(tmp_path):
    env = PointTargetEnv(4, seed=0)
    ppo = PPO(env.obs_dim, env.action_dim, 4, PPOConfig(num_steps=16, epochs=1, num_minibatches=1), seed=0)
    cfg = RunnerConfig(100 * 4 * 16, checkpoint_every=10, progress=False, max_wall_time=1e-9)
    summary = Runner(env, ppo, [], cfg, tmp_path, {}).train()
    # any iteration takes longer than a nanosecond: one iteration, then the budget is spent
    assert (summary["reason"], summary["budget"], summary["iteration"]) == ("done", "wall_time", 1)
    assert summary["samples"] == 4 * 16 and summary["wall_time"] > 1e-9
    again = Runner(env, ppo, [], RunnerConfig(100 * 4 * 16, progress=False, max_wall_time=1e-9), tmp_path, {})
    again.load(latest_checkpoint(tmp_path))
    assert again.train()["iteration"] == 1  # resumed with the budget spent: nothing more
    longer = Runner(env, ppo, [], RunnerConfig(3 * 4 * 16, progress=False, max_wall_time=3600.0), tmp_path, {})
    longer.load(latest_checkpoint(tmp_path))
    assert longer.train() | {"last": None} == {"reason": "done", "budget": "samples", "last": None,
                                               "samples": 3 * 4 * 16, "iteration": 3,
                                               "wall_time": longer.wall_time}


def test_interrupted_mid_iteration_resumes_exactly(tmp_path):
    straight = _runner(tmp_path / "straight", total=3 * 16 * 16)
    straight.train()
    interrupted = _runner(tmp_path / "cut", total=3 * 16 * 16)
    original_step = interrupted.env.step
    calls = {"n": 0}

    def step_then_signal(actions):
        calls["n"] += 1
        if calls["n"] == 21:  # mid-way through the second iteration, as SIGTERM would
            interrupted.request_stop()
        return original_step(actions)

    interrupted.env.step = step_then_signal
    summary = interrupted.train()
    assert summary["reason"] == "signal" and interrupted.iteration == 1
    resumed = _runner(tmp_path / "cut", total=3 * 16 * 16)
    resumed.load(latest_checkpoint(tmp_path / "cut"))
    resumed.train()
    assert torch.equal(_weights(straight), _weights(resumed))


def test_async_update_is_deterministic_and_resumes_bit_identically(tmp_path):
    a = _runner(tmp_path / "a", total=4 * 16 * 16, async_update=True)
    a.train()
    b = _runner(tmp_path / "b", total=4 * 16 * 16, async_update=True)
    b.train()
    serial = _runner(tmp_path / "serial", total=4 * 16 * 16)
    serial.train()
    assert torch.equal(_weights(a), _weights(b))
    assert not torch.equal(_weights(a), _weights(serial))  # one iteration of policy lag changes what is learned
    first = _runner(tmp_path / "resumed", total=2 * 16 * 16, async_update=True)
    first.train()
    second = _runner(tmp_path / "resumed", total=4 * 16 * 16, async_update=True)
    second.load(latest_checkpoint(tmp_path / "resumed"))
    second.train()
    assert torch.equal(_weights(a), _weights(second))
    with pytest.raises(CheckpointError, match="async_update differs"):
        _runner(tmp_path / "mixed", total=4 * 16 * 16).load(latest_checkpoint(tmp_path / "resumed"))
    tuned = _runner(tmp_path / "tuned", total=16 * 16, async_update=True)
    tuned.init_from(tmp_path / "resumed")  # fine-tuning acts with the weights it starts from
    for behaviour, model in zip(tuned.learner.behaviour.parameters(), tuned.learner.model.parameters(), strict=True):
        assert torch.equal(behaviour, model)
    assert torch.equal(_weights(tuned), _weights(second))


def test_async_update_acts_with_the_previous_update_and_logs_one_iteration_late():
    ppo = PPO(2, 1, 4, PPOConfig(num_steps=2, epochs=1, num_minibatches=1, async_update=True), seed=0)
    obs = np.ones((4, 2), dtype=np.float32)

    def rollout():
        for _ in range(2):
            ppo.act(obs)
            ppo.process_step(np.ones(4), np.zeros(4, bool), np.zeros(4, bool), {"final_obs": obs})

    def actor(model):
        return torch.cat([p.detach().flatten() for p in model.actor.parameters()])

    rollout()
    first = ppo.update(obs)  # starts learning from rollout 1 and returns at once
    assert set(first) == set(ASYNC_STATS) and all(math.isnan(v) for v in first.values())
    before = actor(ppo.behaviour)
    rollout()  # collected by the initial policy while rollout 1 is learned from
    second = ppo.update(obs)  # rollout 1's statistics; the behaviour model takes its result
    assert all(math.isfinite(second[k]) for k in ASYNC_STATS)
    assert 0.0 < second["policy/importance_weight"] <= 1.0
    assert not torch.equal(actor(ppo.behaviour), before)


def test_bad_checkpoints_give_one_line_errors(tmp_path):
    runner = _runner(tmp_path / "run", total=16 * 16)
    runner.train()
    good = latest_checkpoint(tmp_path / "run")
    empty = tmp_path / "empty.pt"
    empty.write_bytes(b"")
    truncated = tmp_path / "truncated.pt"
    truncated.write_bytes(good.read_bytes()[: good.stat().st_size // 2])
    cases = {empty: "empty file", truncated: "truncated or corrupt", tmp_path / "nope.pt": "not found"}
    for path, reason in cases.items():
        with pytest.raises(CheckpointError) as err:
            runner.load(path)
        assert str(path) in str(err.value) and reason in str(err.value) and "\n" not in str(err.value)
    data = load_checkpoint(good)
    del data["algo"]
    missing = tmp_path / "missing.pt"
    torch.save(data, missing)
    with pytest.raises(CheckpointError, match="missing key 'algo'"):
        runner.load(missing)
    data = load_checkpoint(good)
    data["algo"]["model"]["actor.mean.0.weight"] = torch.zeros(3, 3)
    wrong = tmp_path / "wrong.pt"
    torch.save(data, wrong)
    with pytest.raises(CheckpointError) as err:
        runner.load(wrong)
    assert "wrong shape" in str(err.value) and str(wrong) in str(err.value) and "\n" not in str(err.value)


@pytest.mark.parametrize("async_update", [False, True])
def test_learns_tiny_task_within_seconds(tmp_path, async_update):
    env = PointTargetEnv(32, seed=0)
    ppo = PPO(2, 1, 32, PPOConfig(num_steps=50, epochs=5, num_minibatches=4, learning_rate=1e-3, hidden=(64, 64),
                                  async_update=async_update), seed=0)
    runner = Runner(env, ppo, [], RunnerConfig(32 * 50 * 40, checkpoint_every=1000, progress=False), tmp_path, {})
    first = evaluate(ppo.act_inference)
    runner.train()
    last = evaluate(ppo.act_inference)
    # random policy: about -0.67 per step; the optimum is near 0 once the point reaches the target
    assert first < -20 and last > 0.5 * first + 12, (first, last)


def test_onnx_export_matches_torch(tmp_path):
    ppo = PPO(55, 10, 4, PPOConfig(num_steps=4), seed=0)
    ppo.model.normalizer.update(torch.randn(500, 55) * 3 + 1)
    policy = ppo.export_policy()
    path = export_onnx(policy, 55, tmp_path / "policy.onnx")
    assert verify_onnx(policy, path, 55, samples=1000) <= 1e-5


def test_config_validation():
    with pytest.raises(ValueError, match="num_steps"):
        PPOConfig(num_steps=0)
    with pytest.raises(ValueError, match="gamma"):
        PPOConfig(gamma=1.5)
    with pytest.raises(ValueError, match="critic_dtype"):
        PPOConfig(critic_dtype="float16")
    assert math.isclose(PPOConfig().gamma, 0.98) and PPOConfig().learning_rate == 3e-4


def test_runner_logs_the_envs_own_time_split(tmp_path):
    import csv
    import time

    class TimedEnv(PointTargetEnv):
        """Sleeps 2 ms per step in 'physics' and counts it, as the walking task's timings do."""

        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            self.timings = {"physics": 0.0}

        def step(self, actions):
            t0 = time.perf_counter()
            time.sleep(0.002)
            self.timings["physics"] += time.perf_counter() - t0
            return super().step(actions)

    env = TimedEnv(16, seed=0)
    ppo = PPO(env.obs_dim, env.action_dim, env.num_envs, PPOConfig(num_steps=16, epochs=1, num_minibatches=1))
    Runner(env, ppo, [], RunnerConfig(2 * 16 * 16, progress=False), tmp_path, {}).train()
    with (tmp_path / "metrics.csv").open() as f:
        rows = list(csv.DictReader(f))
    for row in rows:
        physics, whole = float(row["perf/env_physics_share"]), float(row["perf/env_share"])
        assert 0.0 < physics <= whole <= 1.0  # the env's part is inside its step, the step inside the iteration
        total = whole + float(row["perf/inference_share"]) + float(row["perf/update_share"])
        assert 0.5 < total <= 1.0 + 1e-6


#: The point task's mirror: x -> -x and target -> -target, action -> -action.
_POINT_MIRROR = (np.array([0, 1]), np.array([-1.0, -1.0]), np.array([0]), np.array([-1.0]))


def test_symmetry_loss_by_hand():
    ppo = PPO(2, 1, 4, PPOConfig(num_steps=4, hidden=(8,), symmetry_coef=1.0), seed=0, mirror=_POINT_MIRROR)
    ppo.model.normalizer.update(torch.tensor([[0.5, -1.0], [1.5, 3.0]]))
    raw = torch.tensor([[0.2, -0.7], [1.0, 0.4]])
    z = ppo.model.normalizer(raw)
    torch.testing.assert_close(ppo.model.normalizer.denormalize(z), raw)
    mu = ppo.model.policy_mean(raw)
    expected = ((ppo.model.policy_mean(-raw) - (-mu)) ** 2).mean()
    torch.testing.assert_close(symmetry_loss(ppo.model.actor.mu, ppo.model.normalizer, z, mu, ppo.mirror), expected)


def test_symmetry_loss_makes_the_policy_symmetric(tmp_path):
    def asymmetry(coef):
        env = PointTargetEnv(32, seed=0)
        ppo = PPO(2, 1, 32, PPOConfig(num_steps=50, learning_rate=1e-3, hidden=(64, 64), symmetry_coef=coef), seed=0,
                  mirror=_POINT_MIRROR)
        runner = Runner(env, ppo, [], RunnerConfig(32 * 50 * 10, checkpoint_every=1000, progress=False),
                        tmp_path / str(coef), {})
        last = runner.train()
        obs = np.random.default_rng(1).uniform(-1, 1, size=(256, 2)).astype(np.float32)
        return float(np.abs(ppo.act_inference(obs) + ppo.act_inference(-obs)).mean()), last

    (without, _), (with_loss, stats) = asymmetry(0.0), asymmetry(10.0)
    assert with_loss < 0.3 * without, (with_loss, without)
    assert stats["last"]["loss/symmetry"] < 0.01


def test_symmetry_needs_a_valid_mirror():
    with pytest.raises(ValueError, match="needs the env's mirror"):
        PPO(2, 1, 4, PPOConfig(symmetry_coef=0.5))
    with pytest.raises(ValueError, match="observation mirror must be a permutation"):
        PPO(2, 1, 4, PPOConfig(symmetry_coef=0.5), mirror=(np.array([0, 0]), np.ones(2), np.array([0]), np.ones(1)))
    with pytest.raises(ValueError, match="symmetry_coef must be >= 0"):
        PPOConfig(symmetry_coef=-1.0)


def test_more_minibatches_than_transitions_is_one_line():
    from learning.ppo import PPO, PPOConfig

    with pytest.raises(ValueError, match=r"num_minibatches = 100000 exceeds the 32 transitions of a rollout"):
        PPO(obs_dim=3, action_dim=2, num_envs=2, cfg=PPOConfig(num_steps=16, num_minibatches=100_000), device="cpu")
