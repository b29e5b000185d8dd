"""The robot's specification (§3.2, Table 1): joint order, limits, torques, velocities, PD gains, poses.

This module is the single source of truth for the robot. ``biped.model.generate`` writes the MJCF and the
URDF in ``models/`` from it, and a test checks that the committed files equal the generated ones.

How Table 1 is read here (measured, see ``docs/robot.md``):

* ranges are in degrees and converted to radians; the knee flexes over [-140°, 0°] (foot moves back),
  the hip pitch flexes the thigh forward toward +90°;
* hip roll's peak torque "5000 Nm" is read as 50.00 Nm with the decimal point lost;
* "stiffness" and "damping" cannot be joint springs/dampers in N·m/rad and N·m·s/rad: a damping of
  1000 N·m·s/rad caps a 45.9 N·m hip at 0.046 rad/s, 200x below its 576°/s. We read them in
  milli-units (x1e-3) as passive joint stiffness and viscous damping, which leaves every joint able
  to reach its Table 1 velocity under its peak torque.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from biped.core.constants import JOINT_NAMES, LEG_JOINT_KINDS, SIDES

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
#: Reflected rotor inertia added to every actuated joint [kg·m^2] (not in Table 1; keeps 500 Hz stable).
ARMATURE = 0.01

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


@dataclass(frozen=True)
class JointSpec:
    """One actuated joint, in simulation units.

    Attributes:
        name: e.g. ``left_knee_pitch``.
        kind: e.g. ``knee_pitch``.
        side: ``left`` or ``right``.
        lower: lower position limit [rad].
        upper: upper position limit [rad].
        peak_torque: actuator torque limit [N·m].
        max_velocity: velocity limit [rad/s] (MuJoCo does not enforce it; the task does).
        stiffness: passive spring toward 0 [N·m/rad].
        damping: passive viscous damping [N·m·s/rad].
        kp: PD stiffness [N·m/rad].
        kd: PD damping [N·m·s/rad].

    """

    name: str
    kind: str
    side: str
    lower: float
    upper: float
    peak_torque: float
    max_velocity: float
    stiffness: float
    damping: float
    kp: float
    kd: float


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


@dataclass(frozen=True)
class RobotSpec:
    """The whole robot: joints in toolkit order and the body facts the models must satisfy.

    Attributes:
        joints: actuated joints, in ``JOINT_NAMES`` order.
        total_mass: [kg].
        standing_height: head top above the floor with straight legs [m].
        sole_size: sole length (x) and width (y) [m].

    """

    joints: tuple[JointSpec, ...]
    total_mass: float = 30.0
    standing_height: float = 1.33
    sole_size: tuple[float, float] = (0.22, 0.11)
    nominal_pose: dict[str, float] = field(default_factory=stand_pose)

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Actuated joint names in toolkit order."""
        return tuple(j.name for j in self.joints)

    @property
    def num_joints(self) -> int:
        """Number of actuated joints."""
        return len(self.joints)

    def array(self, attribute: str) -> np.ndarray:
        """Return one ``JointSpec`` attribute for all joints as a float array, in toolkit order."""
        return np.array([getattr(j, attribute) for j in self.joints], dtype=np.float64)

    def nominal_q(self) -> np.ndarray:
        """Return the nominal (stand) joint positions [rad] in toolkit order."""
        return np.array([self.nominal_pose[n] for n in self.joint_names], dtype=np.float64)


def default_spec(kp: dict[str, float] | None = None, kd: dict[str, float] | None = None) -> RobotSpec:
    """Build the robot spec with the chosen (or given) PD gains per joint kind."""
    kp = DEFAULT_KP if kp is None else kp
    kd = DEFAULT_KD if kd is None else kd
    joints = tuple(_joint_spec(side, kind, kp, kd) for side in SIDES for kind in LEG_JOINT_KINDS)
    assert tuple(j.name for j in joints) == JOINT_NAMES
    return RobotSpec(joints=joints)
