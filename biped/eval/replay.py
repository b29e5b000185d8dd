"""Open-loop PD replay of a reference walk in MuJoCo: the one replay loop, recorded as a trace and summarised.

The replay starts from the reference's first state and, every reference period, sends the reference
joint angles as position-actuator targets, then runs the physics steps of that period at the scene's
PD gains, without any feedback. After the reference ends its last targets are held for ``hold_s``. It
stops at the first fall (``biped.core.falls``). It is not a pass/fail gate: it measures how long the
robot stays up, and (through the recorded contacts) the contact-force ZMP of a dynamically replayed walk.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from biped.core.falls import fall_reason, is_fallen
from biped.core.frames import tilt_from_quat
from biped.core.periods import substeps_per_policy_step
from biped.core.robots import Robot
from biped.eval.contact_zmp import ContactZmp
from biped.eval.trace import Trace, reference_arrays, reference_fields, reference_robot
from biped.model.scene import load_scene
from biped.task.config import CONTACT_FORCE_THRESHOLD


@dataclass(frozen=True)
class ReplayResult:
    """Outcome of an open-loop PD replay.

    Attributes:
        duration_s: Replayed time: the reference plus the hold at its last target [s].
        survived_s: Time until the first fall (``duration_s`` if it never fell) [s].
        fell: Whether it fell.
        reason: ``"height"`` or ``"tilt"`` when it fell, else ``""``.
        reference_s: Duration of the reference itself [s].
        trunk_height_min: Lowest trunk height before the fall [m].
        tilt_max: Largest trunk tilt before the fall [rad].
        drift_xy: Horizontal trunk distance to the reference at the end (or at the fall) [m].
        joint_rms: RMS joint tracking error before the fall [rad].
    """

    duration_s: float
    survived_s: float
    fell: bool
    reason: str
    reference_s: float
    trunk_height_min: float
    tilt_max: float
    drift_xy: float
    joint_rms: float

    def as_dict(self) -> dict[str, object]:
        """Plain dict (JSON-ready)."""
        return asdict(self)


def _feedforward_targets(fields: Any, name: str, targets: np.ndarray, qvel_ref: np.ndarray,
                         model: mujoco.MjModel) -> np.ndarray:
    """Position targets that make each position actuator apply ``kp (q_ref − q) + kv (q̇_ref − q̇) + τ_ff``.

    A position actuator's force is ``kp (ctrl − q) − kv q̇``, so ``ctrl = q_ref + (τ_ff + kv q̇_ref) / kp``.

    Raises:
        ValueError: The reference has no finite ``torque_ff`` of the targets' shape (one line).
    """
    try:
        torque_ff = np.asarray(fields("torque_ff"), dtype=np.float64)
    except (KeyError, AttributeError):
        raise ValueError(f"{name}: feedforward needs the reference's 'torque_ff' (dataset v2)") from None
    if torque_ff.shape != targets.shape or not np.all(np.isfinite(torque_ff)):
        raise ValueError(f"{name}: 'torque_ff' must be finite with shape {targets.shape}")
    legs = targets.shape[1]
    kp, kv = model.actuator_gainprm[:legs, 0], -model.actuator_biasprm[:legs, 2]
    return targets + (torque_ff + kv * qvel_ref[:, 6:]) / kp


def _simulate(cop: ContactZmp, start: tuple[np.ndarray, np.ndarray], controls: np.ndarray, substeps: int,
              fall_height: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, bool]:
    """Step from ``start`` under ``controls[k - 1]`` for period ``k`` until the controls end or the robot falls.

    Returns qpos, qvel, qacc, the centre of pressure and the sole forces at each recorded state (the start
    first), and whether it fell (the fallen state is the last one recorded).
    """
    model, data = cop.model, cop.data
    data.qpos[:], data.qvel[:] = start
    data.ctrl[:] = controls[0]
    rows: dict[str, list[np.ndarray]] = {"qpos": [], "qvel": [], "qacc": [], "cop": [], "force": []}
    fell = False
    for k in range(len(controls)):
        if k > 0:
            data.ctrl[:] = controls[k - 1]
            for _ in range(substeps):
                mujoco.mj_step(model, data)
        mujoco.mj_forward(model, data)  # contacts and forces at the recorded state
        p, f = cop.from_data(data)
        for key, value in (("qpos", data.qpos), ("qvel", data.qvel), ("qacc", data.qacc), ("cop", p), ("force", f)):
            rows[key].append(np.array(value, copy=True))
        if k > 0 and bool(is_fallen(data.qpos[2], data.qpos[3:7], min_trunk_height=fall_height)):
            fell = True
            break
    return (*(np.array(rows[k]) for k in ("qpos", "qvel", "qacc", "cop", "force")), fell)


def pd_replay(
    reference: object,
    hold_s: float = 1.0,
    contact_threshold: float = CONTACT_FORCE_THRESHOLD,
    name: str | None = None,
    model_path: str | Path | None = None,
    feedforward: bool = False,
    robot: Robot | None = None,
) -> tuple[Trace, ReplayResult]:
    """Replay a reference open loop (see the module docstring): the trace, one sample per period, and its summary.

    Sample 0 is the reference's first state; sample ``k`` the state after ``k`` periods, with the contact
    forces, the centre of pressure and MuJoCo's accelerations at it (``mj_forward``).

    Args:
        reference: A ``WalkTrajectory`` or ``(ReferenceDataset, traj_idx)``.
        hold_s: Hold at the final targets [s].
        contact_threshold: A sole is in contact above this normal force [N].
        name: Label of the trace.
        model_path: MuJoCo scene (None: the robot's); its timestep must divide the reference period.
        feedforward: Add the reference's feed-forward joint torques (``torque_ff``, the inverse dynamics of
            the motion with its contact forces) and joint velocities to the PD: sent as a target offset
            ``(τ_ff + kd q̇_ref) / kp`` so that a position actuator applies ``kp (q_ref − q) + kd (q̇_ref − q̇)
            + τ_ff``, within its force and control ranges.
        robot: The robot of a ``WalkTrajectory`` (a dataset records its own; ``reference_robot``).

    Raises:
        ValueError: The model's timestep does not divide the reference period, or ``feedforward`` is asked
            of a reference without finite ``torque_ff`` of the right shape (one line).
    """
    qpos_ref, qvel_ref, targets, dt = reference_arrays(reference)
    fields, default_name = reference_fields(reference)
    loaded = reference_robot(reference, robot)
    model = load_scene(robot=loaded) if model_path is None else mujoco.MjModel.from_xml_path(str(model_path))
    fall_height, held = loaded.dims.fall_height, loaded.held
    if feedforward:
        targets = _feedforward_targets(fields, default_name, targets, qvel_ref, model)
    try:
        substeps = substeps_per_policy_step(dt, model.opt.timestep)
    except ValueError as err:
        raise ValueError(f"{model_path or loaded.ref}: {err}") from None
    n_ref = len(qpos_ref)
    n_total = n_ref + int(round(hold_s / dt))
    ref_idx = np.minimum(np.arange(n_total + 1), n_ref - 1)
    start = held.full(qpos_ref[0], qvel_ref[0])  # held joints at their stand
    qpos, qvel, qacc, p_cop, force_arr, fell = _simulate(ContactZmp(model, contact_threshold), start,
                                                         held.controls(targets)[ref_idx], substeps, fall_height)
    idx = ref_idx[:len(qpos)]
    label = name or f"{default_name} (PD{' + feed-forward' if feedforward else ''} tracking)"
    trace = _replay_trace(label, dt, (qpos, qvel, qacc, p_cop, force_arr, fell), fields, idx, contact_threshold,
                          loaded)
    return trace, _replay_result(trace, qpos_ref, idx, n_total, dt, fall_height)


def _replay_trace(label: str, dt: float, simulated: tuple, fields: Callable[[str], np.ndarray], idx: np.ndarray,
                  contact_threshold: float, robot: Robot) -> Trace:
    """The replay's trace: the simulated legs' states (held joints apart) beside the reference's samples ``idx``."""
    qpos, qvel, qacc, p_cop, force_arr, fell = simulated
    held = robot.held
    count = len(qpos)
    return Trace(
        name=label,
        kind="pd_tracking",
        dt=dt,
        qpos=qpos[:, held.leg_positions],
        qvel=qvel[:, held.leg_velocities],
        command=fields("command").astype(np.float64)[idx],
        gait_time=fields("phase").astype(np.float64)[idx],
        contact=force_arr > contact_threshold,
        segment=np.zeros(count, dtype=np.int64),
        falls=int(fell),
        fall_times=[(count - 1) * dt] if fell else [],
        p_world_cop=p_cop,
        foot_force=force_arr,
        qacc=qacc[:, held.leg_velocities],
        q_held=qpos[:, held.leg_positions.stop :] if len(held) else None,
        zmp_planned=fields("zmp_planned").astype(np.float64)[idx],
        footsteps=fields("footsteps").astype(np.float64),
        footstep_sides=fields("footstep_sides").astype(np.int64),
        robot=robot,
    )


