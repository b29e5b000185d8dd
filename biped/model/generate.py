"""Generate the robot's MJCF and URDF from one Python description (the single source of truth).

Every link is one solid primitive (box, cylinder or sphere) whose mass and uniform-density inertia
give the link's inertial; the same primitive is its collision and visual shape (a capsule in MJCF,
where MuJoCo collides capsules faster than cylinders; the inertial is explicit, so the shape change
does not change the dynamics). Joint frames carry translations only: in the zero pose every link
frame is parallel to the world frame, x forward, y left, z up.

``python -m biped.model.generate`` rewrites ``models/mou_biped/``; ``tests/model/test_generate.py`` checks that the
committed files equal what this module generates.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from biped.core.constants import ARMATURE, FOOT_FRAMES, IMU_FRAME, SIDES, TRUNK_FRAME
from biped.core.periods import MODEL_PHYSICS_DT
from biped.core.robot import RobotSpec
from biped.model.mou_biped import (
    ANKLE_TO_SOLE,
    FOOT_LINKS,
    HIP_LATERAL,
    HIP_YAW_DROP,
    HIP_YAW_TO_PITCH,
    MJCF_ROBOT_PATH,
    MJCF_SCENE_PATH,
    NON_FOOT_BODIES,
    ROBOT_DIR,
    ROBOT_NAME,
    SHANK,
    SOLE_FORWARD,
    SOLE_THICKNESS,
    STRAIGHT_TRUNK_HEIGHT,
    THIGH,
    URDF_PATH,
    design_spec,
    stand_trunk_height,
)


@dataclass(frozen=True)
class Primitive:
    """A solid shape in its link frame. ``size``: box full sizes, (radius, length) or (radius,)."""

    shape: str  # "box" | "cylinder" | "sphere"
    size: tuple[float, ...]
    pos: tuple[float, float, float]

    def inertia(self, mass: float) -> np.ndarray:
        """Diagonal inertia about the primitive's centre [kg·m^2] for a uniform solid of ``mass``."""
        if self.shape == "box":
            sx, sy, sz = self.size
            return mass / 12.0 * np.array([sy**2 + sz**2, sx**2 + sz**2, sx**2 + sy**2])
        if self.shape == "cylinder":  # axis along z
            r, length = self.size
            side = mass * (3.0 * r**2 + length**2) / 12.0
            return np.array([side, side, 0.5 * mass * r**2])
        if self.shape == "sphere":
            return np.full(3, 0.4 * mass * self.size[0] ** 2)
        raise ValueError(f"unknown primitive shape {self.shape!r}")


@dataclass(frozen=True)
class Link:
    """One rigid link and the joint that attaches it to its parent.

    ``joint_kind`` is ``"free"`` (root), ``"revolute"`` (actuated) or ``"locked"`` (upper body; a
    fixed joint in URDF and a jointless, welded body in MJCF).
    """

    name: str
    parent: str | None
    joint: str
    joint_kind: str
    origin: tuple[float, float, float]
    axis: tuple[float, float, float]
    mass: float
    primitive: Primitive | None
    rgba: str = "0.7 0.7 0.75 1"


def _mirror(v: tuple[float, float, float]) -> tuple[float, float, float]:
    return (v[0], -v[1], v[2])


def _leg(side: str) -> list[Link]:
    """Hip yaw, hip roll, hip pitch, knee pitch, ankle pitch, then the foot.

    Axes: pitch joints turn about -y, so that hip pitch > 0 swings the thigh forward and knee < 0
    moves the foot back (Table 1's ranges). Roll and yaw are mirrored so that positive means
    abduction and toes-out on both legs.
    """
    s = 1.0 if side == "left" else -1.0
    grey, dark = "0.75 0.75 0.8 1", "0.25 0.27 0.3 1"
    links = [
        Link(f"{side}_hip_yaw_link", TRUNK_FRAME, f"{side}_hip_yaw", "revolute",
             (0.0, s * HIP_LATERAL, -HIP_YAW_DROP), (0.0, 0.0, s), 0.8,
             Primitive("cylinder", (0.04, 0.06), (0.0, 0.0, -0.03)), dark),
        Link(f"{side}_hip_roll_link", f"{side}_hip_yaw_link", f"{side}_hip_roll", "revolute",
             (0.0, 0.0, -HIP_YAW_TO_PITCH), (s, 0.0, 0.0), 0.4,
             Primitive("box", (0.06, 0.06, 0.04), (0.0, 0.0, 0.0)), dark),
        Link(f"{side}_thigh", f"{side}_hip_roll_link", f"{side}_hip_pitch", "revolute",
             (0.0, 0.0, 0.0), (0.0, -1.0, 0.0), 2.6,
             Primitive("cylinder", (0.05, THIGH), (0.0, 0.0, -THIGH / 2)), grey),
        Link(f"{side}_shank", f"{side}_thigh", f"{side}_knee_pitch", "revolute",
             (0.0, 0.0, -THIGH), (0.0, -1.0, 0.0), 1.6,
             Primitive("cylinder", (0.04, SHANK), (0.0, 0.0, -SHANK / 2)), grey),
        Link(FOOT_LINKS[side], f"{side}_shank", f"{side}_ankle_pitch", "revolute",
             (0.0, 0.0, -SHANK), (0.0, -1.0, 0.0), 0.8,
             Primitive("box", (0.22, 0.11, SOLE_THICKNESS),
                       (SOLE_FORWARD, 0.0, -ANKLE_TO_SOLE + SOLE_THICKNESS / 2)), dark),
    ]
    return links


