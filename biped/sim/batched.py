"""Batched MuJoCo stepping through ``mujoco.rollout``: one call per policy step, PD targets held.

``BatchedSim`` keeps the full physics state of ``num_envs`` robots in one ``(N, nstate)`` array
(``mjSTATE_FULLPHYSICS``: time, qpos, qvel, act, plugin state). A step hands that array, the held
controls and preallocated outputs to a persistent ``mujoco.rollout.Rollout`` thread pool, which runs
``substeps`` physics steps per robot. No per-robot Python loop runs on this path.

Robots can also be stepped in groups of rows, in the background: :meth:`BatchedSim.step_async` starts
the physics of a row range on one worker thread (``mujoco.rollout`` releases the GIL, and the calls of
several groups run one after another on it) and :meth:`BatchedSim.step_wait` returns its result. Rows
are independent robots, so a robot's trajectory is the same whichever groups it is stepped in.

Divergence is detected per robot, never silently: MuJoCo's rollout stops integrating a robot whose
simulation diverges (bad accelerations) and pads its remaining substeps with the last state, so its
clock stops. A robot whose clock did not advance by ``substeps * dt``, or whose state is not finite,
is reported in ``StepResult.diverged``.
"""

from __future__ import annotations

from collections.abc import Sequence
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass

import mujoco
import numpy as np
from mujoco import rollout

from biped.core.cores import usable_cores
from biped.sim.state_views import StateViews

_STATE_SPEC = mujoco.mjtState.mjSTATE_FULLPHYSICS
_CTRL_SPEC = mujoco.mjtState.mjSTATE_CTRL.value
_XFRC_SPEC = _CTRL_SPEC | mujoco.mjtState.mjSTATE_XFRC_APPLIED.value


@dataclass
class StepResult:
    """Views into the simulator's buffers after one policy step (valid until the next step).

    Attributes:
        qpos: ``(N, nq)`` positions after the step (MuJoCo layout, wxyz quaternion).
        qvel: ``(N, nv)`` velocities after the step (free joint: world linear, body angular).
        sensordata: ``(N, substeps, nsensordata)`` sensor values at every substep.
        diverged: ``(N,)`` bool, robots whose simulation diverged during this step.
    """

    qpos: np.ndarray
    qvel: np.ndarray
    sensordata: np.ndarray
    diverged: np.ndarray


