r"""What one policy step's sensors report: torques, sole contacts, sole positions, non-foot contacts.

``BatchedSim`` returns every sensor at every substep as one ``(N, substeps, nsensordata)`` array;
:class:`SensorReadout` knows which columns are which (from the model's sensor table, by name) and
reduces them over the step:

.. math::

    \tau = \frac{1}{S} \sum_{s=1}^{S} \tau_s, \qquad
    c_{side} = \Big[\frac{1}{S} \sum_{s=1}^{S} f_{z,side,s} > f_{min}\Big],

with ``S`` the substeps of the step and ``f_min`` ``TaskConfig.contact_force_threshold``. The sole
positions are the last substep's; a non-foot contact is one at any substep.

What the *policy* observes (noise, latency, dropped terms) is ``biped.task.sensing``; this module is
what the task itself reads to reward and terminate.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from biped.core.constants import SIDES
from biped.core.robot import RobotSpec
from biped.model.scene import non_foot_bodies


@dataclass(frozen=True)
class Sensed:
    """What one step's sensors report (all ``(N, ...)``).

    Attributes:
        torque: ``(N, J)`` actuator torque averaged over the substeps [N·m].
        contact: ``(N, 2)`` bool, sole normal force above ``contact_force_threshold`` on average (left, right).
        sole_pos: ``(N, 2, 3)`` sole centres at the last substep, world frame [m].
        non_foot_contact: ``(N,)`` bool, a non-foot body touched the floor during the step.
    """

    torque: np.ndarray
    contact: np.ndarray
    sole_pos: np.ndarray
    non_foot_contact: np.ndarray


class SensorReadout:
    """The sensor columns of a scene, found by name, and the reduction of one step's values."""

    def __init__(self, model: mujoco.MjModel, spec: RobotSpec) -> None:
        sensor = {
            model.sensor(i).name: np.arange(model.sensor_adr[i], model.sensor_adr[i] + model.sensor_dim[i])
            for i in range(model.nsensor)
        }
        missing = [name for name in (*(f"{j}_torque" for j in spec.joint_names),
                                     *(f"{side}_foot_{kind}" for side in SIDES for kind in ("force", "pos")))
                   if name not in sensor]
        if missing:
            raise ValueError(f"SensorReadout: the scene has no sensor {missing[0]!r}")
        self.torque_cols = np.concatenate([sensor[f"{j}_torque"] for j in spec.joint_names])
        #: the floor-contact sensors of the bodies that are not feet (none if the robot has none)
        self.contact_cols = np.concatenate([np.zeros(0, dtype=int)] + [
            sensor[f"{b}_floor_contact"] for b in non_foot_bodies(model)])
        # each sole's normal force (the first component of its force sensor) and its position, left then right
        self.force_cols = np.array([sensor[f"{side}_foot_force"][0] for side in SIDES])
        self.sole_cols = np.concatenate([sensor[f"{side}_foot_pos"] for side in SIDES])

    def sole_positions(self, sensordata: np.ndarray) -> np.ndarray:
        """``(N, 2, 3)`` sole centres (left, right) [m] from one ``(N, nsensordata)`` sensor row each."""
        return sensordata[:, self.sole_cols].reshape(len(sensordata), len(SIDES), 3)

    def read(self, sensordata: np.ndarray, contact_force_threshold: float) -> Sensed:
        """Reduce one step's ``(N, substeps, nsensordata)`` sensor values to :class:`Sensed`.

        ``contact_force_threshold``: the mean sole normal force above which a sole is in contact [N].
        """
        return Sensed(
            torque=sensordata[:, :, self.torque_cols].mean(axis=1),
            contact=sensordata[:, :, self.force_cols].mean(axis=1) > contact_force_threshold,
            sole_pos=self.sole_positions(sensordata[:, -1]),
            non_foot_contact=(sensordata[:, :, self.contact_cols] > 0).any(axis=(1, 2)),
        )
