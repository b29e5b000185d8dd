"""Generate the kid-size biped ``kid_biped`` (a URDF alone, no MJCF) and its ``robot.toml`` from one description.

A second robot, built unlike the built-in one: 6-joint legs with ankle roll, other names (``base_link``,
``l_knee``, ``l_sole``...), and an upper body with joints (a waist yaw and two shoulder pitch joints, merged
into the trunk at the stand: ``other_joints = "merge"``) with a fixed head and fixed elbows. Every link is
one solid primitive whose mass and uniform-density inertia give its inertial, and which is its visual and
collision shape. Joint frames are translations only: in the zero pose every frame is parallel to the world,
x forward, y left, z up.

Axes: hip pitch, knee and ankle pitch turn about -y on both legs (hip pitch > 0 swings the thigh forward,
knee < 0 bends the shank back); yaw and roll are mirrored (left +z / +x, right -z / -x). Efforts and speeds
follow kid-size servos (Dynamixel XM430/XM540-class torques; 8-10 rad/s, faster than those servos,
because the toolkit's gait keeps its timing at this size and the pitch joints then turn as fast as the
built-in robot's: measured on the reference walks, 7 rad/s saturated the knees and hip pitches).

``python -m biped.model.kid_biped`` rewrites ``models/kid_biped/``; ``tests/model/test_kid_biped.py`` checks
that the committed files equal what this module generates.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from biped.model.generate import Primitive, num, urdf_geometry, vec, write_generated
from models import MODELS_DIR

__all__ = [
    "KID_DIR",
    "generate_kid_config",
    "generate_kid_urdf",
    "generated_kid_files",
    "kid_links",
    "write_kid_models",
]

Vec = tuple[float, float, float]

KID_DIR = MODELS_DIR / "kid_biped"
NAME = "kid_biped"
HIP_LATERAL = 0.045  # [m], hip-yaw axis to the sagittal plane
HIP_YAW_DROP = 0.035  # [m], pelvis origin to the hip-yaw joint
HIP_YAW_TO_ROLL = 0.03  # [m]; hip roll and hip pitch axes coincide
THIGH = 0.15  # [m], hip pitch axis to knee
SHANK = 0.15  # [m], knee to ankle (ankle pitch and roll axes coincide)
ANKLE_TO_SOLE = 0.035  # [m]
SOLE_FORWARD = 0.01  # [m], sole centre ahead of the ankle axis
SOLE = (0.12, 0.065, 0.02)  # sole box: length, width, thickness [m]
STAND_BEND = 0.35  # [rad]: hip pitch +a, knee -2a, ankle pitch +a (sole flat, under the hip)

#: Leg roles (robot_config.LEG_ROLES) and their joint names without the side prefix.
LEG_JOINTS = {"hip_yaw": "hip_yaw", "hip_roll": "hip_roll", "hip_pitch": "hip_pitch", "knee_pitch": "knee",
              "ankle_pitch": "ankle_pitch", "ankle_roll": "ankle_roll"}
#: PD gains by role, chosen by measurement (stand_test at 500 Hz and 250 Hz); the held joints use hip pitch's.
KP = {"hip_yaw": 25.0, "hip_roll": 30.0, "hip_pitch": 30.0, "knee_pitch": 50.0, "ankle_pitch": 30.0,
      "ankle_roll": 25.0}
KD = {role: 1.0 for role in LEG_JOINTS}


@dataclass(frozen=True)
class Motor:
    """A revolute joint's limits: range [rad], effort [N·m], velocity [rad/s], viscous damping [N·m·s/rad]."""

    lower: float
    upper: float
    effort: float
    velocity: float
    damping: float = 0.1


MOTORS = {
    "hip_yaw": Motor(-0.8, 0.8, 7.0, 8.0),
    "hip_roll": Motor(-0.5, 0.5, 8.0, 8.0),
    "hip_pitch": Motor(-0.8, 1.6, 12.0, 10.0),
    "knee_pitch": Motor(-2.4, 0.0, 12.0, 10.0),
    "ankle_pitch": Motor(-1.2, 1.2, 8.0, 10.0),
    "ankle_roll": Motor(-0.5, 0.5, 8.0, 8.0),
    "waist_yaw": Motor(-1.0, 1.0, 6.0, 6.0),
    "shoulder_pitch": Motor(-2.5, 2.5, 4.0, 7.0),
}