def _arm(side: str) -> list[Link]:
    s = 1.0 if side == "left" else -1.0
    return [
        Link(f"{side}_shoulder", "torso", f"{side}_shoulder_pitch", "locked",
             (0.0, s * 0.19, 0.28), (0.0, -1.0, 0.0), 0.2, Primitive("sphere", (0.045,), (0.0, 0.0, 0.0))),
        Link(f"{side}_shoulder_roll_link", f"{side}_shoulder", f"{side}_shoulder_roll", "locked",
             (0.0, 0.0, 0.0), (s, 0.0, 0.0), 0.1, None),
        Link(f"{side}_upper_arm", f"{side}_shoulder_roll_link", f"{side}_shoulder_yaw", "locked",
             (0.0, 0.0, 0.0), (0.0, 0.0, s), 1.0, Primitive("cylinder", (0.035, 0.24), (0.0, 0.0, -0.12))),
        Link(f"{side}_forearm", f"{side}_upper_arm", f"{side}_elbow_pitch", "locked",
             (0.0, 0.0, -0.24), (0.0, -1.0, 0.0), 0.8, Primitive("cylinder", (0.03, 0.24), (0.0, 0.0, -0.12))),
    ]


def robot_links() -> list[Link]:
    """All links, parents before children: trunk (pelvis), upper body (locked), then both legs."""
    upper = [
        Link("torso", TRUNK_FRAME, "waist_yaw", "locked", (0.0, 0.0, 0.06), (0.0, 0.0, 1.0), 8.0,
             Primitive("box", (0.16, 0.28, 0.34), (0.0, 0.0, 0.16)), "0.55 0.6 0.7 1"),
        Link("neck", "torso", "neck_yaw", "locked", (0.0, 0.0, 0.33), (0.0, 0.0, 1.0), 0.2,
             Primitive("cylinder", (0.03, 0.04), (0.0, 0.0, 0.02))),
        Link("head", "neck", "neck_pitch", "locked", (0.0, 0.0, 0.04), (0.0, -1.0, 0.0), 1.2,
             Primitive("sphere", (0.075,), (0.0, 0.0, 0.055)), "0.85 0.85 0.9 1"),
    ]
    trunk = Link(TRUNK_FRAME, None, "root", "free", (0.0, 0.0, STRAIGHT_TRUNK_HEIGHT), (0.0, 0.0, 1.0),
                 4.0, Primitive("box", (0.14, 0.24, 0.10), (0.0, 0.0, 0.0)), "0.55 0.6 0.7 1")
    return [trunk, *upper, *_arm("left"), *_arm("right"), *_leg("left"), *_leg("right")]


# Sole-centre and IMU frames: massless frames fixed to a link (URDF links, MJCF sites).
def _frames() -> list[tuple[str, str, tuple[float, float, float]]]:
    sole = (SOLE_FORWARD, 0.0, -ANKLE_TO_SOLE)
    return [
        (IMU_FRAME, TRUNK_FRAME, (0.0, 0.0, 0.0)),
        (FOOT_FRAMES["left"], FOOT_LINKS["left"], sole),
        (FOOT_FRAMES["right"], FOOT_LINKS["right"], sole),
    ]


def num(x: float) -> str:
    """Format a float deterministically and compactly (no '-0'), for MJCF, URDF and TOML."""
    text = f"{x:.12g}"
    return "0" if text in ("-0", "0") else text


