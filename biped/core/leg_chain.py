r"""Leg roles read from the kinematic chain: each joint's axis and its place between the trunk and the sole.

A leg is the chain of revolute joints from the trunk (the floating base) to a sole frame. In the zero
pose, with the trunk at the origin, each joint's axis :math:`a` in the trunk frame names its kind: the
component :math:`\max_i |a_i| \ge` :data:`AXIS_ALIGNMENT` decides (x: roll, y: pitch, z: yaw; either sign).
The three pitch joints are, in chain order, the hip, the knee and the ankle; the joints before the knee
are the hip's (one yaw, one roll, one pitch, in any order) and those after it the ankle's (its pitch,
optionally a roll). So hips ordered yaw → roll → pitch, pitch → roll → yaw or any other order read
alike, and a vendor's axis signs do not matter.

:func:`find_legs` gives each leg as ``{role: joint}`` in chain order (trunk to foot), which is the
toolkit's joint order for that robot; roles a config names are checked against what the chain says.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import pinocchio as pin

__all__ = ["AXIS_ALIGNMENT", "AXIS_NAMES", "REVOLUTE_MODELS", "chain_joints", "find_legs", "joint_axes",
           "roles_of_chain"]

#: Smallest |cosine| between a joint's axis and a trunk axis for the joint to count as turning about it.
AXIS_ALIGNMENT = 0.9
#: Pinocchio's one-DoF revolute joint models (about x, y, z, or an unaligned axis).
REVOLUTE_MODELS = ("JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned")
#: The kind of joint that turns about the trunk's x, y and z axes.
AXIS_NAMES = ("roll", "pitch", "yaw")


def chain_joints(model: pin.Model, frame: str) -> list[int]:
    """Joint ids from the floating base (excluded) down to the joint that moves ``frame``, trunk first."""
    chain, j = [], model.frames[model.getFrameId(frame)].parentJoint
    while j > 1:  # 0 is the universe, 1 the free flyer
        chain.append(j)
        j = model.parents[j]
    return chain[::-1]


def joint_axes(model: pin.Model) -> np.ndarray:
    """``(njoints, 3)`` unit rotation axis of each one-DoF joint in the trunk frame, zero pose (zeros elsewhere)."""
    import pinocchio as pin

    data = model.createData()
    q = pin.neutral(model)
    pin.computeJointJacobians(model, data, q)
    axes = np.zeros((model.njoints, 3))
    for jid in range(2, model.njoints):
        if model.joints[jid].nv != 1:
            continue
        J = pin.getJointJacobian(model, data, jid, pin.ReferenceFrame.WORLD)
        w = J[3:, model.joints[jid].idx_v]
        axes[jid] = w / np.linalg.norm(w) if np.linalg.norm(w) > 0 else 0.0
    return axes


def _kind(axis: np.ndarray) -> str | None:
    i = int(np.argmax(np.abs(axis)))
    return AXIS_NAMES[i] if abs(axis[i]) >= AXIS_ALIGNMENT else None


def roles_of_chain(names: list[str], axes: list[np.ndarray]) -> dict[str, str]:
    """``{role: joint}`` in chain order for one leg's joints (trunk to foot) and their trunk-frame axes.

    Raises:
        ValueError: The chain does not read as a leg: an axis along none of x, y, z, not three pitch
            joints, a hip without one yaw, roll and pitch, or an ankle with more than a pitch and a roll
            (one line showing the chain as ``joint(kind)``).
    """
    kinds = [_kind(a) for a in axes]
    shown = " -> ".join(f"{n}({k or 'tilted axis'})" for n, k in zip(names, kinds, strict=True)) or "no joint"
    if None in kinds:
        n, a = next((n, a) for n, a, k in zip(names, axes, kinds, strict=True) if k is None)
        raise ValueError(f"joint '{n}' turns about {np.round(a, 3).tolist()} in the trunk frame, along none of "
                         f"its x, y, z axes (|cos| < {AXIS_ALIGNMENT}): the chain {shown} does not read as a leg")
    pitch = [i for i, k in enumerate(kinds) if k == "pitch"]
    if len(pitch) != 3:
        raise ValueError(f"a leg needs three pitch joints (hip, knee, ankle), the chain {shown} has {len(pitch)}")
    knee = pitch[1]
    hip, ankle = kinds[:knee], kinds[knee + 1:]
    if sorted(hip) != ["pitch", "roll", "yaw"]:
        raise ValueError(f"a hip needs one yaw, one roll and one pitch joint before the knee, the chain {shown} "
                         f"has {', '.join(hip) or 'none'}")
    if ankle not in (["pitch"], ["pitch", "roll"], ["roll", "pitch"]):
        raise ValueError(f"an ankle is its pitch joint and at most a roll joint after the knee, the chain {shown} "
                         f"has {', '.join(ankle) or 'none'}")
    roles = {}
    for i, (name, kind) in enumerate(zip(names, kinds, strict=True)):
        part = "hip" if i < knee else "knee" if i == knee else "ankle"
        roles[f"{part}_{kind}"] = name
    return roles


def find_legs(model: pin.Model, soles: Mapping[str, str],
              named: Mapping[str, Mapping[str, str]]) -> dict[str, dict[str, str]]:
    """Each side's ``{role: joint}`` in chain order, read from the chain to its sole frame.

    Args:
        model: The robot with a free flyer (Pinocchio).
        soles: The sole frame of each side (``left``, ``right``).
        named: Roles a config names by side (may be empty): each must be what the chain says.

    Raises:
        ValueError: A chain that does not read as a leg, a named role that disagrees with the chain, or
            legs whose roles come in different orders (one line naming the side).
    """
    axes = joint_axes(model)
    legs = {}
    for side, frame in soles.items():
        chain = chain_joints(model, frame)
        not_revolute = [model.names[j] for j in chain if not model.joints[j].shortname().startswith(REVOLUTE_MODELS)]
        if not_revolute:
            raise ValueError(f"the {side} leg's joint '{not_revolute[0]}' is "
                             f"{model.joints[model.getJointId(not_revolute[0])].shortname()}, not a revolute joint")
        try:
            roles = roles_of_chain([model.names[j] for j in chain], [axes[j] for j in chain])
        except ValueError as err:
            raise ValueError(f"the {side} leg (trunk to '{frame}'): {err}") from None
        for role, joint in named.get(side, {}).items():
            if roles.get(role) != joint:
                found = next((r for r, j in roles.items() if j == joint), None)
                what = f"the chain makes it the {found}" if found else f"it is not on the chain to '{frame}'"
                raise ValueError(f"legs.{side}.{role} names '{joint}', but {what} "
                                 f"(the chain: {' -> '.join(f'{j}({r})' for r, j in roles.items())})")
        legs[side] = roles
    orders = {side: tuple(roles) for side, roles in legs.items()}
    if len(set(orders.values())) > 1:
        raise ValueError("the legs' joints come in different orders ("
                         + "; ".join(f"{side}: {' -> '.join(order)}" for side, order in orders.items())
                         + "): the toolkit needs one order for both")
    return legs
