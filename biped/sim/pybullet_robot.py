r"""A robot in PyBullet from its working URDF, with the collision shapes and the frames of its MuJoCo scene.

The PyBullet twin of a scene (:mod:`biped.sim.pybullet_sim`) loads the robot's working URDF (the toolkit's
names, merged joints fixed: ``Robot.urdf``) with its inertials (``URDF_USE_INERTIA_FROM_FILE``). What the
URDF does not say the same way as the MuJoCo scene is taken from the compiled scene itself, so both engines
meet the ground with the same shapes:

* every ``<collision>`` and ``<visual>`` is replaced by the scene's geoms that touch the floor or the terrain
  tiles (:func:`ground_geoms`: MuJoCo's ``contype``/``conaffinity`` rule), placed in the link of the body that
  holds them (a body of a fused MJCF, such as the built-in robot's trunk, is the URDF link of that name);
* ``<dynamics>`` is dropped: joint damping and stiffness are applied with the PD law, as MuJoCo does
  (:mod:`biped.sim.pybullet_pd`);
* a link without ``<inertial>`` (a frame: the sole, the IMU) gets zero mass, as MuJoCo gives it (PyBullet's
  default would be 1 kg).

:class:`LinkMap` ties each PyBullet link to the MuJoCo body that holds it: a link that is a scene body is that
body, any other (a fused link) belongs to the body of its nearest ancestor that is.
"""

from __future__ import annotations

import warnings
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np
from scipy.spatial.transform import Rotation

from biped.core.body_tree import is_below

#: MuJoCo geom types the twin can build, and the URDF geometry each becomes.
_SHAPES = {int(mujoco.mjtGeom.mjGEOM_BOX): "box", int(mujoco.mjtGeom.mjGEOM_SPHERE): "sphere",
           int(mujoco.mjtGeom.mjGEOM_CAPSULE): "capsule", int(mujoco.mjtGeom.mjGEOM_CYLINDER): "cylinder"}
#: The base link's index in PyBullet's link numbering.
BASE_LINK = -1


def _collide(model: mujoco.MjModel, a: int, b: int) -> bool:
    """MuJoCo's filter: geoms ``a`` and ``b`` collide when one's ``contype`` meets the other's ``conaffinity``."""
    contype, conaffinity = model.geom_contype, model.geom_conaffinity
    return bool((contype[a] & conaffinity[b]) or (contype[b] & conaffinity[a]))


def ground_geoms(model: mujoco.MjModel) -> dict[int, tuple[int, ...]]:
    """``{robot geom: (the world geoms it touches, ...)}`` for every robot geom that touches a world geom."""
    world = np.flatnonzero(model.geom_bodyid == 0)
    out = {}
    for g in np.flatnonzero(model.geom_bodyid != 0):
        touched = tuple(int(w) for w in world if _collide(model, int(g), int(w)))
        if touched:
            out[int(g)] = touched
    return out


def _origin(pos: np.ndarray, quat_wxyz: np.ndarray) -> ET.Element:
    """A URDF ``<origin>`` of a MuJoCo pose (``rpy``: roll, pitch, yaw about the fixed axes).

    At a pitch of ±90° (G1's shoulder capsules, its waist's inertia frame) the roll and yaw share one axis:
    scipy warns and sets yaw to 0, and the roll it returns then carries the whole turn, so the rotation is
    exact and the warning is noise.
    """
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="Gimbal lock detected", category=UserWarning)
        rpy = Rotation.from_quat(quat_wxyz, scalar_first=True).as_euler("xyz")
    return ET.Element("origin", xyz=" ".join(f"{v:.17g}" for v in pos), rpy=" ".join(f"{v:.17g}" for v in rpy))


def _geometry(model: mujoco.MjModel, g: int) -> ET.Element:
    """The URDF ``<geometry>`` of MuJoCo geom ``g`` (one-line error for a shape the twin cannot build)."""
    kind = _SHAPES.get(int(model.geom_type[g]))
    if kind is None:
        body = model.body(model.geom_bodyid[g]).name
        raise ValueError(f"PyBullet twin: geom {model.geom(g).name or g} of body {body}"
                         f" is a MuJoCo type {int(model.geom_type[g])} shape, which the twin does not build")
    size = model.geom_size[g]
    geometry = ET.Element("geometry")
    if kind == "box":
        ET.SubElement(geometry, "box", size=" ".join(f"{2 * v:.17g}" for v in size))
    elif kind == "sphere":
        ET.SubElement(geometry, "sphere", radius=f"{size[0]:.17g}")
    else:  # a capsule's or cylinder's length is its straight part, MuJoCo's size[1] is half of it
        ET.SubElement(geometry, kind, radius=f"{size[0]:.17g}", length=f"{2 * size[1]:.17g}")
    return geometry