@dataclass(frozen=True)
class Link:
    """One link and the joint to its parent (``motor`` None: a fixed joint; ``parent`` None: the root).

    A link without mass is a frame (IMU, sole): no inertial, no geometry.
    """

    name: str
    parent: str | None
    joint: str
    origin: Vec
    mass: float = 0.0
    primitive: Primitive | None = None
    axis: Vec = (0.0, 0.0, 0.0)
    motor: Motor | None = None


def _leg(p: str) -> list[Link]:
    """Hip yaw, hip roll, hip pitch, knee, ankle pitch, ankle roll, then the sole frame (``p``: "l" or "r")."""
    s = 1.0 if p == "l" else -1.0
    pitch = (0.0, -1.0, 0.0)
    j = {role: f"{p}_{name}" for role, name in LEG_JOINTS.items()}
    sole_z = -ANKLE_TO_SOLE + SOLE[2] / 2
    return [
        Link(f"{p}_hip_yaw_link", "base_link", j["hip_yaw"], (0.0, s * HIP_LATERAL, -HIP_YAW_DROP), 0.15,
             Primitive("cylinder", (0.02, HIP_YAW_TO_ROLL), (0.0, 0.0, -HIP_YAW_TO_ROLL / 2)),
             (0.0, 0.0, s), MOTORS["hip_yaw"]),
        Link(f"{p}_hip_roll_link", f"{p}_hip_yaw_link", j["hip_roll"], (0.0, 0.0, -HIP_YAW_TO_ROLL), 0.3,
             Primitive("box", (0.05, 0.04, 0.04), (0.0, 0.0, 0.0)), (s, 0.0, 0.0), MOTORS["hip_roll"]),
        Link(f"{p}_thigh", f"{p}_hip_roll_link", j["hip_pitch"], (0.0, 0.0, 0.0), 0.45,
             Primitive("box", (0.045, 0.045, THIGH), (0.0, 0.0, -THIGH / 2)), pitch, MOTORS["hip_pitch"]),
        Link(f"{p}_shank", f"{p}_thigh", j["knee_pitch"], (0.0, 0.0, -THIGH), 0.4,
             Primitive("box", (0.04, 0.045, SHANK), (0.0, 0.0, -SHANK / 2)), pitch, MOTORS["knee_pitch"]),
        Link(f"{p}_ankle_link", f"{p}_shank", j["ankle_pitch"], (0.0, 0.0, -SHANK), 0.15,
             Primitive("box", (0.04, 0.045, 0.03), (0.0, 0.0, 0.0)), pitch, MOTORS["ankle_pitch"]),
        Link(f"{p}_foot", f"{p}_ankle_link", j["ankle_roll"], (0.0, 0.0, 0.0), 0.25,
             Primitive("box", SOLE, (SOLE_FORWARD, 0.0, sole_z)), (s, 0.0, 0.0), MOTORS["ankle_roll"]),
        Link(f"{p}_sole", f"{p}_foot", f"{p}_sole_joint", (SOLE_FORWARD, 0.0, -ANKLE_TO_SOLE)),
    ]


def _arm(p: str) -> list[Link]:
    """A shoulder pitch joint (held) and a fixed elbow: upper arm and forearm hang straight down."""
    s = 1.0 if p == "l" else -1.0
    return [
        Link(f"{p}_upper_arm", "torso", f"{p}_shoulder_pitch", (0.0, s * 0.095, 0.15), 0.2,
             Primitive("cylinder", (0.02, 0.12), (0.0, 0.0, -0.06)), (0.0, -1.0, 0.0), MOTORS["shoulder_pitch"]),
        Link(f"{p}_forearm", f"{p}_upper_arm", f"{p}_elbow", (0.0, 0.0, -0.12), 0.15,
             Primitive("cylinder", (0.018, 0.11), (0.0, 0.0, -0.055))),
    ]


def kid_links() -> list[Link]:
    """All links, parents before children: pelvis (the floating base), IMU, upper body, then both legs."""
    return [
        Link("base_link", None, "", (0.0, 0.0, 0.0), 1.0, Primitive("box", (0.08, 0.14, 0.05), (0.0, 0.0, 0.0))),
        Link("imu_link", "base_link", "imu_joint", (0.0, 0.0, 0.0)),
        Link("torso", "base_link", "waist_yaw", (0.0, 0.0, 0.03), 1.6,
             Primitive("box", (0.08, 0.14, 0.17), (0.0, 0.0, 0.085)), (0.0, 0.0, 1.0), MOTORS["waist_yaw"]),
        Link("head", "torso", "neck", (0.0, 0.0, 0.17), 0.35, Primitive("sphere", (0.055,), (0.0, 0.0, 0.065))),
        *_arm("l"), *_arm("r"), *_leg("l"), *_leg("r"),
    ]


