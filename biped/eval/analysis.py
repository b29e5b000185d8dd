"""Everything derived from a :class:`~biped.eval.trace.Trace`: kinematics, the ZMPs, support margins, touch-downs.

:func:`analyze_trace` runs Pinocchio on the trace's MuJoCo states and returns a :class:`TraceAnalysis`
per sample (and per touch-down); ``biped.eval.summary`` pools several into ``metrics.json``. Three ZMPs
are compared: the contact-force ZMP (the centre of pressure, ``biped.eval.contact_zmp``), the centroidal
ZMP from finite-difference accelerations (``biped.core.zmp``), and placo's planned ZMP (reference walks).
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from biped.core.constants import GRAVITY
from biped.core.frames import heading_velocity, roll_pitch_yaw, wrap_angle, yaw_from_matrix
from biped.core.gait import foot_height_targets
from biped.core.kinematics import RobotKinematics
from biped.core.robots import Robot
from biped.core.support import support_margins
from biped.core.zmp import support_ground_height, zmp_from_centroidal
from biped.eval.contact_zmp import MIN_NORMAL_FORCE
from biped.eval.trace import Trace

#: Samples within this time after a reset are a start transient: left out of sway [s].
START_TRANSIENT_S = 1.0
#: Half width of the window around a command switch for the switch sway [s].
SWITCH_WINDOW_S = 1.0
#: A touch-down needs the foot off the floor for at least this many samples before it (debounce).
MIN_AIR_SAMPLES = 2


def trace_velocities(qpos: np.ndarray, qvel: np.ndarray) -> np.ndarray:
    """``(T, 3)`` trunk (vx, vy) [m/s] in the heading frame and ωz [rad/s] of MuJoCo states (``biped.core.frames``)."""
    R = Rotation.from_quat(qpos[:, 3:7], scalar_first=True).as_matrix()
    return heading_velocity(R, qvel[:, 0:3], qvel[:, 3:6])


def tracking_errors(qpos: np.ndarray, qvel: np.ndarray, command: np.ndarray) -> np.ndarray:
    """``(T, 3)`` |vx − vx_cmd|, |vy − vy_cmd| [m/s] (heading frame), |ωz − ωz_cmd| [rad/s] (the task's definition)."""
    return np.abs(trace_velocities(qpos, qvel) - command)


def _segment_runs(segment: np.ndarray) -> list[slice]:
    """Slices of the runs of equal ``segment`` values."""
    edges = np.flatnonzero(np.diff(segment) != 0) + 1
    bounds = np.concatenate([[0], edges, [len(segment)]])
    return [slice(int(a), int(b)) for a, b in zip(bounds[:-1], bounds[1:], strict=True)]


@dataclass
class TraceAnalysis:
    """Everything derived from one :class:`Trace`, per sample (``T``) or per touch-down (``M``).

    Attributes:
        trace: The source.
        T_feet: ``(T, 2, 4, 4)`` sole poses ``T_world_left``, ``T_world_right`` (Pinocchio).
        com: ``(T, 3)`` ``p_world_com`` [m].
        zmp_centroidal: ``(T, 2)`` ZMP from centroidal dynamics (finite-difference accelerations) [m].
        zmp_exact: ``(T, 2)`` the same with MuJoCo's accelerations (traces with ``qacc``), or None.
        margin_centroidal: ``(T,)`` its signed distance to the support polygon [m] (> 0 inside, −inf in flight).
        margin_contact: ``(T,)`` the same for the contact-force ZMP, or None.
        margin_planned: ``(T,)`` the same for placo's planned ZMP, or None.
        foot_height: ``(T, 2)`` sole heights above the ground under them [m]; ``foot_height_target`` the gait
            function's targets [m].
        roll: ``(T,)`` pelvis roll [rad]; ``pitch`` pelvis pitch [rad].
        tracking_err: ``(T, 3)`` absolute velocity tracking errors ([m/s], [m/s], [rad/s]).
        valid: ``(T,)`` samples that end a step (not a reset state).
        steady: ``(T,)`` valid samples past the start transient of their round.
        switch: ``(T,)`` samples where the command switches (scenarios with switches only).
        switch_window: ``(T,)`` steady samples within ±1 s of a switch.
        td_index: ``(M,)`` sample of each touch-down; ``td_side`` its sole (0 left, 1 right).
        td_err_target: ``(M,)`` distance of the landing sole to the task's target for that foot [m] (NaN if none).
        td_err_planned: ``(M,)`` distance to the nearest planned footstep of that side [m] (NaN if none).
        td_yaw_err_planned: ``(M,)`` yaw error to that planned footstep [rad].
    """

    trace: Trace
    T_feet: np.ndarray
    com: np.ndarray
    zmp_centroidal: np.ndarray
    zmp_exact: np.ndarray | None
    margin_centroidal: np.ndarray
    margin_contact: np.ndarray | None
    margin_planned: np.ndarray | None
    foot_height: np.ndarray
    foot_height_target: np.ndarray
    roll: np.ndarray
    pitch: np.ndarray
    tracking_err: np.ndarray
    valid: np.ndarray
    steady: np.ndarray
    switch: np.ndarray
    switch_window: np.ndarray
    td_index: np.ndarray
    td_side: np.ndarray
    td_err_target: np.ndarray
    td_err_planned: np.ndarray
    td_yaw_err_planned: np.ndarray

    @property
    def t(self) -> np.ndarray:
        """``(T,)`` time [s]."""
        return self.trace.t

    @property
    def p_world_feet(self) -> np.ndarray:
        """``(T, 2, 3)`` sole centres [m]."""
        return self.T_feet[:, :, :3, 3]


_KIN: dict[tuple[int, Robot], RobotKinematics] = {}


def _kinematics(robot: Robot) -> RobotKinematics:
    key = (os.getpid(), robot)
    if key not in _KIN:
        _KIN[key] = robot.kinematics()
    return _KIN[key]


def _centroidal_zmp(com: np.ndarray, dh_lin: np.ndarray, dh_ang: np.ndarray, mass: float,
                    ground_z: np.ndarray | float = 0.0) -> np.ndarray:
    """``zmp_from_centroidal`` in the plane ``z = ground_z``; NaN where the ground carries < ``MIN_NORMAL_FORCE``."""
    fz = dh_lin[:, 2] + mass * GRAVITY
    with np.errstate(divide="ignore", invalid="ignore"):
        zmp = zmp_from_centroidal(com, dh_lin, dh_ang, mass, ground_z=ground_z)
    zmp[fz < MIN_NORMAL_FORCE] = np.nan
    return zmp


def centroidal_quantities(
    qpos: np.ndarray, qvel: np.ndarray, dt: float, segment: np.ndarray | None, kin: RobotKinematics,
    ground_z: np.ndarray | float = 0.0,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Sole poses, CoM and centroidal ZMP along MuJoCo states, accelerations by finite differences.

    The velocities are MuJoCo's (converted to Pinocchio's local free-flyer convention, where ``a = v̇``
    component-wise); the accelerations are their central differences within each segment.

    Args:
        qpos: ``(T, 7 + J)`` MuJoCo positions.
        qvel: ``(T, 6 + J)`` MuJoCo velocities.
        dt: Sample period [s].
        segment: ``(T,)`` segment ids (differences never cross a boundary); None: one segment.
        kin: The robot's Pinocchio model.
        ground_z: height of the ZMP's plane [m], one or ``(T,)`` (``biped.core.zmp.support_ground_height``).

    Returns:
        ``(T_feet (T, 2, 4, 4), p_world_com (T, 3) [m], p_world_zmp (T, 2) [m])``.
    """
    q, v = kin.from_mujoco(qpos, qvel)
    assert v is not None
    a = np.zeros_like(v)
    for run in _segment_runs(np.zeros(len(q)) if segment is None else segment):
        if run.stop - run.start >= 2:
            a[run] = np.gradient(v[run], dt, axis=0)
    c = kin.centroidal_trajectory(q, v, a, feet=True)
    assert c.T_world_feet is not None
    return c.T_world_feet, c.p_world_com, _centroidal_zmp(c.p_world_com, c.dh_linear, c.dh_angular, kin.mass, ground_z)


def exact_zmp(qpos: np.ndarray, qvel: np.ndarray, qacc: np.ndarray, kin: RobotKinematics,
              ground_z: np.ndarray | float = 0.0) -> np.ndarray:
    """Centroidal ZMP ``(T, 2)`` [m] with MuJoCo's own accelerations instead of finite differences.

    MuJoCo's free-joint ``qacc`` is ``[p̈ (world), ω̇ (trunk)]``; Pinocchio's local ``a`` is
    ``[d/dt(R^T ṗ) = R^T p̈ − ω × v, ω̇]``. Equal to the CoP when both models agree (a model check).
    """
    q, v = kin.from_mujoco(qpos, qvel)
    _, a = kin.from_mujoco(qpos, qacc)  # rotates p̈ into the trunk frame and permutes the joints
    assert v is not None and a is not None
    a[:, 0:3] -= np.cross(v[:, 3:6], v[:, 0:3])
    c = kin.centroidal_trajectory(q, v, a)
    return _centroidal_zmp(c.p_world_com, c.dh_linear, c.dh_angular, kin.mass, ground_z)


def _touchdowns(contact: np.ndarray, segment: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Samples and sides of touch-downs: contact after at least ``MIN_AIR_SAMPLES`` samples without, same segment."""
    index, side = [], []
    for s in range(2):
        air = 0
        for k in range(len(contact)):
            if k > 0 and segment[k] != segment[k - 1]:
                air = 0
            if contact[k, s]:
                if air >= MIN_AIR_SAMPLES:
                    index.append(k)
                    side.append(s)
                air = 0
            else:
                air += 1
    order = np.argsort(index, kind="stable")
    return np.asarray(index, dtype=np.int64)[order], np.asarray(side, dtype=np.int64)[order]


def _sample_masks(trace: Trace) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The ``(T,)`` masks of a trace's samples: valid, steady, the switches, the switch windows.

    Valid: not a round's first sample; steady: valid and past :data:`START_TRANSIENT_S`; switches: the
    command changed (for a scenario that switches); windows: the steady samples within
    :data:`SWITCH_WINDOW_S` of a switch in the same round.
    """
    T = len(trace)
    start = np.zeros(T, dtype=bool)
    start[0] = True
    start[1:] = trace.segment[1:] != trace.segment[:-1]
    valid = ~start
    since = np.zeros(T, dtype=np.int64)  # samples since the start of their segment
    for run in _segment_runs(trace.segment):
        since[run] = np.arange(run.stop - run.start)
    steady = valid & (since >= int(round(START_TRANSIENT_S / trace.dt)))
    switch = np.zeros(T, dtype=bool)
    if trace.has_switches:
        changed = np.any(np.abs(np.diff(trace.command, axis=0)) > 1e-9, axis=1)
        switch[1:] = changed & valid[1:]
    window = np.zeros(T, dtype=bool)
    half = int(round(SWITCH_WINDOW_S / trace.dt))
    for k in np.flatnonzero(switch):
        lo, hi = max(0, k - half), min(T, k + half + 1)
        window[lo:hi] |= trace.segment[lo:hi] == trace.segment[k]
    return valid, steady, switch, window & steady


def _landing_errors(trace: Trace, feet: np.ndarray, td_index: np.ndarray,
                    td_side: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per touch-down: the landing errors against the task's targets and against the planned footsteps.

    The distance [m] to the task's target, to the nearest planned footstep of that foot, and the yaw
    error [rad] to that footstep; NaN where the trace has no such targets.
    """
    R_land = feet[td_index, td_side, :3, :3]
    p_land = feet[td_index, td_side, :2, 3]
    yaw_land = yaw_from_matrix(R_land)
    err_target = np.full(len(td_index), np.nan)
    if trace.targets is not None and trace.target_sides is not None and len(td_index):
        # the landing foot's target is the next footstep if it is that foot's, else the last one (it landed late)
        slot = np.where(trace.target_sides[td_index, 1] == td_side, 1, 0)
        target = trace.targets[td_index, slot, :2]
        err_target = np.linalg.norm(p_land - target, axis=1)
    err_plan = np.full(len(td_index), np.nan)
    yaw_plan = np.full(len(td_index), np.nan)
    if trace.footsteps is not None and trace.footstep_sides is not None and len(td_index):
        for m, (p, s) in enumerate(zip(p_land, td_side, strict=True)):
            same = trace.footsteps[trace.footstep_sides == s]
            if len(same):
                d = np.linalg.norm(same[:, :2] - p, axis=1)
                j = int(np.argmin(d))
                err_plan[m] = d[j]
                yaw_plan[m] = abs(float(wrap_angle(yaw_land[m] - same[j, 2])))
    return err_target, err_plan, yaw_plan


def analyze_trace(trace: Trace, sole_size: tuple[float, float] | None = None,
                  kin: RobotKinematics | None = None) -> TraceAnalysis:
    """Derive the per-sample quantities of a trace (see :class:`TraceAnalysis`).

    Args:
        trace: The rollout.
        sole_size: Sole (length, width) [m]; the trace's robot's if None.
        kin: Pinocchio model (the trace's robot's, cached, if None).
    """
    size = sole_size or trace.robot.dims.sole_size
    kin = kin or _kinematics(trace.robot)
    contact = trace.contact.astype(bool)
    plane_z = support_ground_height(trace.ground_z, contact)  # every height is above the ground under it
    feet, com, zmp = centroidal_quantities(trace.qpos, trace.qvel, trace.dt, trace.segment, kin, plane_z)
    margin_c = support_margins(zmp, feet, contact, size)
    margin_cop = None if trace.p_world_cop is None else support_margins(trace.p_world_cop, feet, contact, size)
    margin_plan = None if trace.zmp_planned is None else support_margins(trace.zmp_planned, feet, contact, size)
    roll, pitch, _ = roll_pitch_yaw(Rotation.from_quat(trace.qpos[:, 3:7], scalar_first=True).as_matrix())
    valid, steady, switch, window = _sample_masks(trace)
    td_index, td_side = _touchdowns(contact, trace.segment)
    err_target, err_plan, yaw_plan = _landing_errors(trace, feet, td_index, td_side)
    return TraceAnalysis(
        trace=trace,
        T_feet=feet,
        com=com,
        zmp_centroidal=zmp,
        zmp_exact=None if trace.qacc is None else exact_zmp(trace.qpos, trace.qvel, trace.qacc, kin, plane_z),
        margin_centroidal=margin_c,
        margin_contact=margin_cop,
        margin_planned=margin_plan,
        foot_height=feet[:, :, 2, 3] - trace.ground_z,
        foot_height_target=foot_height_targets(trace.gait_time, trace.gait),
        roll=roll,
        pitch=pitch,
        tracking_err=tracking_errors(trace.qpos, trace.qvel, trace.command),
        valid=valid,
        steady=steady,
        switch=switch,
        switch_window=window,
        td_index=td_index,
        td_side=td_side,
        td_err_target=err_target,
        td_err_planned=err_plan,
        td_yaw_err_planned=yaw_plan,
    )
