r"""The scene's sensors on a PyBullet robot, written in MuJoCo's ``sensordata`` layout.

:class:`SensorLayout` reads the compiled scene's sensor table (type, object, address) once; each row is then
filled at the instant MuJoCo measures it (the state at the start of a physics step, the contact forces
that act during it):

===============  ========================================================================================
``framepos``      the site's world position [m]
``framequat``     the site's world orientation, wxyz
``gyro``          the site's angular velocity in the site frame [rad/s]
``velocimeter``   the site's linear velocity in the site frame [m/s]
``jointpos/vel``  the joint's angle [rad] and rate [rad/s]
``actuatorfrc``   the servo's clipped force [N·m] (:class:`biped.sim.pybullet_pd.ServoLaw`)
``contact``       with the world, from PyBullet's contact points of the step: ``found`` counts the body's
                  (or subtree's) points on the ground; ``force`` with ``netforce`` is their summed force,
                  world frame, as MuJoCo reports it: the robot's force on the ground, :math:`-\sum_i f_i` of
                  the ground's forces :math:`f_i`; ``pos`` with ``netforce`` is their force-weighted centroid,
                  :math:`\sum_i f_{z,i} p_i / \sum_i f_{z,i}` (the foot's centre of pressure; zeros without one)
===============  ========================================================================================

The kinematic rows (site frames and velocities, joints) are functions of the state alone: they are MuJoCo's
kinematics of PyBullet's state (``mj_sensorPos``, ``mj_sensorVel``), which the engine runs anyway for the
implicit step's mass matrix; tests/sim/test_pybullet_sim.py checks PyBullet's own link frames and
velocities against them. Any other sensor type (an accelerometer, a subtree quantity) is a one-line error
naming it: the task drops the accelerometer.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from biped.sim.pybullet_robot import LinkMap

_S = mujoco.mjtSensor
_SITE_KINDS = (int(_S.mjSENS_FRAMEPOS), int(_S.mjSENS_FRAMEQUAT), int(_S.mjSENS_GYRO), int(_S.mjSENS_VELOCIMETER))
_JOINT_KINDS = (int(_S.mjSENS_JOINTPOS), int(_S.mjSENS_JOINTVEL))
_FOUND = 1 << int(mujoco.mjtConDataField.mjCONDATA_FOUND)
_FORCE = 1 << int(mujoco.mjtConDataField.mjCONDATA_FORCE)
_POS = 1 << int(mujoco.mjtConDataField.mjCONDATA_POS)
_NETFORCE = 3


@dataclass(frozen=True)
class ContactSensor:
    """A contact sensor against the world: its columns, the links it sums over and what it reports.

    ``kind``: ``"found"`` (the points counted), ``"force"`` (their net force) or ``"pos"`` (their centroid).
    """

    cols: slice
    links: frozenset[int]
    kind: str


class SensorLayout:
    """Which PyBullet quantity goes in which ``sensordata`` column of a scene (see the module).

    Raises:
        ValueError: a sensor the PyBullet engine does not measure (one line naming it).
    """

    def __init__(self, model: mujoco.MjModel, links: LinkMap) -> None:
        self.nsensordata = model.nsensordata
        self.contacts: list[ContactSensor] = []
        kinematic: list[int] = []  # the columns of the site and joint sensors
        actuators: list[tuple[int, int]] = []  # (column, actuator)
        for i in range(model.nsensor):
            kind, obj, adr = int(model.sensor_type[i]), int(model.sensor_objid[i]), int(model.sensor_adr[i])
            cols = slice(adr, adr + int(model.sensor_dim[i]))
            name = model.sensor(i).name
            if (kind in _SITE_KINDS and model.sensor_objtype[i] == mujoco.mjtObj.mjOBJ_SITE) or kind in _JOINT_KINDS:
                kinematic.extend(range(cols.start, cols.stop))
            elif kind == _S.mjSENS_ACTUATORFRC:
                actuators.append((adr, obj))
            elif kind == _S.mjSENS_CONTACT:
                self.contacts.append(self._contact(model, links, i, cols, name))
            else:
                raise ValueError(f"PyBullet engine: sensor {name!r} (MuJoCo type {kind}) is not measured in PyBullet")
        self.kinematic_cols = np.array(kinematic, dtype=int)
        self.actuator_cols = np.array([col for col, _ in actuators], dtype=int)
        self.actuator_ids = np.array([a for _, a in actuators], dtype=int)
        #: ``(L + 1, C)`` whether PyBullet link ``l`` (row ``l + 1``: the base is -1) counts in contact sensor ``C``
        self._members = np.zeros((max(links.body_of_link) + 2, len(self.contacts)), dtype=bool)
        for k, sensor in enumerate(self.contacts):
            self._members[np.array(sorted(sensor.links)) + 1, k] = True

    @staticmethod
    def _contact(model: mujoco.MjModel, links: LinkMap, i: int, cols: slice, name: str) -> ContactSensor:
        data, reduce = int(model.sensor_intprm[i, 0]), int(model.sensor_intprm[i, 1])
        against_world = model.sensor_reftype[i] == mujoco.mjtObj.mjOBJ_BODY and model.sensor_refid[i] == 0
        objtype, obj = model.sensor_objtype[i], int(model.sensor_objid[i])
        if objtype == mujoco.mjtObj.mjOBJ_XBODY:  # a subtree
            members = links.links_in_subtree(model, obj)
        elif objtype == mujoco.mjtObj.mjOBJ_BODY:
            members = tuple(link for link, b in links.body_of_link.items() if b == obj)
        else:
            members = ()
        kinds = {(_FOUND, reduce): "found", (_FORCE, _NETFORCE): "force", (_POS, _NETFORCE): "pos"}
        kind = kinds.get((data, reduce))
        if not against_world or not members or kind is None:
            raise ValueError(f"PyBullet engine: contact sensor {name!r} is neither a body's contact count nor a "
                             "subtree's net force or its point against the world")
        return ContactSensor(cols, frozenset(members), kind)

    def fill_kinematics(self, row: np.ndarray, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        """Write the site and joint sensors of ``data``'s state (after MuJoCo's kinematics and ``mj_comVel``)."""
        mujoco.mj_sensorPos(model, data)
        mujoco.mj_sensorVel(model, data)
        row[self.kinematic_cols] = data.sensordata[self.kinematic_cols]

    def fill_actuators(self, row: np.ndarray, actuator_force: np.ndarray) -> None:
        """Write the actuator sensors from the servos' ``(J,)`` forces (actuator order) [N·m]."""
        row[self.actuator_cols] = actuator_force[self.actuator_ids]

    def fill_contacts(self, row: np.ndarray, contact_links: np.ndarray, f_world_ground: np.ndarray,
                      p_world_contact: np.ndarray) -> None:
        """Write the contact sensors from the step's ground contacts.

        ``(K,)`` robot links, ``(K, 3)`` the ground's forces on them [N] and ``(K, 3)`` the points [m], world frame.
        """
        members = self._members[contact_links + 1]  # (K, C)
        for k, s in enumerate(self.contacts):
            mine = members[:, k]
            if s.kind == "force":
                row[s.cols] = -f_world_ground[mine].sum(axis=0)
            elif s.kind == "pos":
                load = f_world_ground[mine, 2]
                total = load.sum()
                row[s.cols] = (load @ p_world_contact[mine]) / total if total > 0.0 else 0.0
            else:
                row[s.cols] = float(mine.sum())
