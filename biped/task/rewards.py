r"""The reward: one pure function per term (Table 2, Eq. 21, signs fixed) and the table that weighs them.

Every term is ``exp(-err / σ)`` in [0, 1] except ``alive`` (−1 at a fall) and ``zmp_margin`` (in [−1, 1]);
the step reward is

.. math::

    r_t = \sum_i w_i \, r_i(s_t, a_t),

with the weights ``w_i`` of :data:`REWARDS` (overridable per term by ``TaskConfig.reward_scales``). The
table is the only list of terms: the term names, the default scales and the ``reward/<name>`` log keys all
come from it. To add a term, write its function here and add one :class:`RewardTerm` row. A term without a
default scale (``zmp_margin``) is off unless a config gives it one.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from biped.core.numerics import ordered_sum
from biped.core.validate import POSITIVE, Bound, check_fields
from biped.task.path import current_foot_targets

if TYPE_CHECKING:
    from biped.task.state import TaskState


@dataclass(frozen=True)
class RewardKernels:
    """Widths of the exponential kernels ``exp(-err² / σ)`` of Table 2 (signs fixed, docs/task.md).

    Attributes:
        velocity_delta: ``δ`` of r_vel; σ = max(δ · |v_cmd|², velocity_sigma_min).
        velocity_sigma_min: floor of r_vel's σ [(m/s)²].
        orientation: σ of r_o on ``1 - <q, q̂>²``.
        action: σ of r_ad on the summed squared action change.
        torque: σ of r_τ on the summed squared change of torque / peak torque.
        foot_height: σ of r_per [m²] (wide on purpose: a narrow kernel pays standing still).
        footstep: σ of r_imi [m²].
        forward: σ of r_for [m²].
        zmp_margin: the ZMP margin [m] that earns the whole ``zmp_margin`` reward.
        landing: σ of r_land on a touch-down's squared distance to its target [m²].
    """

    velocity_delta: float = 1.0
    velocity_sigma_min: float = 0.01
    orientation: float = 0.02
    action: float = 1.0
    torque: float = 0.2
    foot_height: float = 0.0025
    footstep: float = 0.05
    forward: float = 0.25
    zmp_margin: float = 0.01
    landing: float = 0.0025

    BOUNDS: ClassVar[dict[str, Bound]] = dict.fromkeys(
        ("velocity_delta", "velocity_sigma_min", "orientation", "action", "torque", "foot_height", "footstep",
         "forward", "zmp_margin", "landing"), POSITIVE)

    def __post_init__(self) -> None:
        check_fields(self)



def reward_velocity_tracking(
    v_heading: np.ndarray, wz: np.ndarray, command: np.ndarray, delta: float, sigma_min: float
) -> np.ndarray:
    """r_vel = exp(-|v - v_cmd|² / max(δ |v_cmd|², σ_min)) over (vx, vy, ωz) (Table 2, sign fixed)."""
    err = ordered_sum((v_heading - command[:, :2]) ** 2, axis=1) + (wz - command[:, 2]) ** 2
    sigma = np.maximum(delta * ordered_sum(command**2, axis=1), sigma_min)
    return np.exp(-err / sigma)


def reward_orientation(quat_wxyz: np.ndarray, yaw_ref: np.ndarray, sigma: float) -> np.ndarray:
    """r_o = exp(-(1 - <q, q̂>²) / σ), q̂ upright with the reference heading (Table 2, sign fixed)."""
    half = 0.5 * yaw_ref
    dot = quat_wxyz[:, 0] * np.cos(half) + quat_wxyz[:, 3] * np.sin(half)
    return np.exp(-(1.0 - dot**2) / sigma)


def reward_action_smoothness(action: np.ndarray, last_action: np.ndarray, sigma: float) -> np.ndarray:
    """r_ad = exp(-Σ (a_{t-1} - a_t)² / σ)."""
    return np.exp(-ordered_sum((last_action - action) ** 2, axis=1) / sigma)


def reward_torque_smoothness(torque: np.ndarray, last_torque: np.ndarray, peak: np.ndarray, sigma: float) -> np.ndarray:
    """r_τ = exp(-Σ ((τ_{t-1} - τ_t) / τ_peak)² / σ)."""
    return np.exp(-ordered_sum(((last_torque - torque) / peak) ** 2, axis=1) / sigma)


def reward_alive(terminated: np.ndarray) -> np.ndarray:
    """r_alive = -1 at a termination (a fall), 0 otherwise; a time-out is not a termination."""
    return -terminated.astype(np.float64)


def reward_foot_height(height: np.ndarray, target: np.ndarray, sigma: float) -> np.ndarray:
    """r_per = exp(-Σ_feet (h_tar - h)² / σ), targets from the periodic gait function (Eq. 4-5).

    ``height``: each sole's height above the ground under it [m], not its world z.
    """
    return np.exp(-ordered_sum((target - height) ** 2, axis=1) / sigma)


def reward_footstep(p_feet_xy: np.ndarray, p_targets_xy: np.ndarray, sigma: float) -> np.ndarray:
    """r_imi = exp(-Σ_feet |p_tar - p|² / σ): each foot toward its current target foothold."""
    return np.exp(-ordered_sum((p_targets_xy - p_feet_xy) ** 2, axis=(1, 2)) / sigma)


def reward_forward_progress(p_root_xy: np.ndarray, p_target_xy: np.ndarray, sigma: float) -> np.ndarray:
    """r_for = exp(-|p_tar - p_root|² / σ): the trunk's ground projection toward the next foothold."""
    return np.exp(-ordered_sum((p_target_xy - p_root_xy) ** 2, axis=1) / sigma)