def vec(values: np.ndarray | tuple[float, ...]) -> str:
    """Floats formatted by :func:`num`, space-separated (an MJCF / URDF attribute)."""
    return " ".join(num(float(x)) for x in values)


def _inertia(link: Link) -> np.ndarray:
    assert link.primitive is not None
    return link.primitive.inertia(link.mass)


# ---------------------------------------------------------------------------------------------- MJCF


def _mjcf_body(link: Link, children: dict[str, list[Link]], spec: RobotSpec, depth: int) -> list[str]:
    pad = "  " * depth
    joints = {j.name: j for j in spec.joints}
    lines = [f'{pad}<body name="{link.name}" pos="{vec(link.origin)}">']
    if link.joint_kind == "free":
        lines.append(f'{pad}  <freejoint name="{link.joint}"/>')
    elif link.joint_kind == "revolute":
        j = joints[link.joint]
        lines.append(
            f'{pad}  <joint name="{j.name}" axis="{vec(link.axis)}" range="{num(j.lower)} {num(j.upper)}" '
            f'stiffness="{num(j.stiffness)}" damping="{num(j.damping)}" armature="{num(ARMATURE)}"/>'
        )
    else:  # locked upper-body joint: the body is welded to its parent (and fused at compile time)
        lines.append(f"{pad}  <!-- {link.joint}: locked -->")
    if link.mass > 0:
        com = link.primitive.pos if link.primitive else (0.0, 0.0, 0.0)
        diag = _inertia(link) if link.primitive else np.full(3, 1e-5)
        lines.append(f'{pad}  <inertial pos="{vec(com)}" mass="{num(link.mass)}" diaginertia="{vec(diag)}"/>')
    p = link.primitive
    if p is not None:
        if p.shape == "box":
            geom = f'type="box" size="{vec(np.array(p.size) / 2)}"'
        elif p.shape == "cylinder":
            r, length = p.size
            geom = f'type="capsule" size="{num(r)} {num(max(length / 2 - r, 1e-3))}"'
        else:
            geom = f'type="sphere" size="{num(p.size[0])}"'
        lines.append(f'{pad}  <geom name="{link.name}_geom" {geom} pos="{vec(p.pos)}" rgba="{link.rgba}"/>')
    for frame, parent, pos in _frames():
        if parent == link.name:
            lines.append(f'{pad}  <site name="{frame}" pos="{vec(pos)}" size="0.01"/>')
    for child in children.get(link.name, []):
        lines += _mjcf_body(child, children, spec, depth + 1)
    lines.append(f"{pad}</body>")
    return lines


def generate_mjcf(spec: RobotSpec | None = None) -> str:
    """Return the robot MJCF (no floor; ``scene.xml`` adds it) as a string."""
    spec = spec or design_spec()
    links = robot_links()
    children: dict[str, list[Link]] = {}
    for link in links[1:]:
        children.setdefault(link.parent, []).append(link)
    body = _mjcf_body(links[0], children, spec, 2)
    stand = spec.nominal_q()
    trunk_z = stand_trunk_height(spec)
    actuators = [
        f'    <position name="{j.name}" joint="{j.name}" kp="{num(j.kp)}" kv="{num(j.kd)}" '
        f'ctrlrange="{num(j.lower)} {num(j.upper)}" forcerange="{num(-j.peak_torque)} {num(j.peak_torque)}"/>'
        for j in spec.joints
    ]
    sensors = [
        f'    <framequat name="imu_quat" objtype="site" objname="{IMU_FRAME}"/>',
        f'    <gyro name="imu_gyro" site="{IMU_FRAME}"/>',
        f'    <velocimeter name="imu_vel" site="{IMU_FRAME}"/>',
        f'    <accelerometer name="imu_acc" site="{IMU_FRAME}"/>',
    ]
    for side in ("left", "right"):  # the net force between the foot and the ground (biped.task.readout)
        sensors.append(f'    <contact name="{side}_foot_force" subtree1="{FOOT_LINKS[side]}" body2="world" '
                       'data="force" reduce="netforce"/>')
    for side in ("left", "right"):
        sensors.append(f'    <framepos name="{side}_foot_pos" objtype="site" objname="{FOOT_FRAMES[side]}"/>')
    for side in ("left", "right"):
        sensors.append(f'    <framequat name="{side}_foot_quat" objtype="site" objname="{FOOT_FRAMES[side]}"/>')
    sensors += [f'    <actuatorfrc name="{j.name}_torque" actuator="{j.name}"/>' for j in spec.joints]
    qpos = np.concatenate([[0.0, 0.0, trunk_z, 1.0, 0.0, 0.0, 0.0], stand])
    return "\n".join(
        [
            "<!-- Generated by biped/model/generate.py from biped/core/robot.py; do not edit by hand. -->",
            f'<mujoco model="{ROBOT_NAME}">',
            '  <compiler angle="radian" autolimits="true" fusestatic="true"/>',
            f'  <option timestep="{num(MODEL_PHYSICS_DT)}" integrator="implicitfast"/>',
            "  <default>",
            '    <geom contype="2" conaffinity="1" condim="3" friction="1 0.005 0.0001"/>',
            "  </default>",
            "  <worldbody>",
            *body,
            "  </worldbody>",
            "  <actuator>",
            *actuators,
            "  </actuator>",
            "  <sensor>",
            *sensors,
            "  </sensor>",
            "  <keyframe>",
            f'    <key name="stand" qpos="{vec(qpos)}" ctrl="{vec(stand)}"/>',
            "  </keyframe>",
            "</mujoco>",
            "",
        ]
    )


