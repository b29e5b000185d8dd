"""The initial-state agent p_ω(s0) (§4.3, Eq. 9-10): it learns toward good starts, its gradient by hand,
the floor against collapse, exact round trips, config errors, and its place in the runner."""

import math

import numpy as np
import pytest

from learning.init_state import (
    InitStateConfig,
    InitStatePart,
    cell_value_gradient,
    entropy,
    entropy_floor_mix,
    entropy_gradient,
    sampling_probabilities,
    score_function_gradient,
)
from learning.runner import Runner, RunnerConfig
from tests.learning.toy_env import PointTargetEnv


def _play_round(part, n_episodes, reward_fn, rng):
    """The env's side: reset with the part's request, end the episode with return reward_fn(start)."""
    req = part.request(np.arange(n_episodes))
    returns = reward_fn(req["start_index"]) + 0.1 * rng.standard_normal(n_episodes)
    episodes = {"env_ids": np.arange(n_episodes), "return": returns, "length": np.full(n_episodes, 600.0),
                "completed": np.ones(n_episodes, bool), **req}
    part.on_episodes(episodes)
    return part.update()


@pytest.mark.parametrize("credit", ["cell", "shared"])
def test_shifts_probability_toward_good_starts(credit):
    part = InitStatePart(8, InitStateConfig(learning_rate=0.1, credit=credit, min_entropy=0.0, seed=0))
    good = lambda idx: np.where(idx < 2, 10.0, 0.0)  # noqa: E731
    assert part.probabilities()[:2].sum() == pytest.approx(0.25)
    rng = np.random.default_rng(0)
    for _ in range(40):
        stats = _play_round(part, 64, good, rng)
    assert part.probabilities()[:2].sum() > 0.8
    assert stats["init_state/episodes"] == 64 and stats["init_state/max_prob"] == pytest.approx(
        part.probabilities().max())
    assert stats["init_state/entropy"] < math.log(8) and 0 < stats["init_state/baseline"] < 10
    assert {f"init_state/prob_{k}" for k in range(8)} <= set(stats)


def test_one_update_matches_a_hand_computation():
    # K = 2, ω = 0 (p = ½, ½), episodes (k=0, G=3) and (k=1, G=1), b = 1, plain SGD, no bonus, no floor:
    # ∇ = ½[(e0 − p)(3 − 1) + (e1 − p)(1 − 1)] = ½ (½, −½) · 2 = (½, −½)  →  ω = lr · (½, −½).
    cfg = InitStateConfig(optimizer="sgd", learning_rate=0.2, initial_baseline=1.0, entropy_coef=0.0,
                          uniform_mix=0.0, baseline_decay=0.5, credit="shared", min_entropy=0.0, seed=0)
    part = InitStatePart(2, cfg)
    part.on_episodes({"start_index": np.array([0, 1]), "return": np.array([3.0, 1.0])})
    stats = part.update()
    np.testing.assert_allclose(part.logits, [0.1, -0.1])
    assert part.baseline == pytest.approx(0.5 * 1.0 + 0.5 * 2.0)  # running mean after the step
    assert stats["init_state/grad_norm"] == pytest.approx(math.sqrt(0.5))
    # With the floor ε the score is (1 − ε) p_k / q_k (e_k − p); at p uniform, q = p, so it scales by 1 − ε.
    np.testing.assert_allclose(score_function_gradient(np.zeros(2), [0, 1], [3.0, 1.0], 1.0, 0.2), [0.4, -0.4])


