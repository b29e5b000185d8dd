r"""A sole read from a foot's collision shapes, for a URDF that has no sole frame.

The foot is the link the last leg joint moves, with its fixed children. MuJoCo loads the URDF's collision
shapes (boxes, cylinders, spheres, meshes) and gives each its bounding box; the eight corners of every
shape of the foot, expressed in the frame of the link the sole is given on (zero pose), bound the foot:

.. math::

    x \in [x_0, x_1],\quad y \in [y_0, y_1],\quad z \ge z_0
    \quad\Rightarrow\quad
    \text{sole centre } \big(\tfrac{x_0 + x_1}{2}, \tfrac{y_0 + y_1}{2}, z_0\big),\quad
    \text{size } (x_1 - x_0,\; y_1 - y_0).

The sole is that box's bottom face, so the link's z axis must point up when the robot stands (nothing
checks that yet: a tilted sole link gives a tilted sole). Spheres as feet give the box around them; a
round heel gives a sole as long as the foot. The URDF is compiled once for all the feet asked.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from biped.core.body_tree import subtree

if TYPE_CHECKING:  # imported where a sole is read: only a robot without sole_size needs MuJoCo
    import mujoco

__all__ = ["SoleBox", "soles_from_collisions"]

#: Unit-cube corners (±1 on each axis): a bounding box's corners are centre + corner * half-size.
_CORNERS = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=float)


@dataclass(frozen=True)
class SoleBox:
    """A sole read from collision shapes.

    Attributes:
        offset: The sole centre in the given link's frame [m].
        size: Length (x) and width (y) [m].
    """

    offset: tuple[float, float, float]
    size: tuple[float, float]


def soles_from_collisions(root: ET.Element, feet: Mapping[str, tuple[str, str]]) -> dict[str, SoleBox]:
    """Each side's sole under its foot link's collision shapes, in the frame of the link it is given on.

    Args:
        root: The URDF, mesh file names already absolute (:func:`biped.core.urdf_packages.resolve_meshes`).
        feet: ``{side: (foot link, sole link)}``: the link the last leg joint moves, and the link the sole is
            given on (the foot link or one fixed below it).

    Raises:
        ValueError: MuJoCo cannot load the URDF, or a foot has no collision shape (one line).
    """
    import mujoco  # local: only a robot without sole_size needs it

    text = ET.tostring(root, encoding="unicode")
    extension = '<mujoco><compiler fusestatic="false" discardvisual="true"/></mujoco>'
    text = text.replace(">", ">" + extension, 1) if text.startswith("<robot") else text
    try:
        model = mujoco.MjModel.from_xml_string(text)
    except ValueError as err:
        first = str(err).splitlines()[0]
        raise ValueError(f"MuJoCo cannot load the URDF to read the foot's shapes ({first})") from None
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    soles = {}
    for side, (foot_link, sole_link) in feet.items():
        try:
            soles[side] = _sole(model, data, foot_link, sole_link)
        except ValueError as err:
            raise ValueError(f"the {side} sole: {err}") from None
    return soles


def _sole(model: mujoco.MjModel, data: mujoco.MjData, foot_link: str, sole_link: str) -> SoleBox:
    foot, sole = model.body(foot_link).id, model.body(sole_link).id
    bodies = set(subtree(model, foot))
    corners = []
    for g in range(model.ngeom):
        if int(model.geom_bodyid[g]) not in bodies:
            continue
        centre, half = model.geom_aabb[g, :3], model.geom_aabb[g, 3:]
        local = centre + _CORNERS * half
        corners.append(data.geom_xpos[g] + local @ data.geom_xmat[g].reshape(3, 3).T)
    if not corners:
        raise ValueError(f"the foot link '{foot_link}' has no collision shape to read a sole from: "
                         "give feet.sole_size (and feet.sole_offset) in robot.toml")
    R_world_sole = data.xmat[sole].reshape(3, 3)
    in_sole = (np.concatenate(corners) - data.xpos[sole]) @ R_world_sole
    lo, hi = in_sole.min(axis=0), in_sole.max(axis=0)
    offset = (float(0.5 * (lo[0] + hi[0])), float(0.5 * (lo[1] + hi[1])), float(lo[2]))
    return SoleBox(offset, (float(hi[0] - lo[0]), float(hi[1] - lo[1])))
