"""ROS ``map_server`` files: a YAML description plus a PGM/PNG image, read into and written from arrays.

Keys: ``image`` (resolved against the YAML's folder when relative), ``resolution`` [m/cell], ``origin``
[x, y, yaw], ``negate`` (default 0), ``occupied_thresh`` (0.65), ``free_thresh`` (0.196), ``mode``
(``trinary``, ``scale`` or ``raw``). The image's row 0 is the top (largest y) of the map; the arrays here
have row 0 at the bottom, as :class:`~reference.footsteps.grid.GridMap` does, and the flip happens on the
way in and out.
"""

from __future__ import annotations

import io
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import yaml
from PIL import Image

from biped.core.io import one_line, write_atomic


def read_map_yaml(path: str | Path, unknown_is_occupied: bool = True) -> tuple[np.ndarray, float, list[float]]:
    """Read a map_server map into an occupancy array (True = occupied, row 0 at the bottom of the map).

    Args:
        path: The YAML file.
        unknown_is_occupied: Treat cells that are neither free nor occupied as occupied.

    Returns:
        ``(occupancy, resolution [m/cell], origin [x, y, yaw])``, not yet validated as a map.

    Raises:
        ValueError: One line naming the file and the problem.

    """
    p = Path(path)
    try:
        meta = yaml.safe_load(p.read_text())
    except FileNotFoundError:
        raise ValueError(f"{p}: no such map file") from None
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
        raise ValueError(f"{p}: unreadable map YAML ({one_line(exc)})") from None
    if not isinstance(meta, dict):
        raise ValueError(f"{p}: map YAML must be a mapping")
    for key in ("image", "resolution", "origin"):
        if key not in meta:
            raise ValueError(f"{p}: missing key {key!r}")
    try:
        res = float(meta["resolution"])
        origin = [float(v) for v in meta["origin"]]
        negate = int(meta.get("negate", 0))
        occ_th = float(meta.get("occupied_thresh", 0.65))
        free_th = float(meta.get("free_thresh", 0.196))
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{p}: bad map value ({one_line(exc)})") from None
    mode = str(meta.get("mode", "trinary"))
    if mode not in ("trinary", "scale", "raw"):
        raise ValueError(f"{p}: unknown map mode {mode!r} (expected trinary, scale or raw)")
    if len(origin) != 3:
        raise ValueError(f"{p}: origin must be [x, y, yaw], got {meta['origin']!r}")
    img_path = Path(str(meta["image"]))
    if not img_path.is_absolute():
        img_path = p.parent / img_path
    try:
        with Image.open(img_path) as im:
            has_alpha = im.mode in ("RGBA", "LA", "PA") or "transparency" in im.info
            rgba = np.asarray(im.convert("RGBA"), dtype=np.float64)
    except FileNotFoundError:
        raise ValueError(f"{p}: map image {img_path} not found") from None
    except OSError as exc:
        raise ValueError(f"{p}: unreadable map image {img_path} ({one_line(exc)})") from None
    value = rgba[..., :3].mean(axis=2)  # map_server averages the colour channels
    if negate:
        value = 255.0 - value
    if mode == "raw":
        occ_p = np.where(value <= 100.0, value / 100.0, np.nan)
    else:
        occ_p = (255.0 - value) / 255.0
    occupied = occ_p > occ_th
    free = occ_p < free_th
    if has_alpha:
        transparent = rgba[..., 3] == 0
        occupied &= ~transparent
        free &= ~transparent
    grid = occupied | (~free if unknown_is_occupied else np.zeros_like(occupied))
    return grid[::-1], res, origin  # image row 0 is the top of the map


def write_map_yaml(path: str | Path, occupancy: np.ndarray, resolution: float, origin: Sequence[float]) -> None:
    """Write map_server YAML plus a trinary PGM beside it (``<stem>.pgm``).

    Args:
        path: Destination ``.yaml`` file.
        occupancy: Boolean ``(rows, cols)`` array, True = occupied, row 0 at the bottom of the map.
        resolution: Cell size [m/cell].
        origin: World pose (x [m], y [m], yaw [rad]) of the lower-left corner of cell (0, 0); the yaw is
            written as 0.

    """
    p = Path(path)
    img_path = p.with_suffix(".pgm")
    pixels = np.where(occupancy[::-1], 0, 254).astype(np.uint8)
    buffer = io.BytesIO()
    Image.fromarray(pixels, mode="L").save(buffer, format="PPM")  # PGM for one channel
    write_atomic(img_path, buffer.getvalue())
    meta = {
        "image": img_path.name,
        "resolution": resolution,
        "origin": [origin[0], origin[1], 0.0],
        "negate": 0,
        "occupied_thresh": 0.65,
        "free_thresh": 0.196,
        "mode": "trinary",
    }
    write_atomic(p, yaml.safe_dump(meta, sort_keys=False))