def reward_zmp_margin(margin: np.ndarray, target: float) -> np.ndarray:
    r"""r_zmp = clip(d / d*, −1, 1): the ZMP's signed distance ``d`` to its support polygon, up to the margin d*.

    Not in Table 2 (#43): a gait that keeps its ZMP on the sole's edge tips over at the first disturbance.
    Linear, so every millimetre inside pays the same up to ``target``, and a ZMP outside costs as much; 0 in
    flight (``d`` NaN), where no support polygon exists.
    """
    return np.where(np.isnan(margin), 0.0, np.clip(np.nan_to_num(margin) / target, -1.0, 1.0))


def reward_landing(touchdown: np.ndarray, p_feet_xy: np.ndarray, p_targets_xy: np.ndarray,
                   sigma: float) -> np.ndarray:
    r"""r_land = Σ_feet [touch-down] exp(−‖p_tar − p‖² / σ): paid once per step, as the foot lands.

    Not in Table 2 (#43): ``footstep`` pulls each foot toward its target all the time, this scores where it
    lands. A foot that lands early still aims at the next footstep, one that lands late at the footstep its
    clock has just passed (:func:`biped.task.path.current_foot_targets`), as the analysis's landing error does.

    .. math:: r_{land} = \sum_{f} \mathbb{1}[\text{touch-down}_f] \, e^{-\lVert p^{tar}_f - p_f \rVert^2 / \sigma}
    """
    err = ordered_sum((p_targets_xy - p_feet_xy) ** 2, axis=2)  # (N, 2)
    return ordered_sum(np.where(touchdown, np.exp(-err / sigma), 0.0), axis=1)


def reward_contact_phase(contact: np.ndarray, stance: np.ndarray) -> np.ndarray:
    """Share of feet whose contact matches the gait function (stance: contact, swing: none).

    Not in Table 2: without it standing still beats stepping (docs/task.md).
    """
    return np.mean(contact == stance, axis=1)


