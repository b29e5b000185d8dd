"""The omnidirectional-gait curriculum of §4.5 (Eq. 13-18, Algorithm 1).

Difficulty levels form the set (Eq. 13)

    Λ = {l | 0 ≤ l ≤ l_max},

and the task maps a level to a turning-angle magnitude (not this module's concern). At every env
reset a level is drawn from the discretized distribution centred on the current level ``c``
(Eq. 16-18):

    ρ_{σ,c}(l) = exp(−π |l − c| / σ²),    ρ_{σ,c}(Λ) = Σ_{l∈Λ} ρ_{σ,c}(l),    D(l) = ρ_{σ,c}(l) / ρ_{σ,c}(Λ).

The paper calls this a Gaussian, but Eq. 16 has ``|l − c|``, not ``(l − c)²``: it is a discrete
Laplace-shaped (two-sided geometric) kernel. We follow the equation as written. ``σ²`` is
``CurriculumConfig.sigma ** 2``.

Each finished episode gives a completion indicator S_l ∈ {0, 1} (Eq. 14) at the level it was reset
with; the completion rate Pr(l) (Eq. 15) is the mean of the last ``window`` indicators at level l.
Algorithm 1: when Pr(c) > k (strictly) with at least ``min_episodes`` indicators at c, the
curriculum advances c ← c + 1 (and clears the window of the new level so that its rate is measured
on episodes played after the promotion); at c = l_max it is "randomized", which we read as: from
then on every level is drawn uniformly from Λ. Otherwise c is maintained.
"""

from __future__ import annotations

import copy
import math
import numbers
from dataclasses import dataclass
from typing import Any

import numpy as np

from learning.validation import check_finite, check_int


@dataclass(frozen=True)
class CurriculumConfig:
    """Settings of the curriculum (§4.5).

    Attributes:
        num_levels: ``l_max + 1``, the number of difficulty levels in Λ (Eq. 13).
        sigma: ``σ``; the kernel of Eq. 16 uses ``σ² = sigma ** 2``. 1.5 rather than 1: with σ = 1, Eq. 16
            puts 96 % of resets on the current level, which is barely a distribution
            (docs/learning-components.md).
        threshold: ``k``; the level advances when Pr(c) > k (strict, Algorithm 1).
        window: ``N``, the most recent episodes per level kept for Pr(l) (Eq. 15).
        min_episodes: episodes needed at level ``c`` before Algorithm 1 may advance it.
        start_level: initial ``c``.
        seed: seed of the curriculum's own ``np.random.Generator`` (None: fresh entropy).

    """

    num_levels: int = 6
    sigma: float = 1.5
    threshold: float = 0.8
    window: int = 100
    min_episodes: int = 50
    start_level: int = 0
    seed: int | None = None

    def __post_init__(self) -> None:
        check_finite(self)
        check_int("CurriculumConfig", "num_levels", self.num_levels, 1)
        if not (isinstance(self.sigma, numbers.Real) and math.isfinite(self.sigma) and self.sigma > 0):
            raise ValueError(f"CurriculumConfig.sigma must be finite and > 0, got {self.sigma!r}")
        if not (isinstance(self.threshold, numbers.Real) and 0.0 <= self.threshold <= 1.0):
            raise ValueError(f"CurriculumConfig.threshold must be in [0, 1], got {self.threshold!r}")
        check_int("CurriculumConfig", "window", self.window, 1)
        check_int("CurriculumConfig", "min_episodes", self.min_episodes, 1)
        if self.min_episodes > self.window:
            raise ValueError(
                f"CurriculumConfig.min_episodes must be <= window ({self.window}), got {self.min_episodes}"
            )
        check_int("CurriculumConfig", "start_level", self.start_level, 0)
        if self.start_level >= self.num_levels:
            raise ValueError(
                f"CurriculumConfig.start_level must be < num_levels ({self.num_levels}), got {self.start_level}"
            )
        if self.seed is not None:
            check_int("CurriculumConfig", "seed", self.seed, 0)


_STATE_KEYS = ("level", "randomized", "windows", "ptr", "count", "total", "rng_state")


