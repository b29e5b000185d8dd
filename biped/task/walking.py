"""The omnidirectional walking task (§4.6, §5.1, Table 2): a batched MDP over ``BatchedSim``.

One module, one task, as in MuJoCo Playground: the typed config is ``biped.task.config``, the
observation ``biped.task.observation``, the reward table ``biped.task.rewards``, and
:class:`OmniWalkTask` owns the batched state and the order of a step.

Per policy step (50 Hz): the action ``a ∈ [-1, 1]^J`` (``J`` leg joints: 10 for the built-in robot, 12 with
ankle roll; ``TaskConfig.robot``) is an increment of the joint targets
(Eq. 19), ``q_tar,t = clip(q_tar,t-1 + action_scale · a, joint range)``; the targets are held for the
step's physics substeps by MuJoCo's position actuators (implicit PD, torque clipped to the joints' peak torques).

Commands ``(vx, vy, ωz)`` are in the heading frame. From the command the task integrates a reference
pelvis path ``p_ref, ψ_ref`` (``biped.task.path``); the target footsteps are the sole poses on it at the
gait function's touch-down times (§4.2). A reference dataset (``reference.dataset``) can supply initial
states and commands instead of the uniform sampler.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, Any

import numpy as np
from scipy.spatial.transform import Rotation

from biped.core.falls import is_fallen
from biped.core.frames import yaw_from_matrix
from biped.core.periods import CONTROL_DT
from biped.core.robot import RobotSpec
from biped.core.robots import UNNAMED_ROBOT, check_same_robot
from biped.sim.randomization import delays
from biped.task.commands import level_commands, sample_commands
from biped.task.config import TaskConfig
from biped.task.history import ObservationHistory, history_layout
from biped.task.observation import flatten, observation_layout, observation_terms
from biped.task.path import advance_path, limit_path_lag
from biped.task.privileged import PrivilegedObservation, actor_obs_dim
from biped.task.readout import Sensed, SensorReadout
from biped.task.rewards import REWARDS, RewardInputs, reward_terms
from biped.task.sensing import Sensing
from biped.task.starts import InitialStates, default_starts, reference_starts, resolve_dataset, stand_starts
from biped.task.state import TaskState, compute_state
from biped.task.world import build_world

if TYPE_CHECKING:

    from reference.dataset import ReferenceDataset


#: The rows of every robot: :meth:`OmniWalkTask.step` is one group of all of them.
ALL_ROWS = slice(None)

#: Spacing [m] of the points of a sole's face a start is lifted by: a sole tilted by up to 0.2 rad across a
#: square's edge stays within 1 mm of the ground between them (``SensorReadout.sole_face_points``).
START_SOLE_SPACING = 0.004


class OmniWalkTask:
    """``num_envs`` robots walking to commanded velocities and footsteps; batched numpy in, numpy out."""

    def __init__(self, cfg: TaskConfig, spec: RobotSpec | None = None,
                 dataset: ReferenceDataset | None = None) -> None:
        self.cfg = cfg
        self.robot = robot = cfg.robot
        self.spec = spec = spec or robot.spec
        if spec.joint_names != robot.spec.joint_names:
            raise ValueError(f"OmniWalkTask: the spec's joints {spec.joint_names} are not robot "
                             f"{robot.name!r}'s {robot.spec.joint_names}")
        self.rng = np.random.default_rng(cfg.seed)
        self.dataset = dataset if dataset is not None else resolve_dataset(cfg.reference_dataset, cfg.robot)
        if dataset is not None:
            check_same_robot(f"reference dataset {dataset.path}", dataset.meta.get("robot", UNNAMED_ROBOT),
                             dataset.meta.get("robot_hash"), robot, dataset.meta.get("robot_files"))
        base, models, self.terrain, self.pushes, self.sim = build_world(cfg, spec, self.rng)
        dr = cfg.domain_randomization
        self.sensing = Sensing(cfg.observation, cfg.velocity_estimate_tau, cfg.velocity_estimate_noise, dr,
                               cfg.num_envs, CONTROL_DT, self.rng)
        #: the actor's past reports, stacked after its current one (``biped.task.history``)
        self.history = ObservationHistory(cfg.num_envs, cfg.observation_history)
        #: the critic's privileged blocks after the actor's observation (None: the critic sees the actor's)
        self.privileged = (PrivilegedObservation(base, models, self.terrain, self.pushes, self.sensing,
                                                 robot.dims.length_scale)
                           if cfg.critic_observation == "privileged" else None)
        self.model = base
        self.num_envs = n = cfg.num_envs
        self.action_dim = spec.num_joints
        #: the reward terms this task computes, in the reward table's order (those with a scale)
        self.reward_terms = tuple(name for name in REWARDS if name in cfg.reward_scales)
        self._zmp = "zmp_margin" in self.reward_terms  # the one term that needs the ZMP, computed for it only
        self.readout = SensorReadout(base, spec)
        #: the left sole centre in the pelvis path frame at the standing pose [m] (the right one mirrored)
        self._p_path_sole = (robot.dims.sole_forward, robot.dims.hip_lateral)
        self._lower, self._upper = spec.array("lower"), spec.array("upper")
        self._peak = spec.array("peak_torque")
        self._delay = delays(n, self.rng, dr.action_delay_steps, dr.enabled)
        self._init_batched_state(n)
        obs = self.reset()
        actor = history_layout(observation_layout(self.sensing.kept(self._observation_terms(self.state))),
                               cfg.observation_history)
        end = max(block.stop for block in actor.values())
        privileged = observation_layout(self._privileged_terms(self.state, ALL_ROWS))
        #: the observation's blocks: the actor's report and its past, then the critic's privileged ones (if any)
        self.obs_layout = {**actor, **{k: slice(v.start + end, v.stop + end) for k, v in privileged.items()}}
        self.obs_dim = obs.shape[1]
        #: the actor's prefix of the observation: what the sensors give, the exported policy's input
        self.actor_obs_dim = actor_obs_dim(self.obs_layout)

    def _init_batched_state(self, n: int) -> None:
        """The task's per-robot arrays at their values before the first reset, and its hooks."""
        spec = self.spec
        self.q_target = np.tile(spec.nominal_q(), (n, 1))
        self._target_history = np.repeat(self.q_target[:, None], int(self._delay.max(initial=0)) + 1, 1)
        self.last_action = np.zeros((n, self.action_dim))
        self.last_torque = np.zeros((n, self.action_dim))
        self._torque_valid = np.zeros(n, dtype=bool)
        self._last_contact = np.ones((n, 2), dtype=bool)  # soles in contact after the last step (left, right)
        self.command = np.zeros((n, 3))
        #: what a resampled command of env ids is drawn from (None: uniform over the task's range); the
        #: curriculum's env keeps each episode's commands inside its level's box (``TaskEnv``)
        self.command_sampler: Callable[[np.ndarray], np.ndarray] | None = None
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
        self._stepping: dict[tuple[int, int], tuple[np.ndarray, Any]] = {}  # rows started, not yet finished

    # -- state ----------------------------------------------------------------------------------------
    @property
    def state(self) -> TaskState:
        """The current ``TaskState`` (computed from the simulator after each step or reset)."""
        assert self._state is not None
        return self._state

    def _compute_state(self, ids: np.ndarray | slice | None = None) -> TaskState:
        """State of all robots, or of ``ids`` (indices or a slice) only."""
        sel = slice(None) if ids is None else ids
        qpos = self.sim.qpos[sel]
        ground_z = self.terrain.height(qpos[:, :2], sel)
        return compute_state(qpos, self.sim.qvel[sel], self.q_target[sel], self.command[sel], self.p_world_ref[sel],
                             self.yaw_ref[sel], self.gait_time[sel], self.cfg.gait, self._p_path_sole, ground_z)

    def _observation_terms(self, state: TaskState) -> dict[str, np.ndarray]:
        """The exact observation blocks of a state (``biped.task.observation``)."""
        return observation_terms(state, self.spec, self.robot.dims.stand_trunk_height, self.cfg.gait,
                                 self.cfg.include_joint_targets)

    def observation(self) -> np.ndarray:
        """``(N, obs_dim)`` float32 copy of what the robots observe now (their last step's or reset's)."""
        return self._obs.copy()

    def _privileged_terms(self, state: TaskState, rows: slice | np.ndarray) -> dict[str, np.ndarray]:
        """The critic's privileged blocks of the robots ``rows`` (``biped.task.privileged``; {} without them)."""
        return {} if self.privileged is None else self.privileged.terms(state, rows)

    def _observe(self, state: TaskState, rows: slice | np.ndarray, reset: bool) -> np.ndarray:
        """What the robots ``rows`` in ``state`` observe, flat: the report and its past, then any privileged blocks.

        The report is ``biped.task.sensing``'s (noise, latency), its past ``biped.task.history``'s; the critic's
        blocks are exact and undelayed.
        """
        report = self.sensing.delayed(flatten(self.sensing.blocks(self._observation_terms(state), rows, reset)),
                                      rows, reset)
        obs = self.history.stacked(report, rows, reset)
        privileged = self._privileged_terms(state, rows)
        return np.concatenate([obs, flatten(privileged)], axis=1) if privileged else obs

    # -- commands and initial states ------------------------------------------------------------------
    def sample_commands(self, n: int, rng: np.random.Generator | None = None) -> np.ndarray:
        """``(n, 3)`` commands uniform in ``[command_low, command_high]`` (drawn from ``rng``, default the task's)."""
        return sample_commands(self.rng if rng is None else rng, n, self.cfg.command_low, self.cfg.command_high)

    def level_commands(self, levels: np.ndarray, num_levels: int) -> np.ndarray:
        """Commands for curriculum levels (``biped.task.commands.level_commands``)."""
        return level_commands(self.rng, levels, num_levels, self.cfg.command_low, self.cfg.command_high)

    def set_commands(self, env_ids: np.ndarray, commands: np.ndarray) -> None:
        """Replace the commands of ``env_ids`` (the reference path continues from where it is)."""
        self.command[env_ids] = commands

    def default_initial_states(self, n: int, rng: np.random.Generator | None = None) -> InitialStates:
        """Default resets (:func:`biped.task.starts.default_starts`), drawn from ``rng`` (default the task's own)."""
        return default_starts(self, n, self.rng if rng is None else rng)

    def dataset_initial_states(self, traj_idx: np.ndarray, time_idx: np.ndarray) -> InitialStates:
        """Reference states, their equivalent commands and gait phases (:func:`biped.task.starts.reference_starts`)."""
        return reference_starts(self, traj_idx, time_idx)

    def stand_initial_states(self, n: int, rng: np.random.Generator | None = None) -> InitialStates:
        """Noisy stands (:func:`biped.task.starts.stand_starts`), drawn from ``rng`` (default the task's own)."""
        return stand_starts(self, n, self.rng if rng is None else rng)

    def reset(self, env_ids: np.ndarray | None = None, initial_states: InitialStates | None = None) -> np.ndarray:
        """Reset ``env_ids`` (all if None) to ``initial_states`` (default: :meth:`default_initial_states`).

        Returns the full ``(N, obs_dim)`` observation.
        """
        self._reset(np.arange(self.num_envs) if env_ids is None else np.asarray(env_ids, dtype=np.int64),
                    initial_states)
        return self._obs.copy()

    def _reset(self, ids: np.ndarray, initial_states: InitialStates | None = None) -> None:
        """:meth:`reset` of ``ids`` without the copy of the observation (a step reads its rows itself)."""
        if len(ids):
            init = initial_states or self.initial_state_fn(ids)
            self._apply_reset(ids, init)
        if self._state is None or len(ids) == self.num_envs:
            self._state = self._compute_state()
            self._obs = self._observe(self._state, ALL_ROWS, reset=True)
        elif len(ids):
            sub = self._compute_state(ids)
            for f in dataclasses.fields(sub):
                getattr(self._state, f.name)[ids] = getattr(sub, f.name)
            self._obs[ids] = self._observe(sub, ids, reset=True)

    def _apply_reset(self, ids: np.ndarray, init: InitialStates) -> None:
        n, legs = len(ids), self.action_dim
        shapes = (("qpos", init.qpos, (7 + legs, self.sim.nq)), ("qvel", init.qvel, (6 + legs, self.sim.nv)),
                  ("command", init.command, (3,)))
        for name, arr, widths in shapes:
            if np.ndim(arr) != 2 or len(arr) != n or np.shape(arr)[1] not in widths:
                shape = " or ".join(str((n, w)) for w in sorted(set(widths)))
                raise ValueError(f"reset: initial_states.{name} must have shape {shape}, got {np.shape(arr)}")
            if not np.all(np.isfinite(arr)):
                raise ValueError(f"reset: initial_states.{name} is not finite")
        try:  # a start of the legs alone (a reference's): the held joints at their stand, still
            qpos, qvel = self.robot.held.full(init.qpos, init.qvel)
        except ValueError as err:
            raise ValueError(f"reset: initial_states: {err}") from None
        qpos[:, 2] += self.terrain.height(qpos[:, :2], ids)  # the start's height is above the ground under it
        if init.lift_to_floor:
            # Joint noise, a flat sole on a slope or a tilted one across a square's edge can put part of a sole
            # inside the ground: lift the base by the lowest point of the soles' faces above the ground under it.
            sensors = self.sim.sensors_at(qpos, np.zeros((n, self.sim.nv)))
            face = self.readout.sole_face_points(sensors, START_SOLE_SPACING).reshape(n, -1, 3)
            qpos[:, 2] -= (face[..., 2] - self.terrain.height(face[..., :2], ids)).min(axis=1)
        self.sim.set_qpos_qvel(ids, qpos, qvel)
        self.terrain.follow(qpos[:, :2], ids, force=True)
        q_target = qpos[:, 7 : 7 + legs] if init.q_target is None else init.q_target
        self.q_target[ids] = np.clip(q_target, self._lower, self._upper)
        self._target_history[ids] = self.q_target[ids][:, None]
        self.last_action[ids] = 0.0
        self._torque_valid[ids] = False
        self._last_contact[ids] = True  # an episode's first step counts no touch-down
        self.command[ids] = init.command
        self.yaw_ref[ids] = yaw_from_matrix(Rotation.from_quat(qpos[:, 3:7], scalar_first=True).as_matrix())
        self.p_world_ref[ids] = qpos[:, :2]
        self.gait_time[ids] = init.gait_time
        self.episode_step[ids] = 0
        self.episode_return[ids] = 0.0
        self.pushes.reset(ids)

    # -- stepping -------------------------------------------------------------------------------------
    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """Apply ``(N, J)`` actions in [-1, 1]; returns ``obs, reward, terminated, truncated, info``.

        Ended robots are reset in the same call; ``info["final_obs"]`` holds their last observation
        (and the current one for the others), ``info["time_outs"]`` the truncations for bootstrapping,
        ``info["reward_terms"]`` each unscaled term, ``info["diverged"]`` the robots whose physics diverged.
        """
        self.step_async(actions, ALL_ROWS, background=False)
        return self.step_wait(ALL_ROWS)

    def step_async(self, actions: np.ndarray, rows: slice, background: bool = True) -> None:
        """Start the step of the robots ``rows`` (a slice) with their ``(n, J)`` actions.

        The physics runs on the simulator's background thread (``background``) while the caller works
        on other rows; :meth:`step_wait` finishes the step. A robot's step is the same whichever groups
        it is stepped in; what the task's shared generator draws (resets, pushes, commands) follows the
        order in which groups are finished.
        """
        t0 = time.perf_counter()
        n = len(range(*rows.indices(self.num_envs)))
        actions = self._check_actions(actions, n)
        ctrl = self.robot.held.controls(self._apply_actions(actions, rows))
        force = self.pushes.forces(rows)
        t1 = time.perf_counter()
        if background:
            self.sim.step_async(ctrl, rows, force)
            self._stepping[rows.indices(self.num_envs)[:2]] = (actions, None)
        else:
            self._stepping[rows.indices(self.num_envs)[:2]] = (actions, self.sim.step(ctrl, rows, force))
        t2 = time.perf_counter()
        self.timings["task"] += t1 - t0
        self.timings["physics"] += t2 - t1

    def step_wait(self, rows: slice) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """Finish the :meth:`step_async` of ``rows``: what :meth:`step` returns, for those robots."""
        key = rows.indices(self.num_envs)[:2]
        if key not in self._stepping:
            raise RuntimeError(f"step_wait: rows {key[0]}:{key[1]} were not started with step_async")
        t1 = time.perf_counter()
        actions, result = self._stepping.pop(key)
        if result is None:
            result = self.sim.step_wait(rows)
        t2 = time.perf_counter()
        self.pushes.schedule(self.episode_step[rows], rows, self.rng)
        self.terrain.follow(self.sim.qpos[rows, :2], rows)
        self._advance_clocks(rows)
        state = self._compute_state(rows)
        self._store_state(rows, state)
        sensed = self.readout.read(result.sensordata, self.cfg.contact_force_threshold, self._zmp)
        terminated = self._terminations(state, sensed, result.diverged)
        truncated = (self.episode_step[rows] >= self.cfg.episode_steps) & ~terminated
        terms, reward = self._rewards(state, actions, sensed, terminated, result.diverged, rows)
        self.last_action[rows] = actions
        self.last_torque[rows] = sensed.torque
        self._torque_valid[rows] = True
        self._last_contact[rows] = sensed.contact
        self.episode_return[rows] += reward
        obs = self._observe(state, rows, reset=False)
        obs[result.diverged] = 0.0
        self._obs[rows] = obs
        done = terminated | truncated
        info: dict[str, Any] = {
            "reward_terms": terms,
            "time_outs": truncated.copy(),
            "diverged": result.diverged.copy(),
            "final_obs": obs,
            "episode_return": np.where(done, self.episode_return[rows], np.nan),
            "episode_length": np.where(done, self.episode_step[rows], 0),
            "contact": sensed.contact,
            "sole_force": sensed.sole_force,
            "sole_pos": sensed.sole_pos,
            "tracking_abs_err": state.tracking_abs_err(),
        }
        t3 = time.perf_counter()
        if done.any():
            info["final_obs"] = obs.copy()
            self._reset(key[0] + np.flatnonzero(done))
            obs = self._obs[rows].copy()
        self._resample_commands(rows)
        t4 = time.perf_counter()
        self.timings["physics"] += t2 - t1
        self.timings["task"] += t3 - t2
        self.timings["reset"] += t4 - t3
        return obs, reward.astype(np.float32), terminated, truncated, info

    def _store_state(self, rows: slice, state: TaskState) -> None:
        """Make ``state`` (of ``rows``) the current state of those robots."""
        if self._state is None or state.q.shape[0] == self.num_envs:
            self._state = state
            return
        for f in dataclasses.fields(state):
            getattr(self._state, f.name)[rows] = getattr(state, f.name)

    def sole_heights(self, p_world_soles: np.ndarray, rows: slice | np.ndarray = ALL_ROWS) -> np.ndarray:
        """``(n, 2)`` heights [m] of sole centres ``(n, 2, 3)`` above the ground under them (``Terrain.height``)."""
        return p_world_soles[..., 2] - self.terrain.height(p_world_soles[..., :2], rows)

    def _check_actions(self, actions: np.ndarray, n: int) -> np.ndarray:
        """``(n, J)`` finite actions clipped to [-1, 1]; a wrong shape or a non-finite action is a one-line error."""
        actions = np.asarray(actions, dtype=np.float64)
        if actions.shape != (n, self.action_dim):
            raise ValueError(f"step: actions must have shape {(n, self.action_dim)}, got {actions.shape}")
        bad = ~np.isfinite(actions).all(axis=1)
        if bad.any():
            raise ValueError(f"step: non-finite action for env index {int(np.flatnonzero(bad)[0])}")
        return np.clip(actions, -1.0, 1.0)

    def _apply_actions(self, actions: np.ndarray, rows: slice) -> np.ndarray:
        """Integrate the target increments (Eq. 19) and return the (possibly delayed) targets to send."""
        q_target = self.q_target[rows] = np.clip(self.q_target[rows] + self.cfg.action_scale * actions,
                                                 self._lower, self._upper)
        delay = self._delay[rows]
        if self._target_history.shape[1] == 1 or not delay.any():  # no robot is delayed: the history is unread
            return q_target
        history = self._target_history[rows]  # a view: the rolled history is written back into it
        history[:] = np.roll(history, 1, axis=1)
        history[:, 0] = q_target
        return history[np.arange(len(delay)), delay]

    def _advance_clocks(self, rows: slice) -> None:
        """One policy period along the reference path (kept near the trunk), the gait clock and the episode."""
        p_world_ref, self.yaw_ref[rows] = advance_path(self.p_world_ref[rows], self.yaw_ref[rows], self.command[rows],
                                                       CONTROL_DT)
        self.gait_time[rows] += 1.0
        self.episode_step[rows] += 1
        self.p_world_ref[rows] = limit_path_lag(p_world_ref, self.sim.qpos[rows, :2], self.cfg.max_path_lag)

    def _terminations(self, state: TaskState, sensed: Sensed, diverged: np.ndarray) -> np.ndarray:
        """Falls (``biped.core.falls``), non-foot floor contacts (if configured) and diverged physics."""
        cfg = self.cfg
        fallen = is_fallen(state.trunk_height, state.quat_wxyz, cfg.min_trunk_height, cfg.max_tilt)
        return fallen | (cfg.terminate_on_non_foot_contact & sensed.non_foot_contact) | diverged

    def _rewards(self, state: TaskState, actions: np.ndarray, sensed: Sensed, terminated: np.ndarray,
                 diverged: np.ndarray, rows: slice) -> tuple[dict[str, np.ndarray], np.ndarray]:
        """The unscaled reward terms and the weighted sum (a diverged robot earns only the fall penalty)."""
        inputs = RewardInputs(
            state=state,
            actions=actions,
            last_action=self.last_action[rows],
            torque=sensed.torque,
            last_torque=np.where(self._torque_valid[rows, None], self.last_torque[rows], sensed.torque),
            peak_torque=self._peak,
            contact=sensed.contact,
            sole_pos=sensed.sole_pos,
            sole_height=self.sole_heights(sensed.sole_pos, rows),
            terminated=terminated,
            zmp_margin=sensed.zmp_margin,
            touchdown=sensed.contact & ~self._last_contact[rows],
        )
        terms = reward_terms(inputs, self.cfg.kernels, self.reward_terms)
        if diverged.any():  # a diverged robot's physics is garbage
            for name in terms:
                terms[name] = np.where(diverged, -1.0 if name == "alive" else 0.0, terms[name])
        reward = sum(self.cfg.reward_scales[name] * terms[name] for name in self.reward_terms)
        return terms, reward

    def _resample_commands(self, rows: slice) -> None:
        """Draw new commands every ``command_resample_steps`` steps of an episode (0: never)."""
        every = self.cfg.command_resample_steps
        if not every:
            return
        steps = self.episode_step[rows]
        due = (steps > 0) & (steps % every == 0)
        if due.any():
            ids = rows.indices(self.num_envs)[0] + np.flatnonzero(due)
            sampler = self.command_sampler
            self.set_commands(ids, sampler(ids) if sampler is not None else self.sample_commands(len(ids)))

    # -- checkpoints ----------------------------------------------------------------------------------
    _STATE_ARRAYS = ("q_target", "_target_history", "last_action", "last_torque", "_torque_valid", "command",
                     "p_world_ref", "yaw_ref", "gait_time", "episode_step", "episode_return", "_delay", "_obs",
                     "_last_contact")
    _LATER_ARRAYS = ("_last_contact",)  # not in an older checkpoint: kept as they are (no touch-down counted)

    def state_dict(self) -> dict[str, Any]:
        """Everything needed to continue bit-identically: physics states, task arrays, generator."""
        return {
            "sim_state": self.sim.get_state(),
            "rng": self.rng.bit_generator.state,
            "pushes": self.pushes.state_dict(),
            "sensing": self.sensing.state_dict(),
            "history": self.history.state_dict(),
            **{name: getattr(self, name).copy() for name in self._STATE_ARRAYS},
        }

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        """Restore :meth:`state_dict` (shapes must match this task's)."""
        for name in ("sim_state", "rng", "pushes", "sensing", *self._STATE_ARRAYS):
            if name not in state and name not in self._LATER_ARRAYS:
                raise KeyError(name)
        if np.shape(state["sim_state"]) != self.sim.state.shape:
            raise ValueError(f"size mismatch for sim_state: {np.shape(state['sim_state'])} vs {self.sim.state.shape}")
        self.sim.state[:] = state["sim_state"]
        self.rng.bit_generator.state = state["rng"]
        for name in (n for n in self._STATE_ARRAYS if n in state):
            current = getattr(self, name)
            if np.shape(state[name]) != current.shape:
                raise ValueError(f"size mismatch for {name}: {np.shape(state[name])} vs {current.shape}")
            setattr(self, name, np.array(state[name], dtype=current.dtype))
        self.pushes.load_state_dict(state["pushes"])
        self.sensing.load_state_dict(state["sensing"])
        self.history.load_state_dict(state.get("history"))  # none in a checkpoint from before the history
        self.terrain.follow(self.sim.qpos[:, :2], force=True)
        self._state = self._compute_state()

    def close(self) -> None:
        """Release the simulator threads."""
        self.sim.close()

    def memory_per_env_bytes(self) -> int:
        """Approximate bytes per robot: simulator buffers plus the task's arrays."""
        task_arrays = sum(getattr(self, name).nbytes for name in self._STATE_ARRAYS)  # the per-robot arrays
        models = self.sim.models
        model_bytes = 0 if models[0] is models[-1] else models[0].nbuffer  # per-env models under DR
        return (self.sim.memory_bytes() + task_arrays) // self.num_envs + model_bytes