def generate_scene() -> str:
    """Return the MuJoCo scene: the robot, a floor and lights."""
    return "\n".join(
        [
            "<!-- Generated by biped/model/generate.py; do not edit by hand. -->",
            f'<mujoco model="{ROBOT_NAME}_scene">',
            f'  <include file="{MJCF_ROBOT_PATH.name}"/>',
            '  <visual><global offwidth="1280" offheight="720"/><headlight diffuse="0.6 0.6 0.6"/></visual>',
            "  <asset>",
            '    <texture name="grid" type="2d" builtin="checker" rgb1="0.2 0.3 0.4" rgb2="0.3 0.4 0.5" '
            'width="512" height="512" mark="edge" markrgb="0.8 0.8 0.8"/>',
            '    <material name="grid" texture="grid" texrepeat="2 2" texuniform="true" reflectance="0.1"/>',
            '    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.4 0.6 0.8" rgb2="0 0 0" '
            'width="512" height="512"/>',
            "  </asset>",
            "  <worldbody>",
            '    <light name="sun" pos="0 0 4" dir="0 0 -1" directional="true"/>',
            '    <geom name="floor" type="plane" size="0 0 0.05" material="grid" contype="1" conaffinity="1"/>',
            "  </worldbody>",
            "  <sensor>",
            *(
                f'    <contact name="{body}_floor_contact" body1="{body}" body2="world" data="found"/>'
                for body in NON_FOOT_BODIES
            ),
            "  </sensor>",
            "</mujoco>",
            "",
        ]
    )


# ---------------------------------------------------------------------------------------------- URDF


def urdf_geometry(p: Primitive) -> str:
    """The URDF ``<geometry>`` content of a primitive."""
    if p.shape == "box":
        return f'<box size="{vec(p.size)}"/>'
    if p.shape == "cylinder":
        return f'<cylinder radius="{num(p.size[0])}" length="{num(p.size[1])}"/>'
    return f'<sphere radius="{num(p.size[0])}"/>'


