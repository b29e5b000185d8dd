r"""One robot in its own PyBullet world: the twin of its MuJoCo model, its ground, and one physics step.

A :class:`PyBulletWorld` is one ``DIRECT`` client (worlds share nothing, so a robot's trajectory does not
depend on the others). From the robot's own compiled MuJoCo model it takes everything a perturbation
changes, so a stress condition is the same numbers in both engines:

* masses and inertias: each link's URDF mass and inertia times its body's MuJoCo mass over the URDF's;
* friction: MuJoCo takes the larger of two geoms' sliding frictions, PyBullet multiplies them: the ground
  gets 1 and a link the largest ``max(f_geom, f_ground)`` of its geoms;
* the servo law and the joints' damping, springs and rotor inertia (:class:`~biped.sim.pybullet_pd.ServoLaw`);
* the ground: the world's floor plane and terrain boxes at their MuJoCo poses, re-read before every step
  (``biped.model.terrain`` moves a robot's tiles as it walks); a link touches the floor, the tiles, or both,
  as its geoms do in MuJoCo (PyBullet collision groups);
* gravity and the timestep.

A step (:meth:`PyBulletWorld.substep`, :data:`SPLIT` PyBullet steps) reads the sensors at the step's start,
applies the servo and passive
torques made implicit (:func:`~biped.sim.pybullet_pd.implicit_torque`) and the push (at the MuJoCo body's CoM,
world frame), and lets PyBullet solve and integrate the step; the contact sensors are PyBullet's contact
points of that step. PyBullet's default joint motors, its link damping and sleeping are off.
"""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np
from scipy.spatial.transform import Rotation

from biped.sim.pybullet_pd import ServoLaw, external_force, implicit_torque, rigid_dynamics
from biped.sim.pybullet_robot import BASE_LINK, ground_geoms, link_map
from biped.sim.pybullet_sensors import SensorLayout
from biped.sim.pybullet_state import BaseFrame, from_pybullet, to_pybullet

#: PyBullet steps per MuJoCo physics step. The implicit torque's contact forces are one PyBullet step old
#: (``biped.sim.pybullet_pd``); at the task's 4 ms that lag lets the kid robot's stand rock and fall within 3 s,
#: at 2 ms it stands (docs/analysis.md, *Second engine*).
SPLIT = 2
#: PyBullet collision groups: the robot's links, the floor plane, the terrain boxes.
_ROBOT, _FLOOR, _TILES = 1, 2, 4


