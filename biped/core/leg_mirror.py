r"""The legs' mirror, read from the model: which sign maps each left joint onto its right twin.

Reflecting through the trunk's sagittal (xz) plane maps a point :math:`p` to :math:`Sp`,
:math:`S = \mathrm{diag}(1, -1, 1)`, and a rotation axis (a pseudovector) to :math:`Ra`,
:math:`R = -S = \mathrm{diag}(-1, 1, -1)`. A robot is mirror-symmetric when, role by role in the zero pose,

.. math::

    S\,p_L = p_R, \qquad R\,a_L = s\,a_R, \quad s \in \{+1, -1\},

the two joints' bodies weigh the same, and their limits and standing angles map by :math:`s`
(:math:`q_R = s\,q_L`). The mirrored joint state is then :math:`q'_R = s\,q_L`, :math:`q'_L = s\,q_R`: a
pitch joint has :math:`s = +1`; a roll or yaw joint whose right axis is the left one reflected (the usual
convention) has :math:`s = +1`, and one whose vendor gave both legs the same axis has :math:`s = -1`.

:func:`leg_mirror` gives the signs, or why the robot is not symmetric; the tolerances let a CAD export's
rounding through but not a different part.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from biped.core.leg_chain import joint_axes

if TYPE_CHECKING:
    import pinocchio as pin

__all__ = ["MIRROR_ANGLE_TOL", "MIRROR_LENGTH_TOL", "MIRROR_MASS_TOL", "LegMirror", "leg_mirror"]

#: Largest mirror mismatch of a joint's place [m].
MIRROR_LENGTH_TOL = 5e-3
#: Largest mirror mismatch of an axis (as a unit vector), a limit or a standing angle [rad].
MIRROR_ANGLE_TOL = 0.02
#: Largest relative mirror mismatch of a body's mass.
MIRROR_MASS_TOL = 0.05

_POINT = np.array([1.0, -1.0, 1.0])
_AXIS = -_POINT


@dataclass(frozen=True)
class LegMirror:
    """The legs' mirror: one sign per role (chain order), and None or why the robot is not symmetric.

    Attributes:
        signs: :math:`s` per role, the left leg's chain order.
        asymmetry: None for a mirror-symmetric robot, else one line saying what breaks the mirror.
    """

    signs: tuple[float, ...]
    asymmetry: str | None


def _limits(model: pin.Model, jid: int) -> np.ndarray:
    iq = model.joints[jid].idx_q
    return np.array([model.lowerPositionLimit[iq], model.upperPositionLimit[iq]])


def _pair(model: pin.Model, data: pin.Data, axes: np.ndarray, role: str, left: str, right: str,
          stand: Mapping[str, float]) -> tuple[float, str | None]:
    """The sign of one role's pair and the first mismatch found (None: they mirror)."""
    jl, jr = model.getJointId(left), model.getJointId(right)
    turned = _AXIS * axes[jl]
    s = 1.0 if float(turned @ axes[jr]) >= 0 else -1.0
    if np.linalg.norm(turned - s * axes[jr]) > MIRROR_ANGLE_TOL:
        return s, f"the {role} axes do not mirror ({left} {np.round(axes[jl], 3).tolist()}, {right} " \
                  f"{np.round(axes[jr], 3).tolist()})"
    gap = float(np.linalg.norm(_POINT * data.oMi[jl].translation - data.oMi[jr].translation))
    if gap > MIRROR_LENGTH_TOL:
        return s, f"the {role} joints are {gap * 1e3:.1f} mm off each other's mirror image"
    ml, mr = model.inertias[jl].mass, model.inertias[jr].mass
    if abs(ml - mr) > MIRROR_MASS_TOL * max(ml, mr):
        return s, f"the {role} joints move bodies of {ml:.3g} and {mr:.3g} kg"
    if np.abs(np.sort(s * _limits(model, jl)) - _limits(model, jr)).max() > MIRROR_ANGLE_TOL:
        return s, f"the {role} limits do not mirror ({left} {_limits(model, jl).round(3).tolist()}, {right} " \
                  f"{_limits(model, jr).round(3).tolist()}, sign {s:+.0f})"
    if abs(s * stand.get(left, 0.0) - stand.get(right, 0.0)) > MIRROR_ANGLE_TOL:
        return s, f"the standing pose is not mirrored at the {role} ({left} {stand.get(left, 0.0):.3g}, " \
                  f"{right} {stand.get(right, 0.0):.3g} rad)"
    return s, None


def leg_mirror(model: pin.Model, legs: Mapping[str, Mapping[str, str]], stand: Mapping[str, float]) -> LegMirror:
    """The mirror of ``legs`` (``{side: {role: joint}}``, the same roles in the same order) on ``model``."""
    import pinocchio as pin

    data = model.createData()
    pin.forwardKinematics(model, data, pin.neutral(model))
    axes = joint_axes(model)
    signs, asymmetry = [], None
    for role, left in legs["left"].items():
        s, why = _pair(model, data, axes, role, left, legs["right"][role], stand)
        signs.append(s)
        asymmetry = asymmetry or why
    return LegMirror(tuple(signs), asymmetry)
