"""What a video draws over the robot: obstacles, the planned footsteps, and a caption per frame.

The obstacles and footsteps are decoration geoms added to MuJoCo's scene after ``update_scene`` (they
take no part in the physics); the caption (time and command) is drawn on the rendered pixels with Pillow.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

__all__ = ["VideoOverlay", "add_overlay_geoms", "draw_caption"]

#: Heights of what is drawn [m]: an obstacle's box, a footstep's plate.
OBSTACLE_HEIGHT = 0.3
FOOTSTEP_THICKNESS = 0.004
_OBSTACLE_RGBA = np.array([0.8, 0.3, 0.2, 0.6], dtype=np.float32)
_FOOTSTEP_RGBA = {0: np.array([0.2, 0.4, 0.9, 0.5], dtype=np.float32),  # left
                  1: np.array([0.9, 0.2, 0.2, 0.5], dtype=np.float32)}  # right


@dataclass(frozen=True)
class VideoOverlay:
    """What to draw over a video.

    Attributes:
        boxes: Obstacles as floor rectangles ``(x0, x1, y0, y1)`` [m], drawn :data:`OBSTACLE_HEIGHT` high.
        footsteps: ``(K, 3)`` planned sole poses (x [m], y [m], θ [rad]), or None.
        footstep_sides: ``(K,)`` 0 left, 1 right (colours), or None.
        sole_size: Sole length and width [m] of the footstep plates.
        captions: One line of text per ``qpos`` row (time, command), or None.
    """

    boxes: tuple[tuple[float, float, float, float], ...] = ()
    footsteps: np.ndarray | None = None
    footstep_sides: np.ndarray | None = None
    sole_size: tuple[float, float] = (0.2, 0.1)
    captions: Sequence[str] | None = None


def _add_box(scene: mujoco.MjvScene, centre: np.ndarray, half: np.ndarray, yaw: float, rgba: np.ndarray) -> bool:
    if scene.ngeom >= scene.maxgeom:
        return False
    c, s = np.cos(yaw), np.sin(yaw)
    mat = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]).reshape(-1)
    mujoco.mjv_initGeom(scene.geoms[scene.ngeom], mujoco.mjtGeom.mjGEOM_BOX, half, centre, mat, rgba)
    scene.ngeom += 1
    return True


def add_overlay_geoms(scene: mujoco.MjvScene, overlay: VideoOverlay) -> int:
    """Add the obstacles and footsteps of ``overlay`` to ``scene`` as decoration boxes; how many were added."""
    added = 0
    for x0, x1, y0, y1 in overlay.boxes:
        centre = np.array([(x0 + x1) / 2, (y0 + y1) / 2, OBSTACLE_HEIGHT / 2])
        half = np.array([(x1 - x0) / 2, (y1 - y0) / 2, OBSTACLE_HEIGHT / 2])
        added += _add_box(scene, centre, half, 0.0, _OBSTACLE_RGBA)
    if overlay.footsteps is not None:
        half = np.array([overlay.sole_size[0] / 2, overlay.sole_size[1] / 2, FOOTSTEP_THICKNESS / 2])
        sides = overlay.footstep_sides if overlay.footstep_sides is not None else np.zeros(len(overlay.footsteps))
        for (x, y, theta), side in zip(overlay.footsteps, sides, strict=True):
            rgba = _FOOTSTEP_RGBA[int(side) % 2]
            added += _add_box(scene, np.array([x, y, FOOTSTEP_THICKNESS / 2]), half, float(theta), rgba)
    return added


def draw_caption(frame: np.ndarray, text: str) -> np.ndarray:
    """``frame`` (H, W, 3 uint8) with ``text`` in its top-left corner, white on a dark band."""
    from PIL import Image, ImageDraw

    image = Image.fromarray(frame)
    draw = ImageDraw.Draw(image)
    box = draw.textbbox((6, 4), text)
    draw.rectangle((0, 0, box[2] + 6, box[3] + 4), fill=(0, 0, 0))
    draw.text((6, 4), text, fill=(255, 255, 255))
    return np.asarray(image)