def twin_urdf(urdf: Path, model: mujoco.MjModel) -> str:
    """The working URDF's text with the scene's ground-touching geoms as its collisions (see the module).

    Raises:
        ValueError: a body of the scene that touches the ground is no link of the URDF, or a shape cannot be
            built (one line).
    """
    root = ET.fromstring(urdf.read_text())
    links = {link.get("name"): link for link in root.iter("link")}
    for link in links.values():
        for child in list(link):
            if child.tag in ("collision", "visual"):
                link.remove(child)
        if link.find("inertial") is None:
            inertial = ET.SubElement(link, "inertial")  # with its origin: PyBullet warns of an inertial without
            ET.SubElement(inertial, "origin", xyz="0 0 0", rpy="0 0 0")
            ET.SubElement(inertial, "mass", value="0")
            ET.SubElement(inertial, "inertia", ixx="0", ixy="0", ixz="0", iyy="0", iyz="0", izz="0")
    for joint in root.iter("joint"):
        for child in list(joint):
            if child.tag == "dynamics":
                joint.remove(child)
    trunk = model.body(1).name
    for g in ground_geoms(model):
        body = model.body(model.geom_bodyid[g]).name
        link = links.get(body)
        if link is None:
            raise ValueError(f"PyBullet twin: the scene's body {body!r} (under {trunk!r}) is no link of {urdf.name}")
        collision = ET.SubElement(link, "collision", name=model.geom(g).name or f"geom_{g}")
        collision.append(_origin(model.geom_pos[g], model.geom_quat[g]))
        collision.append(_geometry(model, g))
    return ET.tostring(root, encoding="unicode")


@dataclass(frozen=True)
class LinkMap:
    """PyBullet links ↔ MuJoCo bodies of one loaded robot.

    Attributes:
        link_of_body: ``{MuJoCo body id: PyBullet link index}`` (:data:`BASE_LINK` for the trunk).
        body_of_link: ``{PyBullet link index: MuJoCo body id}`` for every link, fused ones included.
        joint_index: ``(J,)`` PyBullet joint index of each actuated joint, in actuator order.
        dof_of_joint: ``(J,)`` the MuJoCo ``qvel`` column of each actuated joint.
    """

    link_of_body: dict[int, int]
    body_of_link: dict[int, int]
    joint_index: np.ndarray
    dof_of_joint: np.ndarray

    def links_in_subtree(self, model: mujoco.MjModel, body: int) -> tuple[int, ...]:
        """The PyBullet links whose MuJoCo body is ``body`` or below it."""
        return tuple(link for link, b in self.body_of_link.items() if is_below(model, b, body))


def link_map(p: object, client: int, body_uid: int, model: mujoco.MjModel) -> LinkMap:
    """Tie the links of a loaded robot to the scene's bodies and its actuators to PyBullet joints.

    Raises:
        ValueError: an actuated joint or a scene body is missing from the PyBullet robot (one line).
    """
    bodies = {model.body(b).name: b for b in range(1, model.nbody)}
    root = p.getBodyInfo(body_uid, physicsClientId=client)[0].decode()
    if bodies.get(root) != 1:
        raise ValueError(f"PyBullet twin: the URDF's root link {root!r} is not the scene's trunk "
                         f"{model.body(1).name!r}")
    body_of_link, link_of_body, joints = {BASE_LINK: 1}, {1: BASE_LINK}, {}
    for j in range(p.getNumJoints(body_uid, physicsClientId=client)):
        info = p.getJointInfo(body_uid, j, physicsClientId=client)
        name, parent = info[12].decode(), info[16]
        body_of_link[j] = bodies.get(name, body_of_link[parent])  # parents come first in PyBullet's order
        if name in bodies:
            link_of_body[bodies[name]] = j
        joints[info[1].decode()] = j
    missing = [model.body(b).name for b in range(1, model.nbody) if b not in link_of_body]
    if missing:
        raise ValueError(f"PyBullet twin: the scene's body {missing[0]!r} is no link of the URDF")
    index, dofs = [], []
    for a in range(model.nu):
        jid = int(model.actuator_trnid[a, 0])
        name = model.joint(jid).name
        if name not in joints:
            raise ValueError(f"PyBullet twin: the scene's actuated joint {name!r} is no joint of the URDF")
        index.append(joints[name])
        dofs.append(int(model.jnt_dofadr[jid]))
    return LinkMap(link_of_body, body_of_link, np.array(index), np.array(dofs))
