"""Evaluation of rollouts (§5 and the numbers the paper lacks): ZMP, support polygon, COM, feet, falls, sway.

A rollout is recorded as a :class:`Trace` (one robot, per-sample MuJoCo states and what the task asked
of it), from one of three sources:

* :func:`rollout_scenario`: a policy (ONNX) in the batched walking task, N robots at once, following a
  named scenario (``biped.scenarios``); the contact forces are read per sample from a scratch
  ``MjData`` (``mj_forward`` at the recorded state and joint targets);
* :func:`reference_trace`: a reference walk replayed kinematically (no contact forces; the placo ZMP
  is carried along);
* :func:`pd_tracking_trace`: a reference walk tracked open loop by the PD actuators in MuJoCo.

:func:`analyze_trace` derives everything per sample (Pinocchio kinematics on the MuJoCo states, the two
ZMPs, support polygons, touch-downs, tracking errors, pelvis roll/pitch) into a :class:`TraceAnalysis`,
and :func:`summarize` pools several into the flat ``metrics.json`` dict (docs/analysis.md defines every
key). ``biped analyze`` (:func:`add_analyze_arguments`, :func:`run_analyze`) ties it together and writes
``metrics.json``, ``report.md`` and the figures (``biped.report``).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
import pinocchio as pin
from scipy.spatial.transform import Rotation

from biped.argtypes import json_object_arg
from biped.constants import FOOT_LINKS, GRAVITY, MJCF_SCENE_PATH, SIDES
from biped.gait import GaitConfig, foot_height_targets
from biped.kinematics import RobotKinematics, polygon_signed_distance, support_polygon, zmp_from_centroidal
from biped.robot import default_spec
from biped.scenarios import SCENARIOS, Scenario, get_scenario

__all__ = [
    "METRIC_KEYS",
    "SCHEMA",
    "ContactZmp",
    "Trace",
    "TraceAnalysis",
    "add_analyze_arguments",
    "analyze_policy",
    "analyze_reference",
    "analyze_trace",
    "compare_dirs",
    "evaluate_policy",
    "exact_zmp",
    "heading_velocity",
    "pd_tracking_trace",
    "reference_trace",
    "rollout_scenario",
    "run_analyze",
    "save_metrics",
    "summarize",
    "tracking_errors",
    "write_analysis",
    "trunk_roll_pitch",
]

#: Format tag of ``metrics.json``.
SCHEMA = "biped-analyze/1"
#: Keys every ``metrics.json`` has at its top level (null where not applicable; docs/analysis.md).
METRIC_KEYS = (
    "falls",
    "episodes",
    "vx_abs_err",
    "vy_abs_err",
    "wz_abs_err",
    "zmp_inside_frac",
    "zmp_margin_p5",
    "zmp_margin_median",
    "foot_height_rms",
    "footstep_err_median",
    "sway_switch_over_straight",
)
#: Samples within this time after a reset are a start transient: left out of sway [s].
START_TRANSIENT_S = 1.0
#: Half width of the window around a command switch for the switch sway [s].
SWITCH_WINDOW_S = 1.0
#: A touch-down needs the foot off the floor for at least this many samples before it (debounce).
MIN_AIR_SAMPLES = 2
#: Below this total normal force there is no centre of pressure [N].
MIN_NORMAL_FORCE = 1.0
#: A ZMP this close outside the polygon still counts as inside [m]: a foot rolling on an edge puts the CoP
#: exactly on it, and MuJoCo's contact points and the tilted sole's projection differ by about a millimetre.
ZMP_EDGE_TOL = 0.002


# ------------------------------------------------------------------------------------------ traces


@dataclass
class Trace:
    """Per-sample record of one robot's rollout (``T`` samples, one per policy step).

    A rollout of several rounds (resets after falls and time-outs) is split into segments; sample 0 of a
    segment is the reset state. Accelerations and touch-downs never cross a segment boundary.

    Attributes:
        name: Label for reports (``"policy env 0"``, ``"walk 3"``).
        kind: ``"policy"``, ``"kinematic"`` (reference replayed kinematically) or ``"pd_tracking"``.
        dt: Sample period [s].
        qpos: ``(T, 17)`` MuJoCo positions (quaternion wxyz).
        qvel: ``(T, 16)`` MuJoCo velocities (world linear, trunk angular).
        command: ``(T, 3)`` command active during the step that ended at the sample (vx, vy [m/s], ωz [rad/s]).
        gait_time: ``(T,)`` gait clock [policy steps] (the periodic foot-height reference's argument).
        contact: ``(T, 2)`` bool, left/right sole in contact (normal force above the threshold, or planned).
        segment: ``(T,)`` int, round index (a new one starts at each reset).
        falls: Number of falls (terminations, not time-outs).
        gait: Gait function parameters.
        p_world_cop: ``(T, 2)`` contact-force ZMP (centre of pressure) [m], NaN without contact; None if
            the source has no contact forces (kinematic replay).
        foot_force: ``(T, 2)`` normal floor force on each sole [N], or None.
        qacc: ``(T, 16)`` MuJoCo's accelerations at the samples (``mj_forward``), or None: a check of the
            finite differences (the centroidal ZMP with exact accelerations must equal the CoP).
        targets: ``(T, 3, 3)`` the task's previous/next/next-but-one target footsteps (x, y, θ), or None.
        target_sides: ``(T, 3)`` their sides (0 left, 1 right), or None.
        zmp_planned: ``(T, 2)`` placo's LIPM-planned ZMP [m] (reference walks), or None.
        zmp_reference: ``(T, 2)`` the walk's stored full-body ZMP [m] (from the 100 Hz IK), or None.
        footsteps: ``(K, 3)`` planned footsteps (x, y, θ) the landings are compared with, or None.
        footstep_sides: ``(K,)`` their sides, or None.
        has_switches: The commands switch on purpose (sway at switches applies).
        fall_times: Time of each fall since the start of the rollout [s].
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
    qacc: np.ndarray | None = None
    targets: np.ndarray | None = None
    target_sides: np.ndarray | None = None
    zmp_planned: np.ndarray | None = None
    zmp_reference: np.ndarray | None = None
    footsteps: np.ndarray | None = None
    footstep_sides: np.ndarray | None = None
    has_switches: bool = False
    fall_times: list[float] = field(default_factory=list)

    def __len__(self) -> int:
        return len(self.qpos)

    @property
    def t(self) -> np.ndarray:
        """``(T,)`` time since the start of the rollout [s]."""
        return np.arange(len(self.qpos)) * self.dt


class ContactZmp:
    """Centre of pressure of the floor contacts of a MuJoCo model, on a scratch ``MjData``.

    With the contact forces ``f_i`` (world frame, on the robot) at points ``r_i``, the point ``p`` on the
    floor ``z = z0`` about which their moment has no horizontal component is::

        p_x = (Σ x_i f_zi - Σ (z_i - z0) f_xi) / Σ f_zi,    p_y = (Σ y_i f_zi - Σ (z_i - z0) f_yi) / Σ f_zi

    (the second sums vanish for contacts exactly on the floor; MuJoCo's contact points sit mid-penetration).

    Args:
        model: The scene (floor = the geoms of the world body).
        ground_z: Floor height [m].
    """

    def __init__(self, model: mujoco.MjModel, ground_z: float = 0.0) -> None:
        self.model = model
        self.data = mujoco.MjData(model)
        self.ground_z = ground_z
        self._world = model.geom_bodyid == 0
        self._side_of_geom = np.full(model.ngeom, -1, dtype=np.int64)
        for s, side in enumerate(SIDES):
            body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, FOOT_LINKS[side])
            self._side_of_geom[model.geom_bodyid == body] = s
        self._f6 = np.zeros(6)

    def __call__(
        self, qpos: np.ndarray, qvel: np.ndarray, ctrl: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """CoP at a state: sets ``qpos``, ``qvel`` (and ``ctrl``: the actuators' targets) and runs ``mj_forward``.

        Returns:
            ``(p_world_cop (2,) [m], NaN without contact; foot_force (2,) normal force per sole [N])``.
        """
        d = self.data
        d.qpos[:] = qpos
        d.qvel[:] = qvel
        if ctrl is not None:
            d.ctrl[:] = ctrl
        mujoco.mj_forward(self.model, d)
        return self.from_data(d)

    def from_data(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        """CoP and per-sole normal forces from the contacts of an ``MjData`` after ``mj_forward``."""
        fz_sum = mx = my = 0.0
        foot = np.zeros(2)
        for i in range(data.ncon):
            c = data.contact[i]
            g1, g2 = int(c.geom1), int(c.geom2)
            w1, w2 = self._world[g1], self._world[g2]
            if w1 == w2:
                continue  # not a floor contact (self-collisions are off, but be safe)
            mujoco.mj_contactForce(self.model, data, i, self._f6)
            # the contact force acts on geom2 along the frame's normal (geom1 → geom2)
            f_world = c.frame.reshape(3, 3).T @ self._f6[:3]
            if not w1:
                f_world = -f_world
            robot_geom = g2 if w1 else g1
            r = c.pos
            dz = r[2] - self.ground_z
            fz_sum += f_world[2]
            mx += r[0] * f_world[2] - dz * f_world[0]
            my += r[1] * f_world[2] - dz * f_world[1]
            side = self._side_of_geom[robot_geom]
            if side >= 0:
                foot[side] += f_world[2]
        if fz_sum < MIN_NORMAL_FORCE:
            return np.full(2, np.nan), foot
        return np.array([mx / fz_sum, my / fz_sum]), foot


def _field(source: object, name: str) -> np.ndarray:
    if isinstance(source, dict):
        return np.asarray(source[name])
    return np.asarray(getattr(source, name))


def _reference_parts(reference: object) -> tuple[object, str]:
    """The per-sample container (walk or dataset trajectory dict) and a default name of a reference."""
    if isinstance(reference, tuple):
        dataset, idx = reference
        return dataset.trajectory(int(idx)), f"walk {int(idx)}"
    return reference, "walk"


def reference_trace(reference: object, name: str | None = None, gait: GaitConfig | None = None) -> Trace:
    """A reference walk replayed kinematically (``qpos`` set, no dynamics): planned contacts, placo ZMP beside.

    Args:
        reference: A ``reference.walk.WalkTrajectory`` or ``(ReferenceDataset, traj_idx)``.
        name: Label (default ``"walk"`` / ``"walk <i>"``).
        gait: Gait function of the walk (defaults).
    """
    from biped.playback import reference_arrays

    qpos, qvel, _, dt = reference_arrays(reference)
    src, default_name = _reference_parts(reference)
    n = len(qpos)
    return Trace(
        name=name or default_name,
        kind="kinematic",
        dt=dt,
        qpos=qpos,
        qvel=qvel,
        command=_field(src, "command").astype(np.float64),
        gait_time=_field(src, "phase").astype(np.float64),
        contact=_field(src, "contact").astype(bool),
        segment=np.zeros(n, dtype=np.int64),
        gait=gait or GaitConfig(),
        zmp_planned=_field(src, "zmp_planned").astype(np.float64),
        zmp_reference=_field(src, "zmp").astype(np.float64),
        footsteps=_field(src, "footsteps").astype(np.float64),
        footstep_sides=_field(src, "footstep_sides").astype(np.int64),
    )


def pd_tracking_trace(
    reference: object,
    hold_s: float = 1.0,
    substeps: int = 10,
    contact_threshold: float = 5.0,
    name: str | None = None,
) -> Trace:
    """A reference walk tracked open loop by the PD actuators in MuJoCo, with the contact-force ZMP.

    The same replay as ``biped.playback.pd_replay`` (first reference state, reference joint angles as
    position targets every period, ``substeps`` physics steps, the last targets held ``hold_s``), stopped
    at the first fall (trunk below 0.5 m or tilted beyond 45°); recorded per period.

    Args:
        reference: A ``WalkTrajectory`` or ``(ReferenceDataset, traj_idx)``.
        hold_s: Hold at the final targets [s].
        substeps: Physics steps per reference sample.
        contact_threshold: A sole is in contact above this normal force [N].
        name: Label.
    """
    from biped.playback import FALL_HEIGHT, FALL_TILT, reference_arrays

    qpos_ref, qvel_ref, targets, dt = reference_arrays(reference)
    src, default_name = _reference_parts(reference)
    model = mujoco.MjModel.from_xml_path(str(MJCF_SCENE_PATH))
    cop = ContactZmp(model)
    data = cop.data
    data.qpos[:] = qpos_ref[0]
    data.qvel[:] = qvel_ref[0]
    data.ctrl[:] = targets[0]
    n_ref = len(qpos_ref)
    n_total = n_ref + int(round(hold_s / dt))
    ref_idx = np.minimum(np.arange(n_total + 1), n_ref - 1)
    qpos, qvel, qacc, p_cop, force = [], [], [], [], []
    falls = 0
    for k in range(n_total + 1):
        if k > 0:
            data.ctrl[:] = targets[ref_idx[k - 1]]
            for _ in range(substeps):
                mujoco.mj_step(model, data)
        mujoco.mj_forward(model, data)  # contacts and forces at the recorded state
        p, f = cop.from_data(data)
        qpos.append(data.qpos.copy())
        qvel.append(data.qvel.copy())
        qacc.append(data.qacc.copy())
        p_cop.append(p)
        force.append(f)
        w, x, y, _ = data.qpos[3:7]
        tilt = math.acos(max(-1.0, min(1.0, 1.0 - 2.0 * (x * x + y * y))))
        if data.qpos[2] < FALL_HEIGHT or tilt > FALL_TILT:
            falls = 1
            break
    count = len(qpos)
    idx = ref_idx[:count]
    force_arr = np.array(force)
    return Trace(
        name=name or f"{default_name} (PD tracking)",
        kind="pd_tracking",
        dt=dt,
        qpos=np.array(qpos),
        qvel=np.array(qvel),
        command=_field(src, "command").astype(np.float64)[idx],
        gait_time=_field(src, "phase").astype(np.float64)[idx],
        contact=force_arr > contact_threshold,
        segment=np.zeros(count, dtype=np.int64),
        falls=falls,
        fall_times=[(count - 1) * dt] if falls else [],
        p_world_cop=np.array(p_cop),
        foot_force=force_arr,
        qacc=np.array(qacc),
        zmp_planned=_field(src, "zmp_planned").astype(np.float64)[idx],
        footsteps=_field(src, "footsteps").astype(np.float64),
        footstep_sides=_field(src, "footstep_sides").astype(np.int64),
    )


def _check_policy(policy: Any, obs: np.ndarray, action_dim: int) -> None:
    """One-line errors for a policy whose input or output size does not fit the task."""
    obs_dim = getattr(policy, "obs_dim", obs.shape[1])
    where = getattr(policy, "path", "policy")
    if obs_dim != obs.shape[1]:
        raise ValueError(
            f"{where}: policy expects {obs_dim} observations, the task gives {obs.shape[1]} "
            "(policy and task config do not match)"
        )
    out = np.asarray(policy(obs))
    if out.shape != (obs.shape[0], action_dim):
        raise ValueError(f"{where}: policy outputs shape {out.shape[1:]}, the task needs ({action_dim},) actions")


def rollout_scenario(
    policy: Any,
    scenario: Scenario,
    episodes: int = 3,
    steps: int = 1800,
    task_overrides: dict[str, Any] | None = None,
    seed: int = 0,
    nthread: int | None = None,
) -> list[Trace]:
    """Run a policy on a scenario: ``episodes`` robots batched in one task, ``steps`` policy steps each.

    Rounds last ``scenario.round_steps`` (the task truncates and resets then, and after falls); the scenario's
    commands are set after every step for the next one (the task's own command resampling is off), so the
    policy sees a new command one step after it starts, as it does in training. Domain randomization is off.

    Args:
        policy: Callable ``(N, obs_dim) float32 → (N, 10)``, e.g. ``biped.play.OnnxPolicy``.
        scenario: The command schedule.
        episodes: Robots (one trace each).
        steps: Policy steps per robot.
        task_overrides: Task config of the policy's training run (``resolve_policy``); run-specific keys
            (envs, threads, seed, episode length, resampling, randomization, reference dataset) are replaced.
        seed: Task seed (reset noise).
        nthread: Rollout threads (default: min(episodes, cores)).

    Returns:
        One :class:`Trace` per robot, ``steps + 1`` samples (the initial state first).

    Raises:
        ValueError: The policy's input or output size does not fit the task (one line).
    """
    from biped.task import InitialStates, OmniWalkTask, config_from_dict

    if episodes < 1 or steps < 1:
        raise ValueError(f"episodes and steps must be >= 1, got {episodes} and {steps}")
    drop = ("num_envs", "nthread", "seed", "episode_steps", "command_resample_steps", "domain_randomization")
    keep = {k: v for k, v in (task_overrides or {}).items() if k not in drop}
    threads = nthread or max(1, min(episodes, os.cpu_count() or 1))
    # Every round starts from the noisy stand, so no reference dataset is loaded (or generated).
    cfg = config_from_dict({**keep, "num_envs": episodes, "nthread": threads, "seed": seed,
                            "episode_steps": scenario.round_steps, "command_resample_steps": 0,
                            "reference_dataset": None})
    task = OmniWalkTask(cfg)
    try:
        n = episodes
        ids = np.arange(n)
        round_index = np.zeros(n, dtype=np.int64)

        def initial_states(env_ids: np.ndarray) -> InitialStates:
            init = task.default_initial_states(len(env_ids))
            cmd = scenario.commands(env_ids, round_index[env_ids], np.zeros(len(env_ids), dtype=np.int64),
                                    init.qpos[:, :3], np.zeros(len(env_ids)))
            return InitialStates(init.qpos, init.qvel, cmd, init.gait_time)

        obs = task.reset(initial_states=initial_states(ids))
        _check_policy(policy, obs, task.action_dim)

        def on_reset(env_ids: np.ndarray) -> InitialStates:
            round_index[env_ids] += 1
            return initial_states(env_ids)

        task.initial_state_fn = on_reset
        cops = [ContactZmp(m) for m in task.sim.models]
        threshold = cfg.contact_force_threshold
        T = steps + 1
        rec = {
            "qpos": np.zeros((T, n, task.sim.nq)),
            "qvel": np.zeros((T, n, task.sim.nv)),
            "command": np.zeros((T, n, 3)),
            "gait_time": np.zeros((T, n)),
            "cop": np.zeros((T, n, 2)),
            "force": np.zeros((T, n, 2)),
            "qacc": np.zeros((T, n, task.sim.nv)),
            "targets": np.zeros((T, n, 3, 3)),
            "target_sides": np.zeros((T, n, 3), dtype=np.int64),
            "segment": np.zeros((T, n), dtype=np.int64),
        }
        falls = np.zeros(n, dtype=np.int64)
        fall_times: list[list[float]] = [[] for _ in range(n)]

        def record(k: int, active_command: np.ndarray) -> None:
            s = task.state
            rec["qpos"][k] = task.sim.qpos
            rec["qvel"][k] = task.sim.qvel
            rec["command"][k] = active_command
            rec["gait_time"][k] = task.gait_time
            rec["targets"][k] = s.footsteps
            rec["target_sides"][k] = s.footstep_sides
            rec["segment"][k] = round_index
            for i in range(n):
                rec["cop"][k, i], rec["force"][k, i] = cops[i](task.sim.qpos[i], task.sim.qvel[i], task.q_target[i])
                rec["qacc"][k, i] = cops[i].data.qacc

        record(0, task.command.copy())
        for k in range(1, T):
            active = task.command.copy()
            obs, _, terminated, truncated, _ = task.step(policy(obs))
            for i in np.flatnonzero(terminated):
                falls[i] += 1
                fall_times[i].append(k * task.spec.control_dt)
            done = terminated | truncated
            # a robot that ended this step was reset inside it: the sample is its next round's first state
            record(k, np.where(done[:, None], task.command, active))
            nxt = scenario.commands(ids, round_index, task.episode_step, task.state.p_world_trunk, task.state.yaw)
            task.set_commands(ids, nxt)
        traces = []
        for i in range(n):
            traces.append(
                Trace(
                    name=f"{scenario.name} env {i}",
                    kind="policy",
                    dt=task.spec.control_dt,
                    qpos=rec["qpos"][:, i].copy(),
                    qvel=rec["qvel"][:, i].copy(),
                    command=rec["command"][:, i].copy(),
                    gait_time=rec["gait_time"][:, i].copy(),
                    contact=rec["force"][:, i] > threshold,
                    segment=rec["segment"][:, i].copy(),
                    falls=int(falls[i]),
                    gait=cfg.gait,
                    p_world_cop=rec["cop"][:, i].copy(),
                    foot_force=rec["force"][:, i].copy(),
                    qacc=rec["qacc"][:, i].copy(),
                    targets=rec["targets"][:, i].copy(),
                    target_sides=rec["target_sides"][:, i].copy(),
                    footsteps=scenario.footsteps,
                    footstep_sides=scenario.footstep_sides,
                    has_switches=scenario.has_switches,
                    fall_times=fall_times[i],
                )
            )
        return traces
    finally:
        task.close()


# ---------------------------------------------------------------------------------------- analysis


def trunk_roll_pitch(qpos: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pelvis roll, pitch and yaw ``(T,)`` [rad] from MuJoCo ``qpos`` ``(T, 17)`` (ZYX Euler angles)."""
    R = Rotation.from_quat(qpos[:, 3:7], scalar_first=True).as_matrix()
    roll = np.arctan2(R[:, 2, 1], R[:, 2, 2])
    pitch = np.arcsin(np.clip(-R[:, 2, 0], -1.0, 1.0))
    yaw = np.arctan2(R[:, 1, 0], R[:, 0, 0])
    return roll, pitch, yaw


def heading_velocity(qpos: np.ndarray, qvel: np.ndarray) -> np.ndarray:
    """``(T, 3)`` trunk (vx, vy) in the heading frame [m/s] and the world yaw rate ωz [rad/s] (the task's)."""
    R = Rotation.from_quat(qpos[:, 3:7], scalar_first=True).as_matrix()
    yaw = np.arctan2(R[:, 1, 0], R[:, 0, 0])
    c, s = np.cos(yaw), np.sin(yaw)
    v = qvel[:, 0:2]
    v_heading = np.stack([c * v[:, 0] + s * v[:, 1], -s * v[:, 0] + c * v[:, 1]], axis=1)
    wz = np.einsum("nij,nj->ni", R, qvel[:, 3:6])[:, 2]
    return np.concatenate([v_heading, wz[:, None]], axis=1)


def tracking_errors(qpos: np.ndarray, qvel: np.ndarray, command: np.ndarray) -> np.ndarray:
    """``(T, 3)`` |vx − vx_cmd|, |vy − vy_cmd| [m/s] (heading frame), |ωz − ωz_cmd| [rad/s] (the task's definition)."""
    return np.abs(heading_velocity(qpos, qvel) - command)


def _segment_runs(segment: np.ndarray) -> list[slice]:
    """Slices of the runs of equal ``segment`` values."""
    edges = np.flatnonzero(np.diff(segment) != 0) + 1
    bounds = np.concatenate([[0], edges, [len(segment)]])
    return [slice(int(a), int(b)) for a, b in zip(bounds[:-1], bounds[1:], strict=True)]


def _support_margins(p_world_zmp: np.ndarray, T_feet: np.ndarray, contact: np.ndarray,
                     sole_size: tuple[float, float]) -> np.ndarray:
    """Signed distance [m] of each ZMP sample to its support polygon: > 0 inside, −inf in flight, NaN if no ZMP."""
    out = np.full(len(p_world_zmp), np.nan)
    for k, p in enumerate(p_world_zmp):
        if not np.all(np.isfinite(p)):
            continue
        poly = support_polygon(T_feet[k, 0], T_feet[k, 1], bool(contact[k, 0]), bool(contact[k, 1]), sole_size)
        out[k] = polygon_signed_distance(p, poly)
    return out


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
        foot_height: ``(T, 2)`` sole heights [m]; ``foot_height_target`` the gait function's targets [m].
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


_KIN: dict[int, RobotKinematics] = {}


def _kinematics() -> RobotKinematics:
    pid = os.getpid()
    if pid not in _KIN:
        _KIN[pid] = RobotKinematics()
    return _KIN[pid]


def _centroidal_zmp(com: np.ndarray, dh_lin: np.ndarray, dh_ang: np.ndarray, mass: float) -> np.ndarray:
    """``zmp_from_centroidal``, NaN where the floor would have to carry less than ``MIN_NORMAL_FORCE``."""
    fz = dh_lin[:, 2] + mass * GRAVITY
    with np.errstate(divide="ignore", invalid="ignore"):
        zmp = zmp_from_centroidal(com, dh_lin, dh_ang, mass)
    zmp[fz < MIN_NORMAL_FORCE] = np.nan
    return zmp


def centroidal_quantities(
    qpos: np.ndarray, qvel: np.ndarray, dt: float, segment: np.ndarray | None = None,
    kin: RobotKinematics | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Sole poses, CoM and centroidal ZMP along MuJoCo states, accelerations by finite differences.

    The velocities are MuJoCo's (converted to Pinocchio's local free-flyer convention, where ``a = v̇``
    component-wise); the accelerations are their central differences within each segment.

    Args:
        qpos: ``(T, 17)`` MuJoCo positions.
        qvel: ``(T, 16)`` MuJoCo velocities.
        dt: Sample period [s].
        segment: ``(T,)`` segment ids (differences never cross a boundary); None: one segment.
        kin: Pinocchio model (a cached default if None).

    Returns:
        ``(T_feet (T, 2, 4, 4), p_world_com (T, 3) [m], p_world_zmp (T, 2) [m])``.
    """
    kin = kin or _kinematics()
    q, v = kin.from_mujoco(qpos, qvel)
    assert v is not None
    a = np.zeros_like(v)
    for run in _segment_runs(np.zeros(len(q)) if segment is None else segment):
        if run.stop - run.start >= 2:
            a[run] = np.gradient(v[run], dt, axis=0)
    model, data = kin.model, kin.data
    T = len(q)
    com, dh_lin, dh_ang = np.empty((T, 3)), np.empty((T, 3)), np.empty((T, 3))
    feet = np.empty((T, 2, 4, 4))
    fids = [kin.foot_frame_ids[side] for side in SIDES]
    for t in range(T):
        pin.computeCentroidalMomentumTimeVariation(model, data, q[t], v[t], a[t])
        com[t] = data.com[0]
        dh_lin[t] = data.dhg.linear
        dh_ang[t] = data.dhg.angular
        pin.updateFramePlacements(model, data)
        for s, fid in enumerate(fids):
            feet[t, s] = data.oMf[fid].homogeneous
    return feet, com, _centroidal_zmp(com, dh_lin, dh_ang, kin.mass)


def exact_zmp(qpos: np.ndarray, qvel: np.ndarray, qacc: np.ndarray, kin: RobotKinematics | None = None) -> np.ndarray:
    """Centroidal ZMP ``(T, 2)`` [m] with MuJoCo's own accelerations instead of finite differences.

    MuJoCo's free-joint ``qacc`` is ``[p̈ (world), ω̇ (trunk)]``; Pinocchio's local ``a`` is
    ``[d/dt(R^T ṗ) = R^T p̈ − ω × v, ω̇]``. Equal to the CoP when both models agree (a model check).
    """
    kin = kin or _kinematics()
    q, v = kin.from_mujoco(qpos, qvel)
    _, a = kin.from_mujoco(qpos, qacc)  # rotates p̈ into the trunk frame and permutes the joints
    assert v is not None and a is not None
    a[:, 0:3] -= np.cross(v[:, 3:6], v[:, 0:3])
    model, data = kin.model, kin.data
    T = len(q)
    com, dh_lin, dh_ang = np.empty((T, 3)), np.empty((T, 3)), np.empty((T, 3))
    for t in range(T):
        pin.computeCentroidalMomentumTimeVariation(model, data, q[t], v[t], a[t])
        com[t] = data.com[0]
        dh_lin[t] = data.dhg.linear
        dh_ang[t] = data.dhg.angular
    return _centroidal_zmp(com, dh_lin, dh_ang, kin.mass)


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


def _wrap(angle: np.ndarray) -> np.ndarray:
    return (angle + np.pi) % (2.0 * np.pi) - np.pi


def analyze_trace(trace: Trace, sole_size: tuple[float, float] | None = None,
                  kin: RobotKinematics | None = None) -> TraceAnalysis:
    """Derive the per-sample quantities of a trace (see :class:`TraceAnalysis`).

    Args:
        trace: The rollout.
        sole_size: Sole (length, width) [m]; the robot spec's if None.
        kin: Pinocchio model (a cached default if None).
    """
    size = sole_size or default_spec().sole_size
    T = len(trace)
    feet, com, zmp = centroidal_quantities(trace.qpos, trace.qvel, trace.dt, trace.segment, kin)
    contact = trace.contact.astype(bool)
    margin_c = _support_margins(zmp, feet, contact, size)
    margin_cop = None if trace.p_world_cop is None else _support_margins(trace.p_world_cop, feet, contact, size)
    margin_plan = None if trace.zmp_planned is None else _support_margins(trace.zmp_planned, feet, contact, size)
    roll, pitch, _ = trunk_roll_pitch(trace.qpos)
    start = np.zeros(T, dtype=bool)
    start[0] = True
    start[1:] = trace.segment[1:] != trace.segment[:-1]
    valid = ~start
    # samples since the start of their segment
    since = np.zeros(T, dtype=np.int64)
    for run in _segment_runs(trace.segment):
        since[run] = np.arange(run.stop - run.start)
    transient = int(round(START_TRANSIENT_S / trace.dt))
    steady = valid & (since >= transient)
    switch = np.zeros(T, dtype=bool)
    if trace.has_switches:
        changed = np.any(np.abs(np.diff(trace.command, axis=0)) > 1e-9, axis=1)
        switch[1:] = changed & valid[1:]
    window = np.zeros(T, dtype=bool)
    half = int(round(SWITCH_WINDOW_S / trace.dt))
    for k in np.flatnonzero(switch):
        lo, hi = max(0, k - half), min(T, k + half + 1)
        window[lo:hi] |= trace.segment[lo:hi] == trace.segment[k]
    window &= steady
    td_index, td_side = _touchdowns(contact, trace.segment)
    R_land = feet[td_index, td_side, :3, :3]
    p_land = feet[td_index, td_side, :2, 3]
    yaw_land = np.arctan2(R_land[:, 1, 0], R_land[:, 0, 0])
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
                yaw_plan[m] = abs(float(_wrap(yaw_land[m] - same[j, 2])))
    return TraceAnalysis(
        trace=trace,
        T_feet=feet,
        com=com,
        zmp_centroidal=zmp,
        zmp_exact=None if trace.qacc is None else exact_zmp(trace.qpos, trace.qvel, trace.qacc, kin),
        margin_centroidal=margin_c,
        margin_contact=margin_cop,
        margin_planned=margin_plan,
        foot_height=feet[:, :, 2, 3],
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


# ---------------------------------------------------------------------------------------- summary


def _nan_stat(x: np.ndarray, fn: str, q: float = 50.0) -> float:
    x = np.asarray(x, dtype=np.float64)
    x = x[np.isfinite(x)]
    if not len(x):
        return math.nan
    if fn == "mean":
        return float(x.mean())
    if fn == "rms":
        return float(np.sqrt(np.mean(x**2)))
    return float(np.percentile(x, q))


def _zmp_stats(margins: list[np.ndarray]) -> dict[str, float] | None:
    """Inside share (within ``ZMP_EDGE_TOL``; flight counts as outside), on-edge share, margin p5 / median / min [m]."""
    if not margins:
        return None
    m = np.concatenate(margins)
    m = m[~np.isnan(m)]  # samples without a ZMP (no contact force) do not count
    if not len(m):
        return None
    finite = m[np.isfinite(m)]
    return {
        "inside_frac": float(np.mean(m >= -ZMP_EDGE_TOL)),
        "on_edge_frac": float(np.mean(np.abs(m) <= ZMP_EDGE_TOL)),
        "margin_p5": _nan_stat(finite, "p", 5.0),
        "margin_median": _nan_stat(finite, "p", 50.0),
        "margin_min": float(finite.min()) if len(finite) else math.nan,
        "flight_frac": float(np.mean(np.isinf(m))),
        "samples": int(len(m)),
    }


def _apex(height: np.ndarray, target: np.ndarray, mask: np.ndarray) -> float:
    """Mean over scheduled swings (runs of target > 0 within ``mask``) of the highest sole height [m]."""
    swing = (target > 0.0) & mask
    edges = np.flatnonzero(np.diff(np.concatenate([[0], swing.astype(np.int8), [0]])))
    peaks = [height[a:b].max() for a, b in zip(edges[::2], edges[1::2], strict=True) if b - a >= 2]
    return float(np.mean(peaks)) if peaks else math.nan


def _sway(analyses: Sequence[TraceAnalysis]) -> dict[str, float]:
    """Pelvis roll/pitch sway [rad]: RMS deviation from each trace's steady mean, overall and around switches."""
    dev_all, dev_switch, dev_straight, dev_steady = [], [], [], []
    for a in analyses:
        steady = a.steady
        if not steady.any():
            continue
        r0, p0 = a.roll[steady].mean(), a.pitch[steady].mean()
        dev = (a.roll - r0) ** 2 + (a.pitch - p0) ** 2
        dev_all.append(dev[steady])
        if a.trace.has_switches:
            calm = steady & ~a.switch_window
            cmd = a.trace.command
            straight = calm & (np.abs(cmd[:, 1]) < 1e-9) & (np.abs(cmd[:, 2]) < 1e-9) & (np.abs(cmd[:, 0]) > 1e-9)
            dev_switch.append(dev[a.switch_window])
            dev_straight.append(dev[straight])
            dev_steady.append(dev[calm])

    def rms(parts: list[np.ndarray]) -> float:
        x = np.concatenate(parts) if parts else np.zeros(0)
        return float(np.sqrt(x.mean())) if len(x) else math.nan

    switch = rms(dev_switch)
    straight = rms(dev_straight)
    baseline = straight if math.isfinite(straight) else rms(dev_steady)
    ratio = switch / baseline if math.isfinite(switch) and math.isfinite(baseline) and baseline > 0 else math.nan
    return {
        "sway_rms": rms(dev_all),
        "sway_switch": switch,
        "sway_straight": baseline,
        "sway_baseline": "straight" if math.isfinite(straight) else ("steady" if math.isfinite(baseline) else None),
        "sway_switch_over_straight": ratio,
    }


def summarize(analyses: Sequence[TraceAnalysis], episodes: int | None = None) -> dict[str, Any]:
    """Pool analyses into the flat metrics dict of ``metrics.json`` (NaN where not applicable).

    The headline ZMP (``zmp_*``) is the contact-force ZMP when the traces have contact forces (MuJoCo
    rollouts), else the centroidal one (kinematic replays); both, and placo's, are under ``zmp``.
    """
    traces = [a.trace for a in analyses]
    valid = [a.valid for a in analyses]
    err = np.concatenate([a.tracking_err[v] for a, v in zip(analyses, valid, strict=True)])
    has_contact = all(t.p_world_cop is not None for t in traces)
    centroidal = _zmp_stats([a.margin_centroidal[v] for a, v in zip(analyses, valid, strict=True)])
    contact = _zmp_stats([a.margin_contact[v] for a, v in zip(analyses, valid, strict=True)
                          if a.margin_contact is not None]) if has_contact else None
    planned = _zmp_stats([a.margin_planned[v] for a, v in zip(analyses, valid, strict=True)
                          if a.margin_planned is not None])
    primary = contact if has_contact else centroidal

    def distances(first: str, second: str) -> np.ndarray | None:
        """Per-sample distances between two ZMPs (attribute names of the analysis or of its trace)."""
        parts = []
        for a, v in zip(analyses, valid, strict=True):
            x = getattr(a, first, None) if hasattr(a, first) else getattr(a.trace, first)
            y = getattr(a, second, None) if hasattr(a, second) else getattr(a.trace, second)
            if x is not None and y is not None:
                keep = v & np.all(np.isfinite(x), axis=1) & np.all(np.isfinite(y), axis=1)
                if a.trace.p_world_cop is not None:  # without contact force the ZMP is undefined (f_z ≈ 0)
                    keep &= np.all(np.isfinite(a.trace.p_world_cop), axis=1)
                parts.append(np.linalg.norm(x[keep] - y[keep], axis=1))
        return np.concatenate(parts) if parts else None

    def diff_rms(other: str, first: str = "zmp_centroidal") -> float:
        d = distances(first, other)
        return math.nan if d is None else _nan_stat(d, "rms")

    def diff_p95(other: str, first: str = "zmp_centroidal") -> float:
        d = distances(first, other)
        return math.nan if d is None else _nan_stat(d, "p", 95.0)

    h = np.concatenate([a.foot_height[v] for a, v in zip(analyses, valid, strict=True)])
    h_tar = np.concatenate([a.foot_height_target[v] for a, v in zip(analyses, valid, strict=True)])
    apex_l = [_apex(a.foot_height[:, 0], a.foot_height_target[:, 0], a.valid) for a in analyses]
    apex_r = [_apex(a.foot_height[:, 1], a.foot_height_target[:, 1], a.valid) for a in analyses]
    apex_left, apex_right = _nan_stat(np.array(apex_l), "mean"), _nan_stat(np.array(apex_r), "mean")
    asym = abs(apex_left - apex_right) / (0.5 * (apex_left + apex_right)) if apex_left + apex_right > 0 else math.nan
    err_target = np.concatenate([a.td_err_target for a in analyses]) if analyses else np.zeros(0)
    err_plan = np.concatenate([a.td_err_planned for a in analyses]) if analyses else np.zeros(0)
    yaw_plan = np.concatenate([a.td_yaw_err_planned for a in analyses]) if analyses else np.zeros(0)
    planned_steps = any(t.footsteps is not None for t in traces)
    landing = err_plan if planned_steps else err_target
    com = np.concatenate([a.com[v] for a, v in zip(analyses, valid, strict=True)])
    segments = sum(len(np.unique(a.trace.segment[a.valid])) for a in analyses)
    falls = sum(t.falls for t in traces)
    sway = _sway(analyses)
    steps = [int(v.sum()) for v in valid]
    metrics: dict[str, Any] = {
        "schema": SCHEMA,
        "falls": int(falls),
        "episodes": int(episodes if episodes is not None else len(traces)),
        "rounds": int(segments),
        "steps_per_episode": int(max(steps)) if steps else 0,
        "falls_per_round": falls / segments if segments else math.nan,
        "first_fall_s": min((t.fall_times[0] for t in traces if t.fall_times), default=math.nan),
        "vx_abs_err": _nan_stat(err[:, 0], "mean"),
        "vy_abs_err": _nan_stat(err[:, 1], "mean"),
        "wz_abs_err": _nan_stat(err[:, 2], "mean"),
        "zmp_source": "contact" if has_contact else "centroidal",
        "zmp_inside_frac": primary["inside_frac"] if primary else math.nan,
        "zmp_margin_p5": primary["margin_p5"] if primary else math.nan,
        "zmp_margin_median": primary["margin_median"] if primary else math.nan,
        "foot_height_rms": _nan_stat((h - h_tar).ravel(), "rms"),
        "foot_height_rms_left": _nan_stat(h[:, 0] - h_tar[:, 0], "rms"),
        "foot_height_rms_right": _nan_stat(h[:, 1] - h_tar[:, 1], "rms"),
        "swing_apex_left": apex_left,
        "swing_apex_right": apex_right,
        "foot_height_asymmetry": asym,
        "footstep_err_median": _nan_stat(landing, "p", 50.0),
        "footstep_err_p95": _nan_stat(landing, "p", 95.0),
        "footstep_err_reference": "planned" if planned_steps else ("task_targets" if len(err_target) else None),
        "footstep_target_err_median": _nan_stat(err_target, "p", 50.0),
        "footstep_yaw_err_median": _nan_stat(yaw_plan, "p", 50.0),
        "touchdowns": int(len(landing)),
        **sway,
        "com_z_mean": _nan_stat(com[:, 2], "mean"),
        "com_z_std": float(np.std(com[:, 2])) if len(com) else math.nan,
        "zmp": {
            "contact": contact,
            "centroidal": centroidal,
            "planned": planned,
            "centroidal_vs_contact_rms": diff_rms("p_world_cop"),
            "centroidal_vs_contact_p95": diff_p95("p_world_cop"),
            "centroidal_vs_planned_rms": diff_rms("zmp_planned"),
            "centroidal_vs_planned_p95": diff_p95("zmp_planned"),
            "centroidal_vs_stored_rms": diff_rms("zmp_reference"),
            "exact_vs_contact_rms": diff_rms("p_world_cop", "zmp_exact"),
            "exact_vs_contact_p95": diff_p95("p_world_cop", "zmp_exact"),
            "centroidal_vs_exact_rms": diff_rms("zmp_exact"),
        },
    }
    return metrics


def _jsonable(obj: Any) -> Any:
    """NaN and ±inf → None, numpy scalars and arrays → Python."""
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        value = float(obj)
        return value if math.isfinite(value) else None
    if isinstance(obj, Path):
        return str(obj)
    return obj


def save_metrics(path: str | Path, metrics: dict[str, Any]) -> Path:
    """Write ``metrics`` as JSON (NaN → null) and return the path."""
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(_jsonable(metrics), indent=1, allow_nan=False) + "\n")
    return out


def _nanmean0(x: np.ndarray) -> np.ndarray:
    """Mean over axis 0 ignoring NaN; NaN (without a warning) where a column has none."""
    count = np.sum(np.isfinite(x), axis=0)
    total = np.nansum(x, axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(count > 0, total / np.maximum(count, 1), np.nan)


def _save_curves(path: Path, analyses: Sequence[TraceAnalysis]) -> Path:
    """Per-sample curves of an analysis for ``--compare`` overlays (``curves.npz``)."""
    a0 = analyses[0]
    T = min(len(a.trace) for a in analyses)
    err = np.stack([a.tracking_err[:T] for a in analyses])
    valid = np.stack([a.valid[:T] for a in analyses])
    err = np.where(valid[..., None], err, np.nan)
    margins = np.concatenate([(a.margin_contact if a.margin_contact is not None else a.margin_centroidal)[a.valid]
                              for a in analyses])
    np.savez_compressed(
        path,
        t=a0.t[:T],
        tracking_err_mean=_nanmean0(err),
        com=a0.com,
        foot_height=a0.foot_height,
        margins=margins[np.isfinite(margins)],
    )
    return path


# ------------------------------------------------------------------------------------- top level


def evaluate_policy(
    policy_path: str | Path,
    scenario: str | Scenario = "straight",
    episodes: int = 3,
    steps: int = 1800,
    seed: int = 0,
    task_overrides: dict[str, Any] | None = None,
) -> tuple[dict[str, Any], list[TraceAnalysis], Scenario]:
    """Roll a policy out on a scenario and analyse it: ``(metrics, analyses, scenario)``; writes nothing.

    ``task_overrides`` go on top of the policy's training task config (e.g. ``{"physics_dt": 0.002}``
    to evaluate a policy trained at 250 Hz physics at the paper's 500 Hz).

    Raises:
        FileNotFoundError: No policy file (one line).
        ValueError: Not an ONNX policy, or its sizes do not fit the task (one line).
    """
    from biped.play import OnnxPolicy, resolve_policy

    t0 = time.perf_counter()
    onnx_path, task_cfg = resolve_policy(policy_path)
    policy = OnnxPolicy(onnx_path)
    sc = get_scenario(scenario, seed) if isinstance(scenario, str) else scenario
    traces = rollout_scenario(policy, sc, episodes, steps, {**(task_cfg or {}), **(task_overrides or {})}, seed)
    analyses = [analyze_trace(tr) for tr in traces]
    metrics = summarize(analyses, episodes)
    metrics["source"] = {"kind": "policy", "path": str(onnx_path), "obs_dim": int(policy.obs_dim)}
    metrics["scenario"] = sc.as_dict()
    metrics["seed"] = seed
    metrics["task_overrides"] = dict(task_overrides or {})
    metrics["wall_time_s"] = time.perf_counter() - t0
    return metrics, analyses, sc


def analyze_policy(
    policy_path: str | Path,
    scenario: str | Scenario = "straight",
    episodes: int = 3,
    steps: int = 1800,
    seed: int = 0,
    out_dir: str | Path | None = None,
    run_dir: str | Path | None = None,
    figures: bool = True,
    task_overrides: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """Roll a policy out on a scenario, analyse it and (with ``out_dir``) write metrics, report and figures.

    Args:
        policy_path: ``policy.onnx``, or a run / policy folder holding it (and its ``config.json``).
        scenario: A scenario name or object.
        episodes: Robots, batched in one task.
        steps: Policy steps per robot (1800 = 3 rounds of 600).
        seed: Task and scenario seed.
        out_dir: Output folder (nothing is written if None).
        run_dir: Training run folder whose ``metrics.csv`` is plotted (default: the policy's folder if it has one).
        figures: Write the PNG figures.
        task_overrides: Task config keys on top of the policy's training config.

    Returns:
        The metrics dict (also in ``out_dir/metrics.json``).

    Raises:
        FileNotFoundError: No policy file (one line).
        ValueError: Not an ONNX policy, or its sizes do not fit the task (one line).
    """
    metrics, analyses, sc = evaluate_policy(policy_path, scenario, episodes, steps, seed, task_overrides)
    if run_dir is None and Path(policy_path).is_dir() and (Path(policy_path) / "metrics.csv").is_file():
        run_dir = policy_path
    if out_dir is not None:
        grid = sc.route.grid if sc.route is not None else None
        write_analysis(Path(out_dir), metrics, analyses, grid, run_dir, figures,
                       title=f"Policy on scenario `{sc.name}`")
    return metrics


def analyze_reference(
    dataset_path: str | Path,
    episodes: int = 3,
    out_dir: str | Path | None = None,
    run_dir: str | Path | None = None,
    figures: bool = True,
) -> dict[str, Any]:
    """Analyse the first ``episodes`` walks of a reference dataset: kinematic replay, with PD replay falls.

    ZMP, COM, feet and landings come from the kinematic replay (centroidal ZMP beside the placo ZMP);
    ``falls`` counts the walks whose open-loop PD-tracked replay (``biped.playback.pd_replay``) fell.

    Raises:
        reference.dataset.DatasetError: Missing or invalid dataset (a ``ValueError``, one line).
    """
    from biped.playback import pd_replay
    from reference.dataset import load_dataset

    t0 = time.perf_counter()
    path = Path(dataset_path)
    if not path.exists():
        raise FileNotFoundError(f"{path}: no such reference dataset folder")
    dataset = load_dataset(path)
    count = min(max(1, episodes), dataset.n_trajectories)
    analyses, replays = [], []
    for i in range(count):
        analyses.append(analyze_trace(reference_trace((dataset, i))))
        replays.append(pd_replay((dataset, i)))
    metrics = summarize(analyses, count)
    metrics["falls"] = int(sum(r.fell for r in replays))
    metrics["falls_source"] = "open-loop PD-tracked replay"
    metrics["pd_replay"] = {
        "walks": count,
        "fell": int(sum(r.fell for r in replays)),
        "survived_s_mean": float(np.mean([r.survived_s for r in replays])),
        "duration_s_mean": float(np.mean([r.duration_s for r in replays])),
        "per_walk": [r.as_dict() for r in replays],
    }
    metrics["source"] = {"kind": "reference", "path": str(path), "n_trajectories": dataset.n_trajectories}
    metrics["scenario"] = None
    metrics["wall_time_s"] = time.perf_counter() - t0
    if out_dir is not None:
        write_analysis(Path(out_dir), metrics, analyses, None, run_dir, figures, title="Reference walks")
    return metrics


def write_analysis(
    out: Path,
    metrics: dict[str, Any],
    analyses: Sequence[TraceAnalysis],
    grid: object = None,
    run_dir: str | Path | None = None,
    figures: bool = True,
    title: str | None = None,
    notes: Sequence[str] = (),
) -> list[Path]:
    """Write ``metrics.json``, ``curves.npz``, the figures (and training curves of ``run_dir``) and ``report.md``."""
    from biped import report

    out.mkdir(parents=True, exist_ok=True)
    paths = [save_metrics(out / "metrics.json", metrics), _save_curves(out / "curves.npz", analyses)]
    figs: list[Path] = []
    if figures:
        figs = report.analysis_figures(out, analyses, grid=grid)
        if run_dir is not None:
            figs += report.training_figures(run_dir, out)
    paths.append(report.write_report(out / "report.md", metrics, figs, title=title, notes=notes))
    return paths + figs


def compare_dirs(dirs: Sequence[str | Path], out_dir: str | Path) -> dict[str, Any]:
    """Put run folders (``metrics.csv``) and analyze outputs (``metrics.json``) side by side.

    Writes ``compare.md`` (a table), ``compare.json`` and overlaid curves (``compare_training.png`` for run
    folders, ``compare_analysis.png`` for analyze outputs) into ``out_dir``.

    Raises:
        FileNotFoundError: A folder is missing or holds neither file (one line).
    """
    from biped import report

    entries = []
    for d in dirs:
        p = Path(d)
        if not p.is_dir():
            raise FileNotFoundError(f"{p}: no such folder")
        if not (p / "metrics.json").is_file() and not (p / "metrics.csv").is_file():
            raise FileNotFoundError(f"{p}: neither a run folder (metrics.csv) nor an analyze output (metrics.json)")
        entries.append(p)
    return report.write_compare(entries, Path(out_dir))


# -------------------------------------------------------------------------------------------- CLI


def add_analyze_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``biped analyze``."""
    src = parser.add_mutually_exclusive_group()
    src.add_argument("--policy", default=None, help="policy.onnx, or a run / policy folder holding it")
    src.add_argument("--reference", default=None, metavar="DATASET", help="reference dataset folder: analyse its walks")
    src.add_argument("--compare", nargs="+", default=None, metavar="DIR",
                     help="run folders and/or analyze outputs to put side by side")
    parser.add_argument("--scenario", choices=SCENARIOS, default="straight", help="policy scenario (default straight)")
    parser.add_argument("--episodes", type=int, default=3,
                        help="robots, batched (policy), or walks (reference); default 3")
    parser.add_argument("--steps", type=int, default=1800, help="policy steps per episode (default 1800 = 3 x 600)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--run", default=None, metavar="DIR", help="training run folder: plot its metrics.csv")
    parser.add_argument("--task", type=json_object_arg, default={}, metavar="JSON",
                        help="policy: task config overrides on top of its training config (JSON or file)")
    parser.add_argument("--out", default=None, help="output folder (default runs/analyze/<scenario|reference|compare>)")
    parser.add_argument("--no-figures", action="store_true", help="metrics.json and report.md only")
    parser.add_argument("--json", action="store_true", help="print metrics.json to stdout")


def _fmt(value: Any, scale: float = 1.0, digits: int = 3, unit: str = "") -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "n/a"
    return f"{value * scale:.{digits}f}{' ' + unit if unit else ''}"


def run_analyze(args: argparse.Namespace) -> int:
    """Run ``biped analyze``; raises ``ValueError`` / ``FileNotFoundError`` with one-line messages (exit 2)."""
    t0 = time.perf_counter()
    if args.episodes < 1 or args.steps < 1:
        raise ValueError(f"--episodes and --steps must be >= 1, got {args.episodes} and {args.steps}")
    if args.run is not None and not (Path(args.run) / "metrics.csv").is_file():
        raise FileNotFoundError(f"{args.run}: not a run folder (no metrics.csv)")
    if args.compare:
        out = Path(args.out or "runs/analyze/compare")
        result = compare_dirs(args.compare, out)
        if args.json:
            print(json.dumps(_jsonable(result)))
        else:
            print(f"compared {len(args.compare)} folders: {out / 'compare.md'}")
        return 0
    if args.policy is None and args.reference is None:
        if args.run is None:
            raise ValueError("give --policy PATH, --reference DATASET, --compare DIR... or --run DIR")
        from biped import report

        out = Path(args.out or "runs/analyze/training")
        figs = report.training_figures(args.run, out)
        print("\n".join(str(p) for p in figs))
        return 0
    if args.policy is not None:
        out = Path(args.out or f"runs/analyze/{args.scenario}")
        metrics = analyze_policy(args.policy, args.scenario, args.episodes, args.steps, args.seed, out, args.run,
                                 not args.no_figures, args.task)
    else:
        out = Path(args.out or "runs/analyze/reference")
        metrics = analyze_reference(args.reference, args.episodes, out, args.run, not args.no_figures)
    if args.json:
        print(json.dumps(_jsonable(metrics)))
        return 0
    print(f"{out}/metrics.json, report.md and figures written ({time.perf_counter() - t0:.1f} s)")
    print(f"falls {metrics['falls']} in {metrics['episodes']} episodes; |err| vx "
          f"{_fmt(metrics['vx_abs_err'], unit='m/s')}, vy {_fmt(metrics['vy_abs_err'], unit='m/s')}, wz "
          f"{_fmt(metrics['wz_abs_err'], unit='rad/s')}")
    print(f"ZMP ({metrics['zmp_source']}) inside {_fmt(metrics['zmp_inside_frac'], 100, 1, '%')}, margin p5 "
          f"{_fmt(metrics['zmp_margin_p5'], 100, 1, 'cm')}, median {_fmt(metrics['zmp_margin_median'], 100, 1, 'cm')}; "
          f"foot height RMS {_fmt(metrics['foot_height_rms'], 100, 1, 'cm')}; landing error median "
          f"{_fmt(metrics['footstep_err_median'], 100, 1, 'cm')}; sway switch/straight "
          f"{_fmt(metrics['sway_switch_over_straight'], 1, 2)}")
    return 0
