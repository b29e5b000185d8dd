"""A rollout as data: :class:`Trace` (one robot, per-sample MuJoCo states and what it was asked to do).

Traces come from three sources: a policy in the batched task (``biped.eval.rollout``), a reference walk
replayed kinematically (:func:`reference_trace`, here) and a reference walk tracked open loop by the PD
actuators (``biped.eval.replay``). ``biped.eval.analysis`` derives everything else from a trace.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from biped.core.gait import GaitConfig
from biped.core.robots import Robot


@dataclass
class Trace:
    """Per-sample record of one robot's rollout (``T`` samples, one per policy step).

    A rollout of several rounds (resets after falls and time-outs) is split into segments; sample 0 of a
    segment is the reset state. Accelerations and touch-downs never cross a segment boundary.

    Attributes:
        name: Label for reports (``"policy env 0"``, ``"walk 3"``).
        kind: ``"policy"``, ``"kinematic"`` (reference replayed kinematically) or ``"pd_tracking"``.
        dt: Sample period [s].
        qpos: ``(T, 7 + J)`` MuJoCo positions (quaternion wxyz).
        qvel: ``(T, 6 + J)`` MuJoCo velocities (world linear, trunk angular).
        command: ``(T, 3)`` command active during the step that ended at the sample (vx, vy [m/s], ωz [rad/s]).
        gait_time: ``(T,)`` gait clock [policy steps] (the periodic foot-height reference's argument).
        contact: ``(T, 2)`` bool, left/right sole in contact (normal force above the threshold, or planned).
        segment: ``(T,)`` int, round index (a new one starts at each reset).
        falls: Number of falls (terminations, not time-outs).
        gait: Gait function parameters.
        p_world_cop: ``(T, 2)`` contact-force ZMP (centre of pressure) [m], NaN without contact; None if
            the source has no contact forces (kinematic replay).
        foot_force: ``(T, 2)`` vertical ground force on each foot [N] (``biped.task.readout.sole_loads``), or None.
        sole_ground_z: ``(T, 2)`` ground height under each sole centre [m] (``Terrain.height``), or None: flat
            ground at 0. Every height of the analysis is taken above it.
        qacc: ``(T, 6 + J)`` MuJoCo's accelerations at the samples (``mj_forward``), or None: a check of the
            finite differences (the centroidal ZMP with exact accelerations must equal the CoP).
        targets: ``(T, 3, 3)`` the task's previous/next/next-but-one target footsteps (x, y, θ), or None.
        target_sides: ``(T, 3)`` their sides (0 left, 1 right), or None.
        zmp_planned: ``(T, 2)`` placo's LIPM-planned ZMP [m] (reference walks), or None.
        zmp_reference: ``(T, 2)`` the walk's stored full-body ZMP [m] (differences of its stored q), or None.
        footsteps: ``(K, 3)`` planned footsteps (x, y, θ) the landings are compared with, or None.
        footstep_sides: ``(K,)`` their sides, or None.
        has_switches: The commands switch on purpose (sway at switches applies).
        fall_times: Time of each fall since the start of the rollout [s].
        pushes: Pushes the robot received (``biped.task.pushes``).
        push_force: ``(T, 3)`` world-frame force of the push that acted during the step that ended at the
            sample [N] (zeros: none), or None: not recorded.
        torque: ``(T, J)`` actuator torque averaged over the step that ended at the sample [N·m], or None.
        q_target: ``(T, J)`` the PD targets after the sample's step [rad], or None.
        q_held: ``(T, H)`` the held joints' angles [rad] (:mod:`biped.core.held_joints`; ``qpos`` and ``qvel``
            are the legs' alone), or None: none held. The kinematic quantities treat them as at their stand.
        robot: The robot it is of (``biped.core.robots``).
    """

    name: str
    kind: str
    dt: float
    qpos: np.ndarray
    qvel: np.ndarray
    command: np.ndarray
    gait_time: np.ndarray
    contact: np.ndarray
    segment: np.ndarray
    falls: int = 0
    gait: GaitConfig = field(default_factory=GaitConfig)
    p_world_cop: np.ndarray | None = None
    foot_force: np.ndarray | None = None
    sole_ground_z: np.ndarray | None = None
    qacc: np.ndarray | None = None
    targets: np.ndarray | None = None
    target_sides: np.ndarray | None = None
    zmp_planned: np.ndarray | None = None
    zmp_reference: np.ndarray | None = None
    footsteps: np.ndarray | None = None
    footstep_sides: np.ndarray | None = None
    has_switches: bool = False
    fall_times: list[float] = field(default_factory=list)
    pushes: int = 0
    push_force: np.ndarray | None = None
    torque: np.ndarray | None = None
    q_target: np.ndarray | None = None
    q_held: np.ndarray | None = None
    robot: Robot = field(kw_only=True)

    def __len__(self) -> int:
        return len(self.qpos)

    @property
    def ground_z(self) -> np.ndarray:
        """``(T, 2)`` ground height under each sole [m] (zeros on flat ground)."""
        return np.zeros((len(self.qpos), 2)) if self.sole_ground_z is None else self.sole_ground_z

    def physics_qpos(self) -> np.ndarray:
        """``(T, nq)`` positions of the physics model: ``qpos`` then the held joints' angles (what renders it)."""
        return self.qpos if self.q_held is None else np.concatenate([self.qpos, self.q_held], axis=1)

    @property
    def t(self) -> np.ndarray:
        """``(T,)`` time since the start of the rollout [s]."""
        return np.arange(len(self.qpos)) * self.dt


def reference_arrays(reference: object) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """MuJoCo ``qpos (T, 17)``, ``qvel (T, 16)``, joint targets ``(T, J)`` and the period [s] of a reference.

    Args:
        reference: A ``reference.walk.WalkTrajectory``, or ``(ReferenceDataset, traj_idx)``.
    """
    if isinstance(reference, tuple):
        dataset, traj_idx = reference
        n = int(dataset.lengths[int(traj_idx)])
        idx = np.arange(n)
        qpos, qvel = dataset.state(np.full(n, int(traj_idx)), idx)
        return qpos, qvel, qpos[:, 7:].copy(), float(dataset.dt)
    qpos = np.asarray(reference.qpos())  # type: ignore[attr-defined]
    qvel = np.asarray(reference.qvel())  # type: ignore[attr-defined]
    return qpos, qvel, qpos[:, 7:].copy(), float(reference.dt)  # type: ignore[attr-defined]


def reference_fields(reference: object) -> tuple[Callable[[str], np.ndarray], str]:
    """A getter of a reference's per-sample fields (``"command"``, ``"phase"``, ``"zmp"``, ...) and its default name.

    Args:
        reference: A ``WalkTrajectory`` (attributes), ``(ReferenceDataset, traj_idx)`` or a dataset
            trajectory (``ReferenceDataset.trajectory``: a dict of arrays).
    """
    if isinstance(reference, tuple):
        dataset, idx = reference
        source: dict[str, np.ndarray] = dataset.trajectory(int(idx))
        return (lambda name: np.asarray(source[name])), f"walk {int(idx)}"
    if isinstance(reference, dict):
        return (lambda name: np.asarray(reference[name])), "walk"
    return (lambda name: np.asarray(getattr(reference, name))), "walk"


def reference_robot(reference: object, robot: Robot | None = None) -> Robot:
    """The robot of a reference: a dataset's or a walk's own, else ``robot``.

    Raises:
        ValueError: A reference that records no robot, given none (one line).
    """
    if isinstance(reference, tuple):
        return reference[0].robot
    recorded = getattr(reference, "robot", None)
    if isinstance(recorded, Robot):
        return recorded
    if robot is None:
        raise ValueError("a reference that records no robot needs the robot it was generated for (robot=...)")
    return robot


def reference_gait(reference: object) -> GaitConfig:
    """The gait a reference was generated with: a dataset's recorded walk config's, else the defaults."""
    if isinstance(reference, tuple):
        gait = reference[0].meta.get("parameters", {}).get("walk", {}).get("gait")
        if isinstance(gait, dict):
            return GaitConfig(**gait)
    return GaitConfig()


def reference_trace(reference: object, name: str | None = None, gait: GaitConfig | None = None,
                    robot: Robot | None = None) -> Trace:
    """A reference walk replayed kinematically (``qpos`` set, no dynamics): planned contacts, placo ZMP beside.

    Args:
        reference: A ``reference.walk.WalkTrajectory`` or ``(ReferenceDataset, traj_idx)``.
        name: Label (default ``"walk"`` / ``"walk <i>"``).
        gait: Gait function of the walk (:func:`reference_gait` if None).
        robot: The robot of a ``WalkTrajectory`` (a dataset records its own).
    """
    qpos, qvel, _, dt = reference_arrays(reference)
    fields, default_name = reference_fields(reference)
    n = len(qpos)
    return Trace(
        name=name or default_name,
        kind="kinematic",
        dt=dt,
        qpos=qpos,
        qvel=qvel,
        command=fields("command").astype(np.float64),
        gait_time=fields("phase").astype(np.float64),
        contact=fields("contact").astype(bool),
        segment=np.zeros(n, dtype=np.int64),
        gait=gait or reference_gait(reference),
        zmp_planned=fields("zmp_planned").astype(np.float64),
        zmp_reference=fields("zmp").astype(np.float64),
        footsteps=fields("footsteps").astype(np.float64),
        footstep_sides=fields("footstep_sides").astype(np.int64),
        robot=reference_robot(reference, robot),
    )
