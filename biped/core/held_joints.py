r"""Held joints: a robot's joints outside the legs that the physics holds by PD at their standing angles.

With ``other_joints = "hold"`` (:mod:`biped.core.robot_config`) a waist or an arm keeps its joint in the
physics model, where a PD actuator holds it at the stand; everything that plans or measures the robot's
motion (Pinocchio, placo, the task's observation and actions) reads the kinematic model, in which the held
joints are fixed at that angle, as merged joints are. MuJoCo lists the held joints after the legs
(:mod:`biped.core.robot_urdf` writes the legs first), so a state of the legs is a prefix of the physics
state:

.. math::

    q_\mathrm{pos} = [\,p_\mathrm{trunk}\;(3),\ \mathrm{quat}\;(4),\ q_\mathrm{legs}\;(J),\ q_\mathrm{held}\;(H)\,],
    \qquad q_\mathrm{vel} = [\,v\;(3),\ \omega\;(3),\ \dot q_\mathrm{legs}\;(J),\ \dot q_\mathrm{held}\;(H)\,],
    \qquad u = [\,u_\mathrm{legs}\;(J),\ u_\mathrm{held}\;(H)\,]

A reference walk, a start drawn from it and a trace's legs are ``(7 + J, 6 + J)`` states; :meth:`HeldJoints.full`
extends one to the physics model with each held joint at its standing angle and at rest.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["HeldJoints"]


@dataclass(frozen=True)
class HeldJoints:
    """The held joints of a robot, in the physics model's order (empty: nothing is held).

    Attributes:
        legs: Leg joints ``J`` before them (the robot spec's count).
        names: Joint names in the physics model (the user's own).
        angles: ``(H,)`` standing angle of each [rad] (``robot.toml``'s ``stand``, 0 where it gives none).
    """

    legs: int
    names: tuple[str, ...] = ()
    angles: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        if len(self.names) != len(self.angles):
            raise ValueError(f"HeldJoints: {len(self.names)} names for {len(self.angles)} angles")
        if not all(np.isfinite(self.angles)):
            raise ValueError(f"HeldJoints: angles must be finite, got {self.angles}")

    def __len__(self) -> int:
        return len(self.names)

    def full(self, qpos: np.ndarray, qvel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(..., 7 + J)``, ``(..., 6 + J)`` states of the legs as physics states, the held joints standing still.

        A state that already has the held joints' columns is returned as it is (a copy).

        Raises:
            ValueError: A state of neither width (one line).
        """
        qpos, qvel = np.asarray(qpos, dtype=np.float64), np.asarray(qvel, dtype=np.float64)
        widths = (qpos.shape[-1], qvel.shape[-1])
        if widths == (7 + self.legs + len(self), 6 + self.legs + len(self)):
            return qpos.copy(), qvel.copy()
        if widths != (7 + self.legs, 6 + self.legs):
            raise ValueError(f"HeldJoints.full: a state of {widths[0]} positions and {widths[1]} velocities is "
                             f"neither the legs' ({7 + self.legs}, {6 + self.legs}) nor the physics model's")
        angles = np.broadcast_to(np.asarray(self.angles), qpos.shape[:-1] + (len(self),))
        return (np.concatenate([qpos, angles], axis=-1),
                np.concatenate([qvel, np.zeros(qvel.shape[:-1] + (len(self),))], axis=-1))

    @property
    def leg_positions(self) -> slice:
        """``qpos[..., leg_positions]``: the free base and the legs (the kinematic model's coordinates)."""
        return slice(0, 7 + self.legs)

    @property
    def leg_velocities(self) -> slice:
        """``qvel[..., leg_velocities]``: the base's and the legs' velocities."""
        return slice(0, 6 + self.legs)

    def controls(self, leg_targets: np.ndarray) -> np.ndarray:
        """``(n, J)`` leg PD targets [rad] → ``(n, J + H)`` controls of the physics model (held at the stand)."""
        if not len(self):
            return leg_targets
        angles = np.broadcast_to(np.asarray(self.angles), leg_targets.shape[:-1] + (len(self),))
        return np.concatenate([leg_targets, angles], axis=-1)
