"""Walk pattern generation: a footstep plan becomes a validated whole-body joint trajectory.

Pipeline (see ``docs/reference.md``)::

    FootstepPlan ──► placo supports ──► WalkPatternGenerator (LIPM, ZMP in the supports)
        ──► KinematicsSolver + WalkTasks at the IK rate (100 Hz) ──► q(t)
        ──► finite differences ──► full-body ZMP (Pinocchio centroidal dynamics)
        ──► ZMP correction (shift the CoM target, re-solve) ──► subsample to the output rate (50 Hz)

Timing follows ``biped.gait.GaitConfig``: single support ``swing_steps`` (12 × 20 ms = 0.24 s), double
support ``stance_steps`` (3 × 20 ms = 0.06 s), so one gait cycle is 0.6 s, and the first half period of the
gait function (right foot swinging) is matched to every right swing. placo adds a longer double support
at the start and at the end of a walk (``startend_double_support_duration``).

The legs have no ankle roll (5 DoF each): the foot position tasks are hard, the foot roll/pitch tasks soft
(weight 0.01), so a foot placed off its hip's line rolls with the leg (up to about 0.2 rad; reported as
``foot_tilt_max``); the foot yaw has its own stiffer task (weight 1).

Frames: world x forward, y left, z up. A :class:`WalkTrajectory` stores the base in Pinocchio's free-flyer
convention (quaternion xyzw, twist in the trunk frame); ``qpos()`` / ``qvel()`` give MuJoCo's layout
(quaternion wxyz, world-frame linear velocity, trunk-frame angular velocity).
"""

from __future__ import annotations

import contextlib
import math
import os
from collections.abc import Iterator, Sequence
from dataclasses import asdict, dataclass, field, fields
from typing import Protocol

import numpy as np
import pinocchio as pin
import placo
from scipy.signal import lfilter
from scipy.spatial.transform import Rotation

from biped.constants import FOOT_FRAMES, GRAVITY, JOINT_NAMES, URDF_PATH
from biped.gait import GaitConfig
from biped.kinematics import (
    RobotKinematics,
    pinocchio_to_mujoco,
    sole_corners,
    support_polygon,
    zmp_from_centroidal,
)
from biped.robot import RobotSpec, default_spec

