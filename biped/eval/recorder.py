"""What a scenario rollout records at every policy step, and the per-robot traces made from it.

:func:`biped.eval.rollout.rollout_scenario` steps the task; a :class:`RolloutRecord` reads the task's state
after each step (the simulator's coordinates, the command that was active, the footstep targets, the
torques, the pushes), the heights of the ground under the soles, and the contact forces and centres of
pressure (MuJoCo's at each sampled state, :class:`biped.eval.contact_zmp.ContactZmp`, or a second
engine's own), and cuts the arrays into one :class:`biped.eval.trace.Trace` per robot.
"""

from __future__ import annotations

import numpy as np

from biped.core.periods import CONTROL_DT
from biped.eval.contact_zmp import ContactZmp, engine_contacts
from biped.eval.scenarios import Scenario
from biped.eval.trace import Trace
from biped.task.walking import OmniWalkTask


class RolloutRecord:
    """``(samples, robots, …)`` arrays of one rollout, filled sample by sample from the task's state."""

    def __init__(self, task: OmniWalkTask, samples: int) -> None:
        """Allocate ``samples`` rows for each of the task's robots (the initial state is the first sample)."""
        self.task = task
        n, sim = task.num_envs, task.sim
        self.threshold = task.cfg.contact_force_threshold
        self._ids = np.arange(n)  # every robot, as the pushes are asked for them each sample
        self.own_contacts = task.cfg.engine != "mujoco"  # a second engine's own contacts, not MuJoCo's
        self.cops = [] if self.own_contacts else [ContactZmp(m, self.threshold) for m in sim.models]
        shapes = {"qpos": (sim.nq,), "qvel": (sim.nv,), "command": (3,), "gait_time": (), "cop": (2,),
                  "force": (2,), "ground": (2,), "qacc": (sim.nv,), "targets": (3, 3), "torque": (task.action_dim,),
                  "q_target": (task.action_dim,), "push": (3,)}
        self.rec = {k: np.zeros((samples, n, *shape)) for k, shape in shapes.items()}
        self.rec |= {"target_sides": np.zeros((samples, n, 3), dtype=np.int64),
                     "segment": np.zeros((samples, n), dtype=np.int64)}

    def record(self, k: int, active_command: np.ndarray, round_index: np.ndarray) -> None:
        """Sample ``k``: the task's state now, under the command that was active for the step that led here."""
        task, rec, s = self.task, self.rec, self.task.state
        rec["qpos"][k], rec["qvel"][k] = task.sim.qpos, task.sim.qvel
        rec["command"][k], rec["gait_time"][k] = active_command, task.gait_time
        rec["targets"][k], rec["target_sides"][k], rec["segment"][k] = s.footsteps, s.footstep_sides, round_index
        rec["torque"][k], rec["q_target"][k] = task.last_torque, task.q_target
        rec["push"][k] = task.pushes.acting_force(self._ids)
        # every height above the ground under the soles; the loads (the task's sensors) at the instant of
        # the sample, as the centre of pressure is
        soles = task.readout.sole_positions(task.sim.sensors_at(task.sim.qpos, task.sim.qvel))
        rec["ground"][k] = task.terrain.height(soles[..., :2])
        self._contacts(k)

    def _contacts(self, k: int) -> None:
        """Sample ``k``'s centre of pressure, sole forces and accelerations, from the engine that made it."""
        task, rec = self.task, self.rec
        if self.own_contacts:
            rec["cop"][k], rec["force"][k], rec["qacc"][k] = engine_contacts(
                task.sim, task.readout.force_cols, self.threshold, rec["ground"][k])
        controls = task.robot.held.controls(task.q_target)
        for i, cop in enumerate(self.cops):
            rec["cop"][k, i], rec["force"][k, i] = cop(task.sim.qpos[i], task.sim.qvel[i], controls[i],
                                                       rec["ground"][k, i])
            rec["qacc"][k, i] = cop.data.qacc

    def traces(self, scenario: Scenario, falls: np.ndarray, fall_times: list[list[float]]) -> list[Trace]:
        """One :class:`Trace` per robot, in the kinematic model's coordinates (held joints apart)."""
        task, rec, cfg = self.task, self.rec, self.task.cfg
        held = task.robot.held
        legs_q, legs_v = held.leg_positions, held.leg_velocities
        return [Trace(name=f"{scenario.name} env {i}", kind="policy", dt=CONTROL_DT,
                      qpos=rec["qpos"][:, i, legs_q].copy(), qvel=rec["qvel"][:, i, legs_v].copy(),
                      command=rec["command"][:, i].copy(), gait_time=rec["gait_time"][:, i].copy(),
                      contact=rec["force"][:, i] > self.threshold, segment=rec["segment"][:, i].copy(),
                      falls=int(falls[i]), gait=cfg.gait, p_world_cop=rec["cop"][:, i].copy(),
                      foot_force=rec["force"][:, i].copy(), sole_ground_z=rec["ground"][:, i].copy(),
                      qacc=rec["qacc"][:, i, legs_v].copy(), targets=rec["targets"][:, i].copy(),
                      target_sides=rec["target_sides"][:, i].copy(), footsteps=scenario.footsteps,
                      footstep_sides=scenario.footstep_sides, has_switches=scenario.has_switches,
                      fall_times=fall_times[i], pushes=int(task.pushes.started[i]),
                      push_force=rec["push"][:, i].copy(), torque=rec["torque"][:, i].copy(),
                      q_target=rec["q_target"][:, i].copy(),
                      q_held=rec["qpos"][:, i, legs_q.stop:].copy() if len(held) else None, robot=cfg.robot)
                for i in range(task.num_envs)]
