"""The working URDFs of a robot: the user's URDF with the toolkit's names, the other joints merged or held.

Inside the toolkit every robot's parts have the same names, so that Pinocchio, placo and MuJoCo read any
robot the way they read the built-in one (placo's ``HumanoidRobot`` needs a root link ``trunk`` and sole
frames ``left_foot`` and ``right_foot``; the task's sensors are named after the joints):

==========================  ===========================================================================
the config's ...            becomes
==========================  ===========================================================================
``trunk``                   ``trunk`` (the floating base)
``feet.left`` (sole frame)  ``left_foot``; the link it is fixed to, the last leg joint's child,
                            ``left_foot_link`` (a massless sole link is added at ``feet.sole_offset``
                            when the frame is that link or the offset is not zero)
``legs.left.<role>``        ``left_<role>`` (e.g. ``left_knee_pitch``)
``imu``                     ``imu``
==========================  ===========================================================================

Joints that are not leg joints become fixed joints at their standing angle (their links' masses stay, fixed
to their parents): always in the kinematic model Pinocchio and placo read, and in the physics model too
with ``other_joints = "merge"``. With ``"hold"`` the physics model (``hold=True``) keeps them as they are,
under their own names, for the scene's PD to hold (:mod:`biped.core.held_joints`).
Other links or joints that already carry one of these names get the suffix ``_urdf``. The leg joints come
first, in toolkit order (so MuJoCo's ``qpos[7:]`` starts with them). Mesh file names are
made absolute (``package://`` ones found as :mod:`biped.core.urdf_packages` says), so the working URDF can
live in a cache folder.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np

from biped.core.robot_config import RobotConfig, RobotConfigError
from biped.core.urdf_packages import resolve_meshes

__all__ = ["foot_link_name", "working_urdf"]

_SIDES = ("left", "right")
_MOVABLE = ("revolute", "continuous", "prismatic")


def foot_link_name(side: str) -> str:
    """The toolkit's name of the link a sole frame is fixed to (``left_foot_link``)."""
    return f"{side}_foot_link"


def _vector(text: str | None, default: tuple[float, float, float]) -> np.ndarray:
    return np.array([float(v) for v in text.split()]) if text else np.array(default, dtype=float)


def _fold_angle(joint: ET.Element, angle: float) -> None:
    """Make ``joint`` fixed at ``angle`` [rad]: its origin's rotation composed with the rotation about its axis."""
    from scipy.spatial.transform import Rotation

    origin = joint.find("origin")
    if origin is None:
        origin = ET.SubElement(joint, "origin")
    axis_el = joint.find("axis")
    axis = _vector(axis_el.get("xyz") if axis_el is not None else None, (1.0, 0.0, 0.0))
    rpy = _vector(origin.get("rpy"), (0.0, 0.0, 0.0))
    rotation = Rotation.from_euler("xyz", rpy) * Rotation.from_rotvec(axis / np.linalg.norm(axis) * angle)
    origin.set("rpy", " ".join(f"{v:.12g}" for v in rotation.as_euler("xyz")))
    origin.set("xyz", origin.get("xyz", "0 0 0"))
    joint.set("type", "fixed")
    for tag in ("axis", "limit", "dynamics", "mimic", "safety_controller", "calibration"):
        for child in joint.findall(tag):
            joint.remove(child)


def working_urdf(cfg: RobotConfig, hold: bool = False) -> str:
    """Return the working URDF text of ``cfg`` (see the module docstring): the other joints kept with ``hold``.

    Raises:
        RobotConfigError: The URDF cannot be parsed, the sole frame is not a link of a foot, or a held joint
            has a leg joint's toolkit name (one line).
    """
    try:
        root = ET.parse(cfg.urdf).getroot()
    except (ET.ParseError, OSError) as err:
        raise RobotConfigError(f"{cfg.path}: cannot parse the URDF {cfg.urdf} ({err})") from None
    links = {link.get("name"): link for link in root.findall("link")}
    joints = {joint.get("name"): joint for joint in root.findall("joint")}
    link_names = {cfg.trunk: "trunk"}
    if cfg.imu is not None:
        link_names[cfg.imu] = "imu"
    extra: list[tuple[str, str, tuple[float, float, float]]] = []  # (parent, sole link, offset): new sole links
    for side in _SIDES:
        last = cfg.legs[side][list(cfg.legs[side])[-1]]
        foot_link = joints[last].find("child").get("link")
        sole, offset = cfg.feet[side], cfg.sole_offset[side]
        if sole != foot_link and sole not in links:
            raise RobotConfigError(f"{cfg.path}: the {side} sole frame '{sole}' must be a link of {cfg.urdf.name}")
        link_names[foot_link] = foot_link_name(side)
        if sole == foot_link or any(offset):
            extra.append((link_names.get(sole, sole), f"{side}_foot", offset))
        else:
            link_names[sole] = f"{side}_foot"
    joint_names = {cfg.legs[side][role]: f"{side}_{role}" for side in _SIDES for role in cfg.legs[side]}
    leg_joints = set(joint_names)
    taken_links, taken_joints = set(link_names.values()), set(joint_names.values())
    for name in links:
        if name not in link_names and name in taken_links:
            link_names[name] = f"{name}_urdf"
    for name in joints:
        if name not in joint_names and name in taken_joints:
            if hold and joints[name].get("type") in _MOVABLE:
                raise RobotConfigError(f"{cfg.path}: held joint '{name}' has a leg joint's toolkit name; rename it "
                                       "or merge it (other_joints = \"merge\")")
            joint_names[name] = f"{name}_urdf"
    for name, link in links.items():
        link.set("name", link_names.get(name, name))
    try:
        resolve_meshes(root, cfg.urdf.parent, cfg.package_paths)
    except ValueError as err:
        raise RobotConfigError(f"{cfg.path}: {cfg.urdf.name}: {err}") from None
    for name, joint in joints.items():
        joint.set("name", joint_names.get(name, name))
        for tag in ("parent", "child"):
            el = joint.find(tag)
            el.set("link", link_names.get(el.get("link"), el.get("link")))
        if name not in leg_joints and joint.get("type") in _MOVABLE and not hold:
            _fold_angle(joint, cfg.stand.get(name, 0.0))
    for parent, sole, offset in extra:
        ET.SubElement(root, "link", name=sole)
        joint = ET.SubElement(root, "joint", name=f"{sole}_frame", type="fixed")
        ET.SubElement(joint, "parent", link=parent)
        ET.SubElement(joint, "child", link=sole)
        ET.SubElement(joint, "origin", xyz=" ".join(f"{v:.12g}" for v in offset), rpy="0 0 0")
    _legs_first(root, [f"{side}_{role}" for side in _SIDES for role in cfg.legs[side]])
    return ET.tostring(root, encoding="unicode")


def _legs_first(root: ET.Element, leg_joints: list[str]) -> None:
    """Put the leg joints first, in toolkit order, then the others as they were.

    MuJoCo numbers a URDF's joints in the order it lists them: so ``qpos[7:7 + n]`` are the leg joints in
    toolkit order, whatever order the vendor wrote.
    """
    joints = root.findall("joint")
    by_name = {j.get("name"): j for j in joints}
    for joint in joints:
        root.remove(joint)
    legs = set(leg_joints)
    rest = [j for j in joints if j.get("name") not in legs]
    root.extend([by_name[name] for name in leg_joints] + rest)
