"""The contact-force ZMP: the centre of pressure of a MuJoCo model's floor contacts."""

from __future__ import annotations

import mujoco
import numpy as np

from biped.core.constants import SIDES

#: Below this total normal force there is no centre of pressure [N].
MIN_NORMAL_FORCE = 1.0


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
        for s, side in enumerate(SIDES):  # a sole's geoms are those of the body that carries its sole site
            self._side_of_geom[model.geom_bodyid == model.site(f"{side}_foot").bodyid] = s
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