def test_cell_credit_matches_a_hand_computation():
    # K = 2, ω = 0, episodes (k=0, G=3), (k=1, G=1): μ̂ = (3, 1), p·μ̂ = 2, ∇ = ½ (3 − 2, 1 − 2) = (½, −½).
    cfg = InitStateConfig(optimizer="sgd", learning_rate=0.2, entropy_coef=0.0, uniform_mix=0.0,
                          baseline_decay=0.5, credit="cell", min_entropy=0.0, seed=0)
    part = InitStatePart(2, cfg)
    part.on_episodes({"start_index": np.array([0, 1]), "return": np.array([3.0, 1.0])})
    part.update()
    np.testing.assert_allclose(part.cell_values, [3.0, 1.0])
    np.testing.assert_allclose(part.logits, [0.1, -0.1])
    # A round with cell 0 alone (two episodes, mean 5): μ̂_0 = ½ · 3 + ½ · 5 = 4, cell 1 keeps its value.
    part.on_episodes({"start_index": np.array([0, 0]), "return": np.array([4.0, 6.0])})
    part.update()
    np.testing.assert_allclose(part.cell_values, [4.0, 1.0])
    # A cell never visited is credited with the mean of the known ones: no push on it.
    fresh = InitStatePart(3, cfg)
    fresh.on_episodes({"start_index": np.array([0, 1]), "return": np.array([3.0, 1.0])})
    grad = fresh.gradient(np.array([0, 1]), np.array([3.0, 1.0]), None, 0.0)  # before the values: all unknown
    np.testing.assert_allclose(grad[:-1], 0.0)
    fresh.update()
    assert math.isnan(fresh.cell_values[2]) and fresh.logits[0] > fresh.logits[2] > fresh.logits[1]


def test_cell_value_gradient_matches_finite_differences():
    rng = np.random.default_rng(2)
    logits, values, eps = rng.standard_normal(6), rng.standard_normal(6) * 10, 0.2

    def expected_return(w):
        return sampling_probabilities(w, eps) @ values

    h = 1e-6
    numeric = [(expected_return(logits + h * e) - expected_return(logits - h * e)) / (2 * h) for e in np.eye(6)]
    np.testing.assert_allclose(cell_value_gradient(logits, values, eps), numeric, atol=1e-6)


def test_entropy_floor_is_the_smallest_mixture_that_meets_it():
    # K = 2, p = (1, 0): H((1 − λ/2, λ/2)) = ½ log 2 has the root λ/2 = 0.1100279 (binary entropy 0.5 bits).
    lam = entropy_floor_mix(np.array([1.0, 0.0]), 0.5)
    assert lam / 2 == pytest.approx(0.1100279, abs=1e-6)
    assert entropy_floor_mix(np.full(4, 0.25), 1.0) == 0.0  # the uniform distribution meets every floor
    assert entropy_floor_mix(np.array([1.0, 0, 0, 0]), 1.0) == pytest.approx(1.0, abs=1e-6)  # only uniform meets 1
    p = np.random.default_rng(0).dirichlet(np.full(10, 0.05))
    lam = entropy_floor_mix(p, 0.9)
    assert entropy((1 - lam) * p + lam / 10) == pytest.approx(0.9 * math.log(10), abs=1e-7)
    assert entropy((1 - lam + 1e-4) * p + (lam - 1e-4) / 10) < 0.9 * math.log(10)


def test_entropy_floor_holds_when_one_start_pays_everything():
    part = InitStatePart(16, InitStateConfig(learning_rate=0.5, min_entropy=0.8, seed=0))
    rng = np.random.default_rng(0)
    for _ in range(100):
        _play_round(part, 32, lambda idx: np.where(idx == 0, 1000.0, 0.0), rng)
    p = sampling_probabilities(part.logits, 0.0)
    assert entropy(p) >= 0.8 * math.log(16) - 1e-7 and part.entropy() >= 0.8 * math.log(16) - 1e-7
    assert np.argmax(p) == 0 and p[0] > 0.3  # the agent still prefers the start that pays, within the floor


def test_mixture_score_matches_finite_differences():
    rng = np.random.default_rng(1)
    logits, eps = rng.standard_normal(5), 0.1
    idx, ret = np.array([0, 3, 3, 4]), np.array([1.0, -2.0, 0.5, 3.0])
    analytic = score_function_gradient(logits, idx, ret, 0.25, eps)

    def objective(w):
        return np.mean(np.log(sampling_probabilities(w, eps)[idx]) * (ret - 0.25))

    h = 1e-6
    numeric = [(objective(logits + h * e) - objective(logits - h * e)) / (2 * h) for e in np.eye(5)]
    np.testing.assert_allclose(analytic, numeric, atol=1e-7)

    def entropy(w):
        p = sampling_probabilities(w, 0.0)
        return -(p * np.log(p)).sum()

    numeric = [(entropy(logits + h * e) - entropy(logits - h * e)) / (2 * h) for e in np.eye(5)]
    np.testing.assert_allclose(entropy_gradient(logits), numeric, atol=1e-7)


