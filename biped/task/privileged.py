r"""What the critic may see and the actor cannot: the simulator's truth about the robot and its world.

With ``TaskConfig.critic_observation = "privileged"`` the task's observation is the actor's (what the sensors
report, ``biped.task.sensing``) followed by these exact blocks, and the env tells the learner where the
actor's part ends (``actor_obs_dim``): the actor reads only its prefix, the critic everything, and the
exported policy takes the actor's part alone. Training-time values, never a deployed policy's input.

==================  =====================================================================================
``true_lin_vel``    the trunk's exact linear velocity, trunk frame [m/s] (the actor gets an estimate)
``true_ang_vel``    its exact angular velocity, trunk frame [rad/s] (the actor's gyro is noisy and late)
``push_force``      the push on the trunk during the last step, heading frame [N] (0 between pushes)
``model_params``    friction, trunk mass, PD gain and torque-limit factors against the nominal model, the
                    trunk's CoM offset in the trunk frame [m], and the contact time constant's factor
``ground_sagittal`` the ground ``a`` ahead of and behind the trunk, above the ground under it [m]
``ground_lateral``  the same ``a`` to its left and right [m] (``a`` = 0.2 m × the robot's length scale)
``obs_delay``       the actor's observation latency [policy steps]
==================  =====================================================================================

The ground samples tell a slope and a step ahead (a plane of slope θ gives :math:`\pm a \tan θ`), the model
factors what the randomization drew, so the critic's value need not average over what the actor must infer.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING

import numpy as np

from biped.core.frames import rotate2d

if TYPE_CHECKING:
    import mujoco

    from biped.model.terrain import Terrain
    from biped.task.pushes import Pushes
    from biped.task.sensing import Sensing
    from biped.task.state import TaskState

__all__ = ["CRITIC_OBSERVATIONS", "GROUND_REACH", "PRIVILEGED_BLOCKS", "PrivilegedObservation", "actor_obs_dim",
           "model_factors"]

#: ``TaskConfig.critic_observation`` choices: the actor's observation, or it and the privileged blocks
CRITIC_OBSERVATIONS = ("actor", "privileged")
#: how far ahead, behind and to each side the ground is sampled, the built-in robot's [m]
GROUND_REACH = 0.2
#: the privileged blocks, in their order after the actor's
PRIVILEGED_BLOCKS = ("true_lin_vel", "true_ang_vel", "push_force", "model_params", "ground_sagittal",
                     "ground_lateral", "obs_delay")


def actor_obs_dim(layout: Mapping[str, slice]) -> int:
    """The actor's prefix of an observation of ``layout``: up to its first privileged block (all of it without)."""
    return min((s.start for name, s in layout.items() if name in PRIVILEGED_BLOCKS),
               default=max(s.stop for s in layout.values()))


def model_factors(base: mujoco.MjModel, models: list[mujoco.MjModel]) -> np.ndarray:
    """``(N, 8)`` per robot: friction, trunk mass, mean kp, torque-limit factors, trunk CoM offset [m], contact.

    The last is the contact time constant's factor (``solref``'s first entry of the first geom: the
    randomization sets every geom's alike).

    Read from each robot's model against ``base`` (what ``biped.sim.randomization`` changed), so any
    randomization, or none (all factors 1, offset 0), is described the same way.
    """
    trunk = base.body("trunk").id
    kp0 = base.actuator_gainprm[:, 0]
    out = np.empty((len(models), 8))
    for i, m in enumerate(models):
        out[i, 0] = m.geom_friction[0, 0] / base.geom_friction[0, 0] if base.geom_friction[0, 0] else 1.0
        out[i, 1] = m.body_mass[trunk] / base.body_mass[trunk]
        out[i, 2] = float(np.mean(m.actuator_gainprm[:, 0] / kp0))
        out[i, 3] = float(np.mean(m.actuator_forcerange[:, 1] / base.actuator_forcerange[:, 1]))
        out[i, 4:7] = m.body_ipos[trunk] - base.body_ipos[trunk]
        out[i, 7] = m.geom_solref[0, 0] / base.geom_solref[0, 0]
    return out


class PrivilegedObservation:
    """The privileged blocks of every robot (see the module docstring).

    Args:
        base: The nominal model.
        models: Each robot's model (randomized or not).
        terrain: The task's ground.
        pushes: The task's pushes (their force during the last step).
        sensing: The actor's sensors (their observation delays, read at each call: a resumed task restores them).
        length_scale: The robot's length scale (the ground samples' reach).
    """

    def __init__(self, base: mujoco.MjModel, models: list[mujoco.MjModel], terrain: Terrain, pushes: Pushes,
                 sensing: Sensing, length_scale: float) -> None:
        self.factors = model_factors(base, models)
        self.terrain, self.pushes, self.sensing = terrain, pushes, sensing
        self.reach = GROUND_REACH * float(length_scale)

    def terms(self, s: TaskState, rows: slice | np.ndarray) -> dict[str, np.ndarray]:
        """The blocks ``{name: (n, width)}`` of the robots ``rows`` in state ``s`` (of those robots)."""
        force = self.pushes.acting_force(rows)
        force_heading = np.concatenate([rotate2d(-s.yaw, force[:, :2]), force[:, 2:]], axis=1)
        a = self.reach
        offsets = np.array([[a, 0.0], [-a, 0.0], [0.0, a], [0.0, -a]])  # ahead, behind, left, right (heading)
        points = s.p_world_trunk[:, None, :2] + rotate2d(s.yaw[:, None], np.broadcast_to(offsets, (len(s.yaw), 4, 2)))
        ground = self.terrain.height(points, rows) - s.ground_z[:, None]
        return {
            "true_lin_vel": s.v_trunk,
            "true_ang_vel": s.w_trunk,
            "push_force": force_heading,
            "model_params": self.factors[rows],
            "ground_sagittal": ground[:, :2],
            "ground_lateral": ground[:, 2:],
            "obs_delay": self.sensing.delay[rows][:, None].astype(np.float64),
        }
