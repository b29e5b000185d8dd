"""Names, paths and fixed rates that the rest of the toolkit refers to. No logic lives here."""

from __future__ import annotations

from models import MODELS_DIR

ROBOT_NAME = "mou_biped"
ROBOT_DIR = MODELS_DIR / ROBOT_NAME
MJCF_ROBOT_PATH = ROBOT_DIR / "robot.xml"
MJCF_SCENE_PATH = ROBOT_DIR / "scene.xml"
URDF_PATH = ROBOT_DIR / "robot.urdf"
#: The shipped omnidirectional policy (``biped demo``, ``play`` and ``stress`` use it by default); ``omni-v1``
#: beside it stays for comparison.
POLICY_DIR = MODELS_DIR / "policies" / "omni-v2"
DEFAULT_POLICY = POLICY_DIR / "policy.onnx"
#: Each shipped robot's shipped policy folder (``biped play --robot NAME`` uses it by default).
SHIPPED_POLICIES = {ROBOT_NAME: POLICY_DIR, "kid_biped": MODELS_DIR / "policies" / "kid-omni-v1"}

SIDES = ("left", "right")
LEG_JOINT_KINDS = ("hip_yaw", "hip_roll", "hip_pitch", "knee_pitch", "ankle_pitch")
#: Actuated joints, in the order used by every array in the toolkit (qpos[7:], actions, ...).
JOINT_NAMES: tuple[str, ...] = tuple(f"{side}_{kind}" for side in SIDES for kind in LEG_JOINT_KINDS)
#: The 10 upper-body joints of the paper's 20-DoF robot; locked (fixed in URDF, welded in MJCF).
LOCKED_JOINT_NAMES: tuple[str, ...] = ("waist_yaw", "neck_yaw") + tuple(
    f"{side}_{kind}"
    for side in SIDES
    for kind in ("shoulder_pitch", "shoulder_roll", "shoulder_yaw", "elbow_pitch")
)

#: Root link (the pelvis). placo's HumanoidRobot requires this name.
TRUNK_FRAME = "trunk"
#: Sole-centre frames (z = 0 on the sole surface). placo's HumanoidRobot requires these names.
FOOT_FRAMES = {"left": "left_foot", "right": "right_foot"}
FOOT_LINKS = {"left": "left_foot_link", "right": "right_foot_link"}
IMU_FRAME = "imu"
REQUIRED_URDF_FRAMES = (TRUNK_FRAME, FOOT_FRAMES["left"], FOOT_FRAMES["right"])

#: MuJoCo sensor names (see docs/robot.md for frames and units).
SENSOR_NAMES = (
    "imu_quat",
    "imu_gyro",
    "imu_vel",
    "imu_acc",
    "left_foot_force",
    "right_foot_force",
    "left_foot_pos",
    "right_foot_pos",
    "left_foot_quat",
    "right_foot_quat",
    *(f"{joint}_torque" for joint in JOINT_NAMES),
)
#: Bodies whose contact with the floor ends an episode (the upper body is fused into ``trunk``).
NON_FOOT_BODIES = (
    "trunk",
    *(f"{side}_{link}" for side in SIDES for link in ("hip_yaw_link", "hip_roll_link", "thigh", "shank")),
)
#: Scene sensors (they need the floor): number of floor contacts of each non-foot body.
SCENE_SENSOR_NAMES = tuple(f"{body}_floor_contact" for body in NON_FOOT_BODIES)

GRAVITY = 9.81  # [m/s^2]
#: MuJoCo friction (sliding, torsional, rolling) of the soles and the floor of a scene built from a URDF, the
#: same as the built-in robot's MJCF default.
SOLE_FRICTION = (1.0, 0.005, 0.0001)