def test_floor_keeps_every_start_possible():
    cfg = InitStateConfig(learning_rate=0.5, uniform_mix=0.05, entropy_coef=0.01, min_entropy=0.0, seed=0)
    part = InitStatePart(16, cfg)
    rng = np.random.default_rng(0)
    for _ in range(100):  # only start 0 pays: without a floor q would collapse onto it
        _play_round(part, 32, lambda idx: np.where(idx == 0, 100.0, 0.0), rng)
    q = part.probabilities()
    assert q[0] > 0.9 and q.min() >= 0.05 / 16 - 1e-12
    # The entropy bonus alone: E[G] + βH peaks at q ∝ exp(G / β), so with a return gap of 1 and β = 0.5 every
    # other start keeps about e^−2 of start 0's probability (β is in return units: 0.01 would allow e^−100).
    bonus = InitStatePart(16, InitStateConfig(learning_rate=0.2, uniform_mix=0.0, entropy_coef=0.5, min_entropy=0.0,
                                              credit="shared", seed=0))
    for _ in range(150):
        _play_round(bonus, 64, lambda idx: np.where(idx == 0, 1.0, 0.0), rng)
    q = bonus.probabilities()
    optimum = np.r_[1.0, np.full(15, math.exp(-2.0))] / (1 + 15 * math.exp(-2.0))
    assert q.min() > 0.01 and q[0] > 0.1
    np.testing.assert_allclose(q, optimum, atol=0.05)


def test_state_dict_round_trip_gives_identical_samples():
    cfg = InitStateConfig(learn_perturbation=True, seed=3)
    a = InitStatePart(6, cfg)
    rng = np.random.default_rng(0)
    for _ in range(3):
        _play_round(a, 20, lambda idx: idx.astype(float), rng)
    req = a.request(np.arange(5))
    a.on_episodes({"start_index": req["start_index"], "return": np.ones(5), "perturbation": req["perturbation"]})
    state = a.state_dict()
    b = InitStatePart(6, InitStateConfig(learn_perturbation=True, seed=99))
    b.load_state_dict(state)
    for _ in range(2):
        ra, rb = a.request(np.arange(7)), b.request(np.arange(7))
        np.testing.assert_array_equal(ra["start_index"], rb["start_index"])
        np.testing.assert_array_equal(ra["perturbation"], rb["perturbation"])
    assert a.update() == b.update()  # the pending episodes travelled too
    np.testing.assert_array_equal(a.logits, b.logits)
    with pytest.raises(ValueError, match="missing key 'baseline'"):
        b.load_state_dict({k: v for k, v in state.items() if k != "baseline"})
    with pytest.raises(ValueError, match="logits shape"):
        InitStatePart(5, cfg).load_state_dict(state)


def test_requests_and_learned_perturbation():
    cfg = InitStateConfig(learn_perturbation=True, learning_rate=0.05, seed=0)
    part = InitStatePart(40, cfg)
    req = part.request(np.arange(1000))
    assert req["start_index"].dtype == np.int64 and req["start_index"].shape == (1000,)
    assert req["start_index"].min() >= 0 and req["start_index"].max() < 40
    assert np.all(req["perturbation"] >= 0)
    assert np.median(req["perturbation"]) == pytest.approx(cfg.init_perturbation, rel=0.1)
    rng = np.random.default_rng(0)
    for _ in range(30):  # smaller perturbations give higher returns: σ_p should shrink
        req = part.request(np.arange(64))
        ret = -req["perturbation"] / cfg.init_perturbation + 0.05 * rng.standard_normal(64)
        part.on_episodes({"start_index": req["start_index"], "return": ret, "perturbation": req["perturbation"]})
        stats = part.update()
    assert part.perturbation_scale < 0.6 * cfg.init_perturbation
    assert stats["init_state/perturbation"] == part.perturbation_scale
    assert "init_state/top10_share" in stats and "init_state/prob_0" not in stats  # K > 32: a summary


