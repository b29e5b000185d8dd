r"""What one policy step's sensors report: torques, sole loads and contacts, sole positions, non-foot contacts.

``BatchedSim`` returns every sensor at every substep as one ``(N, substeps, nsensordata)`` array;
:class:`SensorReadout` knows which columns are which (from the model's sensor table, by name) and
reduces them over the step:

.. math::

    \tau = \frac{1}{S} \sum_{s=1}^{S} \tau_s, \qquad
    f_{side} = \frac{1}{S} \sum_{s=1}^{S} f_{z,side,s}, \qquad c_{side} = [f_{side} > f_{min}],

with ``S`` the substeps of the step and ``f_min`` ``TaskConfig.contact_force_threshold``. A sole's load
:math:`f_{z,side}` is :func:`sole_loads`: the vertical component of the net force the ground exerts on the
foot (MuJoCo's contact sensor over the foot's subtree against the world body, every contact point
counted), the one definition the task and the analysis share. The sole positions are the last
substep's; a non-foot contact is one at any substep.

The ZMP margin (:meth:`SensorReadout.zmp_margin`, the ``zmp_margin`` reward's input) is the last substep's:
the feet's centres of pressure (``{side}_foot_cop``, ``biped.model.scene.add_cop_sensors``) weighted by
their loads,

.. math::

    p_{zmp} = \frac{\sum_{side} f_{z,side}\, p_{cop,side}}{\sum_{side} f_{z,side}},

and its signed distance to the support polygon of the soles in contact (``biped.core.support``: > 0
inside), NaN in flight.

What the *policy* observes (noise, latency, dropped terms) is ``biped.task.sensing``; this module is
what the task itself reads to reward and terminate.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
from scipy.spatial.transform import Rotation

from biped.core.constants import SIDES
from biped.core.robot import RobotSpec
from biped.core.support import support_margins
from biped.model.scene import COP_SENSOR, non_foot_bodies


def force_columns(model: mujoco.MjModel) -> np.ndarray:
    """``(2, 3)`` sensor columns of the feet's net ground force (left, right): MuJoCo contact sensors.

    Raises:
        ValueError: a foot force sensor is missing or not a 3-d net-force contact sensor (one line).
    """
    cols = []
    for side in SIDES:
        i = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, f"{side}_foot_force")
        if i < 0 or model.sensor_type[i] != mujoco.mjtSensor.mjSENS_CONTACT or model.sensor_dim[i] != 3:
            raise ValueError(f"the scene's {side}_foot_force is not a net-force contact sensor of 3 values")
        cols.append(np.arange(model.sensor_adr[i], model.sensor_adr[i] + 3))
    return np.array(cols)


def sole_loads(net_force: np.ndarray) -> np.ndarray:
    """Vertical ground force on each foot [N] from the contact sensors' ``(..., 2, 3)`` net forces.

    MuJoCo's contact sensor reports the force of the foot (its first object) on the ground, world frame:
    the ground pushes back with its negative.
    """
    return -net_force[..., 2]


@dataclass(frozen=True)
class Sensed:
    """What one step's sensors report (all ``(N, ...)``).

    Attributes:
        torque: ``(N, J)`` actuator torque averaged over the substeps [N·m].
        sole_force: ``(N, 2)`` vertical ground force on each foot averaged over the substeps [N] (left, right).
        contact: ``(N, 2)`` bool, ``sole_force`` above ``contact_force_threshold`` (left, right).
        sole_pos: ``(N, 2, 3)`` sole centres at the last substep, world frame [m].
        non_foot_contact: ``(N,)`` bool, a non-foot body touched the floor during the step.
        zmp_margin: ``(N,)`` the last substep's ZMP margin [m] (:meth:`SensorReadout.zmp_margin`), where asked for.
    """

    torque: np.ndarray
    sole_force: np.ndarray
    contact: np.ndarray
    sole_pos: np.ndarray
    non_foot_contact: np.ndarray
    zmp_margin: np.ndarray | None = None


class SensorReadout:
    """The sensor columns of a scene, found by name, and the reduction of one step's values."""

    def __init__(self, model: mujoco.MjModel, spec: RobotSpec) -> None:
        sensor = {
            model.sensor(i).name: np.arange(model.sensor_adr[i], model.sensor_adr[i] + model.sensor_dim[i])
            for i in range(model.nsensor)
        }
        missing = [name for name in (*(f"{j}_torque" for j in spec.joint_names),
                                     *(f"{side}_foot_{kind}" for side in SIDES for kind in ("force", "pos", "quat")),
                                     *(f"{side}{COP_SENSOR}" for side in SIDES))
                   if name not in sensor]
        if missing:
            raise ValueError(f"SensorReadout: the scene has no sensor {missing[0]!r}")
        self.torque_cols = np.concatenate([sensor[f"{j}_torque"] for j in spec.joint_names])
        #: the floor-contact sensors of the bodies that are not feet (none if the robot has none)
        self.contact_cols = np.concatenate([np.zeros(0, dtype=int)] + [
            sensor[f"{b}_floor_contact"] for b in non_foot_bodies(model)])
        # each foot's net ground force (world frame) and its sole's position, left then right
        self.force_cols = force_columns(model)
        self.sole_cols = np.concatenate([sensor[f"{side}_foot_pos"] for side in SIDES])
        self.sole_quat_cols = np.concatenate([sensor[f"{side}_foot_quat"] for side in SIDES])
        self.cop_cols = np.array([sensor[f"{side}{COP_SENSOR}"] for side in SIDES])
        self.sole_size = spec.sole_size

    def sole_positions(self, sensordata: np.ndarray) -> np.ndarray:
        """``(N, 2, 3)`` sole centres (left, right) [m] from one ``(N, nsensordata)`` sensor row each."""
        return sensordata[:, self.sole_cols].reshape(len(sensordata), len(SIDES), 3)

    def sole_face_points(self, sensordata: np.ndarray, spacing: float) -> np.ndarray:
        r"""``(N, 2, K, 3)`` a grid over each sole's face, corners included, at most ``spacing`` [m] apart.

        Over ground made of flat squares a tilted sole's deepest point can lie between its corners, where it
        crosses a square's edge; between grid points it is missed by at most :math:`\Delta \tan\alpha`
        (``spacing`` Δ, the sole's tilt α).
        """
        counts = [int(np.ceil(size / spacing)) + 1 for size in self.sole_size]
        x, y = (np.linspace(-0.5 * size, 0.5 * size, k) for size, k in zip(self.sole_size, counts, strict=True))
        grid = np.stack(np.meshgrid(x, y, indexing="ij"), axis=-1).reshape(-1, 2)
        return self._on_soles(sensordata, np.column_stack([grid, np.zeros(len(grid))]))

    def T_world_soles(self, sensordata: np.ndarray) -> np.ndarray:
        """``(N, 2, 4, 4)`` each sole frame's pose in the world (left, right) from ``(N, nsensordata)`` rows."""
        n = len(sensordata)
        quat = sensordata[:, self.sole_quat_cols].reshape(n * len(SIDES), 4)  # MuJoCo's wxyz
        T = np.zeros((n, len(SIDES), 4, 4))
        T[..., :3, :3] = Rotation.from_quat(quat, scalar_first=True).as_matrix().reshape(n, len(SIDES), 3, 3)
        T[..., :3, 3] = self.sole_positions(sensordata)
        T[..., 3, 3] = 1.0
        return T

    def _on_soles(self, sensordata: np.ndarray, p_sole: np.ndarray) -> np.ndarray:
        """``(N, 2, K, 3)`` world positions of ``(K, 3)`` points in each sole's frame (left, right) [m]."""
        T = self.T_world_soles(sensordata)
        return np.einsum("nsij,kj->nski", T[..., :3, :3], p_sole) + T[..., None, :3, 3]

    def zmp_margin(self, sensordata: np.ndarray, contact_force_threshold: float) -> np.ndarray:
        """``(N,)`` the ZMP's signed distance to the support polygon [m] from one ``(N, nsensordata)`` row each.

        > 0 inside; NaN where no sole carries more than ``contact_force_threshold`` [N] (flight).
        """
        load = sole_loads(sensordata[:, self.force_cols])  # (N, 2)
        contact = load > contact_force_threshold
        weight = np.where(contact, load, 0.0)
        total = weight.sum(axis=1)
        cop = sensordata[:, self.cop_cols][..., :2]  # (N, 2, 2)
        zmp = np.einsum("ns,nsk->nk", weight, cop) / np.where(total > 0.0, total, 1.0)[:, None]
        margin = support_margins(zmp, self.T_world_soles(sensordata), contact, self.sole_size)
        return np.where(contact.any(axis=1), margin, np.nan)

    def read(self, sensordata: np.ndarray, contact_force_threshold: float, zmp: bool = False) -> Sensed:
        """Reduce one step's ``(N, substeps, nsensordata)`` sensor values to :class:`Sensed`.

        ``contact_force_threshold``: the mean sole normal force above which a sole is in contact [N];
        ``zmp``: also the ZMP margin (what only the ``zmp_margin`` reward reads).
        """
        sole_force = sole_loads(sensordata[:, :, self.force_cols]).mean(axis=1)
        return Sensed(
            torque=sensordata[:, :, self.torque_cols].mean(axis=1),
            sole_force=sole_force,
            contact=sole_force > contact_force_threshold,
            sole_pos=self.sole_positions(sensordata[:, -1]),
            non_foot_contact=(sensordata[:, :, self.contact_cols] > 0).any(axis=(1, 2)),
            zmp_margin=self.zmp_margin(sensordata[:, -1], contact_force_threshold) if zmp else None,
        )
