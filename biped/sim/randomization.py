"""Domain randomization and fixed perturbations: one set of ranges, drawn per robot; off by default.

A range ``(low, high)`` is drawn uniformly per robot; ``low == high`` fixes the value, which is how the
stress test (``biped.eval.stress``) sets one perturbation for every robot with the same code that
randomizes training. :meth:`DomainRandomizationConfig.neutral` is the config that changes nothing.

Model parameters (friction, link masses, trunk mass and CoM, PD gains, motor strength) give each robot its
own ``MjModel`` copy (:func:`perturbed_model`), which ``mujoco.rollout`` accepts per robot at no extra
stepping cost. Pushes (a force at the trunk), action and observation delays and observation noise act on
the task's state and are applied by ``biped.task``.
"""

from __future__ import annotations

import copy
import dataclasses
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from biped.core.validate import NON_NEGATIVE, POSITIVE, Bound, check_fields

if TYPE_CHECKING:
    import mujoco

#: The observation blocks that can carry sensor noise: ``noise_<block>`` fields of the config.
NOISY_BLOCKS = ("trunk_rpy", "trunk_lin_vel", "trunk_ang_vel", "trunk_target_pos", "joint_pos", "joint_vel",
                "footsteps")


#: When a push starts within its window (``DomainRandomizationConfig.push_phase``).
PUSH_PHASES = ("random", "switch")


