"""The curriculum of §4.5 (Eq. 13-18, Algorithm 1) against hand-computed values."""

import math

import numpy as np
import pytest

from learning.curriculum import CurriculumConfig, GaussianCurriculum


def _cur(**kw):
    base = dict(num_levels=4, sigma=1.0, threshold=0.8, window=10, min_episodes=5, seed=0)
    base.update(kw)
    return GaussianCurriculum(CurriculumConfig(**base))


def test_probabilities_by_hand_c0_and_c2():
    e1, e2, e3 = math.exp(-math.pi), math.exp(-2 * math.pi), math.exp(-3 * math.pi)
    # c = 0: rho = [1, e^-pi, e^-2pi, e^-3pi]  (|l - c|, not squared)
    z0 = 1 + e1 + e2 + e3
    np.testing.assert_allclose(_cur().probabilities(), [1 / z0, e1 / z0, e2 / z0, e3 / z0], rtol=1e-12)
    # c = 2: rho = [e^-2pi, e^-pi, 1, e^-pi]
    z2 = e2 + e1 + 1 + e1
    np.testing.assert_allclose(_cur(start_level=2).probabilities(), [e2 / z2, e1 / z2, 1 / z2, e1 / z2], rtol=1e-12)
    # sigma enters as sigma^2: sigma = 2 -> exp(-pi |l - c| / 4)
    p = _cur(sigma=2.0).probabilities()
    rho = np.exp(-np.pi * np.arange(4) / 4.0)
    np.testing.assert_allclose(p, rho / rho.sum(), rtol=1e-12)
    assert p[0] == pytest.approx(0.5685, abs=1e-3)  # hand check: 1 / (1 + .456 + .208 + .095) = 0.5685
    assert p.sum() == pytest.approx(1.0)


def test_sampling_frequencies_match_distribution():
    cur = _cur(start_level=1, sigma=1.5)
    levels = cur.sample(20_000)
    assert levels.dtype == np.int64 and levels.shape == (20_000,)
    freq = np.bincount(levels, minlength=4) / levels.size
    np.testing.assert_allclose(freq, cur.probabilities(), atol=0.01)
    assert cur.sample(0).shape == (0,)


def test_seeded_sampling_is_reproducible():
    np.testing.assert_array_equal(_cur(seed=3).sample(100), _cur(seed=3).sample(100))


def test_completion_rate_by_hand_and_window():
    cur = _cur(window=4, min_episodes=1)
    cur.record(np.array([0, 0, 1, 0]), np.array([True, False, True, True]))
    assert cur.completion_rate(0) == pytest.approx(2 / 3)
    assert cur.completion_rate(1) == 1.0
    assert math.isnan(cur.completion_rate(2))
    # 0/1 ints accepted; window 4 keeps the newest four at level 0: [F, T, 0, 0] -> 1/4
    cur.record(np.array([0, 0]), np.array([0, 0]))
    assert cur.completion_rate(0) == pytest.approx(1 / 4)
    # a batch longer than the window keeps its newest four: [1, 1, 1, 0] -> 3/4
    cur.record(np.zeros(6, dtype=int), np.array([0, 0, 1, 1, 1, 0]))
    assert cur.completion_rate(0) == pytest.approx(3 / 4)
    rates = cur.completion_rates()
    np.testing.assert_allclose(rates[:2], [0.75, 1.0])
    assert np.isnan(rates[2:]).all()
    np.testing.assert_array_equal(cur.episodes, [11, 1, 0, 0])  # 3 + 2 + 6 at level 0


def test_record_rejects_bad_input():
    cur = _cur()
    with pytest.raises(ValueError, match="levels must lie"):
        cur.record(np.array([4]), np.array([True]))
    with pytest.raises(ValueError, match="equal length"):
        cur.record(np.array([0, 1]), np.array([True]))
    with pytest.raises(ValueError, match="0/1"):
        cur.record(np.array([0]), np.array([0.5]))


