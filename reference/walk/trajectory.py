"""What a walk is made of: the support and side codes, the footstep protocol, the checks and the trajectory."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING, Protocol

import numpy as np

from biped.core.kinematics import pinocchio_to_mujoco

if TYPE_CHECKING:
    from biped.core.robots import Robot

__all__ = [
    "SIDE_CODES",
    "SUPPORT_CODES",
    "FootstepLike",
    "WalkGenerationError",
    "WalkTrajectory",
    "WalkValidation",
]

#: ``support`` codes per sample: both feet, left foot only, right foot only.
SUPPORT_CODES = {"double": 0, "left": 1, "right": 2}
#: ``footstep_sides`` codes.
SIDE_CODES = {"left": 0, "right": 1}


class WalkGenerationError(ValueError):
    """placo (or the plan) could not produce a walk; the one-line message names the plan and parameters."""


class FootstepLike(Protocol):
    """Anything with a sole-centre pose and a side (``reference.footsteps.Footstep`` qualifies)."""

    x: float
    y: float
    theta: float
    side: str


@dataclass(frozen=True)
class WalkValidation:
    """Checks of one trajectory. Shares are over the output samples; residuals over the IK samples.

    Attributes:
        samples: Output samples.
        zmp_planned_inside: Share of the WPG (LIPM-planned) ZMP inside the support polygon [-].
        zmp_lipm_inside_before: Share of the point-mass ZMP of the actual CoM (``c - c_z c̈ / (g + c̈_z)``)
            inside, before the correction [-].
        zmp_lipm_inside: The same after the correction [-].
        zmp_inside_before: Share of the full-body ZMP inside, before the correction [-].
        zmp_inside: Share of the full-body ZMP inside, after the correction [-].
        zmp_margin_min: Smallest signed distance of the full-body ZMP to the polygon edge (> 0 inside) [m].
        zmp_error_rms_before: RMS of full-body minus planned ZMP before the correction [m].
        zmp_error_rms: The same after the correction [m].
        landing_error_max: Largest distance of a foot in contact to its planned footstep (xyz) [m].
        landing_yaw_error_max: Largest yaw error of a foot in contact [rad].
        foot_position_residual_max: Largest IK foot position residual (hard task) [m].
        foot_tilt_max: Largest foot roll/pitch w.r.t. the flat target (soft task) [rad].
        com_residual_max: Largest CoM residual w.r.t. the (corrected) target [m].
        trunk_orientation_residual_max: Largest trunk orientation residual [rad].
        joint_limit_violation_max: Largest excursion beyond a joint position limit (0 if none) [rad].
        velocity_ratio_max: Largest ``|q̇| / max_velocity`` over joints and samples [-].
        correction_iterations: Correction passes run.
        contact_feasible: Share of samples whose motion some contact forces realise (friction pyramid,
            unilateral, CoP in the soles; ``reference.dynamics.contact_wrench``) [-].
        friction_use_max: Largest ``|F_xy| / (μ F_z)`` of a loaded foot [-].
        cop_margin_min: Smallest distance of a loaded foot's CoP to its sole edge (> 0 inside) [m].
        torque_ratio_max: Largest feed-forward ``|τ_j| / τ_max,j`` [-].
        torque_within: Share of samples with every feed-forward torque within Table 1 [-].
    """

    samples: int
    zmp_planned_inside: float
    zmp_lipm_inside_before: float
    zmp_lipm_inside: float
    zmp_inside_before: float
    zmp_inside: float
    zmp_margin_min: float
    zmp_error_rms_before: float
    zmp_error_rms: float
    landing_error_max: float
    landing_yaw_error_max: float
    foot_position_residual_max: float
    foot_tilt_max: float
    com_residual_max: float
    trunk_orientation_residual_max: float
    joint_limit_violation_max: float
    velocity_ratio_max: float
    correction_iterations: int
    contact_feasible: float
    friction_use_max: float
    cop_margin_min: float
    torque_ratio_max: float
    torque_within: float

    def as_dict(self) -> dict[str, float]:
        """Plain dict (JSON-ready)."""
        return {k: (int(v) if isinstance(v, (int, np.integer)) else float(v)) for k, v in asdict(self).items()}

    def failures(
        self,
        landing_tol: float = 0.01,
        yaw_tol: float = 0.05,
        joint_tol: float = 1e-6,
        velocity_tol: float = 1.0 + 1e-3,
        com_tol: float = 0.06,
        tilt_tol: float = 0.3,
        zmp_outside_tol: float = 0.02,
        min_contact_feasible: float = 0.9,
        min_torque_within: float = 0.0,
        length_scale: float = 1.0,
        min_zmp_inside: float = 0.0,
    ) -> list[str]:
        """Descriptions of the hard checks this trajectory fails (empty if it passes).

        Args:
            landing_tol: Largest accepted foot-to-footstep distance [m].
            yaw_tol: Largest accepted foot-to-footstep yaw error [rad].
            joint_tol: Largest accepted joint limit excursion [rad].
            velocity_tol: Largest accepted ``|q̇| / max_velocity`` [-].
            com_tol: Largest accepted CoM residual (the IK could not place the CoM) [m].
            tilt_tol: Largest accepted foot roll/pitch (soft task; ~0.2 rad is normal, no ankle roll) [rad].
            zmp_outside_tol: Largest accepted distance of the full-body ZMP outside its support polygon [m].
            min_contact_feasible: Smallest accepted share of samples with feasible contact forces [-].
            min_torque_within: Smallest accepted share of samples with every torque within its limit [-]; 0 by
                default: the walks need more knee and ankle torque than Table 1 gives on about a quarter of
                their samples (docs/reference.md), which are kept and reported.
            length_scale: The robot's length scale (``biped.core.robot_dimensions``): the tolerances in metres
                above are the built-in robot's and are multiplied by it.
            min_zmp_inside: Smallest accepted share of samples with the full-body ZMP inside its support [-].
        """
        out = []
        landing_tol, com_tol, zmp_outside_tol = (t * length_scale for t in (landing_tol, com_tol, zmp_outside_tol))
        if not self.landing_yaw_error_max <= yaw_tol:
            out.append(f"landing yaw error {self.landing_yaw_error_max:.3f} rad > {yaw_tol:.3f} rad")
        if not self.foot_tilt_max <= tilt_tol:
            out.append(f"foot tilt {self.foot_tilt_max:.2f} rad > {tilt_tol:.2f} rad")
        if not self.com_residual_max <= com_tol:
            out.append(f"CoM residual {100 * self.com_residual_max:.1f} cm > {100 * com_tol:.1f} cm")
        if not self.landing_error_max <= landing_tol:
            out.append(f"landing error {100 * self.landing_error_max:.2f} cm > {100 * landing_tol:.2f} cm")
        if not self.joint_limit_violation_max <= joint_tol:
            out.append(f"joint limit exceeded by {self.joint_limit_violation_max:.2e} rad")
        if not self.zmp_margin_min >= -zmp_outside_tol:
            out.append(f"full-body ZMP {100 * -self.zmp_margin_min:.1f} cm outside its support polygon")
        if not self.contact_feasible >= min_contact_feasible:
            out.append(f"contact forces realise only {100 * self.contact_feasible:.1f} % of the samples")
        if not self.torque_within >= min_torque_within:
            out.append(f"torques within the limits on only {100 * self.torque_within:.1f} % of the samples")
        if not self.velocity_ratio_max <= velocity_tol:
            out.append(f"joint velocity at {self.velocity_ratio_max:.2f}x the limit")
        if self.zmp_inside < min_zmp_inside:
            out.append(f"full-body ZMP inside {self.zmp_inside:.3f} < {min_zmp_inside:.3f}")
        return out


@dataclass
class WalkTrajectory:
    """A whole-body reference walk sampled at the output rate (``T`` samples).

    Attributes:
        dt: Sample period [s].
        t: ``(T,)`` time since the start of the walk [s].
        q: ``(T, J)`` joint positions, toolkit order [rad].
        qd: ``(T, J)`` joint velocities [rad/s].
        base_pos: ``(T, 3)`` trunk position ``p_world_trunk`` [m].
        base_quat: ``(T, 4)`` trunk orientation, quaternion xyzw (Pinocchio's free flyer).
        base_vel: ``(T, 6)`` trunk twist in the trunk frame (Pinocchio's free flyer ``v[0:6]``): linear
            [m/s], angular [rad/s]. :meth:`qpos` / :meth:`qvel` give the MuJoCo layout.
        feet_pos: ``(T, 2, 3)`` sole centres (left, right) [m].
        feet_yaw: ``(T, 2)`` sole yaw (left, right) [rad].
        com: ``(T, 3)`` CoM ``p_world_com`` [m].
        com_vel: ``(T, 3)`` CoM velocity [m/s].
        zmp_planned: ``(T, 2)`` ZMP of placo's LIPM plan [m].
        zmp: ``(T, 2)`` full-body ZMP (centroidal dynamics, after the correction) [m].
        zmp_lipm: ``(T, 2)`` point-mass ZMP of the actual CoM [m].
        contact: ``(T, 2)`` bool, planned contact (left, right).
        support: ``(T,)`` int8, ``SUPPORT_CODES``: 0 double, 1 left only, 2 right only.
        phase: ``(T,)`` gait phase in policy steps, ``[0, gait.period_steps)``, ``biped.core.gait`` convention.
        command: ``(T, 3)`` equivalent command (vx [m/s], vy [m/s], ωz [rad/s]) in the trunk heading frame.
        next_step: ``(T,)`` int, index in ``footsteps`` of the next footstep to land (``K``: none left).
        foot_force: ``(T, 2, 3)`` contact force on each sole (left, right), world frame [N]
            (``reference.dynamics.contact_wrench``: the forces that realise the motion).
        cop: ``(T, 2, 2)`` each sole's centre of pressure [m] (its centre where it carries no load).
        torque_ff: ``(T, J)`` feed-forward joint torques of the motion with those forces, toolkit order [N·m].
        feasible: ``(T,)`` bool, a sample the robot can be in: full-body ZMP inside its support polygon and
            contact forces that realise the motion (the reset states the task may draw). Torques over Table 1
            do not count here: they bound what the motion can do next, not the state (``torque_ff``).
        footsteps: ``(K, 3)`` planned sole poses (x [m], y [m], θ [rad]), plan order.
        footstep_sides: ``(K,)`` int8, ``SIDE_CODES``.
        start: Start midpoint pose of the plan (x, y, θ), or None.
        goal: Goal midpoint pose of the plan, or None.
        validation: Checks and statistics.
        robot: The robot it was generated for (its ``WalkConfig.robot``).
    """

    dt: float
    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    base_pos: np.ndarray
    base_quat: np.ndarray
    base_vel: np.ndarray
    feet_pos: np.ndarray
    feet_yaw: np.ndarray
    com: np.ndarray
    com_vel: np.ndarray
    zmp_planned: np.ndarray
    zmp: np.ndarray
    zmp_lipm: np.ndarray
    contact: np.ndarray
    support: np.ndarray
    phase: np.ndarray
    command: np.ndarray
    next_step: np.ndarray
    foot_force: np.ndarray
    cop: np.ndarray
    torque_ff: np.ndarray
    feasible: np.ndarray
    footsteps: np.ndarray
    footstep_sides: np.ndarray
    start: tuple[float, float, float] | None
    goal: tuple[float, float, float] | None
    validation: WalkValidation
    robot: Robot

    @property
    def duration(self) -> float:
        """Walk duration [s]."""
        return float(self.t[-1] - self.t[0])

    def __len__(self) -> int:
        return len(self.t)

    def qpos(self) -> np.ndarray:
        """``(T, 7 + J)`` MuJoCo ``qpos``: [p_world_trunk, quat wxyz, joints]."""
        return pinocchio_to_mujoco(np.concatenate([self.base_pos, self.base_quat, self.q], axis=1))[0]

    def qvel(self) -> np.ndarray:
        """``(T, 6 + J)`` MuJoCo ``qvel``: [world linear velocity, trunk-frame angular velocity, joint rates]."""
        q = np.concatenate([self.base_pos, self.base_quat, self.q], axis=1)
        qvel = pinocchio_to_mujoco(q, np.concatenate([self.base_vel, self.qd], axis=1))[1]
        assert qvel is not None
        return qvel