def generate_urdf(spec: RobotSpec | None = None) -> str:
    """Return the robot URDF (floating base implied; load it with a free-flyer root) as a string."""
    spec = spec or design_spec()
    joints = {j.name: j for j in spec.joints}
    out = [
        '<?xml version="1.0"?>',
        "<!-- Generated by biped/model/generate.py from biped/core/robot.py; do not edit by hand. -->",
        f'<robot name="{ROBOT_NAME}">',
    ]
    for link in robot_links():
        out.append(f'  <link name="{link.name}">')
        if link.mass > 0:
            com = link.primitive.pos if link.primitive else (0.0, 0.0, 0.0)
            ixx, iyy, izz = _inertia(link) if link.primitive else np.full(3, 1e-5)
            out += [
                "    <inertial>",
                f'      <origin xyz="{vec(com)}" rpy="0 0 0"/>',
                f'      <mass value="{num(link.mass)}"/>',
                f'      <inertia ixx="{num(ixx)}" ixy="0" ixz="0" iyy="{num(iyy)}" iyz="0" izz="{num(izz)}"/>',
                "    </inertial>",
            ]
        if link.primitive is not None:
            for tag in ("visual", "collision"):
                out += [
                    f"    <{tag}>",
                    f'      <origin xyz="{vec(link.primitive.pos)}" rpy="0 0 0"/>',
                    f"      <geometry>{urdf_geometry(link.primitive)}</geometry>",
                    f"    </{tag}>",
                ]
        out.append("  </link>")
        if link.parent is None:
            continue
        kind = "revolute" if link.joint_kind == "revolute" else "fixed"
        out += [
            f'  <joint name="{link.joint}" type="{kind}">',
            f'    <parent link="{link.parent}"/>',
            f'    <child link="{link.name}"/>',
            f'    <origin xyz="{vec(link.origin)}" rpy="0 0 0"/>',
        ]
        if kind == "revolute":
            j = joints[link.joint]
            out += [
                f'    <axis xyz="{vec(link.axis)}"/>',
                f'    <limit lower="{num(j.lower)}" upper="{num(j.upper)}" effort="{num(j.peak_torque)}" '
                f'velocity="{num(j.max_velocity)}"/>',
                f'    <dynamics damping="{num(j.damping)}" friction="0"/>',
            ]
        out.append("  </joint>")
    for frame, parent, pos in _frames():
        out += [
            f'  <link name="{frame}"/>',
            f'  <joint name="{frame}_frame" type="fixed">',
            f'    <parent link="{parent}"/>',
            f'    <child link="{frame}"/>',
            f'    <origin xyz="{vec(pos)}" rpy="0 0 0"/>',
            "  </joint>",
        ]
    out += ["</robot>", ""]
    return "\n".join(out)


def generate_robot_config(spec: RobotSpec | None = None) -> str:
    """Return ``robot.toml``: the built-in robot as a config like any other (``biped.core.robot_config``).

    Only what the model files cannot say: the leg roles, the feet, the standing pose and the PD gains.
    """
    spec = spec or design_spec()
    lines = [
        # The three headers keep the words they were written with (the design then lived in biped/core/robot.py):
        # a robot is its files' bytes, and a new header would make every recorded run another robot's.
        "# Generated by biped/model/generate.py from biped/core/robot.py; do not edit by hand.",
        "# The built-in robot as a robot config (docs/robots.md); limits, torques and masses come from the URDF.",
        f'name = "{ROBOT_NAME}"',
        f'urdf = "{URDF_PATH.name}"',
        f'mjcf = "{MJCF_SCENE_PATH.name}"  # the MuJoCo scene: robot, floor and the task\'s sensors',
        f'trunk = "{TRUNK_FRAME}"',
        f'imu = "{IMU_FRAME}"',
        'other_joints = "merge"  # the locked upper body is fixed in the URDF: part of the trunk',
        "",
        "[feet]",
        *(f'{side} = "{FOOT_FRAMES[side]}"' for side in SIDES),
        f"sole_size = [{num(spec.sole_size[0])}, {num(spec.sole_size[1])}]",
    ]
    for side in SIDES:
        lines += ["", f"[legs.{side}]", *(f'{j.kind} = "{j.name}"' for j in spec.joints if j.side == side)]
    lines += ["", "[stand]", *(f"{name} = {num(q)}" for name, q in zip(spec.joint_names, spec.nominal_q(), strict=True)
                               if q != 0.0)]
    kinds = list(dict.fromkeys(j.kind for j in spec.joints))
    gains = {j.kind: j for j in spec.joints}
    lines += ["", "[gains.kp]", *(f"{k} = {num(gains[k].kp)}" for k in kinds)]
    lines += ["", "[gains.kd]", *(f"{k} = {num(gains[k].kd)}" for k in kinds), ""]
    return "\n".join(lines)


def generated_files(spec: RobotSpec | None = None) -> dict[Path, str]:
    """Map each model file path to its generated content."""
    return {
        MJCF_ROBOT_PATH: generate_mjcf(spec),
        MJCF_SCENE_PATH: generate_scene(),
        URDF_PATH: generate_urdf(spec),
        ROBOT_DIR / "robot.toml": generate_robot_config(spec),
    }


def write_generated(files: dict[Path, str]) -> list[Path]:
    """Write generated model files (path → content), creating their folders; return their paths."""
    for path, text in files.items():
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    return list(files)


def write_models(spec: RobotSpec | None = None) -> list[Path]:
    """Write the model files into ``models/``; return their paths."""
    return write_generated(generated_files(spec))


if __name__ == "__main__":
    for written in write_models():
        print(written)