def test_advances_only_when_strictly_above_threshold_and_after_min_episodes():
    cur = _cur(threshold=0.8, window=10, min_episodes=5)
    cur.record(np.zeros(4, dtype=int), np.ones(4, dtype=bool))  # Pr = 1 but only 4 < 5 episodes
    assert not cur.update() and cur.level == 0
    cur.record(np.zeros(1, dtype=int), np.zeros(1, dtype=bool))  # 5 episodes, Pr = 4/5 = 0.8: not > k
    assert cur.completion_rate(0) == pytest.approx(0.8)
    assert not cur.update() and cur.level == 0
    cur.record(np.array([0, 1, 1]), np.array([True, False, False]))  # Pr(0) = 5/6 > 0.8
    assert cur.update() and cur.level == 1
    assert math.isnan(cur.completion_rate(1))  # new level judged afresh
    assert cur.completion_rate(0) == pytest.approx(5 / 6)  # old level kept for logging
    assert not cur.update()  # no data at the new level yet


def test_top_level_randomizes_to_uniform():
    cur = _cur(start_level=3, min_episodes=1)
    cur.record(np.array([3, 3]), np.array([True, True]))
    assert not cur.update()  # c does not change ...
    assert cur.randomized and cur.level == 3  # ... but the curriculum is randomized
    np.testing.assert_allclose(cur.probabilities(), np.full(4, 0.25))
    freq = np.bincount(cur.sample(20_000), minlength=4) / 20_000
    np.testing.assert_allclose(freq, 0.25, atol=0.01)
    assert not cur.update() and cur.randomized
    log = cur.log_dict()
    assert log["curriculum/randomized"] == 1.0 and log["curriculum/level"] == 3.0


def test_full_climb():
    cur = _cur(min_episodes=1, window=1)
    for c in range(3):
        cur.record(np.array([c]), np.array([True]))
        assert cur.update() and cur.level == c + 1
    cur.record(np.array([3]), np.array([True]))
    assert not cur.update() and cur.randomized


def test_state_dict_round_trip_gives_identical_samples():
    cur = _cur(seed=11)
    cur.sample(37)
    cur.record(np.array([0, 0, 0, 0, 0, 2]), np.array([1, 1, 1, 1, 1, 0]))
    cur.update()
    state = cur.state_dict()
    expected = cur.sample(500)
    cur.record(np.array([1, 1]), np.array([1, 1]))  # mutate after saving: the saved state must not change

    other = _cur(seed=999, start_level=3)
    other.load_state_dict(state)
    assert other.level == 1 and not other.randomized
    np.testing.assert_array_equal(other.sample(500), expected)
    np.testing.assert_array_equal(other.episodes, [5, 0, 1, 0])
    assert other.completion_rate(0) == 1.0 and other.completion_rate(2) == 0.0
    assert math.isnan(other.completion_rate(1))


def test_load_state_dict_missing_key_and_bad_shape():
    cur = _cur()
    state = cur.state_dict()
    del state["ptr"]
    with pytest.raises(ValueError, match="'ptr'"):
        cur.load_state_dict(state)
    state = cur.state_dict()
    state["windows"] = np.zeros((3, 10), dtype=bool)
    with pytest.raises(ValueError, match="'windows'"):
        cur.load_state_dict(state)


def test_log_dict_keys():
    log = _cur(start_level=2).log_dict()
    assert log["curriculum/level"] == 2.0
    assert math.isnan(log["curriculum/completion_rate"])
    assert log["curriculum/randomized"] == 0.0
    probs = [log[f"curriculum/prob_level_{i}"] for i in range(4)]
    assert sum(probs) == pytest.approx(1.0) and np.argmax(probs) == 2
    assert all(isinstance(v, float) for v in log.values())


@pytest.mark.parametrize(
    ("kw", "field"),
    [
        ({"num_levels": 0}, "num_levels"),
        ({"num_levels": 2.5}, "num_levels"),
        ({"sigma": 0.0}, "sigma"),
        ({"sigma": float("inf")}, "sigma"),
        ({"threshold": 1.5}, "threshold"),
        ({"window": 0}, "window"),
        ({"min_episodes": 0}, "min_episodes"),
        ({"min_episodes": 200}, "min_episodes"),
        ({"start_level": 6}, "start_level"),
        ({"start_level": -1}, "start_level"),
        ({"seed": True}, "seed"),
    ],
)
def test_config_errors(kw, field):
    with pytest.raises(ValueError, match=f"CurriculumConfig.{field}"):
        CurriculumConfig(**kw)
