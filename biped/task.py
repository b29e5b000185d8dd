"""The omnidirectional walking task (§4.6, §5.1, Table 2): a batched MDP over ``BatchedSim``.

One module, one task, as in MuJoCo Playground: ``default_config()`` gives the typed config, the
observation is built by one function (which also defines its size and layout), every reward term is
a pure function returning one named array, and ``OmniWalkTask`` owns the batched state.

Per policy step (50 Hz): the action ``a ∈ [-1, 1]^10`` is an increment of the joint targets
(Eq. 19), ``q_tar,t = clip(q_tar,t-1 + action_scale · a, joint range)``; the targets are held for 10
physics steps of 2 ms by MuJoCo's position actuators (implicit PD, torque clipped to Table 1 peaks).

Commands ``(vx, vy, ωz)`` are in the heading frame (the trunk's yaw frame). From the command the
task integrates a reference pelvis path ``p_ref, ψ_ref``; the target footsteps are the sole poses
on that path at the gait function's touch-down times (§4.2), so a command and a footstep sequence
are two views of one plan. A reference dataset (``reference.dataset``) can supply initial states
and commands instead of the uniform sampler.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from scipy.spatial.transform import Rotation

from biped.constants import JOINT_NAMES, NON_FOOT_BODIES, SIDES
from biped.gait import GaitConfig, foot_height_targets, phase_features, stance_mask
from biped.modelcheck import load_scene
from biped.modelgen import HIP_LATERAL, SOLE_FORWARD, stand_trunk_height
from biped.randomization import (
    DomainRandomizationConfig,
    action_delays,
    push_velocities,
    randomized_models,
)
from biped.robot import RobotSpec, default_spec, substeps_per_policy_step
from biped.sim import BatchedSim

if TYPE_CHECKING:
    from reference.dataset import ReferenceDataset

# ----------------------------------------------------------------------------------------- config


def _default_reward_scales() -> dict[str, float]:
    return {
        "velocity_tracking": 2.0,
        "orientation": 1.0,
        "action_smoothness": 0.3,
        "torque_smoothness": 0.3,
        "alive": 10.0,
        "foot_height": 1.0,
        "footstep": 0.5,
        "forward_progress": 0.3,
        "contact_phase": 1.0,
    }


@dataclass(frozen=True)
class RewardKernels:
    """Widths of the exponential kernels ``exp(-err² / σ)`` of Table 2 (signs fixed, docs/task.md).

    Attributes:
        velocity_delta: ``δ`` of r_vel; σ = max(δ · |v_cmd|², velocity_sigma_min).
        velocity_sigma_min: floor of r_vel's σ [(m/s)²].
        orientation: σ of r_o on ``1 - <q, q̂>²``.
        action: σ of r_ad on the summed squared action change.
        torque: σ of r_τ on the summed squared change of torque / peak torque.
        foot_height: σ of r_per [m²] (wide on purpose: DESIGN's standing-trap finding).
        footstep: σ of r_imi [m²].
        forward: σ of r_for [m²].
    """

    velocity_delta: float = 1.0
    velocity_sigma_min: float = 0.01
    orientation: float = 0.02
    action: float = 1.0
    torque: float = 0.2
    foot_height: float = 0.0025
    footstep: float = 0.05
    forward: float = 0.25


@dataclass(frozen=True)
class TaskConfig:
    """Everything the task needs; ``default_config()`` returns the shipped defaults.

    Attributes:
        num_envs: robots stepped together.
        episode_steps: truncation length (600 policy steps, §5.1).
        nthread: rollout threads (None: all cores).
        action_scale: joint-target increment for ``|a| = 1`` [rad per policy step].
        command_low: lower bounds of (vx [m/s], vy [m/s], ωz [rad/s]).
        command_high: upper bounds.
        command_resample_steps: draw a new command every so many steps (0: once per episode).
        max_path_lag: the reference pelvis path is kept within this distance of the trunk [m].
        gait: periodic gait function timing and height.
        reward_scales: weight of each reward term, keyed by term name.
        kernels: kernel widths of the reward terms.
        min_trunk_height: terminate below this trunk height [m].
        max_tilt: terminate beyond this trunk tilt [rad].
        terminate_on_non_foot_contact: terminate when a non-foot body touches the floor.
        contact_force_threshold: a sole is in contact above this normal force [N].
        reset_joint_noise: uniform joint noise at a default reset [rad].
        reset_velocity_noise: uniform base/joint velocity noise at a default reset.
        include_joint_targets: add ``q_tar`` to the observation (the increments of Eq. 19 need it).
        reference_dataset: where default resets draw reference states from: a dataset folder,
            ``"auto"`` (the default folder of ``biped reference`` if a dataset is there, else none),
            ``"default"`` (that folder, generated on first use) or None (stand only).
        dataset_reset_fraction: share of default resets drawn from the dataset (the rest stand).
        solver_iterations: MuJoCo solver iterations (None: the model's).
        physics_dt: MuJoCo timestep [s]; None takes the model's 0.002 s (the paper's 500 Hz). The default
            0.004 s (250 Hz) halves the physics cost; a policy trained at 500 Hz scores the same at 250 Hz
            and back (docs/task.md). The policy period stays ``control_dt``, a whole number of timesteps.
        domain_randomization: off by default.
        seed: seed of the task's random generator.
    """

    num_envs: int = 64
    episode_steps: int = 600
    nthread: int | None = None
    action_scale: float = 0.08
    command_low: tuple[float, float, float] = (-0.5, -0.5, -0.5)
    command_high: tuple[float, float, float] = (0.5, 0.5, 0.5)
    command_resample_steps: int = 0
    max_path_lag: float = 0.5
    gait: GaitConfig = field(default_factory=GaitConfig)
    reward_scales: dict[str, float] = field(default_factory=_default_reward_scales)
    kernels: RewardKernels = field(default_factory=RewardKernels)
    min_trunk_height: float = 0.45
    max_tilt: float = 0.8
    terminate_on_non_foot_contact: bool = True
    contact_force_threshold: float = 5.0
    reset_joint_noise: float = 0.03
    reset_velocity_noise: float = 0.05
    include_joint_targets: bool = True
    reference_dataset: str | None = "auto"
    dataset_reset_fraction: float = 0.5
    solver_iterations: int | None = None
    physics_dt: float | None = 0.004
    domain_randomization: DomainRandomizationConfig = field(default_factory=DomainRandomizationConfig)
    seed: int = 0

    def __post_init__(self) -> None:
        if self.num_envs < 1:
            raise ValueError(f"TaskConfig.num_envs must be >= 1, got {self.num_envs}")
        if self.episode_steps < 1:
            raise ValueError(f"TaskConfig.episode_steps must be >= 1, got {self.episode_steps}")
        if self.action_scale <= 0:
            raise ValueError(f"TaskConfig.action_scale must be > 0 [rad], got {self.action_scale}")
        if any(lo > hi for lo, hi in zip(self.command_low, self.command_high, strict=True)):
            raise ValueError(f"TaskConfig.command_low {self.command_low} exceeds command_high {self.command_high}")
        if self.physics_dt is not None and self.physics_dt <= 0:
            raise ValueError(f"TaskConfig.physics_dt must be > 0 [s], got {self.physics_dt}")
        if not 0.0 <= self.dataset_reset_fraction <= 1.0:
            raise ValueError(f"TaskConfig.dataset_reset_fraction must be in [0, 1], got {self.dataset_reset_fraction}")
        unknown = set(self.reward_scales) - set(REWARD_TERMS)
        if unknown:
            raise ValueError(f"TaskConfig.reward_scales: unknown term(s) {sorted(unknown)}; known: {REWARD_TERMS}")


def default_config(**overrides: Any) -> TaskConfig:
    """The shipped task config, with keyword overrides (unknown keys raise a one-line error)."""
    return config_from_dict(overrides)


def config_from_dict(values: Mapping[str, Any]) -> TaskConfig:
    """Build a ``TaskConfig`` from a (possibly nested) mapping, e.g. a JSON file's content."""
    known = {f.name: f for f in dataclasses.fields(TaskConfig)}
    kwargs: dict[str, Any] = {}
    for key, value in values.items():
        if key not in known:
            raise ValueError(f"task config: unknown key '{key}' (known: {', '.join(sorted(known))})")
        nested = {"gait": GaitConfig, "kernels": RewardKernels, "domain_randomization": DomainRandomizationConfig}
        if key in nested and isinstance(value, Mapping):
            sub = {f.name for f in dataclasses.fields(nested[key])}
            bad = set(value) - sub
            if bad:
                raise ValueError(f"task config: unknown key '{key}.{sorted(bad)[0]}' (known: {', '.join(sorted(sub))})")
            value = nested[key](**value)
        elif key == "reward_scales":
            value = {**_default_reward_scales(), **value}
        elif isinstance(value, list):
            value = tuple(value)
        kwargs[key] = value
    return TaskConfig(**kwargs)


def config_to_dict(cfg: TaskConfig) -> dict[str, Any]:
    """JSON-ready dict of a config (the inverse of :func:`config_from_dict`)."""
    return dataclasses.asdict(cfg)


# ----------------------------------------------------------------------------- the per-step state


@dataclass
class TaskState:
    """Batched quantities the observation and the rewards are computed from (all ``(N, ...)``).

    Frames: ``world``; ``heading`` is the world frame turned by the trunk yaw; ``trunk`` the pelvis.
    """

    p_world_trunk: np.ndarray  # (N, 3) [m]
    R_world_trunk: np.ndarray  # (N, 3, 3)
    quat_wxyz: np.ndarray  # (N, 4)
    yaw: np.ndarray  # (N,) [rad]
    v_world_trunk: np.ndarray  # (N, 3) [m/s]
    w_trunk: np.ndarray  # (N, 3) angular velocity in the trunk frame [rad/s]
    q: np.ndarray  # (N, 10) [rad]
    qd: np.ndarray  # (N, 10) [rad/s]
    q_target: np.ndarray  # (N, 10) [rad]
    command: np.ndarray  # (N, 3) (vx, vy [m/s], ωz [rad/s]) in the heading frame
    p_world_ref: np.ndarray  # (N, 2) reference pelvis path [m]
    yaw_ref: np.ndarray  # (N,) reference heading [rad]
    gait_time: np.ndarray  # (N,) policy steps into the gait
    footsteps: np.ndarray  # (N, 3, 3) previous, next, next-but-one targets (x, y, θ) in the world
    footstep_sides: np.ndarray  # (N, 3) 0 left, 1 right
    footstep_path: np.ndarray  # (N, 3, 2) reference pelvis position at those touch-downs [m]
    v_heading: np.ndarray  # (N, 2) trunk (vx, vy) in the heading frame [m/s]
    wz: np.ndarray  # (N,) world yaw rate [rad/s]
    foot_height_target: np.ndarray  # (N, 2) periodic gait function targets (left, right) [m]
    stance: np.ndarray  # (N, 2) bool, feet the gait function puts in stance


def _wrap(angle: np.ndarray) -> np.ndarray:
    return (angle + np.pi) % (2.0 * np.pi) - np.pi


def _rotate2d(yaw: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """Rotate ``(N, 2)`` vectors by ``yaw`` ``(N,)``."""
    c, s = np.cos(yaw), np.sin(yaw)
    return np.stack([c * xy[..., 0] - s * xy[..., 1], s * xy[..., 0] + c * xy[..., 1]], axis=-1)


def path_displacement(command: np.ndarray, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pose change after ``tau`` [s] at a constant heading-frame command (exact arc).

    ``command`` is ``(N, 3)``, ``tau`` ``(N,)`` or ``(N, K)``. Returns ``(dp_heading (..., 2), dyaw (...))``:
    the displacement in the start heading frame. Uses ``sin(x)/ω = τ sinc(x/π)`` and
    ``(1 - cos x)/ω = τ (x/2) sinc²(x/2π)`` so that ω = 0 needs no special case.
    """
    extra = (None,) * (np.ndim(tau) - 1)
    vx, vy, wz = (command[(slice(None), i, *extra)] for i in range(3))
    dyaw = wz * tau
    sin_term = tau * np.sinc(dyaw / np.pi)
    cos_term = tau * 0.5 * dyaw * np.sinc(dyaw / (2.0 * np.pi)) ** 2
    return np.stack([vx * sin_term - vy * cos_term, vy * sin_term + vx * cos_term], axis=-1), dyaw


def footstep_targets(
    p_world_ref: np.ndarray, yaw_ref: np.ndarray, command: np.ndarray, gait_time: np.ndarray, gait: GaitConfig
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Target sole poses on the reference path at the last and the next two touch-downs.

    Touch-downs happen at the end of each half period; the right foot lands at the end of the first
    half, the left at the end of the second (``biped.gait``). Returns ``(targets (N, 3, 3), sides
    (N, 3))``: (x, y, θ) in the world for the previous, the next and the next-but-one footstep,
    and their sides (0 left, 1 right).
    """
    half = gait.half_steps
    in_half = np.mod(gait_time, half)
    first_half = np.mod(gait_time, gait.period_steps) < half
    next_side = np.where(first_half, 1, 0)  # the foot swinging now lands next
    taus = (half - in_half)[:, None] + half * np.array([-1.0, 0.0, 1.0])[None, :]
    sides = np.stack([1 - next_side, next_side, 1 - next_side], axis=1)
    dp, dyaw = path_displacement(command, taus * gait.dt)  # (N, 3, 2), (N, 3)
    c, s = np.cos(yaw_ref)[:, None], np.sin(yaw_ref)[:, None]
    path = np.empty(taus.shape + (2,))
    path[..., 0] = p_world_ref[:, None, 0] + c * dp[..., 0] - s * dp[..., 1]
    path[..., 1] = p_world_ref[:, None, 1] + s * dp[..., 0] + c * dp[..., 1]
    yaw = yaw_ref[:, None] + dyaw
    lateral = np.where(sides == 0, HIP_LATERAL, -HIP_LATERAL)
    cy, sy = np.cos(yaw), np.sin(yaw)
    targets = np.empty(taus.shape + (3,))
    targets[..., 0] = path[..., 0] + cy * SOLE_FORWARD - sy * lateral
    targets[..., 1] = path[..., 1] + sy * SOLE_FORWARD + cy * lateral
    targets[..., 2] = _wrap(yaw)
    return targets, sides, path


# ------------------------------------------------------------------------------------ observation


def observation_terms(s: TaskState, spec: RobotSpec, cfg: TaskConfig) -> dict[str, np.ndarray]:
    """The observation, block by block, in order (docs/task.md has the layout).

    The first ten blocks are the paper's 41-D state; ``phase`` and ``foot_height_targets`` are the
    goal ``g_t``; ``joint_targets`` is our addition (the policy outputs increments of it).
    """
    R = s.R_world_trunk
    roll = np.arctan2(R[:, 2, 1], R[:, 2, 2])
    pitch = np.arcsin(np.clip(-R[:, 2, 0], -1.0, 1.0))
    yaw_error = _wrap(s.yaw - s.yaw_ref)
    v_trunk = np.einsum("nji,nj->ni", R, s.v_world_trunk)
    to_ref = _rotate2d(-s.yaw, s.p_world_ref - s.p_world_trunk[:, :2])
    nominal_height = stand_trunk_height(spec)
    target_pos = np.concatenate([to_ref, (nominal_height - s.p_world_trunk[:, 2])[:, None]], axis=1)
    rel = s.footsteps[:, 1:, :2] - s.p_world_trunk[:, None, :2]
    c, sn = np.cos(-s.yaw)[:, None], np.sin(-s.yaw)[:, None]
    steps_xy = np.stack([c * rel[..., 0] - sn * rel[..., 1], sn * rel[..., 0] + c * rel[..., 1]], axis=-1)
    steps_theta = _wrap(s.footsteps[:, 1:, 2] - s.yaw[:, None])
    footsteps = np.concatenate([steps_xy, steps_theta[..., None]], axis=-1).reshape(len(roll), 6)
    nominal = spec.nominal_q()
    terms = {
        "trunk_rpy": np.stack([roll, pitch, yaw_error], axis=1),
        "trunk_lin_vel": v_trunk,
        "trunk_ang_vel": s.w_trunk,
        "trunk_target_pos": target_pos,
        "joint_pos": s.q - nominal,
        "joint_vel": s.qd,
        "command": s.command,
        "footsteps": footsteps,
        "phase": phase_features(s.gait_time, cfg.gait),
        "foot_height_targets": s.foot_height_target,
    }
    if cfg.include_joint_targets:
        terms["joint_targets"] = s.q_target - nominal
    return terms


def observation_layout(terms: Mapping[str, np.ndarray]) -> dict[str, slice]:
    """Slices of each block in the flat observation, derived from the blocks themselves."""
    layout, start = {}, 0
    for name, block in terms.items():
        layout[name] = slice(start, start + block.shape[-1])
        start += block.shape[-1]
    return layout


# ------------------------------------------------------------------------------------ reward terms


def reward_velocity_tracking(
    v_heading: np.ndarray, wz: np.ndarray, command: np.ndarray, delta: float, sigma_min: float
) -> np.ndarray:
    """r_vel = exp(-|v - v_cmd|² / max(δ |v_cmd|², σ_min)) over (vx, vy, ωz) (Table 2, sign fixed)."""
    err = np.sum((v_heading - command[:, :2]) ** 2, axis=1) + (wz - command[:, 2]) ** 2
    sigma = np.maximum(delta * np.sum(command**2, axis=1), sigma_min)
    return np.exp(-err / sigma)


def reward_orientation(quat_wxyz: np.ndarray, yaw_ref: np.ndarray, sigma: float) -> np.ndarray:
    """r_o = exp(-(1 - <q, q̂>²) / σ), q̂ upright with the reference heading (Table 2, sign fixed)."""
    half = 0.5 * yaw_ref
    dot = quat_wxyz[:, 0] * np.cos(half) + quat_wxyz[:, 3] * np.sin(half)
    return np.exp(-(1.0 - dot**2) / sigma)


def reward_action_smoothness(action: np.ndarray, last_action: np.ndarray, sigma: float) -> np.ndarray:
    """r_ad = exp(-Σ (a_{t-1} - a_t)² / σ)."""
    return np.exp(-np.sum((last_action - action) ** 2, axis=1) / sigma)


def reward_torque_smoothness(torque: np.ndarray, last_torque: np.ndarray, peak: np.ndarray, sigma: float) -> np.ndarray:
    """r_τ = exp(-Σ ((τ_{t-1} - τ_t) / τ_peak)² / σ)."""
    return np.exp(-np.sum(((last_torque - torque) / peak) ** 2, axis=1) / sigma)


def reward_alive(terminated: np.ndarray) -> np.ndarray:
    """r_alive = -1 at a termination (a fall), 0 otherwise; a time-out is not a termination."""
    return -terminated.astype(np.float64)


def reward_foot_height(height: np.ndarray, target: np.ndarray, sigma: float) -> np.ndarray:
    """r_per = exp(-Σ_feet (h_tar - h)² / σ), targets from the periodic gait function (Eq. 4-5)."""
    return np.exp(-np.sum((target - height) ** 2, axis=1) / sigma)


def reward_footstep(p_feet_xy: np.ndarray, p_targets_xy: np.ndarray, sigma: float) -> np.ndarray:
    """r_imi = exp(-Σ_feet |p_tar - p|² / σ): each foot toward its current target foothold."""
    return np.exp(-np.sum((p_targets_xy - p_feet_xy) ** 2, axis=(1, 2)) / sigma)


def reward_forward_progress(p_root_xy: np.ndarray, p_target_xy: np.ndarray, sigma: float) -> np.ndarray:
    """r_for = exp(-|p_tar - p_root|² / σ): the trunk's ground projection toward the next foothold."""
    return np.exp(-np.sum((p_target_xy - p_root_xy) ** 2, axis=1) / sigma)


def reward_contact_phase(contact: np.ndarray, stance: np.ndarray) -> np.ndarray:
    """Share of feet whose contact matches the gait function (stance: contact, swing: none).

    Not in Table 2: DESIGN's prototype needed it to make stepping beat standing still.
    """
    return np.mean(contact == stance, axis=1)


REWARD_TERMS = (
    "velocity_tracking",
    "orientation",
    "action_smoothness",
    "torque_smoothness",
    "alive",
    "foot_height",
    "footstep",
    "forward_progress",
    "contact_phase",
)


# ---------------------------------------------------------------------------------- initial states


@dataclass
class InitialStates:
    """Initial states chosen by the caller for :meth:`OmniWalkTask.reset` (the initial-state agent's hook).

    Attributes:
        qpos: ``(n, 17)`` MuJoCo positions (wxyz quaternion).
        qvel: ``(n, 16)`` MuJoCo velocities (world linear, trunk angular).
        command: ``(n, 3)`` heading-frame command.
        gait_time: ``(n,)`` policy steps into the gait cycle at the start.
        q_target: ``(n, 10)`` initial joint targets (default: the joint positions).
        lift_to_floor: shift the base so that the lowest sole touches the floor.
    """

    qpos: np.ndarray
    qvel: np.ndarray
    command: np.ndarray
    gait_time: np.ndarray
    q_target: np.ndarray | None = None
    lift_to_floor: bool = True


# ------------------------------------------------------------------------------------------ the task


def resolve_dataset(source: str | None) -> ReferenceDataset | None:
    """The reference dataset a ``TaskConfig.reference_dataset`` names (see there); None for none."""
    if source is None:
        return None
    from reference.dataset import JSON_NAME, default_dataset_dir, load_dataset, load_or_generate

    if source == "auto":
        folder = default_dataset_dir()
        return load_dataset(folder) if (folder / JSON_NAME).is_file() else None
    if source == "default":
        return load_or_generate()
    return load_dataset(source)



class OmniWalkTask:
    """``num_envs`` robots walking to commanded velocities and footsteps; batched numpy in, numpy out."""

    def __init__(self, cfg: TaskConfig | None = None, spec: RobotSpec | None = None,
                 dataset: ReferenceDataset | None = None) -> None:
        self.cfg = cfg = cfg or default_config()
        self.spec = spec = spec or default_spec()
        self.rng = np.random.default_rng(cfg.seed)
        self.dataset = dataset if dataset is not None else resolve_dataset(cfg.reference_dataset)
        # The task reads no accelerations; an accelerometer alone makes MuJoCo run its post-constraint
        # RNE at every substep (7.5 % of a physics step here).
        base = load_scene(spec, drop_sensors=("imu_acc",))
        if cfg.solver_iterations is not None:
            base.opt.iterations = cfg.solver_iterations
        if cfg.physics_dt is not None:
            base.opt.timestep = cfg.physics_dt
        try:
            substeps = substeps_per_policy_step(spec.control_dt, base.opt.timestep)
        except ValueError as err:
            raise ValueError(f"TaskConfig.{err}") from None
        models = randomized_models(base, cfg.num_envs, self.rng, cfg.domain_randomization)
        self.sim = BatchedSim(models, cfg.num_envs, substeps, cfg.nthread)
        self.model = base
        self.num_envs = n = cfg.num_envs
        self.action_dim = spec.num_joints
        self.reward_terms = tuple(t for t in REWARD_TERMS if t in cfg.reward_scales)
        self._sensor = {
            base.sensor(i).name: slice(base.sensor_adr[i], base.sensor_adr[i] + base.sensor_dim[i])
            for i in range(base.nsensor)
        }
        columns = np.arange(base.nsensordata)
        self._torque_cols = np.concatenate([columns[self._sensor[f"{j}_torque"]] for j in JOINT_NAMES])
        self._contact_cols = np.concatenate([columns[self._sensor[f"{b}_floor_contact"]] for b in NON_FOOT_BODIES])
        self._lower, self._upper = spec.array("lower"), spec.array("upper")
        self._peak = spec.array("peak_torque")
        self._delay = action_delays(n, self.rng, cfg.domain_randomization)
        # batched task state
        self.q_target = np.tile(spec.nominal_q(), (n, 1))
        self._target_history = np.repeat(self.q_target[:, None], cfg.domain_randomization.max_action_delay_steps + 1, 1)
        self.last_action = np.zeros((n, self.action_dim))
        self.last_torque = np.zeros((n, self.action_dim))
        self._torque_valid = np.zeros(n, dtype=bool)
        self.command = np.zeros((n, 3))
        self.p_world_ref = np.zeros((n, 2))
        self.yaw_ref = np.zeros(n)
        self.gait_time = np.zeros(n)
        self.episode_step = np.zeros(n, dtype=np.int64)
        self.episode_return = np.zeros(n)
        self._state: TaskState | None = None
        self._obs = np.zeros((n, 0), dtype=np.float32)
        #: chooses what resets start from: ``env_ids -> InitialStates`` (the initial-state agent's hook)
        self.initial_state_fn: Callable[[np.ndarray], InitialStates] = lambda ids: self.default_initial_states(len(ids))
        #: accumulated wall time [s] of each part of :meth:`step` (read by ``biped bench env``)
        self.timings = {"physics": 0.0, "task": 0.0, "reset": 0.0}
        obs = self.reset()
        self.obs_layout = observation_layout(observation_terms(self.state, spec, cfg))
        self.obs_dim = obs.shape[1]

    # -- state ----------------------------------------------------------------------------------------
    @property
    def state(self) -> TaskState:
        """The current ``TaskState`` (computed from the simulator after each step or reset)."""
        assert self._state is not None
        return self._state

    def _compute_state(self, ids: np.ndarray | None = None) -> TaskState:
        """State of all robots, or of ``ids`` only."""
        sel = slice(None) if ids is None else ids
        qpos, qvel = self.sim.qpos[sel], self.sim.qvel[sel]
        quat = qpos[:, 3:7]
        R = Rotation.from_quat(quat, scalar_first=True).as_matrix()
        gait_time = self.gait_time[sel]
        footsteps, sides, path = footstep_targets(
            self.p_world_ref[sel], self.yaw_ref[sel], self.command[sel], gait_time, self.cfg.gait
        )
        yaw = np.arctan2(R[:, 1, 0], R[:, 0, 0])
        return TaskState(
            p_world_trunk=qpos[:, 0:3].copy(),
            R_world_trunk=R,
            quat_wxyz=quat.copy(),
            yaw=yaw,
            v_world_trunk=qvel[:, 0:3].copy(),
            w_trunk=qvel[:, 3:6].copy(),
            q=qpos[:, 7:].copy(),
            qd=qvel[:, 6:].copy(),
            q_target=self.q_target[sel].copy(),
            command=self.command[sel].copy(),
            p_world_ref=self.p_world_ref[sel].copy(),
            yaw_ref=self.yaw_ref[sel].copy(),
            gait_time=gait_time.copy(),
            footsteps=footsteps,
            footstep_sides=sides,
            footstep_path=path,
            v_heading=_rotate2d(-yaw, qvel[:, 0:2]),
            wz=np.einsum("nj,nj->n", R[:, 2, :], qvel[:, 3:6]),  # world z of the trunk-frame ω
            foot_height_target=foot_height_targets(gait_time, self.cfg.gait),
            stance=stance_mask(gait_time, self.cfg.gait),
        )

    def _observe(self, state: TaskState) -> np.ndarray:
        return np.concatenate(list(observation_terms(state, self.spec, self.cfg).values()), axis=1).astype(np.float32)

    def observation(self) -> np.ndarray:
        """``(N, obs_dim)`` float32 observation of the current state."""
        return self._observe(self.state)

    # -- commands and initial states ------------------------------------------------------------------
    def sample_commands(self, n: int) -> np.ndarray:
        """``(n, 3)`` commands uniform in ``[command_low, command_high]``."""
        return self.rng.uniform(self.cfg.command_low, self.cfg.command_high, size=(n, 3))

    def level_commands(self, levels: np.ndarray, num_levels: int) -> np.ndarray:
        """Commands for curriculum levels (§4.5): level ``l`` of ``L`` turns at |ωz| in [l, l+1)·ωmax/L.

        Difficulty is the turning-rate magnitude; vx, vy stay uniform in their ranges and the turn's sign
        is random. Level 0 walks (nearly) straight; level L−1 turns at up to the command range's limit.
        """
        levels = np.asarray(levels)
        if np.any((levels < 0) | (levels >= num_levels)):
            raise ValueError(f"level_commands: levels must be in [0, {num_levels - 1}], got {levels}")
        commands = self.sample_commands(len(levels))
        wz_max = max(abs(self.cfg.command_low[2]), abs(self.cfg.command_high[2]))
        magnitude = (levels + self.rng.uniform(size=len(levels))) * wz_max / num_levels
        sign = np.where(self.rng.uniform(size=len(levels)) < 0.5, -1.0, 1.0)
        commands[:, 2] = np.clip(sign * magnitude, self.cfg.command_low[2], self.cfg.command_high[2])
        return commands

    def set_commands(self, env_ids: np.ndarray, commands: np.ndarray) -> None:
        """Replace the commands of ``env_ids`` (the reference path continues from where it is)."""
        self.command[env_ids] = commands

    def default_initial_states(self, n: int) -> InitialStates:
        """Default resets: a ``dataset_reset_fraction`` share from the reference dataset, the rest standing."""
        init = self.stand_initial_states(n)
        if self.dataset is None or self.cfg.dataset_reset_fraction == 0.0:
            return init
        from_data = np.flatnonzero(self.rng.uniform(size=n) < self.cfg.dataset_reset_fraction)
        if len(from_data):
            traj, time_idx = self.dataset.sample(self.rng, len(from_data))
            ref = self.dataset_initial_states(traj, time_idx)
            for name in ("qpos", "qvel", "command", "gait_time"):
                getattr(init, name)[from_data] = getattr(ref, name)
        return init

    def dataset_initial_states(self, traj_idx: np.ndarray, time_idx: np.ndarray) -> InitialStates:
        """Reference states, their equivalent commands and gait phases (``reference.dataset``)."""
        if self.dataset is None:
            raise ValueError("dataset_initial_states: this task has no reference dataset")
        qpos, qvel = self.dataset.state(traj_idx, time_idx)
        return InitialStates(qpos=qpos, qvel=qvel, command=self.dataset.command(traj_idx, time_idx),
                             gait_time=self.dataset.phase(traj_idx, time_idx))

    def stand_initial_states(self, n: int) -> InitialStates:
        """Stand keyframe with small joint and velocity noise, double support, sampled commands."""
        qpos = np.zeros((n, self.sim.nq))
        qpos[:, 2] = stand_trunk_height(self.spec)
        qpos[:, 3] = 1.0
        noise = self.cfg.reset_joint_noise
        qpos[:, 7:] = self.spec.nominal_q() + self.rng.uniform(-noise, noise, size=(n, self.action_dim))
        qvel = self.rng.uniform(-1.0, 1.0, size=(n, self.sim.nv)) * self.cfg.reset_velocity_noise
        return InitialStates(qpos=qpos, qvel=qvel, command=self.sample_commands(n), gait_time=np.zeros(n))

    def reset(self, env_ids: np.ndarray | None = None, initial_states: InitialStates | None = None) -> np.ndarray:
        """Reset ``env_ids`` (all if None) to ``initial_states`` (default: :meth:`default_initial_states`).

        Returns the full ``(N, obs_dim)`` observation.
        """
        ids = np.arange(self.num_envs) if env_ids is None else np.asarray(env_ids, dtype=np.int64)
        if len(ids):
            init = initial_states or self.initial_state_fn(ids)
            self._apply_reset(ids, init)
        if self._state is None or len(ids) == self.num_envs:
            self._state = self._compute_state()
            self._obs = self._observe(self._state)
        elif len(ids):
            sub = self._compute_state(ids)
            for f in dataclasses.fields(sub):
                getattr(self._state, f.name)[ids] = getattr(sub, f.name)
            self._obs[ids] = self._observe(sub)
        return self._obs.copy()

    def _apply_reset(self, ids: np.ndarray, init: InitialStates) -> None:
        n = len(ids)
        for name, arr, width in (("qpos", init.qpos, self.sim.nq), ("qvel", init.qvel, self.sim.nv),
                                 ("command", init.command, 3)):
            if np.shape(arr) != (n, width):
                raise ValueError(f"reset: initial_states.{name} must have shape {(n, width)}, got {np.shape(arr)}")
            if not np.all(np.isfinite(arr)):
                raise ValueError(f"reset: initial_states.{name} is not finite")
        qpos = np.array(init.qpos, dtype=np.float64)
        if init.lift_to_floor:
            # Joint noise can put a sole inside the floor: lift the base by the lowest sole.
            sensors = self.sim.sensors_at(qpos, np.zeros((n, self.sim.nv)))
            sole_z = np.stack([sensors[:, self._sensor[f"{side}_foot_pos"]][:, 2] for side in SIDES], axis=1)
            qpos[:, 2] -= sole_z.min(axis=1)
        self.sim.set_qpos_qvel(ids, qpos, init.qvel)
        q_target = qpos[:, 7:] if init.q_target is None else init.q_target
        self.q_target[ids] = np.clip(q_target, self._lower, self._upper)
        self._target_history[ids] = self.q_target[ids][:, None]
        self.last_action[ids] = 0.0
        self._torque_valid[ids] = False
        self.command[ids] = init.command
        R = Rotation.from_quat(qpos[:, 3:7], scalar_first=True).as_matrix()
        self.yaw_ref[ids] = np.arctan2(R[:, 1, 0], R[:, 0, 0])
        self.p_world_ref[ids] = qpos[:, :2]
        self.gait_time[ids] = init.gait_time
        self.episode_step[ids] = 0
        self.episode_return[ids] = 0.0

    # -- stepping -------------------------------------------------------------------------------------
    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """Apply ``(N, 10)`` actions in [-1, 1]; returns ``obs, reward, terminated, truncated, info``.

        Ended robots are reset in the same call; ``info["final_obs"]`` holds their last observation
        (and the current one for the others), ``info["time_outs"]`` the truncations for bootstrapping,
        ``info["reward_terms"]`` each unscaled term, ``info["diverged"]`` the robots whose physics diverged.
        """
        actions = np.asarray(actions, dtype=np.float64)
        if actions.shape != (self.num_envs, self.action_dim):
            raise ValueError(f"step: actions must have shape {(self.num_envs, self.action_dim)}, got {actions.shape}")
        bad = ~np.isfinite(actions).all(axis=1)
        if bad.any():
            raise ValueError(f"step: non-finite action for env index {int(np.flatnonzero(bad)[0])}")
        cfg = self.cfg
        t0 = time.perf_counter()
        actions = np.clip(actions, -1.0, 1.0)
        self.q_target = np.clip(self.q_target + cfg.action_scale * actions, self._lower, self._upper)
        ctrl = self._delayed_targets()
        t1 = time.perf_counter()
        result = self.sim.step(ctrl)
        t2 = time.perf_counter()
        self._apply_pushes()
        # advance the reference path (midpoint heading) and the gait clock
        dt = self.spec.control_dt
        dp, dyaw = path_displacement(self.command, np.full(self.num_envs, dt))
        self.p_world_ref += _rotate2d(self.yaw_ref, dp)
        self.yaw_ref = _wrap(self.yaw_ref + dyaw)
        self.gait_time += 1.0
        self.episode_step += 1
        self._limit_path_lag()
        state = self._state = self._compute_state()
        sensors = result.sensordata
        torque = sensors[:, :, self._torque_cols].mean(axis=1)
        contact = np.stack(
            [sensors[:, :, self._sensor[f"{side}_foot_force"]][..., 0].mean(axis=1) for side in SIDES], axis=1
        ) > cfg.contact_force_threshold
        sole_pos = np.stack([sensors[:, -1, self._sensor[f"{side}_foot_pos"]] for side in SIDES], axis=1)
        non_foot = (sensors[:, :, self._contact_cols] > 0).any(axis=(1, 2))
        tilt_cos = state.R_world_trunk[:, 2, 2]
        terminated = (
            (state.p_world_trunk[:, 2] < cfg.min_trunk_height)
            | (tilt_cos < np.cos(cfg.max_tilt))
            | (cfg.terminate_on_non_foot_contact & non_foot)
            | result.diverged
        )
        truncated = (self.episode_step >= cfg.episode_steps) & ~terminated
        terms = self._reward_terms(state, actions, torque, contact, sole_pos, terminated)
        if result.diverged.any():  # a diverged robot's physics is garbage: it earns only the fall penalty
            for name in terms:
                terms[name] = np.where(result.diverged, -1.0 if name == "alive" else 0.0, terms[name])
        reward = sum(cfg.reward_scales[name] * terms[name] for name in self.reward_terms)
        self.last_action = actions
        self.last_torque = torque
        self._torque_valid[:] = True
        self.episode_return += reward
        obs = self._obs = self._observe(state)
        obs[result.diverged] = 0.0
        done = terminated | truncated
        info: dict[str, Any] = {
            "reward_terms": terms,
            "time_outs": truncated.copy(),
            "diverged": result.diverged.copy(),
            "final_obs": obs,
            "episode_return": np.where(done, self.episode_return, np.nan),
            "episode_length": np.where(done, self.episode_step, 0),
            "contact": contact,
            "sole_pos": sole_pos,
            "tracking_abs_err": self._tracking_abs_err(state),
        }
        t3 = time.perf_counter()
        if done.any():
            ids = np.flatnonzero(done)
            final_obs = obs.copy()
            obs = self.reset(ids)
            info["final_obs"] = final_obs
        if cfg.command_resample_steps:
            due = (self.episode_step > 0) & (self.episode_step % cfg.command_resample_steps == 0)
            if due.any():
                ids = np.flatnonzero(due)
                self.set_commands(ids, self.sample_commands(len(ids)))
        t4 = time.perf_counter()
        self.timings["physics"] += t2 - t1
        self.timings["task"] += (t1 - t0) + (t3 - t2)
        self.timings["reset"] += t4 - t3
        return obs, reward.astype(np.float32), terminated, truncated, info

    def _reward_terms(
        self,
        s: TaskState,
        actions: np.ndarray,
        torque: np.ndarray,
        contact: np.ndarray,
        sole_pos: np.ndarray,
        terminated: np.ndarray,
    ) -> dict[str, np.ndarray]:
        k = self.cfg.kernels
        v_heading, wz_world = s.v_heading, s.wz
        # each foot's current target: the next touch-down for the swinging foot, the last for the other
        left_slot = np.where(s.footstep_sides[:, 1] == 0, 1, 0)
        rows = np.arange(self.num_envs)
        per_foot = np.stack([s.footsteps[rows, left_slot, :2], s.footsteps[rows, 1 - left_slot, :2]], axis=1)
        last_torque = np.where(self._torque_valid[:, None], self.last_torque, torque)
        terms = {
            "velocity_tracking": reward_velocity_tracking(v_heading, wz_world, s.command, k.velocity_delta,
                                                          k.velocity_sigma_min),
            "orientation": reward_orientation(s.quat_wxyz, s.yaw_ref, k.orientation),
            "action_smoothness": reward_action_smoothness(actions, self.last_action, k.action),
            "torque_smoothness": reward_torque_smoothness(torque, last_torque, self._peak, k.torque),
            "alive": reward_alive(terminated),
            "foot_height": reward_foot_height(sole_pos[:, :, 2], s.foot_height_target,
                                              k.foot_height),
            "footstep": reward_footstep(sole_pos[:, :, :2], per_foot, k.footstep),
            "forward_progress": reward_forward_progress(s.p_world_trunk[:, :2], s.footstep_path[:, 1], k.forward),
            "contact_phase": reward_contact_phase(contact, s.stance),
        }
        return {name: terms[name] for name in self.reward_terms}

    def _tracking_abs_err(self, s: TaskState) -> np.ndarray:
        """``(N, 3)`` |vx − vx_cmd|, |vy − vy_cmd| [m/s], |ωz − ωz_cmd| [rad/s]."""
        return np.abs(np.concatenate([s.v_heading, s.wz[:, None]], axis=1) - s.command)

    def _limit_path_lag(self) -> None:
        """Keep the reference path within ``max_path_lag`` of the trunk, so a slow robot is not left behind."""
        p_trunk = self.sim.qpos[:, :2]
        lag = self.p_world_ref - p_trunk
        dist = np.linalg.norm(lag, axis=1)
        over = dist > self.cfg.max_path_lag
        if over.any():
            self.p_world_ref[over] = p_trunk[over] + lag[over] * (self.cfg.max_path_lag / dist[over])[:, None]

    def _delayed_targets(self) -> np.ndarray:
        if self._target_history.shape[1] == 1:
            return self.q_target
        self._target_history = np.roll(self._target_history, 1, axis=1)
        self._target_history[:, 0] = self.q_target
        return self._target_history[np.arange(self.num_envs), self._delay]

    def _apply_pushes(self) -> None:
        dr = self.cfg.domain_randomization
        if not dr.enabled or dr.push_interval_steps == 0:
            return
        due = (self.episode_step + 1) % dr.push_interval_steps == 0
        if due.any():
            self.sim.qvel[due, 0:2] += push_velocities(int(due.sum()), self.rng, dr)

    _STATE_ARRAYS = ("q_target", "_target_history", "last_action", "last_torque", "_torque_valid", "command",
                     "p_world_ref", "yaw_ref", "gait_time", "episode_step", "episode_return", "_delay")

    def state_dict(self) -> dict[str, Any]:
        """Everything needed to continue bit-identically: physics states, task arrays, generator."""
        return {
            "sim_state": self.sim.get_state(),
            "rng": self.rng.bit_generator.state,
            **{name: getattr(self, name).copy() for name in self._STATE_ARRAYS},
        }

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        """Restore :meth:`state_dict` (shapes must match this task's)."""
        for name in ("sim_state", "rng", *self._STATE_ARRAYS):
            if name not in state:
                raise KeyError(name)
        if np.shape(state["sim_state"]) != self.sim.state.shape:
            raise ValueError(f"size mismatch for sim_state: {np.shape(state['sim_state'])} vs {self.sim.state.shape}")
        self.sim.state[:] = state["sim_state"]
        self.rng.bit_generator.state = state["rng"]
        for name in self._STATE_ARRAYS:
            current = getattr(self, name)
            if np.shape(state[name]) != current.shape:
                raise ValueError(f"size mismatch for {name}: {np.shape(state[name])} vs {current.shape}")
            setattr(self, name, np.array(state[name], dtype=current.dtype))
        self._state = self._compute_state()
        self._obs = self._observe(self._state)

    def close(self) -> None:
        """Release the simulator threads."""
        self.sim.close()

    def memory_per_env_bytes(self) -> int:
        """Approximate bytes per robot: simulator buffers plus the task's arrays."""
        task_arrays = sum(
            a.nbytes for a in (self.q_target, self._target_history, self.last_action, self.last_torque, self.command,
                               self.p_world_ref, self.yaw_ref, self.gait_time, self.episode_step)
        )
        models = self.sim.models
        model_bytes = 0 if models[0] is models[-1] else models[0].nbuffer  # per-env models under DR
        return (self.sim.memory_bytes() + task_arrays) // self.num_envs + model_bytes


__all__ = [
    "REWARD_TERMS",
    "InitialStates",
    "OmniWalkTask",
    "RewardKernels",
    "TaskConfig",
    "TaskState",
    "config_from_dict",
    "config_to_dict",
    "default_config",
    "footstep_targets",
    "observation_layout",
    "observation_terms",
    "path_displacement",
    "reward_action_smoothness",
    "reward_alive",
    "reward_contact_phase",
    "reward_foot_height",
    "reward_footstep",
    "reward_forward_progress",
    "reward_orientation",
    "reward_torque_smoothness",
    "reward_velocity_tracking",
]
