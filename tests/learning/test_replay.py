"""Heterogeneous replay of §4.4 (Eq. 11-12) and the uniform ablation buffer, on hand-made transitions."""

import numpy as np
import pytest

from learning.replay import (
    HeteroReplay,
    HeteroReplayConfig,
    UniformReplay,
    UniformReplayConfig,
)
from learning.ring_buffer import RingBuffer


def _batch(obs, act, ids=None):
    """Transitions with obs/action as given; reward carries an id so we can tell them apart."""
    obs = np.asarray(obs, dtype=np.float32).reshape(len(obs), -1)
    act = np.asarray(act, dtype=np.float32).reshape(len(act), -1)
    n = len(obs)
    ids = np.arange(n, dtype=np.float32) if ids is None else np.asarray(ids, dtype=np.float32)
    return {
        "obs": obs,
        "action": act,
        "reward": ids,
        "next_obs": obs + 1.0,
        "done": np.zeros(n, np.float32),
        "time_out": np.zeros(n, np.float32),
    }


def _replay(obs_dim=2, act_dim=1, **kw):
    base = dict(low_capacity=16, high_capacity=16, alpha=0.6, max_round_size=16)
    base.update(kw)
    return HeteroReplay(HeteroReplayConfig(**base), obs_dim, act_dim)


def _ids(buf):
    return sorted(buf.view()["reward"].tolist())


def test_pool_assignment_and_threshold_first_round():
    r = _replay()
    # baseline = first transition: s_o = (0, 0), a_o = 0
    # d = [0, |(3,4)| = 5, |(1,0)| + |1| = 2, |(0,6)| + |-3| = 9]  ->  phi = 16 / 4 = 4
    r.add(_batch([[0, 0], [3, 4]], [[0], [0]], ids=[0, 1]))
    r.add(_batch([[1, 0], [0, 6]], [[1], [-3]], ids=[2, 3]))
    r.end_round()
    s = r.stats()
    assert s["replay/phi"] == pytest.approx(4.0)
    assert _ids(r.low) == [0, 2]  # d = 0, 2 < 4
    assert _ids(r.high) == [1, 3]  # d = 5, 9 >= 4
    assert s["replay/high_share"] == 0.5
    assert s["replay/dist_min"] == 0.0 and s["replay/dist_max"] == pytest.approx(9.0)
    assert r.filter.size == 0 and len(r) == 4
    # next baseline: |d - phi| = [4, 1, 2, 5] -> transition 1, s = (3, 4), a = 0
    np.testing.assert_array_equal(r.baseline_obs, [3, 4])
    np.testing.assert_array_equal(r.baseline_action, [0])
    assert s["replay/baseline_index"] == 1.0


def test_baseline_update_drives_second_round():
    r = _replay()
    r.add(_batch([[0, 0], [3, 4], [1, 0], [0, 6]], [[0], [0], [1], [-3]]))
    r.end_round()  # baseline becomes s = (3, 4), a = 0
    # against (3, 4), 0:  d = [0, 1, 5, 2]  ->  phi = 2;  d = 2 ties into HIGH (d >= phi)
    # (against the old baseline (0, 0), 0 the split would be d = [5, 6, 0, 6.7] instead)
    r.add(_batch([[3, 4], [3, 4], [0, 0], [3, 6]], [[0], [1], [0], [0]], ids=[10, 11, 12, 13]))
    r.end_round()
    assert r.stats()["replay/phi"] == pytest.approx(2.0)
    assert _ids(r.low) == [0, 2, 10, 11]
    assert _ids(r.high) == [1, 3, 12, 13]
    # |d - phi| = [2, 1, 3, 0] -> transition 13, s = (3, 6)
    np.testing.assert_array_equal(r.baseline_obs, [3, 6])
    assert r.rounds == 2


def test_centroid_baseline_rule():
    obs, act = [[0, 0], [4, 0], [0, 4], [3, 3]], [[0]] * 4
    # mean_distance: d = [0, 4, 4, 4.24], phi = 3.06, |d - phi| smallest at 1 (first of the tie)
    r = _replay(baseline_rule="mean_distance")
    r.add(_batch(obs, act))
    r.end_round()
    np.testing.assert_array_equal(r.baseline_obs, [4, 0])
    # centroid (1.75, 1.75): distances [2.47, 2.85, 2.85, 1.77] -> transition 3
    r = _replay(baseline_rule="centroid")
    r.add(_batch(obs, act))
    r.end_round()
    np.testing.assert_array_equal(r.baseline_obs, [3, 3])