class GaussianCurriculum:
    """Discretized level distribution around a current level ``c`` (Eq. 16-18) driven by Algorithm 1.

    Typical use: ``levels = cur.sample(num_resets)`` at env resets; when episodes end,
    ``cur.record(levels_of_those_episodes, completed)``; once per round, ``cur.update()``.
    """

    def __init__(self, config: CurriculumConfig) -> None:
        self.config = config
        cfg = self.config
        self._rng = np.random.default_rng(cfg.seed)
        self._level = int(cfg.start_level)
        self._randomized = False
        # Ring buffer of S_l per level (Eq. 14); filled entries are [0, count) until it wraps.
        self._windows = np.zeros((cfg.num_levels, cfg.window), dtype=bool)
        self._ptr = np.zeros(cfg.num_levels, dtype=np.int64)
        self._count = np.zeros(cfg.num_levels, dtype=np.int64)
        self._total = np.zeros(cfg.num_levels, dtype=np.int64)  # lifetime episodes per level

    # ------------------------------------------------------------------ state
    @property
    def level(self) -> int:
        """The current difficulty ``c``."""
        return self._level

    @property
    def randomized(self) -> bool:
        """True once ``c = l_max`` was completed: levels are then drawn uniformly from Λ."""
        return self._randomized

    @property
    def episodes(self) -> np.ndarray:
        """Lifetime number of recorded episodes per level, shape ``(num_levels,)``."""
        return self._total.copy()

    # ---------------------------------------------------------- distribution
    def probabilities(self) -> np.ndarray:
        """D(l) for every l ∈ Λ, shape ``(num_levels,)``, summing to 1.

        Eq. 16-18: ``D(l) = exp(−π|l − c|/σ²) / Σ_{l'∈Λ} exp(−π|l' − c|/σ²)``; uniform once randomized.
        """
        n = self.config.num_levels
        if self._randomized:
            return np.full(n, 1.0 / n)
        rho = np.exp(-np.pi * np.abs(np.arange(n) - self._level) / self.config.sigma**2)  # Eq. 16, max 1 at l = c
        return rho / rho.sum()  # Eq. 17-18

    def sample(self, n: int) -> np.ndarray:
        """Draw ``n`` levels i.i.d. from D (Eq. 18), one per env reset; int64 array of shape ``(n,)``."""
        check_int("GaussianCurriculum.sample", "n", n, 0)
        return self._rng.choice(self.config.num_levels, size=int(n), p=self.probabilities()).astype(np.int64)

    # ------------------------------------------------------- completion rate
    def record(self, levels: np.ndarray, completed: np.ndarray) -> None:
        """Append completion indicators S_l (Eq. 14) of finished episodes to the windows of their levels.

        Args:
            levels: ``(B,)`` integer level each episode was reset with.
            completed: ``(B,)`` bool (or 0/1) task-completion indicator of each episode.

        """
        levels = np.asarray(levels)
        completed = np.asarray(completed)
        if levels.ndim != 1 or levels.shape != completed.shape:
            raise ValueError(
                f"record: levels and completed must be 1-D of equal length, got {levels.shape} and {completed.shape}"
            )
        if levels.size == 0:
            return
        if not np.issubdtype(levels.dtype, np.integer):
            raise ValueError(f"record: levels must be integers, got dtype {levels.dtype}")
        n = self.config.num_levels
        if levels.min() < 0 or levels.max() >= n:
            raise ValueError(f"record: levels must lie in [0, {n - 1}], got range [{levels.min()}, {levels.max()}]")
        if completed.dtype != np.bool_:
            if not np.all((completed == 0) | (completed == 1)):
                raise ValueError("record: completed must be bool or 0/1")
            completed = completed.astype(bool)

        self._total += np.bincount(levels, minlength=n)
        w = self.config.window
        for lvl in np.flatnonzero(np.bincount(levels, minlength=n)):  # <= num_levels iterations
            s = completed[levels == lvl][-w:]  # only the newest `window` can survive anyway
            idx = (self._ptr[lvl] + np.arange(s.size)) % w
            self._windows[lvl, idx] = s
            self._ptr[lvl] = (self._ptr[lvl] + s.size) % w
            self._count[lvl] = min(self._count[lvl] + s.size, w)

    def completion_rate(self, level: int) -> float:
        """Pr(l) = Σ_i S_l(i) / N over the last N ≤ ``window`` episodes at ``level`` (Eq. 15); NaN if none."""
        check_int("GaussianCurriculum.completion_rate", "level", level, 0)
        if level >= self.config.num_levels:
            raise ValueError(f"completion_rate: level must be < {self.config.num_levels}, got {level}")
        cnt = int(self._count[level])
        return float("nan") if cnt == 0 else float(self._windows[level, :cnt].mean())

    def completion_rates(self) -> np.ndarray:
        """Pr(l) for every level (Eq. 15), shape ``(num_levels,)``; NaN where a level has no data."""
        sums = np.where(np.arange(self.config.window) < self._count[:, None], self._windows, False).sum(axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(self._count > 0, sums / np.maximum(self._count, 1), np.nan)

    # ------------------------------------------------------------ Algorithm 1
    def update(self) -> bool:
        """One decision of Algorithm 1; returns True when ``c`` changed.

        If Pr(c) > k with at least ``min_episodes`` episodes in the window of c: at ``c = l_max``
        randomize (``randomized`` becomes True and D becomes uniform; ``c`` stays, so this returns
        False), else ``c ← c + 1`` and the window of the new level is cleared. Otherwise maintain.
        """
        cfg = self.config
        c = self._level
        if self._randomized or self._count[c] < cfg.min_episodes:
            return False
        if not self.completion_rate(c) > cfg.threshold:  # strict, as in Algorithm 1 line 4
            return False
        if c == cfg.num_levels - 1:
            self._randomized = True
            return False
        self._level = c + 1
        # The new level's old indicators came from an earlier, weaker policy; judge it afresh.
        self._windows[c + 1] = False
        self._ptr[c + 1] = 0
        self._count[c + 1] = 0
        return True

    # ---------------------------------------------------------- persistence
    def state_dict(self) -> dict[str, Any]:
        """Everything needed for a bit-identical resume (level, flag, windows, counters, RNG state)."""
        return {
            "level": self._level,
            "randomized": self._randomized,
            "windows": self._windows.copy(),
            "ptr": self._ptr.copy(),
            "count": self._count.copy(),
            "total": self._total.copy(),
            "rng_state": copy.deepcopy(self._rng.bit_generator.state),
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore from :meth:`state_dict`; a missing key or a shape that does not fit the config is a ValueError."""
        for key in _STATE_KEYS:
            if key not in state:
                raise ValueError(f"GaussianCurriculum.load_state_dict: missing key {key!r}")
        n, w = self.config.num_levels, self.config.window
        windows = np.asarray(state["windows"], dtype=bool)
        if windows.shape != (n, w):
            raise ValueError(f"GaussianCurriculum.load_state_dict: 'windows' must have shape {(n, w)}")
        vecs = {}
        for key in ("ptr", "count", "total"):
            vecs[key] = np.asarray(state[key], dtype=np.int64)
            if vecs[key].shape != (n,):
                raise ValueError(f"GaussianCurriculum.load_state_dict: {key!r} must have shape {(n,)}")
        level = int(state["level"])
        if not 0 <= level < n:
            raise ValueError(f"GaussianCurriculum.load_state_dict: 'level' must be in [0, {n - 1}], got {level}")
        rng = np.random.default_rng()
        rng.bit_generator.state = copy.deepcopy(state["rng_state"])
        self._rng = rng
        self._level = level
        self._randomized = bool(state["randomized"])
        self._windows = windows.copy()
        self._ptr, self._count, self._total = (vecs[k].copy() for k in ("ptr", "count", "total"))

    def log_dict(self) -> dict[str, float]:
        """Scalars for TensorBoard: level, Pr(c) (NaN before data), randomized flag and D(l) per level."""
        out = {
            "curriculum/level": float(self._level),
            "curriculum/completion_rate": self.completion_rate(self._level),
            "curriculum/randomized": float(self._randomized),
            "curriculum/episodes_in_window": float(self._count[self._level]),
        }
        for lvl, p in enumerate(self.probabilities()):
            out[f"curriculum/prob_level_{lvl}"] = float(p)
        return out
