"""The contact-force ZMP: the centre of pressure of a MuJoCo model's floor contacts."""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np

from biped.core.zmp import support_ground_height
from biped.task.readout import force_columns, sole_loads

#: Below this total normal force there is no centre of pressure [N].
MIN_NORMAL_FORCE = 1.0


class ContactZmp:
    """Centre of pressure of the floor contacts of a MuJoCo model, on a scratch ``MjData``.

    With the contact forces ``f_i`` (world frame, on the robot) at points ``r_i``, the point ``p`` on the
    floor ``z = z0`` about which their moment has no horizontal component is::

        p_x = (Σ x_i f_zi - Σ (z_i - z0) f_xi) / Σ f_zi,    p_y = (Σ y_i f_zi - Σ (z_i - z0) f_yi) / Σ f_zi

    (the second sums vanish for contacts exactly on the floor; MuJoCo's contact points sit mid-penetration).

    ``z0`` is the ground under the soles that carry the robot at that instant
    (``biped.core.zmp.support_ground_height`` of the ground under each sole, given per call, and the loads).
    The per-sole loads are the scene's foot force sensors (``biped.task.readout.sole_loads``), the task's
    own definition, read at the same instant as the CoP.

    Args:
        model: The scene (floor = the geoms of the world body).
        contact_force_threshold: a sole carries the robot above this load [N].
    """

    def __init__(self, model: mujoco.MjModel, contact_force_threshold: float) -> None:
        self.model = model
        self.threshold = contact_force_threshold
        self.data = mujoco.MjData(model)
        self._world = model.geom_bodyid == 0
        self._force_cols = force_columns(model)
        self._f6 = np.zeros(6)

    def __call__(
        self, qpos: np.ndarray, qvel: np.ndarray, ctrl: np.ndarray | None = None,
        sole_ground_z: np.ndarray | None = None,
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
        return self.from_data(d, sole_ground_z)

    def from_data(self, data: mujoco.MjData, sole_ground_z: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """CoP and per-sole loads of an ``MjData`` after ``mj_forward``; ``sole_ground_z`` (2,) [m], None: flat at 0."""
        foot = sole_loads(data.sensordata[self._force_cols])
        ground_z = 0.0 if sole_ground_z is None else float(support_ground_height(sole_ground_z, foot > self.threshold))
        points, forces = [], []
        for i in range(data.ncon):
            c = data.contact[i]
            g1, g2 = int(c.geom1), int(c.geom2)
            w1, w2 = self._world[g1], self._world[g2]
            if w1 == w2:
                continue  # not a floor contact (self-collisions are off, but be safe)
            mujoco.mj_contactForce(self.model, data, i, self._f6)
            # the contact force acts on geom2 along the frame's normal (geom1 → geom2)
            f_world = c.frame.reshape(3, 3).T @ self._f6[:3]
            points.append(c.pos.copy())
            forces.append(-f_world if not w1 else f_world)
        return centre_of_pressure(np.reshape(points, (-1, 3)), np.reshape(forces, (-1, 3)), ground_z), foot


def centre_of_pressure(p_world_points: np.ndarray, f_world_ground: np.ndarray, ground_z: float) -> np.ndarray:
    """``(2,)`` the centre of pressure [m] of ground forces ``(K, 3)`` [N] on the robot at points ``(K, 3)`` [m].

    The point on the plane ``z = ground_z`` about which their moment has no horizontal component (the class's
    formula); NaN below :data:`MIN_NORMAL_FORCE` of total normal force.
    """
    fz = f_world_ground[:, 2]
    fz_sum = float(fz.sum())
    if fz_sum < MIN_NORMAL_FORCE:
        return np.full(2, np.nan)
    dz = p_world_points[:, 2] - ground_z
    mx = float((p_world_points[:, 0] * fz - dz * f_world_ground[:, 0]).sum())
    my = float((p_world_points[:, 1] * fz - dz * f_world_ground[:, 1]).sum())
    return np.array([mx / fz_sum, my / fz_sum])


def engine_contacts(sim: Any, force_cols: np.ndarray, threshold: float,
                    sole_ground_z: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Centres of pressure, sole loads and accelerations of a second engine's robots, from their last physics step.

    ``sim``: a ``biped.sim.pybullet_sim.PyBulletSim`` (its ``last_contacts``, ``last_sensordata``, ``last_qacc``);
    ``force_cols``: ``(2, 3)`` the feet's force sensor columns; ``sole_ground_z``: ``(n, 2)`` [m].
    Returns ``(cop (n, 2) [m], foot_force (n, 2) [N], qacc (n, nv))``: what :class:`ContactZmp` gives of MuJoCo.
    """
    n = sim.num_envs
    foot = sole_loads(sim.last_sensordata()[:, force_cols])
    cop = np.full((n, 2), np.nan)
    for i in range(n):
        points, forces = sim.last_contacts(i)
        ground_z = float(support_ground_height(sole_ground_z[i], foot[i] > threshold))
        cop[i] = centre_of_pressure(points, forces, ground_z)
    return cop, foot, np.stack([sim.last_qacc(i) for i in range(n)])
