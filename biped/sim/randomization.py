"""Domain randomization for the walking task: off by default, every range explicit.

Model parameters (friction, link masses, trunk CoM, PD gains) are randomized by giving each robot
its own ``MjModel`` copy, which ``mujoco.rollout`` accepts per robot at no extra stepping cost.
Pushes and action delay act on the task's state and are applied by ``biped.task``.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from typing import ClassVar

import mujoco
import numpy as np

from biped.core.validate import NON_NEGATIVE, POSITIVE, Bound, check_fields


@dataclass(frozen=True)
class DomainRandomizationConfig:
    """Ranges of the randomized quantities; ``enabled=False`` turns all of them off.

    Attributes:
        enabled: master switch.
        friction: floor/sole sliding friction range.
        mass_scale: multiplicative range applied to every link mass (and inertia).
        trunk_com_offset: +- range of the trunk CoM shift per axis [m].
        kp_scale: multiplicative range on the PD stiffness (kd scaled alike).
        push_interval_steps: policy steps between pushes (0: no pushes).
        push_velocity: +- range of the horizontal velocity kick of a push [m/s].
        max_action_delay_steps: each robot's targets are delayed by 0..this many policy steps.
    """

    enabled: bool = False
    friction: tuple[float, float] = (0.6, 1.2)
    mass_scale: tuple[float, float] = (0.9, 1.1)
    trunk_com_offset: float = 0.02
    kp_scale: tuple[float, float] = (0.85, 1.15)
    push_interval_steps: int = 250
    push_velocity: float = 0.3
    max_action_delay_steps: int = 1

    BOUNDS: ClassVar[dict[str, Bound]] = {
        "friction": POSITIVE, "mass_scale": POSITIVE, "kp_scale": POSITIVE, "trunk_com_offset": NON_NEGATIVE,
        "push_interval_steps": NON_NEGATIVE, "push_velocity": NON_NEGATIVE, "max_action_delay_steps": NON_NEGATIVE,
    }

    def __post_init__(self) -> None:
        check_fields(self)
        for name in ("friction", "mass_scale", "kp_scale"):
            lo, hi = getattr(self, name)
            if not 0.0 < lo <= hi:
                raise ValueError(f"DomainRandomizationConfig.{name} must satisfy 0 < low <= high, got {(lo, hi)}")
        if self.trunk_com_offset < 0 or self.push_velocity < 0:
            raise ValueError("DomainRandomizationConfig.trunk_com_offset/push_velocity must be >= 0")
        if self.push_interval_steps < 0 or self.max_action_delay_steps < 0:
            raise ValueError("DomainRandomizationConfig.push_interval_steps/max_action_delay_steps must be >= 0")


def randomized_models(
    base: mujoco.MjModel, num_envs: int, rng: np.random.Generator, cfg: DomainRandomizationConfig
) -> list[mujoco.MjModel]:
    """One model per robot with friction, masses, trunk CoM and PD gains drawn from ``cfg``."""
    if not cfg.enabled:
        return [base] * num_envs
    trunk = base.body("trunk").id
    models = []
    for _ in range(num_envs):
        m = copy.copy(base)  # MjModel copies are deep
        m.geom_friction[:, 0] = rng.uniform(*cfg.friction)
        scale = rng.uniform(*cfg.mass_scale, size=m.nbody)
        scale[0] = 1.0
        m.body_mass[:] = base.body_mass * scale
        m.body_inertia[:] = base.body_inertia * scale[:, None]
        m.body_ipos[trunk] = base.body_ipos[trunk] + rng.uniform(-cfg.trunk_com_offset, cfg.trunk_com_offset, 3)
        k = rng.uniform(*cfg.kp_scale, size=m.nu)
        m.actuator_gainprm[:, 0] = base.actuator_gainprm[:, 0] * k
        m.actuator_biasprm[:, 1] = base.actuator_biasprm[:, 1] * k
        m.actuator_biasprm[:, 2] = base.actuator_biasprm[:, 2] * k
        models.append(m)
    return models


def action_delays(num_envs: int, rng: np.random.Generator, cfg: DomainRandomizationConfig) -> np.ndarray:
    """``(N,)`` int delay in policy steps per robot (zeros when disabled)."""
    if not cfg.enabled or cfg.max_action_delay_steps == 0:
        return np.zeros(num_envs, dtype=np.int64)
    return rng.integers(0, cfg.max_action_delay_steps + 1, size=num_envs)


def push_velocities(num_envs: int, rng: np.random.Generator, cfg: DomainRandomizationConfig) -> np.ndarray:
    """``(N, 2)`` horizontal velocity kicks [m/s] for a push event."""
    return rng.uniform(-cfg.push_velocity, cfg.push_velocity, size=(num_envs, 2))