def test_obs_scale_normalises_the_state_distance():
    obs, act = [[0, 0], [100, 0], [0, 1], [0, 0]], [[0]] * 4
    r = _replay()
    r.add(_batch(obs, act))
    r.end_round()  # d = [0, 100, 1, 0], phi = 25.25
    assert _ids(r.high) == [1]
    r = _replay()
    r.add(_batch(obs, act))
    r.end_round(obs_scale=np.array([100.0, 1.0]))  # d = [0, 1, 1, 0], phi = 0.5
    assert _ids(r.high) == [1, 2]
    with pytest.raises(ValueError, match="obs_scale"):
        r.end_round(obs_scale=np.array([1.0, 0.0]))


def test_matches_per_transition_reference():
    rng = np.random.default_rng(0)
    obs, act = rng.normal(size=(500, 5)), rng.normal(size=(500, 2))
    r = HeteroReplay(HeteroReplayConfig(low_capacity=1000, high_capacity=1000, max_round_size=500), 5, 2)
    r.add(_batch(obs, act))
    r.end_round()
    o32, a32 = obs.astype(np.float32).astype(np.float64), act.astype(np.float32).astype(np.float64)
    d = [np.linalg.norm(o32[i] - o32[0]) + np.linalg.norm(a32[i] - a32[0]) for i in range(500)]
    phi = sum(d) / 500
    assert r.stats()["replay/phi"] == pytest.approx(phi)
    assert _ids(r.high) == [i for i in range(500) if d[i] >= phi]


def test_pool_is_fifo_at_capacity():
    r = _replay(low_capacity=2, high_capacity=2)
    for k in range(3):  # each round: baseline-equal (low) and far (high) transitions
        r.add(_batch([[0, 0], [0, 0], [9, 9]], [[0]] * 3, ids=[10 * k, 10 * k + 1, 10 * k + 2]))
        r.end_round()
    # baseline stays near 0; low gets ids 10k, 10k+1 each round, keeps the newest two
    np.testing.assert_array_equal(r.low.oldest_first()["reward"], [20, 21])
    np.testing.assert_array_equal(r.high.oldest_first()["reward"], [12, 22])


