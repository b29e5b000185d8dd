r"""The built-in robot, ``mou_biped``: the paper's 20-DoF biped with its upper body locked (§3.2, Table 1).

Its design lives here, as the kid robot's lives in :mod:`biped.model.kid_biped`: names, Table 1 as printed
and as read, the PD gains chosen by measurement, the link lengths and the standing pose.
:mod:`biped.model.generate` writes ``models/mou_biped/`` (MJCF, URDF, ``robot.toml``) from it, and a test
checks that the committed files equal the generated ones. The toolkit itself never reads this module: every
layer takes the robot from its files (``biped.core.robots``), like any other robot; only the generator and
the paper checks (``biped.model.checks``, ``biped model``'s Table 1 comparison) do.

How Table 1 is read here (measured, see ``docs/robot.md``):

* ranges are in degrees and converted to radians; the knee flexes over [-140°, 0°] (foot moves back),
  the hip pitch flexes the thigh forward toward +90°;
* hip roll's peak torque "5000 Nm" is read as 50.00 Nm with the decimal point lost;
* "stiffness" and "damping" cannot be joint springs/dampers in N·m/rad and N·m·s/rad: a damping of
  1000 N·m·s/rad caps a 45.9 N·m hip at 0.046 rad/s, 200x below its 576°/s. We read them in
  milli-units (x1e-3) as passive joint stiffness and viscous damping, which leaves every joint able
  to reach its Table 1 velocity under its peak torque.

Every joint frame carries a translation only, so in the zero pose all link frames are parallel to the
world frame (x forward, y left, z up). With hip pitch ``θ_h`` and knee ``θ_k`` (ankle compensating,
sole flat), the trunk origin stands above the sole at

.. math::

    z_{trunk} = d_{drop} + d_{yaw\to pitch} + l_{thigh} \cos θ_h + l_{shank} \cos(θ_h + θ_k) + d_{ankle\to sole}.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from biped.core.constants import SIDES
from biped.core.robot import JointSpec, RobotSpec
from models import MODELS_DIR

ROBOT_NAME = "mou_biped"
ROBOT_DIR = MODELS_DIR / ROBOT_NAME
MJCF_ROBOT_PATH = ROBOT_DIR / "robot.xml"
MJCF_SCENE_PATH = ROBOT_DIR / "scene.xml"
URDF_PATH = ROBOT_DIR / "robot.urdf"

LEG_JOINT_KINDS = ("hip_yaw", "hip_roll", "hip_pitch", "knee_pitch", "ankle_pitch")
#: Actuated joints, in the robot's toolkit order (qpos[7:], actions, ...).
JOINT_NAMES: tuple[str, ...] = tuple(f"{side}_{kind}" for side in SIDES for kind in LEG_JOINT_KINDS)
#: The 10 upper-body joints of the paper's 20-DoF robot; locked (fixed in URDF, welded in MJCF).
LOCKED_JOINT_NAMES: tuple[str, ...] = ("waist_yaw", "neck_yaw") + tuple(
    f"{side}_{kind}"
    for side in SIDES
    for kind in ("shoulder_pitch", "shoulder_roll", "shoulder_yaw", "elbow_pitch")
)
FOOT_LINKS = {"left": "left_foot_link", "right": "right_foot_link"}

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

TOTAL_MASS = 30.0  # [kg] (§3.2)
STANDING_HEIGHT = 1.33  # head top above the floor with straight legs [m] (§3.2)
SOLE_SIZE = (0.22, 0.11)  # sole length (x) and width (y) [m]

_DEG = math.pi / 180.0


@dataclass(frozen=True)
class Table1Row:
    """One row of the paper's Table 1, as printed (degrees, N·m, °/s, raw stiffness/damping)."""

    lower_deg: float
    upper_deg: float
    peak_torque: float
    max_velocity_deg: float
    stiffness: float
    damping: float


#: The paper's Table 1, verbatim (hip roll's torque as printed; see ``HIP_ROLL_PEAK_TORQUE``).
TABLE1: dict[str, Table1Row] = {
    "hip_yaw": Table1Row(-90.0, 90.0, 133.0, 240.0, 0.1, 1000.0),
    "hip_pitch": Table1Row(-60.0, 90.0, 45.9, 576.0, 0.1, 1000.0),
    "hip_roll": Table1Row(-10.0, 10.0, 5000.0, 120.0, 0.1, 1500.0),
    "knee_pitch": Table1Row(-140.0, 0.0, 48.6, 540.0, 1.0, 1500.0),
    "ankle_pitch": Table1Row(-80.0, 80.0, 28.8, 918.0, 0.01, 100.0),
}
#: Hip roll's "5000 Nm" read as 50.00 Nm (a lost decimal point; 5000 Nm is 100x any other joint).
HIP_ROLL_PEAK_TORQUE = 50.0
#: Table 1 stiffness/damping are read in milli-units: passive [N·m/rad] and [N·m·s/rad] = value * 1e-3.
TABLE1_PASSIVE_SCALE = 1e-3

