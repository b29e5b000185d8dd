r"""A robot's dimensions, measured on its model in the standing pose, and the scale of its defaults.

The toolkit's lengths and speeds (command range, swing height, step bounds, fall height, planner lattice)
are set for the built-in robot, whose leg (hip pitch axis to ankle pitch axis, straight) is
:data:`REFERENCE_LEG_LENGTH`. Another robot's defaults follow dynamic similarity with its leg length
:math:`l`: lengths scale by :math:`s = l / l_{ref}` and walking speeds by :math:`\sqrt{s}` (equal Froude
number :math:`v^2 / (g l)`); the gait keeps its timing and turning rates keep their values.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from biped.core.falls import FALL_MIN_TRUNK_HEIGHT
from biped.core.robot import RobotSpec

__all__ = ["REFERENCE_LEG_LENGTH", "RobotDimensions", "measure_dimensions", "scaled"]

T = TypeVar("T")

#: The paper's robot's leg length [m] (thigh + shank, 0.30 m each): the length the toolkit's default lengths and
#: speeds are set for. The built-in robot is designed to it (``biped.model.mou_biped``; a test checks both).
REFERENCE_LEG_LENGTH = 0.60


@dataclass(frozen=True)
class RobotDimensions:
    """What the task, the reference and the analysis read of a robot's size.

    Attributes:
        stand_trunk_height: trunk origin above the floor in the standing pose, both soles on it [m].
        stand_com_height: CoM above the floor in the standing pose [m].
        sole_forward: the left sole centre ahead of the trunk origin in the standing pose [m].
        hip_lateral: the left sole centre left of the trunk origin in the standing pose [m].
        leg_length: hip pitch axis to ankle pitch axis, legs straight [m].
        sole_size: sole length (x) and width (y) [m].
    """

    stand_trunk_height: float
    stand_com_height: float
    sole_forward: float
    hip_lateral: float
    leg_length: float
    sole_size: tuple[float, float]

    @property
    def length_scale(self) -> float:
        """:math:`s = l / l_{ref}`: how this robot's default lengths compare with the built-in robot's."""
        return self.leg_length / REFERENCE_LEG_LENGTH

    @property
    def fall_height(self) -> float:
        """Trunk height below which the robot has fallen [m]: the built-in robot's, times :math:`s`."""
        return FALL_MIN_TRUNK_HEIGHT * self.length_scale

    @property
    def speed_scale(self) -> float:
        r""":math:`\sqrt{s}`: walking speeds at the built-in robot's Froude number."""
        return math.sqrt(self.length_scale)


def measure_dimensions(urdf: Path, spec: RobotSpec) -> RobotDimensions:
    """Measure a robot with toolkit names (``trunk``, ``left_foot``, ``left_hip_pitch``...) on its URDF.

    Raises:
        ValueError: The standing pose does not put the two soles at one height, or the leg has no length
            (one line naming the URDF).
    """
    import pinocchio as pin

    model = pin.buildModelFromUrdf(str(urdf), pin.JointModelFreeFlyer())
    data = model.createData()

    def place(pose: dict[str, float]) -> np.ndarray:
        q = pin.neutral(model)
        for name, value in pose.items():
            q[model.joints[model.getJointId(name)].idx_q] = value
        pin.framesForwardKinematics(model, data, q)
        return q

    place({})
    leg_length = float(np.linalg.norm(data.oMi[model.getJointId("left_hip_pitch")].translation
                                      - data.oMi[model.getJointId("left_ankle_pitch")].translation))
    q = place(spec.nominal_pose)
    soles = {s: data.oMf[model.getFrameId(f"{s}_foot")].translation.copy() for s in ("left", "right")}
    if abs(soles["left"][2] - soles["right"][2]) > 1e-6:
        raise ValueError(f"{urdf}: the standing pose puts the soles at different heights "
                         f"({soles['left'][2]:.4f} and {soles['right'][2]:.4f} m below the trunk)")
    if not leg_length > 0:
        raise ValueError(f"{urdf}: the hip pitch and ankle pitch axes coincide: the leg has no length")
    trunk_height = -float(soles["left"][2])
    com = pin.centerOfMass(model, data, q)
    return RobotDimensions(
        stand_trunk_height=trunk_height,
        stand_com_height=float(com[2]) + trunk_height,
        sole_forward=float(soles["left"][0]),
        hip_lateral=float(soles["left"][1]),
        leg_length=leg_length,
        sole_size=spec.sole_size,
    )


def _times(value: Any, factor: float) -> Any:  # noqa: ANN401 - a float or a tuple of floats
    return tuple(v * factor for v in value) if isinstance(value, tuple) else value * factor


def scaled(config: T, dims: RobotDimensions, lengths: tuple[str, ...] = (), areas: tuple[str, ...] = (),
           speeds: tuple[str, ...] = (), **fixed: Any) -> T:  # noqa: ANN401
    r"""A copy of a dataclass config sized for a robot (fields of floats or tuples of floats).

    ``lengths`` [m] are multiplied by :math:`s`, ``areas`` [m²] by :math:`s^2`, ``speeds`` [m/s] by
    :math:`\sqrt{s}`. ``fixed`` sets other fields in the same step (a config may check fields against each other). The
    built-in robot (:math:`s = 1`) gets its config back unchanged.
    """
    s, v = dims.length_scale, dims.speed_scale
    changes = {name: _times(getattr(config, name), s) for name in lengths}
    changes |= {name: _times(getattr(config, name), s * s) for name in areas}
    changes |= {name: _times(getattr(config, name), v) for name in speeds}
    return dataclasses.replace(config, **changes, **fixed)  # type: ignore[type-var]
