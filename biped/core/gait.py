"""The periodic symmetric gait function of §4.2 (Eq. 4–5), as resolved in docs/paper-map.md.

One period of ``T`` policy steps has two symmetric halves. Each half starts with ``T_std`` steps of
double support and continues with ``T_swi`` steps in which one foot swings: the right foot in the
first half, the left foot in the second. A swinging foot follows the parabola of Eq. 4–5,

    h(τ) = h_max · (1 − (2τ / T_swi − 1)²),      τ ∈ [0, T_swi] steps since lift-off,

which is the paper's ``k_s h_max (t/T_s − k_t)² + c`` with ``T_s = T_swi / 2``, ``k_t = 1``,
``|k_s| = 1`` (so ``k_s k_t² = 1``) and ``c = h_max``; it is 0 at lift-off and touch-down and
``h_max`` at mid-swing. A foot in stance has height 0.

The paper's ``T = 30, T_std = 4, T_swi = 14`` do not add up (2·(4 + 14) ≠ 30). We keep the period
``T = 30`` (0.6 s at 50 Hz) and use ``T_std = 3, T_swi = 12`` (80 % single support), all configurable;
the config insists on ``2·(T_std + T_swi) = T``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from biped.core.periods import CONTROL_DT
from biped.core.validate import NON_NEGATIVE, POSITIVE, Bound, check_fields


@dataclass(frozen=True)
class GaitConfig:
    """Timing and height of the periodic gait.

    Attributes:
        period_steps: ``T``, policy steps per gait cycle.
        stance_steps: ``T_std``, double-support steps at the start of each half period.
        swing_steps: ``T_swi``, single-support (swing) steps in each half period.
        swing_height: ``h_max``, peak sole height above the floor at mid-swing [m].
        dt: policy period [s]: the toolkit's one policy period, ``biped.core.periods.CONTROL_DT`` (a field so
            that saved configs round-trip; any other value is refused: the task steps at that period).

    """

    period_steps: int = 30
    stance_steps: int = 3
    swing_steps: int = 12
    swing_height: float = 0.07
    dt: float = CONTROL_DT

    BOUNDS: ClassVar[dict[str, Bound]] = {"period_steps": Bound(2), "stance_steps": NON_NEGATIVE,
                                          "swing_steps": Bound(1), "swing_height": POSITIVE, "dt": POSITIVE}

    def __post_init__(self) -> None:
        check_fields(self)
        if self.dt != CONTROL_DT:  # the footstep targets would run out of step with the task's clock
            raise ValueError(f"GaitConfig.dt is the policy period, {CONTROL_DT} s (biped.core.periods); got {self.dt}")
        if self.period_steps <= 0 or self.period_steps % 2:
            raise ValueError(f"GaitConfig.period_steps must be a positive even number, got {self.period_steps}")
        if self.stance_steps < 0 or self.swing_steps <= 0:
            raise ValueError(
                f"GaitConfig.stance_steps/swing_steps must be >= 0 / > 0, got {self.stance_steps}/{self.swing_steps}"
            )
        if 2 * (self.stance_steps + self.swing_steps) != self.period_steps:
            raise ValueError(
                "GaitConfig: 2*(stance_steps + swing_steps) must equal period_steps, got "
                f"2*({self.stance_steps} + {self.swing_steps}) != {self.period_steps}"
            )
        if self.swing_height <= 0:
            raise ValueError(f"GaitConfig.swing_height must be > 0 [m], got {self.swing_height}")

    @property
    def half_steps(self) -> int:
        """``T_h``, steps in half a period."""
        return self.period_steps // 2

    @property
    def period(self) -> float:
        """Gait period [s]."""
        return self.period_steps * self.dt


def _swing_profile(tau: np.ndarray, cfg: GaitConfig) -> np.ndarray:
    """Parabolic height for ``tau`` steps since lift-off; 0 outside ``[0, T_swi]``."""
    s = 2.0 * tau / cfg.swing_steps - 1.0
    return np.where((tau >= 0.0) & (tau <= cfg.swing_steps), cfg.swing_height * (1.0 - s**2), 0.0)


def foot_height_targets(t: np.ndarray | float, cfg: GaitConfig = GaitConfig()) -> np.ndarray:
    """Target sole heights ``(..., 2)`` = (left, right) [m] at time ``t`` in policy steps (Eq. 4–5).

    ``t`` may be fractional (for reference gaits sampled faster than the policy) and any shape.
    """
    t = np.mod(np.asarray(t, dtype=np.float64), cfg.period_steps)
    right = _swing_profile(t - cfg.stance_steps, cfg)
    left = _swing_profile(t - cfg.half_steps - cfg.stance_steps, cfg)
    return np.stack([left, right], axis=-1)


def stance_mask(t: np.ndarray | float, cfg: GaitConfig = GaitConfig()) -> np.ndarray:
    """``(..., 2)`` bool (left, right): True where the gait function puts the foot in stance."""
    t = np.mod(np.asarray(t, dtype=np.float64), cfg.period_steps)
    in_half = np.mod(t, cfg.half_steps)
    double = in_half < cfg.stance_steps
    first_half = t < cfg.half_steps
    left = double | first_half
    right = double | ~first_half
    return np.stack([left, right], axis=-1)


def phase_features(t: np.ndarray | float, cfg: GaitConfig = GaitConfig()) -> np.ndarray:
    """``(..., 2)`` = (sin(2πt/T), cos(2πt/T)), the phase vector of §4.6."""
    angle = 2.0 * np.pi * np.asarray(t, dtype=np.float64) / cfg.period_steps
    return np.stack([np.sin(angle), np.cos(angle)], axis=-1)
