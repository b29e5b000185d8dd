"""``PyBulletSim``: the task's simulator interface (``biped.sim.batched.BatchedSim``'s) over PyBullet worlds.

The second engine of ``biped stress --engine pybullet`` (docs/analysis.md, *Second engine*). It takes the
same compiled MuJoCo models the MuJoCo engine would step (one per robot: their perturbations and their
ground) and the robot's working URDF; each robot is a :class:`~biped.sim.pybullet_world.PyBulletWorld`.
The state is kept in MuJoCo's layout (``qpos``, ``qvel``, the clock), so the task's state, observation,
sensing, rewards and the evaluation run on it unchanged; ``step`` returns the same :class:`StepResult`
(sensors at every substep, in the scene's ``sensordata`` layout).

The state array is the truth: a row written by :meth:`set_qpos_qvel`, :meth:`set_state` or into
:attr:`state` is put into its world before the next step. Robots are stepped one after another on the
calling thread (``step_async`` runs the step at once and ``step_wait`` returns it): the same numbers for the
same inputs, whichever groups the rows are stepped in.

PyBullet is imported here, when a simulator is made (:func:`biped.sim.optional.import_pybullet`).
"""

from __future__ import annotations

import tempfile
from collections.abc import Sequence
from pathlib import Path

import mujoco
import numpy as np

from biped.sim.batched import StepResult
from biped.sim.optional import import_pybullet
from biped.sim.pybullet_robot import twin_urdf
from biped.sim.pybullet_world import PyBulletWorld
from biped.sim.state_views import StateViews