__all__ = [
    "SIDE_CODES",
    "SUPPORT_CODES",
    "FootstepLike",
    "finite_difference_states",
    "WalkConfig",
    "WalkGenerationError",
    "WalkGenerator",
    "WalkTrajectory",
    "WalkValidation",
    "generate_walk",
    "signed_distances",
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


# ------------------------------------------------------------------------------------------- config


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
            at its ±10° limit is not worked around by yawing the foot (0.2 rad landing errors otherwise).
            at its ±10° limit is not worked around by yawing the foot (0.2 rad landing errors otherwise).
        trunk_orientation_weight: Soft weight of the trunk orientation task [-].
        com_weight: Soft weight of the CoM task [-].
        ik_rate: IK rate [Hz]; velocities and accelerations for the full-body ZMP are finite differences at
            this rate. Must be an integer multiple of ``output_rate``.
        output_rate: Rate of the returned trajectory [Hz] (50 Hz = the policy rate; finer on request).
        settle_iterations: IK iterations on the first target before t = 0 (from the nominal stand).
        correction_iterations: At most this many ZMP-correction passes, each re-solving the IK with a shifted
            CoM target; they stop once the full-body ZMP is inside on every output sample, and the best pass
            (feet on their footsteps, then the largest inside share) is kept.
        correction_gain: Share of the LIPM-inverted ZMP error removed per pass [-]. The full-body ZMP moves
            about 2.3x what the LIPM predicts for a CoM shift (the legs' angular momentum), hence 0.4.
        joint_limits: Enforce joint position limits in the IK QP.
        velocity_limits: Enforce joint velocity limits in the IK QP (dt = 1 / ik_rate).
        ground_z: Floor height [m].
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
    correction_iterations: int = 2
    correction_gain: float = 0.4
    joint_limits: bool = True
    velocity_limits: bool = True
    ground_z: float = 0.0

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
        ):
            if getattr(self, name) < 0:
                raise ValueError(f"WalkConfig.{name} must be >= 0, got {getattr(self, name)!r}")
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
        """JSON-ready dict of the parameters (the gait config nested)."""
        return asdict(self)


# ------------------------------------------------------------------------------------------- results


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

    def as_dict(self) -> dict[str, float]:
        """Plain dict (JSON-ready)."""
        return {
            k: (int(v) if isinstance(v, (int, np.integer)) else float(v)) for k, v in asdict(self).items()
        }

    def failures(
        self,
        landing_tol: float = 0.01,
        yaw_tol: float = 0.05,
        joint_tol: float = 1e-6,
        velocity_tol: float = 1.0 + 1e-3,
        com_tol: float = 0.06,
        tilt_tol: float = 0.3,
    ) -> list[str]:
        """Descriptions of the hard checks this trajectory fails (empty if it passes).

        Args:
            landing_tol: Largest accepted foot-to-footstep distance [m].
            yaw_tol: Largest accepted foot-to-footstep yaw error [rad].
            joint_tol: Largest accepted joint limit excursion [rad].
            velocity_tol: Largest accepted ``|q̇| / max_velocity`` [-].
            com_tol: Largest accepted CoM residual (the IK could not place the CoM) [m].
            tilt_tol: Largest accepted foot roll/pitch (soft task; ~0.2 rad is normal, no ankle roll) [rad].
        """
        out = []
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
        if not self.velocity_ratio_max <= velocity_tol:
            out.append(f"joint velocity at {self.velocity_ratio_max:.2f}x the limit")
        return out


@dataclass
class WalkTrajectory:
    """A whole-body reference walk sampled at the output rate (``T`` samples).

    Attributes:
        dt: Sample period [s].
        t: ``(T,)`` time since the start of the walk [s].
        q: ``(T, 10)`` joint positions, toolkit order [rad].
        qd: ``(T, 10)`` joint velocities [rad/s].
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
        phase: ``(T,)`` gait phase in policy steps, ``[0, gait.period_steps)``, ``biped.gait`` convention.
        command: ``(T, 3)`` equivalent command (vx [m/s], vy [m/s], ωz [rad/s]) in the trunk heading frame.
        next_step: ``(T,)`` int, index in ``footsteps`` of the next footstep to land (``K``: none left).
        footsteps: ``(K, 3)`` planned sole poses (x [m], y [m], θ [rad]), plan order.
        footstep_sides: ``(K,)`` int8, ``SIDE_CODES``.
        start: Start midpoint pose of the plan (x, y, θ), or None.
        goal: Goal midpoint pose of the plan, or None.
        validation: Checks and statistics.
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
    footsteps: np.ndarray
    footstep_sides: np.ndarray
    start: tuple[float, float, float] | None
    goal: tuple[float, float, float] | None
    validation: WalkValidation

    @property
    def duration(self) -> float:
        """Walk duration [s]."""
        return float(self.t[-1] - self.t[0])

    def __len__(self) -> int:
        return len(self.t)

    def qpos(self) -> np.ndarray:
        """``(T, 17)`` MuJoCo ``qpos``: [p_world_trunk, quat wxyz, joints]."""
        return pinocchio_to_mujoco(np.concatenate([self.base_pos, self.base_quat, self.q], axis=1))[0]

    def qvel(self) -> np.ndarray:
        """``(T, 16)`` MuJoCo ``qvel``: [world linear velocity, trunk-frame angular velocity, joint rates]."""
        q = np.concatenate([self.base_pos, self.base_quat, self.q], axis=1)
        qvel = pinocchio_to_mujoco(q, np.concatenate([self.base_vel, self.qd], axis=1))[1]
        assert qvel is not None
        return qvel


# ------------------------------------------------------------------------------------------- helpers


def signed_distances(points: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """Signed distances ``(N,)`` [m] of ``points`` ``(N, 2)`` to a convex CCW polygon ``(K, 2)``, > 0 inside.

    Vectorized :func:`biped.kinematics.polygon_signed_distance` (same values); an empty polygon gives -inf.
    """
    points = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    if len(polygon) == 0:
        return np.full(len(points), -np.inf)
    a = polygon
    edge = np.roll(polygon, -1, axis=0) - a
    length = np.linalg.norm(edge, axis=1)
    rel = points[:, None, :] - a[None, :, :]
    cross = (edge[None, :, 0] * rel[..., 1] - edge[None, :, 1] * rel[..., 0]) / length
    inside = cross.min(axis=1)
    s = np.clip(np.einsum("nkj,kj->nk", rel, edge) / length**2, 0.0, 1.0)
    nearest = a[None] + s[..., None] * edge[None]
    outside = -np.linalg.norm(nearest - points[:, None, :], axis=2).min(axis=1)
    return np.where(np.all(cross >= 0.0, axis=1), inside, outside)


def _wrap(angle: np.ndarray | float) -> np.ndarray | float:
    return (np.asarray(angle) + np.pi) % (2.0 * np.pi) - np.pi


def _frame(x: float, y: float, theta: float, z: float = 0.0) -> np.ndarray:
    T = np.eye(4)
    c, s = math.cos(theta), math.sin(theta)
    T[:2, :2] = [[c, -s], [s, c]]
    T[:3, 3] = (x, y, z)
    return T


def _yaw(R: np.ndarray) -> np.ndarray:
    """Yaw [rad] of rotation matrices ``(..., 3, 3)`` (ZYX convention)."""
    return np.arctan2(R[..., 1, 0], R[..., 0, 0])


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return text or type(exc).__name__


@contextlib.contextmanager
def _quiet_fds() -> Iterator[None]:
    """Silence C++ writes to stdout/stderr (placo prints self-collision warnings when it loads a URDF)."""
    saved = []
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
    except OSError:
        yield
        return
    try:
        for fd in (1, 2):
            try:
                saved.append((fd, os.dup(fd)))
                os.dup2(devnull, fd)
            except OSError:
                pass
        yield
    finally:
        for fd, copy in saved:
            os.dup2(copy, fd)
            os.close(copy)
        os.close(devnull)


def _second_difference(x: np.ndarray, dt: float) -> np.ndarray:
    """Three-point second derivative along axis 0 (edges copy their neighbour)."""
    out = np.empty_like(x)
    out[1:-1] = (x[2:] - 2.0 * x[1:-1] + x[:-2]) / dt**2
    out[0], out[-1] = out[1], out[-2]
    return out


def finite_difference_states(q: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Pinocchio free-flyer velocities and accelerations ``(T, nv)`` from configurations ``(T, nq)``.

    ``v = [R^T ṗ, ω_trunk, q̇]`` (Pinocchio's local convention) by central differences and ``a = v̇`` by
    three-point second differences (``a_lin = R^T p̈ − ω × v_lin``).

    Args:
        q: ``(T, 7 + n)`` Pinocchio configurations (quaternion xyzw), ``T >= 3``.
        dt: Sample period [s].
    """
    R = Rotation.from_quat(q[:, 3:7]).as_matrix()
    p_dot = np.gradient(q[:, :3], dt, axis=0)
    p_ddot = _second_difference(q[:, :3], dt)
    R_dot = np.gradient(R, dt, axis=0)
    W = np.einsum("nji,njk->nik", R, R_dot)  # R^T Ṙ = [ω]x, body frame
    omega = 0.5 * np.stack(
        [W[:, 2, 1] - W[:, 1, 2], W[:, 0, 2] - W[:, 2, 0], W[:, 1, 0] - W[:, 0, 1]], axis=1
    )
    v_lin = np.einsum("nji,nj->ni", R, p_dot)
    a_lin = np.einsum("nji,nj->ni", R, p_ddot) - np.cross(omega, v_lin)
    v = np.concatenate([v_lin, omega, np.gradient(q[:, 7:], dt, axis=0)], axis=1)
    a = np.concatenate([a_lin, np.gradient(omega, dt, axis=0), _second_difference(q[:, 7:], dt)], axis=1)
    return v, a


def _lipm_smoother(x: np.ndarray, omega: float, dt: float) -> np.ndarray:
    """Convolve ``x`` ``(T, d)`` with the LIPM inverse kernel ``(ω/2) exp(−ω|t|)`` (unit DC gain).

    ``δ = K * z`` is the bounded CoM offset whose LIPM ZMP ``δ − δ̈/ω²`` equals ``z``; a CoM shifted by
    ``K * (−e)`` therefore moves the ZMP by ``−e``. Implemented as a forward and a backward first-order
    recursion, with the signal padded by its edge values over 6 time constants.
    """
    a = math.exp(-omega * dt)
    pad = int(math.ceil(6.0 / (omega * dt)))
    xp = np.concatenate([np.repeat(x[:1], pad, axis=0), x, np.repeat(x[-1:], pad, axis=0)])
    forward = lfilter([1.0], [1.0, -a], xp, axis=0, zi=xp[:1] * (1.0 / (1.0 - a)) * a)[0]
    backward = lfilter([1.0], [1.0, -a], xp[::-1], axis=0, zi=xp[-1:] * (1.0 / (1.0 - a)) * a)[0][::-1]
    y = (forward + backward - xp) * (1.0 - a) / (1.0 + a)
    return y[pad : pad + len(x)]


@dataclass(frozen=True)
class _Part:
    kind: str  # "start" | "double" | "single" | "end"
    t0: float
    t1: float
    contact: tuple[bool, bool]  # (left, right)
    landing: int  # footstep index landed at the end of this part's half period (the swing target)
    polygon: np.ndarray


class _Context:
    """Per-plan lookups shared by the IK passes and the output: support parts, contacts, output samples."""

    def __init__(
        self,
        steps: list[FootstepLike],
        parts: list[_Part],
        part_idx: np.ndarray,
        out: np.ndarray,
        ground_z: float,
    ) -> None:
        self.steps = steps
        self.parts = parts
        self.part_idx = part_idx
        self.out = out
        self.footsteps = np.array([[float(s.x), float(s.y), float(s.theta)] for s in steps])
        self.sides = np.array([SIDE_CODES[s.side] for s in steps], dtype=np.int8)
        self.ground_z = ground_z
        # footstep index each foot stands on, per part (-1 while it swings)
        on = np.full((len(parts), 2), -1, dtype=np.int64)
        for i, part in enumerate(parts):
            for side_i, side in enumerate(("left", "right")):
                if part.contact[side_i]:
                    on[i, side_i] = _footstep_in_contact(steps, part, side)
        self.contact_step = on[part_idx]  # (n, 2)
        # per output sample, the edges of its support polygon, padded to a common count by repeating the
        # first edge (a repeated edge changes neither the inside test nor the nearest-edge distance)
        k_max = max(len(p.polygon) for p in parts)
        a = np.empty((len(parts), k_max, 2))
        for i, part in enumerate(parts):
            poly = np.concatenate([part.polygon, np.repeat(part.polygon[:1], k_max - len(part.polygon), 0)])
            shift = np.roll(part.polygon, -1, axis=0)
            shift = np.concatenate([shift, np.repeat(shift[:1], k_max - len(part.polygon), 0)])
            a[i] = poly
            if i == 0:
                edges = np.empty_like(a)
            edges[i] = shift - poly
        out_part = part_idx[out]
        self._a = a[out_part]  # (n_out, k, 2)
        self._edge = edges[out_part]
        self._length = np.linalg.norm(self._edge, axis=2)

    def distances(self, zmps: np.ndarray) -> np.ndarray:
        """Signed distances ``(m, n_out)`` [m] of ZMP tracks ``(m, n_out, 2)`` to the support polygons.

        Same values as :func:`signed_distances` sample by sample (> 0 inside), in one vectorized pass.
        """
        a, edge, length = self._a[None], self._edge[None], self._length[None]
        rel = zmps[:, :, None, :] - a  # (m, n, k, 2)
        cross = (edge[..., 0] * rel[..., 1] - edge[..., 1] * rel[..., 0]) / length
        s = np.clip((rel[..., 0] * edge[..., 0] + rel[..., 1] * edge[..., 1]) / length**2, 0.0, 1.0)
        gap = rel - s[..., None] * edge
        outside = -np.sqrt(gap[..., 0] ** 2 + gap[..., 1] ** 2).min(axis=-1)
        return np.where(np.all(cross >= 0.0, axis=-1), cross.min(axis=-1), outside)

    def contact_errors(self, feet: np.ndarray) -> tuple[float, float]:
        """Largest position (xyz) [m] and yaw [rad] error of a foot in contact w.r.t. its planned footstep."""
        pos_err, yaw_err = 0.0, 0.0
        for side_i in range(2):
            k = self.contact_step[:, side_i]
            sel = k >= 0
            target = self.footsteps[k[sel]]
            p = feet[sel, side_i, :3, 3]
            dp = np.sqrt(
                (p[:, 0] - target[:, 0]) ** 2 + (p[:, 1] - target[:, 1]) ** 2 + (p[:, 2] - self.ground_z) ** 2
            )
            dyaw = np.abs(_wrap(_yaw(feet[sel, side_i, :3, :3]) - target[:, 2]))
            pos_err = max(pos_err, float(dp.max(initial=0.0)))
            yaw_err = max(yaw_err, float(dyaw.max(initial=0.0)))
        return pos_err, yaw_err


def _footstep_in_contact(steps: list[FootstepLike], part: _Part, side: str) -> int:
    """Index of the footstep that foot ``side`` stands on during ``part`` (it must be in contact)."""
    n = len(steps)
    if part.kind == "start":
        return 0 if steps[0].side == side else 1
    if part.kind == "end":
        return n - 1 if steps[n - 1].side == side else n - 2
    k = part.landing  # single support k-1 swings the other foot to k; double support k-2, k-1 precede k
    if part.kind == "single":
        return k - 1
    return k - 1 if steps[k - 1].side == side else k - 2


@dataclass
class _Pass:
    """One IK pass at the IK rate, with the checks used to pick the best pass."""

    q: np.ndarray  # (n, nq) at the IK rate
    v: np.ndarray  # (n, nv)
    feet: np.ndarray  # (n, 2, 4, 4) T_world_left, T_world_right
    com: np.ndarray  # (n_out, 3), this and below at the output samples
    com_vel: np.ndarray  # (n_out, 3)
    com_target: np.ndarray  # (n_out, 3)
    zmp: np.ndarray  # (n_out, 2) full body
    zmp_lipm: np.ndarray  # (n_out, 2) point mass
    distance: np.ndarray  # (2, n_out) signed distances of zmp, zmp_lipm
    landing_error: float
    landing_yaw_error: float

    @property
    def score(self) -> tuple[bool, float, float]:
        """Sort key: feet on their footsteps, then the full-body ZMP inside share, then its worst margin."""
        ok = self.landing_error <= 0.01 and self.landing_yaw_error <= 0.05
        return (ok, float(np.mean(self.distance[0] > 0.0)), float(np.min(self.distance[0])))


# ------------------------------------------------------------------------------------------- generator


class WalkGenerator:
    """Turns footstep plans into whole-body walks with placo; reuse one instance (loading placo costs ~50 ms).

    Args:
        config: Walk parameters.
        spec: Robot spec (joint limits, sole size); ``default_spec()`` if None.
    """

    def __init__(self, config: WalkConfig | None = None, spec: RobotSpec | None = None) -> None:
        self.config = config or WalkConfig()
        self.spec = spec or default_spec()
        with _quiet_fds():
            self.robot = placo.HumanoidRobot(str(URDF_PATH))
        self.kin = RobotKinematics()
        if list(self.robot.model.names) != list(self.kin.model.names):
            raise RuntimeError("placo and Pinocchio models disagree on the joint order")
        for j in self.spec.joints:
            self.robot.set_joint_limits(j.name, j.lower, j.upper)
            self.robot.set_velocity_limit(j.name, j.max_velocity)
        model = self.kin.model
        self._idx_v = np.array([model.joints[model.getJointId(name)].idx_v for name in JOINT_NAMES])
        self._lower = self.spec.array("lower")
        self._upper = self.spec.array("upper")
        self._vmax = self.spec.array("max_velocity")
        self._q_stand = self._stand_configuration()
        self.params = self._parameters()
        self.wpg = placo.WalkPatternGenerator(self.robot, self.params)
        self.solver = placo.KinematicsSolver(self.robot)
        self.solver.enable_joint_limits(self.config.joint_limits)
        self.solver.enable_velocity_limits(self.config.velocity_limits)
        self.solver.dt = 1.0 / self.config.ik_rate
        self.tasks = placo.WalkTasks()
        self.tasks.initialize_tasks(self.solver, self.robot)
        w = self.config
        self.tasks.left_foot_task.position().configure("left_foot_position", "hard", 1.0)
        self.tasks.right_foot_task.position().configure("right_foot_position", "hard", 1.0)
        self.tasks.left_foot_task.orientation().configure(
            "left_foot_orientation", "soft", w.foot_orientation_weight
        )
        self.tasks.right_foot_task.orientation().configure(
            "right_foot_orientation", "soft", w.foot_orientation_weight
        )
        # the WalkTasks foot orientation keeps roll and pitch (world x, y); yaw gets its own, stiffer task
        self.yaw_tasks = []
        for side, task in (("left", self.tasks.left_foot_task), ("right", self.tasks.right_foot_task)):
            task.orientation().mask.set_axises("xy", "world")
            yaw = self.solver.add_orientation_task(FOOT_FRAMES[side], np.eye(3))
            yaw.configure(f"{side}_foot_yaw", "soft", w.foot_yaw_weight)
            yaw.mask.set_axises("z", "world")
            self.yaw_tasks.append(yaw)
        self.tasks.trunk_orientation_task.configure("trunk_orientation", "soft", w.trunk_orientation_weight)
        self.tasks.com_task.configure("com", "soft", w.com_weight)

    # -- setup ------------------------------------------------------------------------------------------
    def _parameters(self) -> placo.HumanoidParameters:
        cfg = self.config
        p = placo.HumanoidParameters()
        p.single_support_duration = cfg.single_support_duration
        p.single_support_timesteps = round(cfg.single_support_duration / cfg.lipm_dt)
        p.double_support_ratio = cfg.double_support_duration / cfg.single_support_duration
        p.startend_double_support_ratio = cfg.startend_double_support_duration / cfg.single_support_duration
        p.walk_com_height = cfg.com_height
        p.walk_foot_height = cfg.gait.swing_height
        p.walk_trunk_pitch = cfg.trunk_pitch
        p.walk_foot_rise_ratio = cfg.swing_rise_ratio
        p.foot_length, p.foot_width = self.spec.sole_size
        p.feet_spacing = self._feet_spacing
        p.zmp_margin = cfg.zmp_margin
        p.zmp_reference_weight = cfg.zmp_reference_weight
        p.foot_zmp_target_x = 0.0
        p.foot_zmp_target_y = 0.0
        return p

    def _stand_configuration(self) -> np.ndarray:
        """Nominal stand (``spec.nominal_q()``) with the soles on the floor under a trunk at x = y = yaw = 0.

        Also sets ``_p_mid_trunk`` (trunk origin relative to the soles' midpoint) and ``_feet_spacing`` [m].
        """
        q = self.kin.configuration(np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0]), self.spec.nominal_q())
        feet = self.kin.foot_poses(q)
        q[2] = -0.5 * (feet["left"][2, 3] + feet["right"][2, 3])  # lift the trunk until the soles touch z = 0
        mid = 0.5 * (feet["left"][:3, 3] + feet["right"][:3, 3]) + np.array([0.0, 0.0, q[2]])
        self._p_mid_trunk = q[:3] - mid
        self._feet_spacing = float(abs(feet["left"][1, 3] - feet["right"][1, 3]))
        return q

    def describe(self, steps: Sequence[FootstepLike], start: object = None, goal: object = None) -> str:
        """One-line description of a plan (start, goal, number of steps) and the parameters."""

        def fmt(p: object) -> str:
            try:
                return "(" + ", ".join(f"{float(v):.3f}" for v in p) + ")"  # type: ignore[union-attr]
            except (TypeError, ValueError):
                return str(p)

        def midpoint(pair: Sequence[FootstepLike]) -> tuple[float, float, float] | None:
            try:
                a, b = pair
                yaw = math.atan2(math.sin(a.theta) + math.sin(b.theta), math.cos(a.theta) + math.cos(b.theta))
                return ((a.x + b.x) / 2, (a.y + b.y) / 2, yaw)
            except (AttributeError, TypeError, ValueError):
                return None

        # hand-made footstep lists have no start/goal: use the first and last foot pairs
        start = start if start is not None else midpoint(steps[:2])
        goal = goal if goal is not None else midpoint(steps[-2:]) if len(steps) >= 4 else None

        return (
            f"plan start={fmt(start)} goal={fmt(goal)} steps={max(len(steps) - 2, 0)}; {self.config.short()}"
        )

    # -- main entry -------------------------------------------------------------------------------------
    def generate(self, plan: object) -> WalkTrajectory:
        """Generate and validate the walk of a footstep plan.

        Args:
            plan: A ``reference.footsteps.FootstepPlan`` (``steps``, ``start``, ``goal``) or a sequence of
                footsteps: the first two are the initial feet, ``steps[0]`` being the foot that moves first,
                then alternating landing poses, ending squared up.

        Returns:
            The trajectory at ``config.output_rate`` with its ``validation``.

        Raises:
            WalkGenerationError: Malformed plan, or placo failed (LIPM QP or IK QP); one line naming the plan
                and the parameters.
        """
        steps = list(getattr(plan, "steps", plan))
        start = getattr(plan, "start", None)
        goal = getattr(plan, "goal", None)
        try:
            return self._generate(steps, start, goal)
        except WalkGenerationError:
            raise
        except (RuntimeError, ValueError, IndexError) as exc:
            raise WalkGenerationError(f"{self.describe(steps, start, goal)}: {_one_line(exc)}") from None

    def _check_steps(self, steps: list[FootstepLike], start: object, goal: object) -> None:
        def fail(why: str) -> None:
            raise WalkGenerationError(f"{self.describe(steps, start, goal)}: {why}")

        if len(steps) < 3:
            fail(f"need the 2 initial feet and at least 1 step, got {len(steps)} footsteps")
        for i, s in enumerate(steps):
            if s.side not in SIDE_CODES:
                fail(f"footstep {i} side must be 'left' or 'right', got {s.side!r}")
            if not all(math.isfinite(float(v)) for v in (s.x, s.y, s.theta)):
                fail(f"footstep {i} has a non-finite pose")
            if i and s.side == steps[i - 1].side:
                fail(f"footsteps {i - 1} and {i} are both {s.side}: sides must alternate")

    def _generate(self, steps: list[FootstepLike], start: object, goal: object) -> WalkTrajectory:
        self._check_steps(steps, start, goal)
        cfg = self.config
        robot = self.robot
        # -- initial stand on the plan's first two feet ---------------------------------------------
        fl = next(s for s in steps[:2] if s.side == "left")
        fr = next(s for s in steps[:2] if s.side == "right")
        yaw0 = math.atan2(math.sin(fl.theta) + math.sin(fr.theta), math.cos(fl.theta) + math.cos(fr.theta))
        mid = np.array([(fl.x + fr.x) / 2, (fl.y + fr.y) / 2, cfg.ground_z])
        R0 = Rotation.from_euler("z", yaw0)
        q_init = self._q_stand.copy()
        q_init[:3] = mid + R0.apply(self._p_mid_trunk)
        q_init[3:7] = R0.as_quat()
        robot.state.q = q_init
        robot.state.qd = np.zeros(robot.model.nv)
        robot.update_kinematics()
        # -- placo supports and LIPM plan -------------------------------------------------------------
        footsteps = placo.Footsteps()
        for s in steps:
            f = placo.Footstep(self.params.foot_width, self.params.foot_length)
            f.side = placo.HumanoidRobot_Side.left if s.side == "left" else placo.HumanoidRobot_Side.right
            f.frame = _frame(float(s.x), float(s.y), float(s.theta), cfg.ground_z)
            footsteps.append(f)
        supports = placo.FootstepsPlanner.make_supports(footsteps, 0.0, True, True, True)
        com0 = robot.com_world()
        traj = self.wpg.plan(supports, com0, 0.0)
        parts = self._parts(steps)
        if abs(parts[-1].t1 - traj.t_end) > 1e-6:
            raise WalkGenerationError(
                f"{self.describe(steps, start, goal)}: placo's timing ({traj.t_end:.3f} s) differs from the "
                f"expected {parts[-1].t1:.3f} s"
            )
        # -- IK targets at the IK rate --------------------------------------------------------------------
        dt = 1.0 / cfg.ik_rate
        n = int(round(traj.t_end / dt)) + 1
        t = np.arange(n) * dt
        t_eval = np.minimum(t, traj.t_end - 1e-9)
        T_left = np.array([traj.get_T_world_left(ti) for ti in t_eval])
        T_right = np.array([traj.get_T_world_right(ti) for ti in t_eval])
        com_ref = np.array([traj.get_p_world_CoM(ti) for ti in t_eval])
        R_trunk = np.array([traj.get_R_world_trunk(ti) for ti in t_eval])
        zmp_planned = np.array([traj.get_p_world_ZMP(ti, cfg.omega) for ti in t_eval[:: cfg.output_stride]])
        # parts cover [t0, t1) (the gait function's convention), except that the lift-off instant of a single
        # support stays in the double support before it: both feet are still on the floor there, and placo
        # constrains the LIPM ZMP at that knot to the double-support polygon
        t0s = np.array([p.t0 for p in parts])
        part_idx = np.searchsorted(t0s, t + 1e-9, side="right") - 1
        single = np.array([p.kind == "single" for p in parts])
        lift_off = single[part_idx] & (np.abs(t - t0s[part_idx]) < 1e-9)
        part_idx[lift_off] -= 1
        ctx = _Context(steps, parts, part_idx, np.arange(0, n, cfg.output_stride), cfg.ground_z)
        # -- IK passes with the ZMP correction; keep the best pass ----------------------------------------
        offset = np.zeros((n, 3))
        passes = [self._ik_pass(q_init, T_left, T_right, com_ref, R_trunk, offset, ctx)]
        t_out = t[ctx.out]
        for _ in range(cfg.correction_iterations):
            if passes[-1].score[1] >= 1.0:
                break  # the full-body ZMP is already inside everywhere
            # the ZMP error at the output rate, inverted through the LIPM, then back onto the IK samples
            shift = _lipm_smoother(passes[-1].zmp - zmp_planned, cfg.omega, 1.0 / cfg.output_rate)
            offset = offset.copy()
            offset[:, 0] -= cfg.correction_gain * np.interp(t, t_out, shift[:, 0])
            offset[:, 1] -= cfg.correction_gain * np.interp(t, t_out, shift[:, 1])
            try:
                passes.append(self._ik_pass(q_init, T_left, T_right, com_ref, R_trunk, offset, ctx))
            except RuntimeError:
                break  # the shifted CoM made the IK QP infeasible: keep the passes that worked
        best = max(passes, key=lambda p: p.score)
        return self._assemble(
            ctx, start, goal, t, passes[0], best, len(passes) - 1, T_left, T_right, R_trunk, zmp_planned
        )

    def _parts(self, steps: list[FootstepLike]) -> list[_Part]:
        """The support phases that ``make_supports(start, middle, end)`` builds, with their times."""
        cfg = self.config
        p = self.params
        d_se = p.startend_double_support_duration()
        d_ds = p.double_support_duration()
        d_ss = p.single_support_duration
        sole = self.spec.sole_size
        frames = [_frame(float(s.x), float(s.y), float(s.theta), cfg.ground_z) for s in steps]

        def polygon(i: int, j: int | None = None) -> np.ndarray:
            if j is None:  # one sole: its corners are already counter-clockwise, no hull needed
                return sole_corners(frames[i], sole)
            T = {steps[k].side: frames[k] for k in (i, j)}
            return support_polygon(T["left"], T["right"], True, True, sole)

        both = (True, True)
        parts = [_Part("start", 0.0, d_se, both, 2, polygon(0, 1))]
        t = d_se
        n = len(steps)
        for k in range(1, n - 1):
            stance = steps[k].side
            contact = (stance == "left", stance == "right")
            parts.append(_Part("single", t, t + d_ss, contact, k + 1, polygon(k)))
            t += d_ss
            if k != n - 2:
                parts.append(_Part("double", t, t + d_ds, both, k + 2, polygon(k, k + 1)))
                t += d_ds
        parts.append(_Part("end", t, t + d_se, both, n, polygon(n - 2, n - 1)))
        return parts

    def _ik_pass(
        self,
        q_init: np.ndarray,
        T_left: np.ndarray,
        T_right: np.ndarray,
        com_ref: np.ndarray,
        R_trunk: np.ndarray,
        offset: np.ndarray,
        ctx: _Context,
    ) -> _Pass:
        """Run the IK over the whole walk from the stand pose, then the ZMPs and checks of the result."""
        robot, solver, tasks = self.robot, self.solver, self.tasks
        n = len(T_left)
        dt = 1.0 / self.config.ik_rate
        com_target = com_ref + offset
        robot.state.q = q_init.copy()
        robot.state.qd = np.zeros(robot.model.nv)
        robot.update_kinematics()
        yaw_left, yaw_right = self.yaw_tasks
        R_left = np.ascontiguousarray(T_left[:, :3, :3])
        R_right = np.ascontiguousarray(T_right[:, :3, :3])
        yaw_left.R_world_frame = R_left[0]
        yaw_right.R_world_frame = R_right[0]
        tasks.update_tasks(T_left[0], T_right[0], com_target[0], R_trunk[0])
        for _ in range(self.config.settle_iterations):
            solver.solve(True)
            robot.update_kinematics()
        q = np.empty((n, robot.model.nq))
        feet = np.empty((n, 2, 4, 4))
        update, solve, kinematics = tasks.update_tasks, solver.solve, robot.update_kinematics
        left, right, state = robot.get_T_world_left, robot.get_T_world_right, robot.state
        for i in range(n):
            yaw_left.R_world_frame = R_left[i]
            yaw_right.R_world_frame = R_right[i]
            update(T_left[i], T_right[i], com_target[i], R_trunk[i])
            solve(True)
            kinematics()
            q[i] = state.q
            feet[i, 0] = left()
            feet[i, 1] = right()
        v, a = finite_difference_states(q, dt)
        out = ctx.out
        com, com_vel, zmp, zmp_lipm = self._zmp(q[out], v[out], a[out])
        distance = ctx.distances(np.stack([zmp, zmp_lipm]))
        landing, landing_yaw = ctx.contact_errors(feet)
        return _Pass(q, v, feet, com, com_vel, com_target[out], zmp, zmp_lipm, distance, landing, landing_yaw)

    def _zmp(
        self, q: np.ndarray, v: np.ndarray, a: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """CoM, CoM velocity, full-body ZMP (Pinocchio centroidal momentum rate) and point-mass ZMP.

        The loop is :meth:`RobotKinematics.centroidal` without its per-call copies (same model and data).
        """
        model, data = self.kin.model, self.kin.data
        n = len(q)
        com = np.empty((n, 3))
        h_lin = np.empty((n, 3))
        dh_lin = np.empty((n, 3))
        dh_ang = np.empty((n, 3))
        for i in range(n):
            pin.computeCentroidalMomentumTimeVariation(model, data, q[i], v[i], a[i])
            com[i] = data.com[0]
            h_lin[i] = data.hg.linear
            dh_lin[i] = data.dhg.linear
            dh_ang[i] = data.dhg.angular
        gz = self.config.ground_z
        zmp = zmp_from_centroidal(com, dh_lin, dh_ang, self.kin.mass, gz)
        # point mass at the CoM: the same formula without the angular momentum
        zmp_lipm = zmp_from_centroidal(com, dh_lin, np.zeros_like(dh_ang), self.kin.mass, gz)
        return com, h_lin / self.kin.mass, zmp, zmp_lipm

    # -- outputs ----------------------------------------------------------------------------------------
    def _assemble(
        self,
        ctx: _Context,
        start: object,
        goal: object,
        t: np.ndarray,
        first: _Pass,
        best: _Pass,
        iterations: int,
        T_left: np.ndarray,
        T_right: np.ndarray,
        R_trunk: np.ndarray,
        zmp_planned: np.ndarray,
    ) -> WalkTrajectory:
        cfg = self.config
        gait = cfg.gait
        parts, part_idx, out = ctx.parts, ctx.part_idx, ctx.out
        n = len(t)
        K = len(ctx.steps)
        fs, sides = ctx.footsteps, ctx.sides
        # -- per-sample plan quantities --------------------------------------------------------------------
        contact = np.array([p.contact for p in parts], dtype=bool)[part_idx]
        support = np.where(contact.all(axis=1), 0, np.where(contact[:, 0], 1, 2)).astype(np.int8)
        next_step = np.array([p.landing for p in parts], dtype=np.int64)[part_idx]
        phase = np.empty(n)
        half, stance, swing = gait.half_steps, gait.stance_steps, gait.swing_steps
        right = SIDE_CODES["right"]
        for i, part in enumerate(parts):
            sel = part_idx == i
            if part.kind == "end":  # after the last landing: run the double-support window, then hold
                base = 0 if sides[K - 1] == right else half
                phase[sel] = base + half + np.minimum((t[sel] - part.t0) / gait.dt, stance - 1e-6)
                continue
            base = 0 if sides[part.landing] == right else half  # right swings in the first half period
            frac = (t[sel] - part.t0) / (part.t1 - part.t0)
            if part.kind == "single":
                phase[sel] = base + stance + swing * frac
            elif part.kind == "double":
                phase[sel] = base + stance * frac
            else:  # start: hold at the half-period start, then run its last `stance` steps
                phase[sel] = base + np.clip(stance - (part.t1 - t[sel]) / gait.dt, 0.0, None)
        phase = np.mod(phase, gait.period_steps)
        # -- base, joints, feet, CoM ------------------------------------------------------------------------
        q = best.q
        joints = self.kin.joint_positions(q)  # toolkit order
        qd = best.v[:, self._idx_v]
        feet_pos = best.feet[:, :, :3, 3]
        feet_yaw = _yaw(best.feet[:, :, :3, :3])
        trunk_yaw = _yaw(Rotation.from_quat(q[:, 3:7]).as_matrix())
        # -- equivalent command: half the swing-foot displacement per half period, in the heading frame ----
        command = np.zeros((n, 3))
        t_half = self.params.single_support_duration + self.params.double_support_duration()
        for i, part in enumerate(parts):
            if part.kind == "end":
                continue
            k = part.landing
            sel = part_idx == i
            d_world = (fs[k, :2] - fs[k - 2, :2]) / (2.0 * t_half)
            c, s = np.cos(trunk_yaw[sel]), np.sin(trunk_yaw[sel])
            command[sel, 0] = c * d_world[0] + s * d_world[1]
            command[sel, 1] = -s * d_world[0] + c * d_world[1]
            command[sel, 2] = float(_wrap(fs[k, 2] - fs[k - 2, 2])) / (2.0 * t_half)
        # -- validation -------------------------------------------------------------------------------------
        d_planned = ctx.distances(zmp_planned[None])[0]
        foot_res = max(
            float(np.linalg.norm(best.feet[:, 0, :3, 3] - T_left[:, :3, 3], axis=1).max()),
            float(np.linalg.norm(best.feet[:, 1, :3, 3] - T_right[:, :3, 3], axis=1).max()),
        )
        tilt = float(np.arccos(np.clip(best.feet[:, :, 2, 2], -1.0, 1.0)).max())  # sole normal vs +z
        com_res = float(np.linalg.norm(best.com - best.com_target, axis=1).max())
        trunk_res = float(
            (Rotation.from_matrix(R_trunk).inv() * Rotation.from_quat(q[:, 3:7])).magnitude().max()
        )
        limit_violation = float(np.maximum(np.maximum(self._lower - joints, joints - self._upper), 0.0).max())
        velocity_ratio = float((np.abs(qd) / self._vmax).max())

        def rms(err: np.ndarray) -> float:
            return float(np.sqrt(np.mean(np.sum(err**2, axis=1))))

        validation = WalkValidation(
            samples=len(out),
            zmp_planned_inside=float(np.mean(d_planned > 0.0)),
            zmp_lipm_inside_before=float(np.mean(first.distance[1] > 0.0)),
            zmp_lipm_inside=float(np.mean(best.distance[1] > 0.0)),
            zmp_inside_before=float(np.mean(first.distance[0] > 0.0)),
            zmp_inside=float(np.mean(best.distance[0] > 0.0)),
            zmp_margin_min=float(best.distance[0].min()),
            zmp_error_rms_before=rms(first.zmp - zmp_planned),
            zmp_error_rms=rms(best.zmp - zmp_planned),
            landing_error_max=best.landing_error,
            landing_yaw_error_max=best.landing_yaw_error,
            foot_position_residual_max=foot_res,
            foot_tilt_max=tilt,
            com_residual_max=com_res,
            trunk_orientation_residual_max=trunk_res,
            joint_limit_violation_max=limit_violation,
            velocity_ratio_max=velocity_ratio,
            correction_iterations=iterations,
        )

        def pose(p: object) -> tuple[float, float, float] | None:
            if p is None:
                return None
            vals = [float(x) for x in p]  # type: ignore[attr-defined]
            return (vals[0], vals[1], vals[2])

        return WalkTrajectory(
            dt=1.0 / cfg.output_rate,
            t=t[out],
            q=joints[out],
            qd=qd[out],
            base_pos=q[out, 0:3],
            base_quat=q[out, 3:7],
            base_vel=best.v[out, 0:6],
            feet_pos=feet_pos[out],
            feet_yaw=feet_yaw[out],
            com=best.com,
            com_vel=best.com_vel,
            zmp_planned=zmp_planned,
            zmp=best.zmp,
            zmp_lipm=best.zmp_lipm,
            contact=contact[out],
            support=support[out],
            phase=phase[out],
            command=command[out],
            next_step=next_step[out],
            footsteps=fs,
            footstep_sides=sides,
            start=pose(start),
            goal=pose(goal),
            validation=validation,
        )


_GENERATORS: dict[tuple[WalkConfig, int], WalkGenerator] = {}


def generate_walk(plan: object, config: WalkConfig | None = None) -> WalkTrajectory:
    """Generate the walk of ``plan`` with a cached :class:`WalkGenerator` for ``config``.

    Args:
        plan: A ``FootstepPlan`` or a list of footsteps (see :meth:`WalkGenerator.generate`).
        config: Walk parameters (defaults if None).

    Raises:
        WalkGenerationError: See :meth:`WalkGenerator.generate`.
    """
    config = config or WalkConfig()
    key = (config, os.getpid())
    if key not in _GENERATORS:
        _GENERATORS[key] = WalkGenerator(config)
    return _GENERATORS[key].generate(plan)
