"""Parameters of the walk pattern generator, the IK and the ZMP correction (:class:`WalkConfig`)."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import asdict, dataclass, field, fields
from typing import Any, ClassVar

from biped.core.constants import GRAVITY
from biped.core.gait import GaitConfig
from biped.core.robot_dimensions import scaled
from biped.core.robots import BUILTIN_ROBOT, Robot, get_robot

__all__ = ["OPTIMIZERS", "WalkConfig", "walk_config"]

#: CoM sources of the walk generator (``WalkConfig.optimizer``).
OPTIMIZERS = ("lipm", "centroidal")


@dataclass(frozen=True)
class WalkConfig:
    """Parameters of the walk pattern generator, the IK and the ZMP correction.

    Attributes:
        com_height: CoM height of the LIPM and of the IK CoM target [m] (the stand pose has 0.689 m).
        trunk_pitch: Trunk (pelvis) pitch during the walk [rad], positive leans forward.
        gait: Timing and swing height source; single support = ``swing_steps * dt``, double support =
            ``stance_steps * dt``, swing apex = ``swing_height``.
        startend_double_support_duration: Double support at the start and end of a walk [s].
        lipm_dt: Time step of placo's LIPM QP [s]; it must divide both support durations. Coarser is faster
            (the QP grows with the number of steps); 0.03 s gives 8 samples per single support.
        swing_rise_ratio: Share of the swing spent rising/descending vertically at lift-off/touch-down [-].
        zmp_margin: Margin kept by the LIPM ZMP inside the support polygon [m].
        zmp_reference_weight: Weight of the LIPM ZMP-to-support-centre objective [-].
        foot_orientation_weight: Soft weight of the foot roll/pitch tasks (positions are hard) [-]; low, since
            without ankle roll a foot placed off its hip's line must roll with the leg.
        foot_yaw_weight: Soft weight of the foot yaw task [-] (its own task, stiffer), so that a hip roll
            at its ±10° limit is not worked around by yawing the foot (0.2 rad landing errors otherwise).
        trunk_orientation_weight: Soft weight of the trunk orientation task [-].
        com_weight: Soft weight of the CoM task [-].
        ik_rate: IK rate [Hz]; velocities and accelerations for the full-body ZMP are finite differences at
            this rate. Must be an integer multiple of ``output_rate``.
        output_rate: Rate of the returned trajectory [Hz] (50 Hz = the policy rate; finer on request).
        settle_iterations: IK iterations on the first target before t = 0 (from the nominal stand).
        correction_iterations: At most this many passes of the sequential ZMP QP (``reference.walk.zmp_qp``),
            each re-solving the IK with the corrected CoM targets; they stop once the full-body ZMP keeps
            ``zmp_qp_margin`` (less ``zmp_qp_tolerance``) everywhere, and the best pass (feet on their
            footsteps, then the largest inside share, then the worst margin) is kept.
        zmp_qp_margin: Margin the QP asks of the full-body ZMP inside each support polygon [m].
        zmp_qp_tolerance: Convergence tolerance on that margin [m].
        zmp_qp_offset_weight: Weight of the CoM offset ``‖δ‖²`` (the smallest change of the plan) [1/m²].
        zmp_qp_acceleration_weight: Weight of the offset's acceleration ``‖Dδ‖²`` (smoothness) [s⁴/m²].
        zmp_qp_step_weight: Weight of the change per pass ``‖δ − δ_i‖²`` (damping of the SQP) [1/m²].
        zmp_qp_slack_weight: Weight of the squared margin violation of a sample [1/m²].
        zmp_qp_trust_region: Largest change of an offset in one pass [m].
        optimizer: ``"lipm"``: the IK tracks placo's LIPM CoM; ``"centroidal"``: it tracks the CoM and angular
            momentum of a centroidal trajectory optimisation over the same plan (``reference.dynamics.centroidal``,
            casadi + IPOPT, warm-started from the LIPM). The ZMP QP corrects either.
        centroidal_dt: Knot spacing of the centroidal optimisation [s].
        momentum_weight: Soft weight of the IK's angular momentum task (centroidal path only) [-].
        joint_limits: Enforce joint position limits in the IK QP.
        velocity_limits: Enforce joint velocity limits in the IK QP (dt = 1 / ik_rate).
        velocity_limit_scale: The IK's velocity limits as a share of Table 1's [-]; below 1 so that the
            walk leaves the policy and the PD loop headroom (the dataset's target: ≤ 0.9x everywhere).
        ground_z: Floor height [m].
        robot: The robot (``biped.core.robots.Robot``; ``as_dict`` names it by ``Robot.ref``); with ankle roll
            the foot roll/pitch tasks are hard (the foot can stay flat wherever it is placed).
            :func:`walk_config` sizes the lengths above (:data:`LENGTHS`) for it.
    """

    com_height: float = 0.67
    trunk_pitch: float = 0.0
    gait: GaitConfig = field(default_factory=GaitConfig)
    startend_double_support_duration: float = 0.36
    lipm_dt: float = 0.03
    swing_rise_ratio: float = 0.0
    zmp_margin: float = 0.02
    zmp_reference_weight: float = 0.1
    foot_orientation_weight: float = 0.01
    foot_yaw_weight: float = 1.0
    trunk_orientation_weight: float = 1.0
    com_weight: float = 1.0
    ik_rate: float = 100.0
    output_rate: float = 50.0
    settle_iterations: int = 20
    correction_iterations: int = 4
    zmp_qp_margin: float = 0.015
    zmp_qp_tolerance: float = 0.003
    zmp_qp_offset_weight: float = 1.0
    zmp_qp_acceleration_weight: float = 1e-4
    zmp_qp_step_weight: float = 1.0
    zmp_qp_slack_weight: float = 1e3
    zmp_qp_trust_region: float = 0.05
    optimizer: str = "lipm"
    centroidal_dt: float = 0.03
    momentum_weight: float = 0.0
    joint_limits: bool = True
    velocity_limits: bool = True
    velocity_limit_scale: float = 0.9
    ground_z: float = 0.0
    robot: Robot = field(kw_only=True)

    #: The lengths [m] that follow the robot's size (:func:`walk_config`); the swing height is the gait's, the
    #: CoM height follows the standing CoM.
    LENGTHS: ClassVar[tuple[str, ...]] = ("zmp_margin", "zmp_qp_margin", "zmp_qp_tolerance", "zmp_qp_trust_region")

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, float) and not math.isfinite(value):
                raise ValueError(f"WalkConfig.{f.name} must be finite, got {value!r}")
        positive = ("com_height", "startend_double_support_duration", "lipm_dt", "ik_rate", "output_rate")
        for name in positive:
            if not getattr(self, name) > 0:
                raise ValueError(f"WalkConfig.{name} must be > 0, got {getattr(self, name)!r}")
        for name in (
            "zmp_margin",
            "foot_orientation_weight",
            "foot_yaw_weight",
            "trunk_orientation_weight",
            "com_weight",
            "zmp_qp_margin",
            "zmp_qp_tolerance",
            "zmp_qp_offset_weight",
            "zmp_qp_acceleration_weight",
            "zmp_qp_step_weight",
            "momentum_weight",
        ):
            if getattr(self, name) < 0:
                raise ValueError(f"WalkConfig.{name} must be >= 0, got {getattr(self, name)!r}")
        if self.optimizer not in OPTIMIZERS:
            raise ValueError(f"WalkConfig.optimizer must be one of {', '.join(OPTIMIZERS)}, got {self.optimizer!r}")
        for name in ("zmp_qp_slack_weight", "zmp_qp_trust_region", "centroidal_dt"):
            if not getattr(self, name) > 0:
                raise ValueError(f"WalkConfig.{name} must be > 0, got {getattr(self, name)!r}")
        if not 0.0 < self.velocity_limit_scale <= 1.0:
            raise ValueError(f"WalkConfig.velocity_limit_scale must lie in (0, 1], got {self.velocity_limit_scale}")
        if not 0.0 <= self.swing_rise_ratio < 0.5:
            raise ValueError(f"WalkConfig.swing_rise_ratio must lie in [0, 0.5), got {self.swing_rise_ratio}")
        if self.settle_iterations < 0 or self.correction_iterations < 0:
            raise ValueError("WalkConfig.settle_iterations and correction_iterations must be >= 0")
        ratio = self.ik_rate / self.output_rate
        if ratio < 1.0 - 1e-9 or abs(ratio - round(ratio)) > 1e-9:
            raise ValueError(
                f"WalkConfig.ik_rate ({self.ik_rate:g} Hz) must be an integer multiple of output_rate "
                f"({self.output_rate:g} Hz); for a finer output raise ik_rate too"
            )
        for name, duration in (
            ("single support", self.single_support_duration),
            ("double support", self.double_support_duration),
            ("start/end double support", self.startend_double_support_duration),
        ):
            steps = duration / self.lipm_dt
            if duration > 0 and (abs(steps - round(steps)) > 1e-6 or round(steps) < 1):
                raise ValueError(
                    f"WalkConfig.lipm_dt={self.lipm_dt:g} s must divide the {name} duration {duration:g} s"
                )

    @property
    def single_support_duration(self) -> float:
        """Single-support duration [s] (``gait.swing_steps * gait.dt``)."""
        return self.gait.swing_steps * self.gait.dt

    @property
    def double_support_duration(self) -> float:
        """Double-support duration between steps [s] (``gait.stance_steps * gait.dt``)."""
        return self.gait.stance_steps * self.gait.dt

    @property
    def omega(self) -> float:
        """LIPM natural frequency ``sqrt(g / com_height)`` [1/s]."""
        return math.sqrt(GRAVITY / self.com_height)

    @property
    def output_stride(self) -> int:
        """IK samples per output sample."""
        return round(self.ik_rate / self.output_rate)

    def short(self) -> str:
        """One-line summary of the parameters (for error messages and metadata)."""
        parts = []
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, GaitConfig):
                value = f"{value.stance_steps}+{value.swing_steps}x{value.dt:g}s/h{value.swing_height:g}"
            parts.append(f"{f.name}={value:g}" if isinstance(value, float) else f"{f.name}={value}")
        return "WalkConfig(" + ", ".join(parts) + ")"

    def as_dict(self) -> dict[str, object]:
        """JSON-ready dict of the parameters (the gait config nested, the robot as its ``Robot.ref``)."""
        plain = {"robot": self.robot.ref, "gait": asdict(self.gait)}
        return {f.name: plain.get(f.name, getattr(self, f.name)) for f in fields(self)}


def walk_config(robot: Robot | str, **overrides: Any) -> WalkConfig:  # noqa: ANN401
    """The default walk config sized for ``robot`` (``biped.core.robot_dimensions.scaled``), with overrides.

    The CoM height keeps the built-in robot's ratio to the standing CoM height (0.67 m of 0.689 m), and the
    gait is the robot's (``Robot.gait``), unless the robot's ``[walk]`` sets them. ``robot`` is a loaded robot
    or what :func:`~biped.core.robots.get_robot` takes: resolved here, once.
    """
    target = get_robot(robot)
    dims = target.dims
    ratio = WalkConfig.com_height / get_robot(BUILTIN_ROBOT).dims.stand_com_height
    builtin = target.is_builtin and target.name == BUILTIN_ROBOT
    com_height = WalkConfig.com_height if builtin else ratio * dims.stand_com_height
    sized = scaled(WalkConfig(robot=target), dims, lengths=WalkConfig.LENGTHS, gait=target.gait, robot=target,
                   com_height=target.config.walk.get("com_height", com_height))
    return dataclasses.replace(sized, **overrides) if overrides else sized