def _replay_result(trace: Trace, qpos_ref: np.ndarray, idx: np.ndarray, n_total: int, dt: float,
                   fall_height: float) -> ReplayResult:
    """The replay's summary: the states after each period, short of a fall, against the samples they should match."""
    count, fell, n_ref = len(trace.qpos), bool(trace.falls), len(qpos_ref)
    before = slice(1, count - 1 if fell else count)
    q, q_ref = trace.qpos[before], qpos_ref[idx[before]]
    return ReplayResult(
        duration_s=n_total * dt,
        survived_s=(count - 1) * dt if fell else n_total * dt,
        fell=fell,
        reason=fall_reason(float(trace.qpos[-1, 2]), fall_height) if fell else "",
        reference_s=(n_ref - 1) * dt,
        trunk_height_min=float(q[:, 2].min()) if len(q) else math.inf,
        tilt_max=float(tilt_from_quat(q[:, 3:7]).max()) if len(q) else 0.0,
        drift_xy=float(np.hypot(*(trace.qpos[-1, :2] - qpos_ref[idx[-1], :2]))),
        joint_rms=math.sqrt(float(np.mean((q[:, 7:] - q_ref[:, 7:]) ** 2))) if len(q) else math.nan,
    )


def replay_summary(results: list[ReplayResult]) -> dict[str, object]:
    """The ``pd_replay`` block of ``metrics.json``: walks, falls, mean survival and duration, and each walk."""
    return {
        "walks": len(results),
        "fell": int(sum(r.fell for r in results)),
        "survived_s_mean": float(np.mean([r.survived_s for r in results])),
        "duration_s_mean": float(np.mean([r.duration_s for r in results])),
        "per_walk": [r.as_dict() for r in results],
    }