class PyBulletSim(StateViews):
    """``num_envs`` robots, each in its own PyBullet world, behind ``BatchedSim``'s interface.

    Args:
        model: the compiled scene, or one per robot (perturbed, each with its ground).
        num_envs: robots.
        substeps: physics steps per :meth:`step`.
        urdf: the robot's working URDF (``Robot.urdf``).
        push_body: the body a :meth:`step` force pushes (it must be the trunk); None: no pushes.
        implicit: MuJoCo's implicit damping and rotor inertia on PyBullet's step (``PyBulletWorld``).
    """

    def __init__(self, model: mujoco.MjModel | Sequence[mujoco.MjModel], num_envs: int, substeps: int, urdf: Path,
                 push_body: int | None = None, implicit: bool = True) -> None:
        p = import_pybullet()
        models = [model] * num_envs if isinstance(model, mujoco.MjModel) else list(model)
        if len(models) != num_envs:
            raise ValueError(f"PyBulletSim: got {len(models)} models for {num_envs} envs")
        if num_envs < 1 or substeps < 1:
            raise ValueError(f"PyBulletSim: num_envs and substeps must be >= 1, got {num_envs}, {substeps}")
        if push_body not in (None, 1):
            raise ValueError(f"PyBulletSim: pushes act on the trunk (body 1), got body {push_body}")
        self.models, self.model = models, models[0]
        self.num_envs, self.substeps, self.push_body = num_envs, substeps, push_body
        m = self.model
        self.nq, self.nv, self.nu, self.nsensordata = m.nq, m.nv, m.nu, m.nsensordata
        self.dt = float(m.opt.timestep)
        self.nstate = 1 + m.nq + m.nv
        self._qpos = slice(1, 1 + m.nq)
        self._qvel = slice(1 + m.nq, 1 + m.nq + m.nv)
        with tempfile.TemporaryDirectory(prefix="biped-pybullet-") as folder:
            path = Path(folder) / "twin.urdf"
            path.write_text(twin_urdf(urdf, m))
            self.worlds = [PyBulletWorld(p, str(path), mm, implicit) for mm in models]
        self._probe = mujoco.MjData(m)  # sensors_at's
        self.state = np.zeros((num_envs, self.nstate))
        self.state[:, self._qpos] = m.qpos0
        self._held = np.full((num_envs, self.nstate), np.nan)  # what each world holds (NaN: put it there)
        self._out_sensor = np.zeros((num_envs, substeps, m.nsensordata))
        self._pending: dict[tuple[int, int], StepResult] = {}

    # -- state access (qpos, qvel, time, get_state: StateViews) -------------------------------------------
    def set_state(self, env_ids: np.ndarray, states: np.ndarray) -> None:
        """Overwrite the states of ``env_ids`` with ``states`` ``(n, 1 + nq + nv)``."""
        self.state[env_ids] = states
        self._forget(env_ids)

    def _forget(self, env_ids: np.ndarray) -> None:
        """The worlds of ``env_ids`` were moved: their last step's contacts and acceleration are no longer theirs."""
        for i in np.arange(self.num_envs)[env_ids]:
            self.worlds[i].forget_step()

    def set_qpos_qvel(self, env_ids: np.ndarray, qpos: np.ndarray, qvel: np.ndarray, time: float = 0.0) -> None:
        """Set positions and velocities of ``env_ids`` (clock set to ``time``)."""
        self.state[env_ids, 0] = time
        self.state[env_ids, self._qpos] = qpos
        self.state[env_ids, self._qvel] = qvel
        self._forget(env_ids)

    # -- stepping --------------------------------------------------------------------------------------
    def step(self, ctrl: np.ndarray, rows: slice = slice(None), force: np.ndarray | None = None) -> StepResult:
        """Advance the robots of ``rows`` by ``substeps`` physics steps holding ``ctrl`` ``(n, nu)`` [rad].

        ``force``: ``(n, substeps, 3)`` world-frame force [N] on the trunk's CoM at each substep (None: none).
        """
        if force is not None and self.push_body is None:
            raise ValueError("PyBulletSim.step: a force was given to a simulator made without push_body")
        ids = np.arange(self.num_envs)[rows]
        ctrl = np.asarray(ctrl, dtype=np.float64)
        for k, i in enumerate(ids):
            world, row = self.worlds[i], self.state[i]
            if not np.array_equal(self._held[i], row):
                world.set_state(row[self._qpos], row[self._qvel])
            world.sync_ground()
            for s in range(self.substeps):
                world.substep(ctrl[k], None if force is None else force[k, s], self._out_sensor[i, s])
            row[self._qpos], row[self._qvel] = world.qpos, world.qvel
            row[0] += self.substeps * self.dt
            self._held[i] = row
        state = self.state[rows]
        return StepResult(qpos=state[:, self._qpos], qvel=state[:, self._qvel], sensordata=self._out_sensor[rows],
                          diverged=~np.isfinite(state).all(axis=1))

    def step_async(self, ctrl: np.ndarray, rows: slice, force: np.ndarray | None = None) -> None:
        """Step ``rows`` now (on this thread); :meth:`step_wait` returns the result."""
        key = rows.indices(self.num_envs)[:2]
        if key in self._pending:
            raise RuntimeError(f"PyBulletSim.step_async: rows {key[0]}:{key[1]} are already stepping")
        self._pending[key] = self.step(ctrl, rows, force)

    def step_wait(self, rows: slice) -> StepResult:
        """The result of the :meth:`step_async` of ``rows``."""
        key = rows.indices(self.num_envs)[:2]
        if key not in self._pending:
            raise RuntimeError(f"PyBulletSim.step_wait: rows {key[0]}:{key[1]} are not stepping")
        return self._pending.pop(key)

    def sensors_at(self, qpos: np.ndarray, qvel: np.ndarray) -> np.ndarray:
        """Sensor values ``(n, nsensordata)`` at the given states, without changing the simulation.

        The site and joint sensors (``SensorLayout.fill_kinematics``); the contact and actuator columns are
        zero (no step is taken, no force acts).
        """
        out = np.zeros((len(qpos), self.nsensordata))
        d, layout = self._probe, self.worlds[0].sensors
        for i in range(len(qpos)):
            d.qpos[:], d.qvel[:] = qpos[i], qvel[i]
            mujoco.mj_kinematics(self.model, d)
            mujoco.mj_comPos(self.model, d)
            mujoco.mj_comVel(self.model, d)
            layout.fill_kinematics(out[i], self.model, d)
        return out

    def last_contacts(self, i: int) -> tuple[np.ndarray, np.ndarray]:
        """Robot ``i``'s ground contacts of its last physics step: ``(K, 3)`` points [m], the ground's forces [N]."""
        world = self.worlds[i]
        return world.contact_points, world.contact_forces

    def last_sensordata(self) -> np.ndarray:
        """``(N, nsensordata)`` every robot's sensors of its last physics step (zeros before its first)."""
        return self._out_sensor[:, -1]

    def last_qacc(self, i: int) -> np.ndarray:
        """Robot ``i``'s generalized acceleration over its last physics step (MuJoCo layout) [m/s², rad/s²]."""
        return self.worlds[i].qacc

    def close(self) -> None:
        """Disconnect every world."""
        for world in getattr(self, "worlds", []):
            world.close()
        self._pending.clear()

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:  # noqa: BLE001 - interpreter shutdown
            pass

    def memory_bytes(self) -> int:
        """Bytes held by the per-env buffers (state, sensor outputs); PyBullet's own worlds not counted."""
        return self.state.nbytes + self._out_sensor.nbytes + self._held.nbytes