#: PD gains chosen by measurement (``biped model``, docs/robot.md). Under constant targets the paper's
#: kp 80 / kd 5 lets the bent-knee stand buckle at the knee and fall backward after 1.4 s; the knee
#: needs kp >= 300, and these gains stand 10 s with 1.3 cm drift and 2° lean.
DEFAULT_KP: dict[str, float] = {
    "hip_yaw": 200.0,
    "hip_roll": 200.0,
    "hip_pitch": 300.0,
    "knee_pitch": 400.0,
    "ankle_pitch": 200.0,
}
DEFAULT_KD: dict[str, float] = {kind: 10.0 for kind in LEG_JOINT_KINDS}
PAPER_KP, PAPER_KD = 80.0, 5.0


def _joint_spec(side: str, kind: str, kp: dict[str, float], kd: dict[str, float]) -> JointSpec:
    row = TABLE1[kind]
    torque = HIP_ROLL_PEAK_TORQUE if kind == "hip_roll" else row.peak_torque
    return JointSpec(
        name=f"{side}_{kind}",
        kind=kind,
        side=side,
        lower=row.lower_deg * _DEG,
        upper=row.upper_deg * _DEG,
        peak_torque=torque,
        max_velocity=row.max_velocity_deg * _DEG,
        stiffness=row.stiffness * TABLE1_PASSIVE_SCALE,
        damping=row.damping * TABLE1_PASSIVE_SCALE,
        kp=kp[kind],
        kd=kd[kind],
    )


#: Bent-knee standing pose: hip pitch +a, knee -2a, ankle +a keeps the sole flat under the hip.
STAND_KNEE = -0.70  # [rad]


def stand_pose() -> dict[str, float]:
    """Return the ``stand`` keyframe's joint positions [rad] by joint name."""
    half = -STAND_KNEE / 2.0
    pose = {}
    for side in SIDES:
        pose[f"{side}_hip_yaw"] = 0.0
        pose[f"{side}_hip_roll"] = 0.0
        pose[f"{side}_hip_pitch"] = half
        pose[f"{side}_knee_pitch"] = STAND_KNEE
        pose[f"{side}_ankle_pitch"] = half
    return pose


def design_spec(kp: dict[str, float] | None = None, kd: dict[str, float] | None = None) -> RobotSpec:
    """The spec the robot is designed from (Table 1 as read here), with the chosen (or given) PD gains per kind."""
    kp = DEFAULT_KP if kp is None else kp
    kd = DEFAULT_KD if kd is None else kd
    joints = tuple(_joint_spec(side, kind, kp, kd) for side in SIDES for kind in LEG_JOINT_KINDS)
    assert tuple(j.name for j in joints) == JOINT_NAMES
    return RobotSpec(joints=joints, total_mass=TOTAL_MASS, sole_size=SOLE_SIZE, nominal_pose=stand_pose())


# -- geometry -------------------------------------------------------------------------------------------------

#: Hip-yaw axis below the trunk origin [m]; the IMU sits 5 cm above it, at the trunk origin.
HIP_YAW_DROP = 0.05
HIP_LATERAL = 0.08  # [m], hip-yaw axis to the sagittal plane
HIP_YAW_TO_PITCH = 0.06  # [m]
THIGH = 0.30  # [m]
SHANK = 0.30  # [m]
ANKLE_TO_SOLE = 0.06  # [m]
SOLE_FORWARD = 0.02  # [m], sole centre ahead of the ankle axis
SOLE_THICKNESS = 0.03  # [m]
#: Trunk height above the floor with straight legs [m].
STRAIGHT_TRUNK_HEIGHT = HIP_YAW_DROP + HIP_YAW_TO_PITCH + THIGH + SHANK + ANKLE_TO_SOLE


def stand_trunk_height(spec: RobotSpec) -> float:
    """Trunk height [m] that puts both soles exactly on the floor in ``spec``'s ``stand`` pose."""
    pose = spec.nominal_pose
    hip, knee = pose["left_hip_pitch"], pose["left_knee_pitch"]
    leg = THIGH * math.cos(hip) + SHANK * math.cos(hip + knee)
    return HIP_YAW_DROP + HIP_YAW_TO_PITCH + leg + ANKLE_TO_SOLE
