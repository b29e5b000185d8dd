"""A robot's measured command range: the box of its walking envelope, read from ``envelope.json`` beside its config.

``biped reference --envelope --robot R --out FOLDER_OF_ROBOT_TOML`` measures it (``reference.envelope``) and
records the robot's content hash; the box is every command (vx [m/s], vy [m/s], ωz [rad/s]) whose constant
walk the reference generator realises within the robot's limits. A robot without the file has no measured
range (the task then asks for the paper's range at the robot's size, ``biped.task.config.command_range``).
The file is derived data, outside the content hash; an envelope measured for other model files is refused.
"""

from __future__ import annotations

import math
from pathlib import Path

from biped.core.io import parse_json

__all__ = ["ENVELOPE_FILE", "CommandRange", "read_command_range"]

#: The envelope's file name, beside the robot's ``robot.toml``.
ENVELOPE_FILE = "envelope.json"
#: ``(low, high)`` of (vx [m/s], vy [m/s], ωz [rad/s]).
CommandRange = tuple[tuple[float, float, float], tuple[float, float, float]]


def read_command_range(folder: Path, content_hash: str) -> CommandRange | None:
    """The command box of ``folder/envelope.json`` (None without the file), checked against ``content_hash``.

    Raises:
        ValueError: Not JSON, no box of three finite ``low <= 0 <= high`` pairs, or measured for other model
            files (one line naming the file).
    """
    path = Path(folder) / ENVELOPE_FILE
    if not path.is_file():
        return None
    try:
        data = parse_json(path.read_text())
    except (OSError, UnicodeDecodeError, ValueError) as err:
        raise ValueError(f"{path}: not a JSON envelope ({type(err).__name__})") from None
    box = data.get("box") if isinstance(data, dict) else None
    low, high = (box.get("low"), box.get("high")) if isinstance(box, dict) else (None, None)
    pairs = [low, high]
    if not all(isinstance(v, list) and len(v) == 3 and all(_finite(x) for x in v) for v in pairs) or any(
            lo > 0 or hi < 0 for lo, hi in zip(low, high, strict=True)):
        raise ValueError(f"{path}: 'box' must hold 'low' and 'high', three finite numbers each, low <= 0 <= high")
    if data.get("robot_hash") != content_hash:
        raise ValueError(f"{path}: measured for other model files (hash {str(data.get('robot_hash'))[:12]}…, now "
                         f"{content_hash[:12]}…); measure it again: biped reference --envelope --robot "
                         f"{Path(folder) / 'robot.toml'} --out {folder}")
    return tuple(float(x) for x in low), tuple(float(x) for x in high)  # type: ignore[return-value]


def _finite(value: object) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