def generate_kid_urdf() -> str:
    """Return the kid biped's URDF (the floating base implied: load it with a free-flyer root)."""
    out = ['<?xml version="1.0"?>', "<!-- Generated by biped/model/kid_biped.py; do not edit by hand. -->",
           f'<robot name="{NAME}">']
    for link in kid_links():
        p = link.primitive
        if p is None:
            out.append(f'  <link name="{link.name}"/>')
        else:
            ixx, iyy, izz = p.inertia(link.mass)
            out += [f'  <link name="{link.name}">', "    <inertial>", f'      <origin xyz="{vec(p.pos)}" rpy="0 0 0"/>',
                    f'      <mass value="{num(link.mass)}"/>',
                    f'      <inertia ixx="{num(ixx)}" ixy="0" ixz="0" iyy="{num(iyy)}" iyz="0" izz="{num(izz)}"/>',
                    "    </inertial>"]
            for tag in ("visual", "collision"):
                out += [f"    <{tag}>", f'      <origin xyz="{vec(p.pos)}" rpy="0 0 0"/>',
                        f"      <geometry>{urdf_geometry(p)}</geometry>", f"    </{tag}>"]
            out.append("  </link>")
        if link.parent is None:
            continue
        m = link.motor
        out += [f'  <joint name="{link.joint}" type="{"fixed" if m is None else "revolute"}">',
                f'    <parent link="{link.parent}"/>', f'    <child link="{link.name}"/>',
                f'    <origin xyz="{vec(link.origin)}" rpy="0 0 0"/>']
        if m is not None:
            out += [f'    <axis xyz="{vec(link.axis)}"/>',
                    f'    <limit lower="{num(m.lower)}" upper="{num(m.upper)}" effort="{num(m.effort)}" '
                    f'velocity="{num(m.velocity)}"/>',
                    f'    <dynamics damping="{num(m.damping)}" friction="0"/>']
        out.append("  </joint>")
    return "\n".join([*out, "</robot>", ""])


def generate_kid_config() -> str:
    """Return the kid biped's ``robot.toml`` (``biped.core.robot_config``): roles, feet, stand and gains."""
    legs: list[str] = []
    stand: list[str] = []
    for side, p in (("left", "l"), ("right", "r")):
        legs += ["", f"[legs.{side}]", *(f'{role} = "{p}_{name}"' for role, name in LEG_JOINTS.items())]
        a = STAND_BEND
        stand += [f"{p}_hip_pitch = {num(a)}", f"{p}_knee = {num(-2 * a)}", f"{p}_ankle_pitch = {num(a)}"]
    return "\n".join([
        "# Generated by biped/model/kid_biped.py; do not edit by hand.",
        "# A kid-size biped from its URDF alone (docs/robots.md); limits, torques and masses come from the URDF.",
        f'name = "{NAME}"', 'urdf = "robot.urdf"', 'trunk = "base_link"', 'imu = "imu_link"',
        'other_joints = "merge"  # waist yaw and shoulder pitch: fixed at the stand (the task needs merge)', "",
        "[feet]", 'left = "l_sole"', 'right = "r_sole"', f"sole_size = [{num(SOLE[0])}, {num(SOLE[1])}]",
        *legs, "", "[stand]", *stand, "", "[gains.kp]", *(f"{r} = {num(v)}" for r, v in KP.items()),
        "", "[gains.kd]", *(f"{r} = {num(v)}" for r, v in KD.items()), "",
    ])


def generated_kid_files() -> dict[Path, str]:
    """Map each of the kid biped's model files to its generated content."""
    return {KID_DIR / "robot.urdf": generate_kid_urdf(), KID_DIR / "robot.toml": generate_kid_config()}


def write_kid_models() -> list[Path]:
    """Write ``models/kid_biped/``; return the paths written."""
    return write_generated(generated_kid_files())


if __name__ == "__main__":
    for written in write_kid_models():
        print(written)