@dataclass(frozen=True)
class DomainRandomizationConfig:
    """Ranges of the randomized quantities; ``enabled=False`` turns all of them off.

    Attributes:
        enabled: master switch.
        friction_scale: multiplies the sliding friction of every geom (the floor's and the robot's).
        mass_scale: multiplies every link's mass and inertia (one draw per link).
        trunk_mass_scale: multiplies the trunk's mass and inertia, on top of ``mass_scale``.
        trunk_com_offset: +- range of the trunk CoM shift per axis [m].
        kp_scale: multiplies the PD stiffness (the damping is scaled alike).
        motor_strength: multiplies every actuator's torque limit.
        contact_timeconst: range of each robot's contact time constant [s] (MuJoCo's ``solref``, every geom;
            smaller is stiffer), None: the model's. The task checks it against its physics step.
        push_interval_steps: policy steps between pushes (0: no pushes).
        push_force: range of a push's horizontal force at the trunk [N].
        push_duration: how long a push lasts [s].
        push_direction: the push's direction in the world frame [rad]; None: uniform per push.
        push_phase: when within each ``push_interval_steps`` window after the first a push starts: ``"random"``
            (a uniform step of the window, drawn per push) or ``"switch"`` (its end, where the evaluation's
            commands switch; ``biped.task.pushes``).
        push_ramp_steps: a push curriculum: over each robot's first this many policy steps the largest push
            grows linearly from ``push_force``'s low to its high (0: the whole range from the start).
        action_delay_steps: range of each robot's action delay [policy steps] (its targets arrive this late).
        observation_delay_steps: range of each robot's observation delay [policy steps].
        noise_trunk_rpy ... noise_footsteps: standard deviation of the Gaussian noise on each observation
            block of :data:`NOISY_BLOCKS`, in the block's units ([rad], [m/s], [rad/s], [m]).
    """

    enabled: bool = False
    friction_scale: tuple[float, float] = (0.5, 1.5)
    mass_scale: tuple[float, float] = (0.9, 1.1)
    trunk_mass_scale: tuple[float, float] = (0.8, 1.2)
    trunk_com_offset: float = 0.02
    kp_scale: tuple[float, float] = (0.8, 1.2)
    motor_strength: tuple[float, float] = (0.9, 1.1)
    contact_timeconst: tuple[float, float] | None = None
    push_interval_steps: int = 150
    push_force: tuple[float, float] = (0.0, 150.0)
    push_duration: float = 0.1
    push_direction: float | None = None
    push_phase: str = "random"
    push_ramp_steps: int = 0
    action_delay_steps: tuple[int, int] = (0, 1)
    observation_delay_steps: tuple[int, int] = (0, 0)
    noise_trunk_rpy: float = 0.01
    noise_trunk_lin_vel: float = 0.05
    noise_trunk_ang_vel: float = 0.05
    noise_trunk_target_pos: float = 0.01
    noise_joint_pos: float = 0.01
    noise_joint_vel: float = 0.1
    noise_footsteps: float = 0.01

    BOUNDS: ClassVar[dict[str, Bound]] = {
        "friction_scale": POSITIVE, "mass_scale": POSITIVE, "trunk_mass_scale": POSITIVE, "kp_scale": POSITIVE,
        "motor_strength": POSITIVE, "contact_timeconst": Bound(0.0, 1.0, low_open=True),
        "trunk_com_offset": Bound(0.0, 0.2), "push_interval_steps": NON_NEGATIVE,
        "push_ramp_steps": NON_NEGATIVE, "push_force": Bound(0.0, 10_000.0),
        "push_duration": Bound(0.0, 10.0, low_open=True),
        "push_direction": Bound(-10.0, 10.0), "action_delay_steps": Bound(0, 50),
        "observation_delay_steps": Bound(0, 50),
        **{f"noise_{block}": Bound(0.0, 10.0) for block in NOISY_BLOCKS},
    }

    def __post_init__(self) -> None:
        check_fields(self)
        if self.push_phase not in PUSH_PHASES:
            raise ValueError(f"DomainRandomizationConfig.push_phase must be one of {PUSH_PHASES}, "
                             f"got {self.push_phase!r}")
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if isinstance(value, (tuple, list)) and value[0] > value[1]:
                raise ValueError(f"DomainRandomizationConfig.{f.name} must satisfy low <= high, got {value}")

    @classmethod
    def neutral(cls, **changes: Any) -> DomainRandomizationConfig:
        """Enabled, with every range at its identity (nothing changes) except ``changes``."""
        identity: dict[str, Any] = {
            "enabled": True, "friction_scale": (1.0, 1.0), "mass_scale": (1.0, 1.0), "trunk_mass_scale": (1.0, 1.0),
            "trunk_com_offset": 0.0, "kp_scale": (1.0, 1.0), "motor_strength": (1.0, 1.0), "push_interval_steps": 0,
            "action_delay_steps": (0, 0), "observation_delay_steps": (0, 0),
            **{f"noise_{block}": 0.0 for block in NOISY_BLOCKS},
        }
        return cls(**{**identity, **changes})

    def changes_models(self) -> bool:
        """Whether any model parameter is perturbed (else every robot shares the base model)."""
        scales = (self.friction_scale, self.mass_scale, self.trunk_mass_scale, self.kp_scale, self.motor_strength)
        return self.enabled and (any(s != (1.0, 1.0) for s in scales) or self.trunk_com_offset > 0.0
                                 or self.contact_timeconst is not None)

    def noise(self) -> dict[str, float]:
        """``{block: std}`` of the noisy observation blocks (empty when disabled or all zero)."""
        if not self.enabled:
            return {}
        return {b: getattr(self, f"noise_{b}") for b in NOISY_BLOCKS if getattr(self, f"noise_{b}") > 0.0}

    def pushes(self) -> bool:
        """Whether robots are pushed."""
        return self.enabled and self.push_interval_steps > 0 and self.push_force[1] > 0.0


