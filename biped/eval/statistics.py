r"""Statistics across seeds with rliable: interquartile means, stratified-bootstrap intervals, P(X > Y).

Scores are per run (one seed of one method) on one task, so the "stratified" bootstrap of rliable
resamples runs within each method. For ``n`` runs the interquartile mean drops ``⌊n/4⌋`` runs at each end,

.. math::

    \mathrm{IQM}(x) = \frac{1}{n - 2⌊n/4⌋} \sum_{i=⌊n/4⌋+1}^{n-⌊n/4⌋} x_{(i)},

which is the plain mean for n < 4 (three seeds): the interval, not the point, is what the bootstrap adds.
The probability of improvement is the Mann-Whitney statistic

.. math::

    P(X > Y) = \frac{1}{n m} \sum_{i, j} \left( [x_i > y_j] + \tfrac{1}{2} [x_i = y_j] \right),

with its own bootstrap interval. Scores where lower is better (falls, errors, time to walk) are negated
before P(X > Y), so it always reads "X is better than Y".
"""

from __future__ import annotations

import contextlib
import warnings
from collections.abc import Iterator, Mapping

import numpy as np
import scipy.stats

__all__ = ["curve_intervals", "interval_estimates", "probability_of_improvement"]


def _rliable() -> tuple:
    with warnings.catch_warnings():  # arch's import-time deprecations, not ours
        warnings.simplefilter("ignore")
        from rliable import library, metrics
    return library, metrics


@contextlib.contextmanager
def _seeded(seed: int) -> Iterator[dict]:
    """NumPy's global generator seeded for rliable, and the caller's state given back after.

    rliable 1.2 resamples with the global generator (its ``random_state`` reaches arch only), so this is what
    makes an interval reproducible without touching anyone else's random numbers.
    """
    state = np.random.get_state()  # noqa: NPY002 - rliable draws from the legacy global generator
    np.random.seed(seed)  # noqa: NPY002
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", FutureWarning)
            yield {"random_state": np.random.RandomState(seed)}
    finally:
        np.random.set_state(state)  # noqa: NPY002


def _checked(scores: Mapping[str, np.ndarray], what: str) -> dict[str, np.ndarray]:
    out = {}
    for name, values in scores.items():
        arr = np.asarray(values, dtype=np.float64)
        if arr.ndim != 1 or arr.size == 0 or not np.all(np.isfinite(arr)):
            raise ValueError(f"{what}: scores of '{name}' must be a non-empty 1-D array of finite numbers, got "
                             f"{arr.tolist()}")
        out[name] = arr
    return out


def interval_estimates(scores: Mapping[str, np.ndarray], reps: int = 2000, seed: int = 0,
                       confidence: float = 0.95) -> dict[str, tuple[float, float, float]]:
    """Per method: ``(IQM, low, high)`` of its runs' scores, a stratified-bootstrap ``confidence`` interval."""
    library, metrics = _rliable()
    checked = _checked(scores, "interval_estimates")
    with _seeded(seed) as rng:
        points, intervals = library.get_interval_estimates(
            {k: v[:, None] for k, v in checked.items()}, lambda x: np.array([metrics.aggregate_iqm(x)]),
            reps=reps, confidence_interval_size=confidence, **rng)
    return {k: (float(points[k][0]), float(intervals[k][0, 0]), float(intervals[k][1, 0])) for k in checked}


def probability_of_improvement(scores: Mapping[str, np.ndarray], higher_is_better: bool = True, reps: int = 2000,
                               seed: int = 0) -> dict[tuple[str, str], tuple[float, float, float]]:
    """``(P(X > Y), low, high)`` for every ordered pair of methods X ≠ Y: "X is better than Y".

    rliable bootstraps each unordered pair once and the reverse is its mirror, ``P(Y > X) = 1 - P(X > Y)``
    with the interval ``[1 - high, 1 - low]``: on every resample the statistic of ``(Y, X)`` is one minus that
    of ``(X, Y)`` (a tie counts one half either way), so the two bootstrap distributions are mirror images,
    and half the resampling is spent.
    """
    library, _ = _rliable()
    checked = _checked(scores, "probability_of_improvement")
    sign = 1.0 if higher_is_better else -1.0
    names = list(checked)
    pairs = {(x, y): (sign * checked[x][:, None], sign * checked[y][:, None])
             for i, x in enumerate(names) for y in names[i + 1:]}
    if not pairs:
        return {}
    with _seeded(seed) as rng:
        points, intervals = library.get_interval_estimates(pairs, _mann_whitney, reps=reps, **rng)
    out = {}
    for x, y in pairs:
        point = float(points[(x, y)])
        low, high = (float(v) for v in np.asarray(intervals[(x, y)]).ravel()[:2])
        out[(x, y)] = (point, low, high)
        out[(y, x)] = (1.0 - point, 1.0 - high, 1.0 - low)
    return out


def _mann_whitney(scores_x: np.ndarray, scores_y: np.ndarray) -> float:
    """P(X > Y) of ``(runs, tasks)`` scores: rliable's ``metrics.probability_of_improvement`` as one expression.

    rliable calls scipy's ``mannwhitneyu`` per task, which also computes a p-value that is thrown away: about
    1.5 ms a call, and a bootstrap calls it once per resample, pair and metric. Every task has the same ``n m``
    pairs, so the mean over tasks of the per-task statistic is the mean over all of them. A test checks it
    against rliable.
    """
    x, y = scores_x[:, None, :], scores_y[None, :, :]
    return float(np.mean((x > y) + 0.5 * (x == y)))


def _column_iqm(scores: np.ndarray) -> np.ndarray:
    """The IQM of each column of ``(runs, T)`` at once: rliable's ``aggregate_iqm``, the 25 % trimmed mean."""
    return scipy.stats.trim_mean(scores, proportiontocut=0.25, axis=0)


def curve_intervals(curves: Mapping[str, list[tuple[np.ndarray, np.ndarray]]], grid: np.ndarray, reps: int = 500,
                    seed: int = 0) -> dict[str, np.ndarray]:
    """Per method, ``(3, len(grid))``: the IQM of its runs' curves on ``grid`` and the interval's low and high.

    Each run's curve ``(x, y)`` is interpolated linearly onto ``grid`` (x increasing); grid points beyond
    a run's last x are NaN for the method (a curve is not extrapolated), as are points before its first;
    a run without a point (nothing logged yet) leaves its method's band NaN.
    """
    library, _ = _rliable()
    grid = np.asarray(grid, dtype=np.float64)
    out = {}
    for name, runs in curves.items():
        if not runs:
            raise ValueError(f"curve_intervals: '{name}' has no runs")
        ys = np.stack([np.interp(grid, x, y, left=np.nan, right=np.nan) if len(x) else np.full(len(grid), np.nan)
                       for x, y in runs])  # (runs, T)
        covered = np.all(np.isfinite(ys), axis=0)
        band = np.full((3, len(grid)), np.nan)
        if covered.any():
            with _seeded(seed) as rng:
                points, intervals = library.get_interval_estimates(
                    {name: ys[:, covered]}, _column_iqm,
                    reps=reps, **rng)
            band[0, covered], band[1:, covered] = points[name], intervals[name]
        out[name] = band
    return out
