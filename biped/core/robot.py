"""A robot's specification in the toolkit's terms: its leg joints in toolkit order, their limits, gains and poses.

Every robot's spec is built from its files (``biped.core.robot_model.spec_from_robot``); the built-in
robot's design, from which its files are generated, is :mod:`biped.model.mou_biped`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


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


@dataclass(frozen=True)
class RobotSpec:
    """The whole robot: joints in toolkit order and the body facts the models must satisfy.

    Attributes:
        joints: actuated joints, in toolkit order (the chain order of each leg, left then right).
        total_mass: [kg].
        sole_size: sole length (x) and width (y) [m].
        nominal_pose: the ``stand`` keyframe's joint positions [rad] by joint name.

    """

    joints: tuple[JointSpec, ...]
    total_mass: float
    sole_size: tuple[float, float]
    nominal_pose: dict[str, float]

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