class BatchedSim(StateViews):
    """``num_envs`` copies of one MuJoCo model stepped together on a persistent thread pool.

    Args:
        model: the compiled model, or one model per env (same sizes; domain randomization).
        num_envs: number of robots.
        substeps: physics steps per call of :meth:`step`.
        nthread: rollout threads; default: the machine's cores.
        push_body: a body that :meth:`step` can push with a force (``xfrc_applied``) per substep; None: no
            pushes, and the controls are the actuators' alone.
    """

    def __init__(
        self,
        model: mujoco.MjModel | Sequence[mujoco.MjModel],
        num_envs: int,
        substeps: int,
        nthread: int | None = None,
        push_body: int | None = None,
    ) -> None:
        models = [model] * num_envs if isinstance(model, mujoco.MjModel) else list(model)
        if len(models) != num_envs:
            raise ValueError(f"BatchedSim: got {len(models)} models for {num_envs} envs")
        if num_envs < 1 or substeps < 1:
            raise ValueError(f"BatchedSim: num_envs and substeps must be >= 1, got {num_envs}, {substeps}")
        self.models = models
        self.model = models[0]
        self.num_envs = num_envs
        self.substeps = substeps
        self.nthread = nthread or usable_cores()
        self._datas = [mujoco.MjData(self.model) for _ in range(self.nthread)]
        self._pool = rollout.Rollout(nthread=self.nthread)
        self.nstate = mujoco.mj_stateSize(self.model, _STATE_SPEC)
        m = self.model
        self.nq, self.nv, self.nu, self.nsensordata = m.nq, m.nv, m.nu, m.nsensordata
        self._qpos = slice(1, 1 + m.nq)
        self._qvel = slice(1 + m.nq, 1 + m.nq + m.nv)
        self.state = np.zeros((num_envs, self.nstate))
        default = mujoco.MjData(self.model)
        row = np.empty(self.nstate)
        mujoco.mj_getState(self.model, default, row, _STATE_SPEC)
        self.state[:] = row
        self._control_spec = _CTRL_SPEC if push_body is None else _XFRC_SPEC
        self._force_cols = None if push_body is None else slice(m.nu + 6 * push_body, m.nu + 6 * push_body + 3)
        self._ctrl = np.zeros((num_envs, substeps, mujoco.mj_stateSize(m, self._control_spec)))
        self._out_state = np.zeros((num_envs, substeps, self.nstate))
        self._out_sensor = np.zeros((num_envs, substeps, m.nsensordata))
        self._chunk = self.chunk_size(num_envs)
        self.dt = float(m.opt.timestep)
        self._reset_data = mujoco.MjData(self.model)  # sensors_at's own: it may run while a group steps
        self._worker: ThreadPoolExecutor | None = None  # the background physics thread, made on first use
        self._pending: dict[tuple[int, int], Future] = {}

    def chunk_size(self, n: int) -> int:
        """Robots per thread-pool task for a rollout of ``n`` robots: about four tasks per thread."""
        return max(1, n // (self.nthread * 4))

    # -- state access (qpos, qvel, time, get_state: StateViews) -------------------------------------------
    def set_state(self, env_ids: np.ndarray, states: np.ndarray) -> None:
        """Overwrite the full physics states of ``env_ids`` with ``states`` ``(n, nstate)``."""
        self.state[env_ids] = states

    def set_qpos_qvel(self, env_ids: np.ndarray, qpos: np.ndarray, qvel: np.ndarray, time: float = 0.0) -> None:
        """Set positions and velocities of ``env_ids`` (actuator/plugin state cleared, clock set)."""
        rows = np.zeros((len(env_ids), self.nstate))
        rows[:, 0] = time
        rows[:, self._qpos] = qpos
        rows[:, self._qvel] = qvel
        self.state[env_ids] = rows

    # -- stepping -------------------------------------------------------------------------------------
    def step(self, ctrl: np.ndarray, rows: slice = slice(None), force: np.ndarray | None = None) -> StepResult:
        """Advance the robots of ``rows`` (default all) by ``substeps`` physics steps holding ``ctrl`` ``(n, nu)``.

        ``force``: ``(n, substeps, 3)`` world-frame force [N] on the push body at each substep (None: none).
        """
        self._ctrl[rows, :, : self.nu] = ctrl[:, None, :]
        if self._force_cols is not None:
            self._ctrl[rows, :, self._force_cols] = 0.0 if force is None else force
        elif force is not None:
            raise ValueError("BatchedSim.step: a force was given to a simulator made without push_body")
        state, out_state, out_sensor = self.state[rows], self._out_state[rows], self._out_sensor[rows]
        expected_time = state[:, 0] + self.substeps * self.dt
        n = len(state)
        self._pool.rollout(
            self.models if n == self.num_envs else self.models[rows],
            self._datas,
            state,
            self._ctrl[rows],
            control_spec=self._control_spec,
            skip_checks=True,
            nstep=self.substeps,
            initial_warmstart=None,
            state=out_state,
            sensordata=out_sensor,
            chunk_size=self._chunk if n == self.num_envs else self.chunk_size(n),
        )
        state[:] = out_state[:, -1]
        stalled = np.abs(state[:, 0] - expected_time) > 0.5 * self.dt
        not_finite = ~np.isfinite(state).all(axis=1)
        return StepResult(
            qpos=state[:, self._qpos],
            qvel=state[:, self._qvel],
            sensordata=out_sensor,
            diverged=stalled | not_finite,
        )

    def step_async(self, ctrl: np.ndarray, rows: slice, force: np.ndarray | None = None) -> None:
        """Start :meth:`step` of ``rows`` (a slice) on the background thread; :meth:`step_wait` collects it.

        Until then, the caller must not touch those rows' state (other rows are free).
        """
        key = rows.indices(self.num_envs)[:2]
        if key in self._pending:
            raise RuntimeError(f"BatchedSim.step_async: rows {key[0]}:{key[1]} are already stepping")
        if self._worker is None:
            self._worker = ThreadPoolExecutor(1, thread_name_prefix="physics")
        force = None if force is None else np.array(force)
        self._pending[key] = self._worker.submit(self.step, np.array(ctrl), rows, force)

    def step_wait(self, rows: slice) -> StepResult:
        """The result of the :meth:`step_async` of ``rows`` (waits for it; re-raises its error)."""
        key = rows.indices(self.num_envs)[:2]
        if key not in self._pending:
            raise RuntimeError(f"BatchedSim.step_wait: rows {key[0]}:{key[1]} are not stepping")
        return self._pending.pop(key).result()

    def sensors_at(self, qpos: np.ndarray, qvel: np.ndarray) -> np.ndarray:
        """Sensor values ``(n, nsensordata)`` at the given states, without changing the simulator.

        Batched forward kinematics for resets: the sensors of a rollout's first substep are
        evaluated at its initial state.
        """
        n = len(qpos)
        states = np.zeros((n, self.nstate))
        states[:, self._qpos] = qpos
        states[:, self._qvel] = qvel
        out_state, sensordata = np.empty((n, 1, self.nstate)), np.empty((n, 1, self.nsensordata))
        # On the calling thread with its own MjData, so that it can run while a group steps in the
        # background; shapes are built right here, so the wrapper's per-model checks can be skipped.
        rollout.rollout(
            self.models[:n] if len(self.models) >= n else [self.model] * n,
            self._reset_data,
            states,
            np.zeros((n, 1, self.nu)),
            control_spec=_CTRL_SPEC,
            skip_checks=True,
            nstep=1,
            initial_warmstart=None,
            state=out_state,
            sensordata=sensordata,
        )
        return sensordata[:, 0]

    def close(self) -> None:
        """Stop the thread pool (after any physics still running in the background)."""
        if self._worker is not None:
            self._worker.shutdown(wait=True)
            self._worker = None
            self._pending.clear()
        if self._pool is not None:
            self._pool.close()
            self._pool = None

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:  # noqa: BLE001 - interpreter shutdown
            pass

    def memory_bytes(self) -> int:
        """Bytes held by the per-env buffers (state, controls, outputs), for ``biped bench env``."""
        return sum(a.nbytes for a in (self.state, self._ctrl, self._out_state, self._out_sensor))