def test_marginals_and_unknown_episodes():
    part = InitStatePart(12, InitStateConfig(seed=0))
    part.logits[:] = np.arange(12) / 4.0
    gait, phase = part.marginals((3, 4))
    np.testing.assert_allclose(gait, part.probabilities().reshape(3, 4).sum(1))
    np.testing.assert_allclose(phase.sum(), 1.0)
    part.on_episodes({"start_index": np.array([-1, 2]), "return": np.array([5.0, 1.0])})  # −1: not ours
    assert part.update()["init_state/episodes"] == 1
    with pytest.raises(ValueError, match="lack 'start_index'"):
        part.on_episodes({"return": np.array([1.0])})
    with pytest.raises(ValueError, match="shape"):
        part.marginals((5, 5))


def test_config_validation_names_the_field():
    for kwargs, field in [({"learning_rate": 0.0}, "learning_rate"), ({"optimizer": "rmsprop"}, "optimizer"),
                          ({"baseline_decay": 1.0}, "baseline_decay"), ({"uniform_mix": 1.5}, "uniform_mix"),
                          ({"entropy_coef": -1.0}, "entropy_coef"), ({"perturbation_spread": 0.0},
                                                                      "perturbation_spread"),
                          ({"credit": "global"}, "credit"), ({"min_entropy": 1.5}, "min_entropy"),
                          ({"min_entropy": float("nan")}, "min_entropy")]:
        with pytest.raises(ValueError, match=f"InitStateConfig.{field}") as err:
            InitStateConfig(**kwargs)
        assert "\n" not in str(err.value)
    with pytest.raises(ValueError, match="num_candidates"):
        InitStatePart(0)


class _BankEnv(PointTargetEnv):
    """PointTargetEnv whose resets honour ``start_index``: start k puts the point on the target iff k < 2."""

    def __init__(self, num_envs, seed=0):
        super().__init__(num_envs, seed=seed, episode_steps=10)
        self.start = np.full(num_envs, -1)

    def _reset(self, ids):
        super()._reset(ids)
        if self._request is not None:
            self.start[ids] = self._request(ids)["start_index"]
            near = self.start[ids] < 2
            self.x[ids] = np.where(near, self.target[ids], self.target[ids] + 1.5)

    def step(self, actions):
        ended = self.t + 1 >= self.episode_steps
        starts = self.start[ended].copy()
        out = super().step(actions)
        if "episodes" in out[4]:
            out[4]["episodes"]["start_index"] = starts
        return out


class _StillLearner:
    """Agent 1 frozen at 'do nothing', so that only agent 2 can raise the shared return."""

    name = "still"

    def __init__(self, num_envs, num_steps):
        self.num_envs, self.num_steps, self.steps = num_envs, num_steps, 0

    def act(self, obs):
        return np.zeros((len(obs), 1), np.float32)

    def process_step(self, rewards, terminated, truncated, info):
        self.steps += 1

    @property
    def ready(self):
        return self.steps % self.num_steps == 0

    def update(self, last_obs):
        return {}

    def state_dict(self):
        return {"steps": self.steps}

    def load_state_dict(self, state):
        self.steps = state["steps"]


def test_part_learns_through_the_runner(tmp_path):
    env = _BankEnv(16)
    part = InitStatePart(8, InitStateConfig(learning_rate=0.2, min_entropy=0.0, seed=0))
    learner = _StillLearner(16, 20)
    runner = Runner(env, learner, [part], RunnerConfig(16 * 20 * 15, checkpoint_every=1000, progress=False), tmp_path,
                    {})
    runner.train()
    assert part.probabilities()[:2].sum() > 0.8
    assert part.updates == 15


def test_log_histograms_writes_tensorboard_events(tmp_path):
    from torch.utils.tensorboard import SummaryWriter

    part = InitStatePart(6, InitStateConfig(seed=0))
    part.logits[:] = np.arange(6.0)
    writer = SummaryWriter(str(tmp_path))
    part.log_histograms(writer, step=3, shape=(2, 3), names=("gait", "phase"))
    writer.close()
    assert any(p.name.startswith("events.out.tfevents") and p.stat().st_size > 0 for p in tmp_path.iterdir())
