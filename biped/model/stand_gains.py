r"""Gains that stand: the PD stiffness each tilting leg joint needs to hold the standing robot up.

Standing on both soles, a roll or pitch joint of each leg carries everything above it: rotating both
legs' joints by δ tilts that mass, of CoM height ``h`` above the joints' axes, like an inverted pendulum,
while the two PD loops push back with ``2 k_p δ``. The stand is statically stable only if

.. math::

    2\,k_p > m_{above}\, g\, h, \qquad m_{above} = M - 2\, m_{below},

with :math:`m_{below}` the mass of the leg from the joint down (its subtree) and ``h`` the height of the CoM
of the rest above the joint's origin, both from the model in its standing pose (Pinocchio). The ratio
:math:`2 k_p / (m_{above} g h)` is the joint's margin: below 1 the robot sags over it and falls (a vendor's
gains are often a position servo's, far below it). The yaw joints carry no gravity torque, and the knee's
load is a squat, not a tilt; neither is listed. ``suggested_kp`` asks for a margin of :data:`SUGGESTED_MARGIN`.
"""

from __future__ import annotations

import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from biped.core.constants import GRAVITY
from biped.core.robot_envelope import ENVELOPE_FILE
from biped.core.robots import Robot, get_robot

__all__ = ["SUGGESTED_MARGIN", "TILT_ROLES", "JointStiffness", "copy_with_gains", "stand_stiffness"]

#: The leg roles whose rotation tilts the body over the soles (roll and pitch, hip and ankle).
TILT_ROLES = ("hip_roll", "hip_pitch", "ankle_pitch", "ankle_roll")
#: The margin a suggested stiffness asks for.
SUGGESTED_MARGIN = 2.0


@dataclass(frozen=True)
class JointStiffness:
    """One tilting role's need and what the config gives it.

    Attributes:
        role: The leg role.
        mass_above: :math:`m_{above}` [kg].
        height: ``h`` [m].
        needed_kp: :math:`m_{above} g h / 2` [N·m/rad], per joint.
        kp: The config's stiffness [N·m/rad].
        margin: ``kp / needed_kp``.
        suggested_kp: ``SUGGESTED_MARGIN × needed_kp`` [N·m/rad].
    """

    role: str
    mass_above: float
    height: float
    needed_kp: float
    kp: float
    margin: float
    suggested_kp: float


def stand_stiffness(robot: Robot) -> list[JointStiffness]:
    """Each tilting role's needed stiffness in the standing pose, against the config's (see the module)."""
    kin = robot.kinematics()
    model, data = kin.model, kin.data
    q = kin.configuration(np.array([0.0, 0.0, robot.dims.stand_trunk_height]), np.array([0.0, 0.0, 0.0, 1.0]),
                          robot.spec.nominal_q())
    pin.centerOfMass(model, data, q, True)  # subtree masses and CoMs too, each in its joint's frame
    total, com = float(data.mass[0]), np.asarray(data.com[0])  # the whole robot's, in the world frame
    rows = []
    for role in (r for r in TILT_ROLES if r in robot.roles):
        ids = [model.getJointId(f"{side}_{role}") for side in ("left", "right")]
        below = [float(data.mass[j]) for j in ids]
        above = total - sum(below)
        com_below = [np.asarray(data.oMi[j].act(data.com[j])) for j in ids]  # to the world frame
        com_above = (total * com - sum(m * c for m, c in zip(below, com_below, strict=True))) / above
        height = float(com_above[2] - np.mean([data.oMi[j].translation[2] for j in ids]))
        needed = max(above * GRAVITY * height / 2.0, 0.0)
        kp = float(robot.config.kp[role])
        rows.append(JointStiffness(role, above, height, needed, kp, kp / needed if needed > 0 else float("inf"),
                                   SUGGESTED_MARGIN * needed))
    return rows


def copy_with_gains(robot: Robot, folder: Path, kp: dict[str, float]) -> Robot:
    """A copy of ``robot``'s config folder in ``folder`` (named after it) with the roles' kp of ``kp`` changed.

    For trying gains without editing the robot's files; the copy has no envelope (its hash is another).
    """
    shutil.copytree(robot.config.path.parent, folder, ignore=shutil.ignore_patterns(ENVELOPE_FILE))
    lines, section = [], None
    for line in (folder / robot.config.path.name).read_text().splitlines():
        section = line.strip() if line.startswith("[") else section
        role = line.split("=", 1)[0].strip()
        if section == "[gains.kp]" and role in kp:
            line = f"{role} = {kp[role]!r}"
        lines.append(f'name = "{folder.name}"' if line.startswith("name =") else line)
    (folder / robot.config.path.name).write_text("\n".join(lines) + "\n")
    return get_robot(folder / robot.config.path.name)
