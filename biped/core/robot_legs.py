"""What a robot config leaves to its URDF: the legs' roles and, where not given, the soles.

:func:`read_legs` is :func:`biped.core.robot_config.load_robot`'s model step: it loads the URDF with
Pinocchio, checks that the trunk is its root and that the sole frames exist, reads each leg's roles from
its chain (:mod:`biped.core.leg_chain`), and reads the soles from the feet's collision shapes
(:mod:`biped.core.sole_geometry`) when the config gives no ``feet.sole_size``.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from biped.core.leg_chain import find_legs
from biped.core.sole_geometry import soles_from_collisions
from biped.core.urdf_packages import resolve_meshes

if TYPE_CHECKING:
    import pinocchio as pin

__all__ = ["SOLE_SIZE_TOL", "load_urdf_model", "read_legs"]

#: Largest difference between the two soles read from the feet's shapes [m]; beyond it the config must say.
SOLE_SIZE_TOL = 5e-3

Offsets = dict[str, tuple[float, float, float]]


def load_urdf_model(urdf: Path) -> pin.Model:
    """Pinocchio's model of ``urdf`` with a free flyer.

    Raises:
        ValueError: It does not parse (one line).
    """
    import pinocchio as pin

    try:
        return pin.buildModelFromUrdf(str(urdf), pin.JointModelFreeFlyer())
    except (RuntimeError, ValueError) as err:
        first = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
        raise ValueError(f"cannot parse the URDF {urdf} ({first})") from None


def _check_frames(model: pin.Model, urdf: Path, trunk: str, feet: Mapping[str, str]) -> None:
    import pinocchio as pin

    frames = {model.frames[i].name: model.frames[i] for i in range(model.nframes)}
    frame = frames.get(trunk)
    if frame is None or frame.type != pin.FrameType.BODY:
        raise ValueError(f"trunk '{trunk}' is not a link of {urdf.name}")
    if frame.parentJoint != 1 or not np.allclose(frame.placement.homogeneous, np.eye(4)):
        raise ValueError(f"trunk '{trunk}' must be the URDF's root link (the floating base)")
    for side, name in feet.items():
        if name not in frames:
            raise ValueError(f"the {side} foot frame '{name}' is not in {urdf.name}")


def _soles(urdf: Path, feet: Mapping[str, str], legs: Mapping[str, Mapping[str, str]],
           offsets: Offsets | None, package_paths: tuple[Path, ...]) -> tuple[Offsets, tuple[float, float]]:
    """Offsets (the given ones, else read) and one size for both soles, read from the feet's shapes."""
    try:
        root = ET.parse(urdf).getroot()
        resolve_meshes(root, urdf.parent, package_paths)
    except (ET.ParseError, OSError, ValueError) as err:
        raise ValueError(f"{urdf.name}: {err}") from None
    children = {j.get("name"): j.find("child").get("link") for j in root.findall("joint")
                if j.find("child") is not None}
    read = soles_from_collisions(root, {side: (children[list(legs[side].values())[-1]], feet[side])
                                        for side in ("left", "right")})
    gap = float(np.abs(np.subtract(read["left"].size, read["right"].size)).max())
    if gap > SOLE_SIZE_TOL:
        raise ValueError(f"the feet's collision shapes give soles of {read['left'].size} and "
                         f"{read['right'].size} m: give feet.sole_size")
    return offsets or {side: box.offset for side, box in read.items()}, read["left"].size


def read_legs(urdf: Path, trunk: str, feet: Mapping[str, str], hints: Mapping[str, Mapping[str, str]],
              offsets: Offsets | None, size: tuple[float, float] | None,
              package_paths: tuple[Path, ...]) -> tuple[dict[str, dict[str, str]], Offsets, tuple[float, float]]:
    """``(legs, sole offsets, sole size)`` of a config (see the module docstring).

    Raises:
        ValueError: An unusable URDF, trunk or sole frame, a chain that is not a leg, a named role the chain
            contradicts, or feet without shapes to read a sole from (one line).
    """
    model = load_urdf_model(urdf)
    _check_frames(model, urdf, trunk, feet)
    legs = find_legs(model, feet, hints)
    if size is None:
        offsets, size = _soles(urdf, feet, legs, offsets, package_paths)
    return legs, offsets or {side: (0.0, 0.0, 0.0) for side in feet}, size