def _two_pools(alpha):
    r = _replay(low_capacity=64, high_capacity=64, max_round_size=64, alpha=alpha)
    n = 40  # 20 at the baseline (reward 0 -> LOW), 20 far away (reward 1 -> HIGH)
    obs = np.zeros((n, 2))
    obs[n // 2 :] = 10.0
    r.add(_batch(obs, np.zeros((n, 1)), ids=(np.arange(n) >= n // 2)))
    r.end_round()
    assert r.low.size == 20 and r.high.size == 20
    return r


def test_alpha_share_statistically():
    r = _two_pools(alpha=0.3)
    out = r.sample(20_000, np.random.default_rng(1))
    assert out["reward"].mean() == pytest.approx(0.3, abs=0.015)
    assert out["obs"].shape == (20_000, 2) and out["obs"].dtype == np.float32
    np.testing.assert_array_equal(out["obs"][:, 0], 10.0 * out["reward"])  # fields stay aligned
    np.testing.assert_array_equal(out["next_obs"], out["obs"] + 1.0)


def test_one_pool_empty():
    r = _replay(alpha=0.0)
    r.add(_batch([[1, 1]] * 3, [[0]] * 3))  # all d = 0 = phi -> all HIGH
    r.end_round()
    assert r.low.size == 0 and r.high.size == 3
    out = r.sample(50, 0)  # alpha = 0 but LOW is empty: everything from HIGH
    assert out["reward"].shape == (50,)
    r = _replay(alpha=1.0)
    r.low.add(_batch([[1, 1]] * 2, [[0]] * 2, ids=[7, 7]), 2)  # only LOW filled
    np.testing.assert_array_equal(r.sample(20, 0)["reward"], 7.0)
    with pytest.raises(ValueError, match="empty"):
        _replay().sample(4, 0)


def test_state_dict_round_trip():
    r = _two_pools(alpha=0.6)
    r.add(_batch([[1, 2], [3, 4]], [[0], [1]], ids=[5, 6]))  # leave a partial round in F
    state = r.state_dict()
    expected = r.sample(256, np.random.default_rng(7))
    r.end_round()  # mutate after saving
    r.add(_batch([[5, 5]], [[5]]))
    r2 = _replay(low_capacity=64, high_capacity=64, max_round_size=64, alpha=0.6)
    r2.load_state_dict(state)
    got = r2.sample(256, np.random.default_rng(7))
    for k in expected:
        np.testing.assert_array_equal(got[k], expected[k])
    assert r2.filter.size == 2 and r2.rounds == 1
    # the same next round gives the same split and baseline
    r3 = _replay(low_capacity=64, high_capacity=64, max_round_size=64, alpha=0.6)
    r3.load_state_dict(state)
    for x in (r2, r3):
        x.add(_batch([[0, 0], [10, 10], [4, 4]], [[0]] * 3, ids=[8, 9, 10]))
        x.end_round(obs_scale=np.array([2.0, 3.0]))
    assert _ids(r2.low) == _ids(r3.low) and _ids(r2.high) == _ids(r3.high)
    np.testing.assert_array_equal(r2.baseline_obs, r3.baseline_obs)
    assert r2.stats() == r3.stats()


def test_load_state_dict_errors():
    r = _replay()
    state = r.state_dict()
    del state["baseline_obs"]
    with pytest.raises(ValueError, match="'baseline_obs'"):
        r.load_state_dict(state)
    state = r.state_dict()
    del state["low"]["ptr"]
    with pytest.raises(ValueError, match="'ptr'"):
        r.load_state_dict(state)
    with pytest.raises(ValueError, match="capacity"):
        _replay(low_capacity=8).load_state_dict(r.state_dict())


def test_memory_bytes():
    r = HeteroReplay(HeteroReplayConfig(low_capacity=10, high_capacity=20, max_round_size=5), 3, 2, {"logp": 1})
    arrays = [a for buf in (r.low, r.high, r.filter) for a in buf.data.values()]
    assert r.memory_bytes() == sum(a.nbytes for a in arrays)
    per_transition = (3 + 2 + 1 + 3 + 1 + 1 + 1) * 4  # obs, action, reward, next_obs, done, time_out, logp
    assert r.memory_bytes() == (10 + 20 + 5) * per_transition
    u = UniformReplay(UniformReplayConfig(capacity=7), 3, 2)
    assert u.memory_bytes() == sum(a.nbytes for a in u.buffer.data.values()) == 7 * 11 * 4


def test_add_validation_and_extra_fields():
    r = HeteroReplay(HeteroReplayConfig(low_capacity=8, high_capacity=8, max_round_size=4), 2, 1, {"logp": ()})
    b = _batch([[0, 0], [1, 1]], [[0], [1]])
    with pytest.raises(ValueError, match="'logp'"):
        r.add(b)
    b["logp"] = np.array([-1.0, -2.0])
    r.add(b)
    with pytest.raises(ValueError, match="unknown"):
        r.add({**b, "extra": np.zeros(2)})
    with pytest.raises(ValueError, match="'reward'"):
        r.add({**b, "reward": np.zeros((2, 1))})
    with pytest.raises(ValueError, match="max_round_size"):
        r.add(_batch([[0, 0]] * 3, [[0]] * 3) | {"logp": np.zeros(3)})
    r.end_round()
    assert set(r.sample(3, 0)) == {"obs", "action", "reward", "next_obs", "done", "time_out", "logp"}


def test_accepts_torch_tensors():
    torch = pytest.importorskip("torch")
    r = _replay()
    b = {k: torch.as_tensor(v) for k, v in _batch([[0, 0], [3, 4]], [[0], [0]]).items()}
    r.add(b)
    r.end_round()
    assert r.stats()["replay/phi"] == pytest.approx(2.5)


def test_uniform_replay():
    u = UniformReplay(UniformReplayConfig(capacity=3), 2, 1)
    assert isinstance(u.buffer, RingBuffer)
    u.add(_batch([[0, 0]] * 5, [[0]] * 5))
    u.end_round(obs_scale=np.ones(2))
    np.testing.assert_array_equal(u.buffer.oldest_first()["reward"], [2, 3, 4])
    out = u.sample(30_000, np.random.default_rng(0))
    freq = np.bincount(out["reward"].astype(int), minlength=5)[2:] / 30_000
    np.testing.assert_allclose(freq, 1 / 3, atol=0.015)
    state = u.state_dict()
    expected = u.sample(64, 3)
    u2 = UniformReplay(UniformReplayConfig(capacity=3), 2, 1)
    u2.load_state_dict(state)
    np.testing.assert_array_equal(u2.sample(64, 3)["reward"], expected["reward"])
    assert u2.stats() == {"replay/size": 3.0, "replay/rounds": 1.0, "replay/added": 5.0}
    del state["buffer"]
    with pytest.raises(ValueError, match="'buffer'"):
        u2.load_state_dict(state)


@pytest.mark.parametrize(
    ("kw", "field"),
    [
        ({"low_capacity": 0}, "low_capacity"),
        ({"high_capacity": 1.5}, "high_capacity"),
        ({"alpha": -0.1}, "alpha"),
        ({"alpha": 1.1}, "alpha"),
        ({"max_round_size": 0}, "max_round_size"),
        ({"baseline_rule": "median"}, "baseline_rule"),
    ],
)
def test_config_errors(kw, field):
    with pytest.raises(ValueError, match=f"HeteroReplayConfig.{field}"):
        HeteroReplayConfig(**kw)
    with pytest.raises(ValueError, match="UniformReplayConfig.capacity"):
        UniformReplayConfig(capacity=0)