def perturbed_model(base: mujoco.MjModel, friction_scale: float = 1.0, mass_scale: np.ndarray | float = 1.0,
                    trunk_mass_scale: float = 1.0, trunk_com_offset: np.ndarray | None = None, kp_scale: np.ndarray |
                    float = 1.0, motor_strength: float = 1.0, contact_timeconst: float | None = None) -> mujoco.MjModel:
    """A copy of ``base`` with friction, masses, trunk mass and CoM, PD gains, torque limits and contacts changed.

    ``mass_scale`` is one factor or one per body, ``kp_scale`` one or one per actuator; ``trunk_com_offset``
    [m] shifts the trunk's CoM; ``contact_timeconst`` [s] is every geom's (None: ``base``'s). ``base`` is
    unchanged.
    """
    m = copy.copy(base)  # MjModel copies are deep
    trunk = base.body("trunk").id
    scale = np.broadcast_to(np.asarray(mass_scale, dtype=np.float64), (base.nbody,)).copy()
    scale[0] = 1.0  # the world body
    scale[trunk] *= trunk_mass_scale
    m.geom_friction[:, 0] = base.geom_friction[:, 0] * friction_scale
    m.body_mass[:] = base.body_mass * scale
    m.body_inertia[:] = base.body_inertia * scale[:, None]
    if trunk_com_offset is not None:
        m.body_ipos[trunk] = base.body_ipos[trunk] + trunk_com_offset
    k = np.broadcast_to(np.asarray(kp_scale, dtype=np.float64), (base.nu,))
    m.actuator_gainprm[:, 0] = base.actuator_gainprm[:, 0] * k
    m.actuator_biasprm[:, 1] = base.actuator_biasprm[:, 1] * k
    m.actuator_biasprm[:, 2] = base.actuator_biasprm[:, 2] * k
    m.actuator_forcerange[:] = base.actuator_forcerange * motor_strength
    if contact_timeconst is not None:
        m.geom_solref[:, 0] = contact_timeconst
    return m


def randomized_models(
    base: mujoco.MjModel, num_envs: int, rng: np.random.Generator, cfg: DomainRandomizationConfig
) -> list[mujoco.MjModel]:
    """One model per robot with friction, masses, trunk mass and CoM, PD gains, strength and contacts from ``cfg``.

    Every robot shares ``base`` when no model parameter is perturbed. A robot's contact time constant is its
    last draw, and only drawn with a range: a config without one draws what it drew before the range existed.
    """
    if not cfg.changes_models():
        return [base] * num_envs
    return [perturbed_model(base,
                            friction_scale=rng.uniform(*cfg.friction_scale),
                            mass_scale=rng.uniform(*cfg.mass_scale, size=base.nbody),
                            trunk_mass_scale=rng.uniform(*cfg.trunk_mass_scale),
                            trunk_com_offset=rng.uniform(-cfg.trunk_com_offset, cfg.trunk_com_offset, 3),
                            kp_scale=rng.uniform(*cfg.kp_scale, size=base.nu),
                            motor_strength=rng.uniform(*cfg.motor_strength),
                            contact_timeconst=None if cfg.contact_timeconst is None
                            else rng.uniform(*cfg.contact_timeconst))
            for _ in range(num_envs)]


def delays(num_envs: int, rng: np.random.Generator, steps: tuple[int, int], enabled: bool) -> np.ndarray:
    """``(N,)`` int delays [policy steps] drawn in ``steps`` (zeros when disabled)."""
    if not enabled or steps[1] == 0:
        return np.zeros(num_envs, dtype=np.int64)
    return rng.integers(steps[0], steps[1] + 1, size=num_envs)


def push_forces(num_envs: int, rng: np.random.Generator, cfg: DomainRandomizationConfig,
                high: np.ndarray | None = None) -> np.ndarray:
    """``(N, 3)`` world-frame forces [N] of a push event: horizontal, magnitude and direction from ``cfg``.

    ``high``: ``(N,)`` each push's largest magnitude in place of ``push_force``'s high (a push curriculum).
    """
    magnitude = rng.uniform(cfg.push_force[0], cfg.push_force[1] if high is None else high, size=num_envs)
    if cfg.push_direction is None:
        angle = rng.uniform(-np.pi, np.pi, size=num_envs)
    else:
        angle = np.full(num_envs, cfg.push_direction)
    return np.stack([magnitude * np.cos(angle), magnitude * np.sin(angle), np.zeros(num_envs)], axis=1)