@dataclass(frozen=True)
class RewardInputs:
    """What the reward terms read after one step (all ``(N, ...)``), beside the new :class:`TaskState`.

    Attributes:
        state: The state after the step.
        actions: ``(N, J)`` actions of this step (clipped to [-1, 1]).
        last_action: ``(N, J)`` actions of the previous step (zeros after a reset).
        torque: ``(N, J)`` mean actuator torque over the step's substeps [N·m].
        last_torque: ``(N, J)`` the previous step's (this step's after a reset) [N·m].
        peak_torque: ``(J,)`` Table 1 peak torques [N·m].
        contact: ``(N, 2)`` bool, soles in contact (left, right).
        sole_pos: ``(N, 2, 3)`` sole centres at the end of the step [m].
        sole_height: ``(N, 2)`` their height above the ground under them [m] (``Terrain.height``).
        terminated: ``(N,)`` bool, episodes that ended in a fall.
        zmp_margin: ``(N,)`` the ZMP's signed distance to the support polygon [m], NaN in flight; None unless
            the ``zmp_margin`` term is on (``biped.task.readout.SensorReadout.zmp_margin``).
        touchdown: ``(N, 2)`` bool, soles in contact now that were not after the previous step (none in an
            episode's first step).
    """

    state: TaskState
    actions: np.ndarray
    last_action: np.ndarray
    torque: np.ndarray
    last_torque: np.ndarray
    peak_torque: np.ndarray
    contact: np.ndarray
    sole_pos: np.ndarray
    sole_height: np.ndarray
    terminated: np.ndarray
    zmp_margin: np.ndarray | None = None
    touchdown: np.ndarray | None = None


@dataclass(frozen=True)
class RewardTerm:
    """One row of the reward table: its default weight (None: off unless asked for) and how it reads its inputs."""

    scale: float | None
    compute: Callable[[RewardInputs, RewardKernels], np.ndarray]


#: The reward table: term name → default scale and inputs. Its order is the order of the sum.
REWARDS: dict[str, RewardTerm] = {
    "velocity_tracking": RewardTerm(2.0, lambda x, k: reward_velocity_tracking(
        x.state.v_heading, x.state.wz, x.state.command, k.velocity_delta, k.velocity_sigma_min)),
    "orientation": RewardTerm(1.0, lambda x, k: reward_orientation(x.state.quat_wxyz, x.state.yaw_ref, k.orientation)),
    "action_smoothness": RewardTerm(0.3, lambda x, k: reward_action_smoothness(x.actions, x.last_action, k.action)),
    "torque_smoothness": RewardTerm(0.3, lambda x, k: reward_torque_smoothness(
        x.torque, x.last_torque, x.peak_torque, k.torque)),
    "alive": RewardTerm(10.0, lambda x, k: reward_alive(x.terminated)),
    "foot_height": RewardTerm(1.0, lambda x, k: reward_foot_height(
        x.sole_height, x.state.foot_height_target, k.foot_height)),
    "footstep": RewardTerm(0.5, lambda x, k: reward_footstep(
        x.sole_pos[:, :, :2], current_foot_targets(x.state.footsteps, x.state.footstep_sides), k.footstep)),
    "forward_progress": RewardTerm(0.3, lambda x, k: reward_forward_progress(
        x.state.p_world_trunk[:, :2], x.state.footstep_path[:, 1], k.forward)),
    "contact_phase": RewardTerm(1.0, lambda x, k: reward_contact_phase(x.contact, x.state.stance)),
    "zmp_margin": RewardTerm(None, lambda x, k: reward_zmp_margin(x.zmp_margin, k.zmp_margin)),
    "landing": RewardTerm(None, lambda x, k: reward_landing(
        x.touchdown, x.sole_pos[:, :, :2], current_foot_targets(x.state.footsteps, x.state.footstep_sides), k.landing)),
}


def default_reward_scales() -> dict[str, float]:
    """``{term: default scale}`` of the terms of :data:`REWARDS` that are on by default."""
    return {name: term.scale for name, term in REWARDS.items() if term.scale is not None}


def reward_terms(inputs: RewardInputs, kernels: RewardKernels, names: tuple[str, ...]) -> dict[str, np.ndarray]:
    """The unscaled terms ``names`` (of :data:`REWARDS`), each ``(N,)``."""
    return {name: REWARDS[name].compute(inputs, kernels) for name in names}
