"""Statistics across seeds (rliable): the IQM, intervals and P(X > Y) against hand-computed values."""

import numpy as np
import pytest

from biped.eval.statistics import curve_intervals, interval_estimates, probability_of_improvement


def test_iqm_trims_a_quarter_at_each_end_and_its_interval_holds_it():
    est = interval_estimates({"a": np.arange(1.0, 9.0), "b": [2.0, 4.0, 9.0]}, reps=500)
    point, low, high = est["a"]
    assert point == pytest.approx(4.5)  # n = 8: drop 2 at each end, mean of 3, 4, 5, 6
    assert low <= point <= high and low >= 1.0 and high <= 8.0
    assert est["b"][0] == pytest.approx(5.0)  # n = 3 < 4: nothing trimmed, the mean
    assert interval_estimates({"c": [0.3, 0.3, 0.3]}, reps=200)["c"] == pytest.approx((0.3, 0.3, 0.3))
    # the same seed gives the same interval
    assert interval_estimates({"a": np.arange(8.0)}, reps=300, seed=4) == interval_estimates(
        {"a": np.arange(8.0)}, reps=300, seed=4)


def test_probability_of_improvement_by_hand():
    # x = (1, 2, 3) against y = (2, 2, 2): 1 loses 3 times, 2 ties 3 times (½ each), 3 wins 3 times: 4.5 / 9
    poi = probability_of_improvement({"x": [1.0, 2.0, 3.0], "y": [2.0, 2.0, 2.0]}, reps=200)
    assert poi[("x", "y")][0] == pytest.approx(0.5) and poi[("y", "x")][0] == pytest.approx(0.5)
    # lower is better: (1, 2) beats (3, 4) always
    poi = probability_of_improvement({"low": [1.0, 2.0], "high": [3.0, 4.0]}, higher_is_better=False, reps=200)
    assert poi[("low", "high")] == pytest.approx((1.0, 1.0, 1.0))
    assert poi[("high", "low")] == pytest.approx((0.0, 0.0, 0.0))
    assert probability_of_improvement({"only": [1.0]}) == {}
    assert set(probability_of_improvement({"a|b": [1.0], "c": [2.0]}, reps=50)) == {("a|b", "c"), ("c", "a|b")}


def test_the_reverse_pair_is_the_mirror_and_agrees_with_rliables_own_bootstrap_of_it():
    from rliable import library, metrics

    from biped.eval.statistics import _seeded

    a, b = np.array([0.1, 0.4, 0.2, 0.9, 0.5]), np.array([0.3, 0.3, 0.8, 0.6, 0.7])
    poi = probability_of_improvement({"a": a, "b": b}, reps=3000, seed=2)
    point, low, high = poi[("a", "b")]
    assert point == pytest.approx(9 / 25)  # of 25 pairs a wins 9: 0.4 and 0.5 beat both 0.3s, 0.9 beats all
    assert poi[("b", "a")] == pytest.approx((1.0 - point, 1.0 - high, 1.0 - low), abs=1e-12)
    with _seeded(5) as rng:  # rliable bootstrapping (b, a) itself, on its own resamples
        points, intervals = library.get_interval_estimates({"b|a": (b[:, None], a[:, None])},
                                                           metrics.probability_of_improvement, reps=3000, **rng)
    assert float(points["b|a"]) == pytest.approx(1.0 - point)
    assert np.ravel(intervals["b|a"])[:2] == pytest.approx([1.0 - high, 1.0 - low], abs=0.05)


def test_the_mann_whitney_statistic_is_rliables_with_ties_and_unequal_runs():
    from rliable import metrics

    from biped.eval.statistics import _mann_whitney

    rng = np.random.default_rng(3)
    for n, m, tasks in ((3, 3, 1), (2, 5, 1), (4, 3, 2)):
        x, y = rng.integers(0, 4, (n, tasks)).astype(float), rng.integers(0, 4, (m, tasks)).astype(float)  # ties
        assert _mann_whitney(x, y) == pytest.approx(metrics.probability_of_improvement(x, y), abs=1e-12)
    same = np.array([[1.0], [2.0], [2.0]])
    assert _mann_whitney(same, same) == 0.5  # rliable's special case, which the formula gives by symmetry


def test_curve_bands_interpolate_and_do_not_extrapolate():
    x = np.array([0.0, 10.0])
    bands = curve_intervals({"m": [(x, np.array([0.0, 10.0])), (x, np.array([0.0, 10.0]))],
                             "short": [(np.array([0.0, 5.0]), np.array([1.0, 1.0]))]},
                            np.array([0.0, 2.5, 10.0]), reps=100)
    np.testing.assert_allclose(bands["m"], [[0.0, 2.5, 10.0]] * 3)  # two equal runs: a band of width 0
    assert np.isnan(bands["short"][:, 2]).all() and bands["short"][0, 1] == pytest.approx(1.0)


def test_a_band_is_rliables_iqm_per_grid_point_and_a_run_without_points_leaves_it_nan():
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        from rliable import metrics
    rng = np.random.default_rng(2)
    x = np.linspace(0.0, 1.0, 9)
    runs = [(x, rng.normal(size=9)) for _ in range(6)]
    band = curve_intervals({"m": runs}, x, reps=50)["m"]
    np.testing.assert_allclose(band[0], [metrics.aggregate_iqm(np.array([y[i] for _, y in runs])) for i in range(9)])
    assert np.all(band[1] <= band[0] + 1e-12) and np.all(band[0] <= band[2] + 1e-12)
    empty = curve_intervals({"m": [*runs, (np.zeros(0), np.zeros(0))]}, x, reps=50)["m"]
    assert np.isnan(empty).all()


def test_bad_scores_are_one_line_naming_the_method():
    with pytest.raises(ValueError, match="scores of 'ppo' must be a non-empty 1-D array of finite numbers") as err:
        interval_estimates({"ppo": [1.0, float("nan")]})
    assert "\n" not in str(err.value)
    with pytest.raises(ValueError, match="'ours'"):
        probability_of_improvement({"ppo": [1.0], "ours": []})
