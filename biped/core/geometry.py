r"""The leg's link lengths and the heights derived from them (what the generator, the task and the checks share).

Every joint frame carries a translation only, so in the zero pose all link frames are parallel to the
world frame (x forward, y left, z up). With hip pitch ``θ_h`` and knee ``θ_k`` (ankle compensating,
sole flat), the trunk origin stands above the sole at

.. math::

    z_{trunk} = d_{drop} + d_{yaw\to pitch} + l_{thigh} \cos θ_h + l_{shank} \cos(θ_h + θ_k) + d_{ankle\to sole}.
"""

from __future__ import annotations

import math

from biped.core.robot import RobotSpec, default_spec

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


def stand_trunk_height(spec: RobotSpec | None = None) -> float:
    """Trunk height [m] that puts both soles exactly on the floor in the ``stand`` pose."""
    spec = spec or default_spec()
    pose = spec.nominal_pose
    hip, knee = pose["left_hip_pitch"], pose["left_knee_pitch"]
    leg = THIGH * math.cos(hip) + SHANK * math.cos(hip + knee)
    return HIP_YAW_DROP + HIP_YAW_TO_PITCH + leg + ANKLE_TO_SOLE