class PyBulletWorld:
    """One robot of ``model`` in a PyBullet client loaded from ``urdf_path`` (the twin URDF).

    Args:
        p: the ``pybullet`` module.
        urdf_path: :func:`biped.sim.pybullet_robot.twin_urdf` written to a file.
        model: the robot's own compiled MuJoCo model (perturbed or not).
        implicit: add MuJoCo's implicit damping and rotor inertia to PyBullet's step (False: PyBullet's own
            explicit step; docs/analysis.md measures both).
    """

    def __init__(self, p: Any, urdf_path: str, model: mujoco.MjModel, implicit: bool = True) -> None:
        self.p, self.model, self.implicit = p, model, implicit
        self.client = c = p.connect(p.DIRECT)
        self.uid = p.loadURDF(urdf_path, flags=p.URDF_USE_INERTIA_FROM_FILE, physicsClientId=c)
        self.links = link_map(p, c, self.uid, model)
        self.sensors = SensorLayout(model, self.links)
        self.frame = BaseFrame.from_dynamics_info(p.getDynamicsInfo(self.uid, BASE_LINK, physicsClientId=c))
        self.joints = [int(j) for j in self.links.joint_index]
        self.dofs = self.links.dof_of_joint
        self.law = ServoLaw.from_model(model)
        self.dt = float(model.opt.timestep)
        self._data = mujoco.MjData(model)  # the mass matrix's scratch
        self._trunk_com = model.body_ipos[1].copy()  # the push acts at the trunk body's CoM (fused links included)
        p.setGravity(*model.opt.gravity, physicsClientId=c)
        p.setTimeStep(self.dt / SPLIT, physicsClientId=c)
        n = p.getNumJoints(self.uid, physicsClientId=c)
        p.setJointMotorControlArray(self.uid, list(range(n)), p.VELOCITY_CONTROL, forces=[0.0] * n, physicsClientId=c)
        self._ground = self._build_ground()
        self._apply_dynamics()
        self.qpos = np.zeros(model.nq)
        self.qvel = np.zeros(model.nv)
        self.qpos[3] = 1.0
        self.forget_step()

    def forget_step(self) -> None:
        """No last step: no contacts, no acceleration (after the robot is put somewhere else)."""
        #: the last step's ground contacts: robot link, world point [m], the ground's force on the robot [N]
        self.contact_links, self.contact_points, self.contact_forces = (np.zeros(0, dtype=int), np.zeros((0, 3)),
                                                                        np.zeros((0, 3)))
        #: the last step's generalized acceleration (MuJoCo layout), ``(qvel' - qvel) / dt``
        self.qacc = np.zeros(self.model.nv)
        self._f_ext = np.zeros(self.model.nv)  # the last step's contact, limit and push forces (generalized)
        self._points_of_steps: list[np.ndarray] = []

    # -- the model -------------------------------------------------------------------------------------
    def _build_ground(self) -> dict[int, int]:
        """A PyBullet body per world geom a robot geom touches: ``{MuJoCo geom: PyBullet body}``."""
        p, c, m = self.p, self.client, self.model
        touched = ground_geoms(m)
        world = sorted({w for ws in touched.values() for w in ws})
        bodies = {}
        for w in world:
            if m.geom_type[w] == mujoco.mjtGeom.mjGEOM_PLANE:
                shape, group = p.createCollisionShape(p.GEOM_PLANE, physicsClientId=c), _FLOOR
            elif m.geom_type[w] == mujoco.mjtGeom.mjGEOM_BOX:
                shape = p.createCollisionShape(p.GEOM_BOX, halfExtents=list(m.geom_size[w]), physicsClientId=c)
                group = _TILES
            else:
                raise ValueError(f"PyBullet engine: world geom {m.geom(w).name!r} is neither a plane nor a box")
            bodies[w] = p.createMultiBody(0, shape, physicsClientId=c)
            p.setCollisionFilterGroupMask(bodies[w], -1, group, _ROBOT, physicsClientId=c)
            p.changeDynamics(bodies[w], -1, lateralFriction=1.0, restitution=0.0, physicsClientId=c)
        self._placed: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self._link_masks = {link: 0 for link in self.links.body_of_link}
        self._link_friction = {link: 0.0 for link in self.links.body_of_link}
        for g, ws in touched.items():
            link = self.links.link_of_body[int(m.geom_bodyid[g])]
            for w in ws:
                self._link_masks[link] |= _FLOOR if m.geom_type[w] == mujoco.mjtGeom.mjGEOM_PLANE else _TILES
                self._link_friction[link] = max(self._link_friction[link], m.geom_friction[g, 0],
                                                m.geom_friction[w, 0])
        for link, mask in self._link_masks.items():
            p.setCollisionFilterGroupMask(self.uid, link, _ROBOT, mask, physicsClientId=c)
        return bodies

    def _apply_dynamics(self) -> None:
        """Masses, inertias and frictions of the model (see the module), damping and sleeping off."""
        p, c, m = self.p, self.client, self.model
        info = {link: p.getDynamicsInfo(self.uid, link, physicsClientId=c) for link in self.links.body_of_link}
        urdf_mass = np.zeros(m.nbody)
        for link, body in self.links.body_of_link.items():
            urdf_mass[body] += info[link][0]
        for link, body in self.links.body_of_link.items():
            scale = m.body_mass[body] / urdf_mass[body] if urdf_mass[body] > 0 else 1.0
            p.changeDynamics(self.uid, link, mass=info[link][0] * scale,
                             localInertiaDiagonal=[v * scale for v in info[link][2]],
                             lateralFriction=self._link_friction[link], spinningFriction=0.0, rollingFriction=0.0,
                             restitution=0.0, linearDamping=0.0, angularDamping=0.0, jointDamping=0.0,
                             physicsClientId=c)
        # alone: PyBullet 3.2.7 applies the other arguments of a call with activationState to the base
        p.changeDynamics(self.uid, BASE_LINK, activationState=p.ACTIVATION_STATE_DISABLE_SLEEPING, physicsClientId=c)

    def sync_ground(self) -> None:
        """Place the ground bodies where the MuJoCo model holds its world geoms now (moved ones only)."""
        m = self.model
        for g, body in self._ground.items():
            pos, quat = m.geom_pos[g], m.geom_quat[g]
            last = self._placed.get(g)
            if last is None or not (np.array_equal(last[0], pos) and np.array_equal(last[1], quat)):
                xyzw = Rotation.from_quat(quat, scalar_first=True).as_quat()
                self.p.resetBasePositionAndOrientation(body, list(pos), list(xyzw), physicsClientId=self.client)
                self._placed[g] = (pos.copy(), quat.copy())

    # -- state -----------------------------------------------------------------------------------------
    def set_state(self, qpos: np.ndarray, qvel: np.ndarray) -> None:
        """Put the robot at MuJoCo ``qpos``, ``qvel``."""
        p, c = self.p, self.client
        self.qpos[:], self.qvel[:] = qpos, qvel
        pos, orn, v, w = to_pybullet(self.frame, self.qpos, self.qvel)
        p.resetBasePositionAndOrientation(self.uid, pos, orn, physicsClientId=c)
        p.resetBaseVelocity(self.uid, v, w, physicsClientId=c)
        p.resetJointStatesMultiDof(self.uid, self.joints, [[x] for x in self.qpos[7:]],
                                   targetVelocities=[[x] for x in self.qvel[6:]], physicsClientId=c)

    def _read_state(self) -> None:
        """``qpos``, ``qvel`` (MuJoCo layout) from PyBullet's base and joints, now."""
        p, c = self.p, self.client
        pos, orn = p.getBasePositionAndOrientation(self.uid, physicsClientId=c)
        v, w = p.getBaseVelocity(self.uid, physicsClientId=c)
        R = np.reshape(p.getMatrixFromQuaternion(orn), (3, 3))
        from_pybullet(self.frame, pos, R, v, w, self.qpos, self.qvel)
        states = p.getJointStates(self.uid, self.joints, physicsClientId=c)
        self.qpos[7:] = [s[0] for s in states]
        self.qvel[6:] = [s[1] for s in states]

    # -- stepping --------------------------------------------------------------------------------------
    def substep(self, q_target: np.ndarray, force: np.ndarray | None, row: np.ndarray) -> None:
        """One MuJoCo physics step holding ``q_target`` ``(J,)``, ``force`` ``(3,)`` [N] on the trunk; sensors: ``row``.

        It is :data:`SPLIT` PyBullet steps, each with its own servo torque. ``row`` gets the sensors at the
        step's start (``SensorLayout``); the servo force and the contact forces are the means over the step.
        """
        qvel0 = self.qvel.copy()
        servo = np.zeros(self.law.kp.shape)
        links, forces = [], []
        for k in range(SPLIT):
            servo += self._pybullet_step(q_target, force, row if k == 0 else None) / SPLIT
            links.append(self.contact_links)
            forces.append(self.contact_forces / SPLIT)
        self.contact_links, self.contact_forces = np.concatenate(links), np.concatenate(forces)
        self.contact_points = np.concatenate([self._points_of_steps.pop(0) for _ in range(SPLIT)])
        self.sensors.fill_actuators(row, servo)
        self.sensors.fill_contacts(row, self.contact_links, self.contact_forces, self.contact_points)
        self.qacc[:] = (self.qvel - qvel0) / self.dt

    def _pybullet_step(self, q_target: np.ndarray, force: np.ndarray | None, row: np.ndarray | None) -> np.ndarray:
        """One PyBullet step of ``dt / SPLIT``: its start's kinematic sensors in ``row`` (if given); its servo force."""
        p, c, d, h = self.p, self.client, self._data, self.dt / SPLIT
        q, qd = self.qpos[7:], self.qvel[6:]
        d.qpos[:], d.qvel[:] = self.qpos, self.qvel
        M, bias = rigid_dynamics(self.model, d)  # also MuJoCo's kinematics of this state: the site sensors
        servo = self.law.actuator_force(q_target, q, qd)
        torque = servo + self.law.passive_force(q, qd)
        if self.implicit:
            torque = implicit_torque(M, bias, self.dofs, self.law, torque, h, np.abs(servo) >= self.law.force_limit,
                                     self._f_ext)
        if row is not None:
            self.sensors.fill_kinematics(row, self.model, d)
        p.setJointMotorControlArray(self.uid, self.joints, p.TORQUE_CONTROL, forces=list(torque), physicsClientId=c)
        if force is not None and np.any(force):
            at = d.xpos[1] + d.xmat[1].reshape(3, 3) @ self._trunk_com
            p.applyExternalForce(self.uid, BASE_LINK, list(force), list(at), p.WORLD_FRAME, physicsClientId=c)
        qvel0 = self.qvel.copy()
        p.stepSimulation(physicsClientId=c)
        self._read_contacts()
        self._points_of_steps.append(self.contact_points)
        self._read_state()
        self._f_ext = external_force(M, bias, self.dofs, torque, (self.qvel - qvel0) / h)
        return servo

    def _read_contacts(self) -> None:
        """The step's ground contact points: each link, point and the ground's force on the robot (world frame)."""
        points = self.p.getContactPoints(bodyA=self.uid, physicsClientId=self.client)  # the ground is all else
        self.contact_links = np.array([pt[3] for pt in points], dtype=int)
        self.contact_points = np.array([pt[6] for pt in points]).reshape(-1, 3)
        self.contact_forces = np.array([np.multiply(pt[9], pt[7]) + np.multiply(pt[10], pt[11])
                                        + np.multiply(pt[12], pt[13]) for pt in points]).reshape(-1, 3)

    def close(self) -> None:
        """Disconnect the client."""
        if self.client is not None:
            self.p.disconnect(physicsClientId=self.client)
            self.client = None
