"""A robot is a config file plus its model: ``robot.toml`` beside the URDF (and MJCF) it describes.

The config names what the toolkit cannot read from the model: the trunk, where the soles are, the
standing pose, the PD gains and what to do with the other joints. The robot's own facts (which joint plays
which leg role, joint limits, torques, velocities, damping, masses, and the soles' size where not given)
are read from the model files, never restated. :func:`load_robot` reads and checks a config;
:func:`~biped.core.robot_model.check_robot_model` checks it against its URDF with Pinocchio;
:func:`~biped.core.robot_model.spec_from_robot` turns both into the toolkit's :class:`RobotSpec`.

A minimal config (every key is described in docs/robots.md)::

    name = "kid"
    urdf = "kid.urdf"                 # relative to this file
    trunk = "base_link"               # the floating-base link
    [feet]
    left = "l_ankle_link"             # a sole-centre frame, or the link the sole is given on
    right = "r_ankle_link"
    sole_offset = [0.02, 0.0, -0.03]  # optional: the sole centre in that link [m] (right: y mirrored)
    sole_size = [0.12, 0.06]          # optional: length (x), width (y) [m]; else read from the foot's shapes
    [stand]                           # standing pose [rad] by joint name (others 0)
    l_hp = 0.3
    [gains.kp]                        # PD gains by role (the roles: biped.core.leg_chain)
    hip_yaw = 40.0
    ...

``[legs.left]`` (role = joint name) may name roles; each is checked against what the chain says.
"""

from __future__ import annotations

import hashlib
import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from biped.core.io import parse_toml
from biped.core.urdf_packages import resolve_package_file
from biped.core.validate import plain_name
from models import MODELS_DIR

__all__ = [
    "LEG_ROLES",
    "RobotConfig",
    "RobotConfigError",
    "builtin_robots",
    "load_robot",
]

#: The robot every command uses when it is given none: the paper's (``models/mou_biped``).
BUILTIN_ROBOT = "mou_biped"
#: The robot of a task config, run, dataset or policy that names none (the format's rule: files written before
#: they named their robot are all the built-in robot's). What reads a config or a file uses this; no function
#: falls back to a robot when its caller names none.
UNNAMED_ROBOT = BUILTIN_ROBOT
#: The leg roles (the usual order, trunk to foot; a robot's own order is its chain's); every leg has the first five.
LEG_ROLES = ("hip_yaw", "hip_roll", "hip_pitch", "knee_pitch", "ankle_pitch", "ankle_roll")
#: What happens to joints that are not leg joints: held at the standing pose by PD, or merged into the trunk.
OTHER_JOINT_MODES = ("hold", "merge")
#: How the links other than the feet collide with the ground (only their touching it matters: it ends an
#: episode): each mesh shape as the box around it (fast), or the URDF's shapes as they are.
LINK_COLLISION_MODES = ("boxes", "shapes")
_SIDES = ("left", "right")
#: Bounds on a URDF read from a config, checked before any parser builds a model from it. Real robots are far
#: inside them (a 29-DoF humanoid: ~100 kB, ~40 links; the meshes live in their own files); a 22 MB URDF of
#: 100k fixed links kept Pinocchio and MuJoCo busy for minutes.
MAX_URDF_BYTES = 8 * 2**20
MAX_URDF_LINKS = 1000
_KEYS = {"name", "urdf", "mjcf", "trunk", "imu", "feet", "legs", "stand", "gains", "other_joints", "package_paths",
         "link_collisions", "walk"}
#: ``[walk]``: the walking gait's sizes where the ones scaled from the built-in robot ask too much of a robot.
WALK_KEYS = ("swing_height", "com_height")


class RobotConfigError(ValueError):
    """A robot config or its model is unusable: one line naming the file and the key or part."""


@dataclass(frozen=True)
class RobotConfig:
    """A robot as its config file describes it (paths resolved, values checked; see the module docstring).

    Attributes:
        name: The robot's name (``--robot NAME`` finds ``models/NAME/robot.toml``).
        path: The config file.
        urdf: The URDF (Pinocchio, placo).
        mjcf: The MJCF robot (MuJoCo), or None: built from the URDF.
        trunk: The floating-base link.
        imu: The IMU frame, or None (the trunk's origin).
        feet: ``{"left": frame, "right": frame}``: the frames the soles are given in.
        sole_size: Sole length (x) and width (y) [m] (given, or read from the foot's collision shapes).
        legs: ``{side: {role: joint name}}`` in chain order, trunk to foot (:mod:`biped.core.leg_chain`).
        stand: Standing pose by joint name [rad] (joints not listed: 0).
        kp: PD stiffness by role [N·m/rad].
        kd: PD damping by role [N·m·s/rad].
        other_joints: :data:`OTHER_JOINT_MODES`.
        package_paths: Folders searched for the URDF's ``package://`` meshes before the URDF's own folder
            and its parents (:mod:`biped.core.urdf_packages`).
        sole_offset: The sole centre in each side's ``feet`` frame [m] (zero: the frame is the sole centre).
        link_collisions: :data:`LINK_COLLISION_MODES` (a scene built from the URDF; an MJCF scene is as written).
        walk: :data:`WALK_KEYS` given (``[walk]``): the swing foot's apex above the ground and the walking CoM's
            height [m], in place of the sizes scaled from the built-in robot (``Robot.gait``,
            ``reference.walk.walk_config``).
    """

    name: str
    path: Path
    urdf: Path
    mjcf: Path | None
    trunk: str
    imu: str | None
    feet: dict[str, str]
    sole_size: tuple[float, float]
    legs: dict[str, dict[str, str]]
    stand: dict[str, float] = field(default_factory=dict)
    kp: dict[str, float] = field(default_factory=dict)
    kd: dict[str, float] = field(default_factory=dict)
    other_joints: str = "hold"
    package_paths: tuple[Path, ...] = ()
    sole_offset: dict[str, tuple[float, float, float]] = field(
        default_factory=lambda: {side: (0.0, 0.0, 0.0) for side in _SIDES})
    link_collisions: str = "boxes"
    walk: dict[str, float] = field(default_factory=dict)

    @property
    def roles(self) -> tuple[str, ...]:
        """The leg roles this robot has, in chain order (both legs have the same, in the same order)."""
        return tuple(self.legs["left"])

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Leg joints in toolkit order: the left leg trunk to foot, then the right (chain order)."""
        return tuple(self.legs[side][role] for side in _SIDES for role in self.roles)

    def content_hash(self) -> str:
        """sha256 of the config file, then the URDF, then the MJCF bytes (what a run or dataset records)."""
        h = hashlib.sha256()
        for p in (self.path, self.urdf, self.mjcf):
            if p is not None:
                h.update(p.read_bytes())
        return h.hexdigest()


def builtin_robots() -> dict[str, Path]:
    """The robots shipped with the toolkit: ``{name: models/<name>/robot.toml}``."""
    return {p.parent.name: p for p in sorted(MODELS_DIR.glob("*/robot.toml"))}


def _fail(path: Path, why: str) -> None:
    raise RobotConfigError(f"{path}: {why}")


def _string(path: Path, table: dict[str, Any], key: str, where: str, optional: bool = False) -> str | None:
    value = table.get(key)
    if value is None and optional:
        return None
    if not isinstance(value, str) or not value:
        _fail(path, f"'{where}{key}' must be a non-empty string, got {value!r}")
    return value


def _number(path: Path, value: Any, where: str, positive: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        _fail(path, f"'{where}' must be a finite number, got {value!r}")
    if positive and not value > 0:
        _fail(path, f"'{where}' must be > 0, got {value!r}")
    return float(value)


def _table(path: Path, data: dict[str, Any], key: str, optional: bool = False) -> dict[str, Any]:
    value = data.get(key, {} if optional else None)
    if not isinstance(value, dict):
        _fail(path, f"'[{key}]' must be a table, got {value!r}")
    return value


def _read_files(path: Path, data: dict[str, Any], package_paths: tuple[Path, ...]) -> dict[str, Path]:
    """The model files, relative to the config or ``package://`` ones (:mod:`biped.core.urdf_packages`)."""
    files = {}
    for key in ("urdf", "mjcf"):
        rel = _string(path, data, key, "", optional=key == "mjcf")
        if rel is None:
            continue
        try:
            files[key] = resolve_package_file(rel, path.parent, package_paths)
        except ValueError as err:
            _fail(path, f"'{key}': {err}")
        if not files[key].is_file():
            _fail(path, f"'{key}' file {files[key]} not found")
    _check_urdf_size(path, files["urdf"])
    return files


def _check_urdf_size(path: Path, urdf: Path) -> None:
    """Refuse a URDF past :data:`MAX_URDF_BYTES` or with more than :data:`MAX_URDF_LINKS` links (streamed count)."""
    size = urdf.stat().st_size
    if size > MAX_URDF_BYTES:
        _fail(path, f"'urdf' {urdf.name} is {size / 2**20:.1f} MiB: more than the {MAX_URDF_BYTES // 2**20} MiB a "
                    "robot description may have")
    links = 0
    try:
        for _, element in ET.iterparse(urdf, events=("start",)):
            links += element.tag == "link"
            if links > MAX_URDF_LINKS:
                _fail(path, f"'urdf' {urdf.name} has more than {MAX_URDF_LINKS} links")
    except ET.ParseError as err:
        _fail(path, f"'urdf' {urdf.name} is not XML: {err}")


def _vector(path: Path, value: Any, where: str, n: int) -> tuple[float, ...]:
    if not isinstance(value, list) or len(value) != n:
        _fail(path, f"'{where}' must be a list of {n} numbers [m], got {value!r}")
    return tuple(_number(path, v, f"{where}[{i}]") for i, v in enumerate(value))


def _read_feet(path: Path, data: dict[str, Any]) -> tuple[dict[str, str], dict[str, tuple[float, float, float]] | None,
                                                          tuple[float, float] | None]:
    """``(sole frames, sole offsets or None, sole size or None)``: None is read from the collision shapes."""
    feet_t = _table(path, data, "feet")
    unknown = sorted(set(feet_t) - {*_SIDES, "sole_size", "sole_offset"})
    if unknown:
        _fail(path, f"unknown key(s) feet.{', feet.'.join(unknown)} (known: left, right, sole_offset, sole_size)")
    feet = {side: _string(path, feet_t, side, "feet.") for side in _SIDES}
    size = None
    if "sole_size" in feet_t:
        raw = feet_t["sole_size"]
        if not isinstance(raw, list) or len(raw) != 2:
            _fail(path, f"'feet.sole_size' must be [length, width] in metres, got {raw!r}")
        size = (_number(path, raw[0], "feet.sole_size[0]", True), _number(path, raw[1], "feet.sole_size[1]", True))
    offsets = None
    raw = feet_t.get("sole_offset")
    if isinstance(raw, dict):
        offsets = {side: _vector(path, raw.get(side), f"feet.sole_offset.{side}", 3) for side in _SIDES}
    elif raw is not None:  # one offset: the left's, mirrored for the right
        x, y, z = _vector(path, raw, "feet.sole_offset", 3)
        offsets = {"left": (x, y, z), "right": (x, -y, z)}
    return feet, offsets, size  # type: ignore[return-value]


def _read_hints(path: Path, data: dict[str, Any]) -> dict[str, dict[str, str]]:
    """The roles ``[legs.SIDE]`` names (any, or none: the chain tells them)."""
    legs_t = _table(path, data, "legs", optional=True)
    unknown_sides = sorted(set(legs_t) - set(_SIDES))
    if unknown_sides:
        _fail(path, f"unknown table(s) legs.{', legs.'.join(unknown_sides)} (sides: left, right)")
    hints: dict[str, dict[str, str]] = {}
    for side in _SIDES:
        leg = legs_t.get(side, {})
        if not isinstance(leg, dict):
            _fail(path, f"'[legs.{side}]' must be a table of role = joint name")
        unknown_roles = sorted(set(leg) - set(LEG_ROLES))
        if unknown_roles:
            _fail(path, f"'legs.{side}' has unknown role(s) {', '.join(unknown_roles)} (roles: {', '.join(LEG_ROLES)})")
        hints[side] = {r: _string(path, leg, r, f"legs.{side}.") for r in LEG_ROLES if r in leg}  # type: ignore[misc]
    names = [j for side in _SIDES for j in hints[side].values()]
    doubled = sorted({j for j in names if names.count(j) > 1})
    if doubled:
        _fail(path, f"joint(s) {', '.join(doubled)} given more than one role")
    return hints


def _read_gains(path: Path, data: dict[str, Any], roles: tuple[str, ...]) -> dict[str, dict[str, float]]:
    gains = _table(path, data, "gains")
    kp_kd = {}
    for key in ("kp", "kd"):
        table = gains.get(key)
        if not isinstance(table, dict):
            _fail(path, f"'[gains.{key}]' must be a table of role = value")
        missing = [r for r in roles if r not in table]
        if missing:
            _fail(path, f"'gains.{key}' lacks the role(s) {', '.join(missing)} (the legs' roles: {', '.join(roles)})")
        kp_kd[key] = {r: _number(path, table[r], f"gains.{key}.{r}", positive=key == "kp") for r in roles}
        if key == "kd" and any(v < 0 for v in kp_kd[key].values()):
            _fail(path, "'gains.kd' values must be >= 0")
    return kp_kd


def _read_packages(path: Path, data: dict[str, Any]) -> tuple[Path, ...]:
    packages = data.get("package_paths", [])
    if not isinstance(packages, list) or not all(isinstance(p, str) and p for p in packages):
        _fail(path, f"'package_paths' must be a list of folders (relative to this file), got {packages!r}")
    package_paths = tuple((path.parent / p).resolve() for p in packages)
    missing_dirs = [str(p) for p in package_paths if not p.is_dir()]
    if missing_dirs:
        _fail(path, f"'package_paths' folder {missing_dirs[0]} not found")
    return package_paths


def load_robot(robot: str | Path) -> RobotConfig:
    """Read and check a robot config: a built-in name (``mou_biped``), a ``robot.toml``, or a folder holding one.

    The legs' roles, and the sole where the config gives no size, are read from the URDF
    (:mod:`biped.core.robot_legs`).

    Raises:
        RobotConfigError: No such robot, unreadable TOML, or a missing, unknown or malformed key, or legs
            that do not read as legs (one line naming the file and the key).
    """
    from biped.core.robot_legs import read_legs  # local: Pinocchio (and MuJoCo for soles) only when a robot loads

    path = _config_path(robot)
    try:
        data = parse_toml(path.read_text())
    except (ValueError, UnicodeDecodeError, OSError) as err:
        raise RobotConfigError(f"{path}: cannot read the robot config ({err})") from None
    unknown = sorted(set(data) - _KEYS)
    if unknown:
        _fail(path, f"unknown key(s) {', '.join(unknown)} (known: {', '.join(sorted(_KEYS))})")
    name = _string(path, data, "name", "")
    try:  # the name names the working URDF's cache folder: it must stay inside it
        plain_name("'name'", name)
    except ValueError as err:
        _fail(path, str(err))
    package_paths = _read_packages(path, data)
    files = _read_files(path, data, package_paths)
    trunk = _string(path, data, "trunk", "")
    feet, offsets, size = _read_feet(path, data)
    hints = _read_hints(path, data)
    stand = {str(k): _number(path, v, f"stand.{k}") for k, v in _table(path, data, "stand", True).items()}
    other = data.get("other_joints", "hold")
    if other not in OTHER_JOINT_MODES:
        _fail(path, f"'other_joints' must be one of {', '.join(OTHER_JOINT_MODES)}, got {other!r}")
    collisions = data.get("link_collisions", "boxes")
    if collisions not in LINK_COLLISION_MODES:
        _fail(path, f"'link_collisions' must be one of {', '.join(LINK_COLLISION_MODES)}, got {collisions!r}")
    try:
        legs, offsets, size = read_legs(files["urdf"], trunk, feet, hints, offsets, size, package_paths)
    except ValueError as err:
        _fail(path, str(err))
    kp_kd = _read_gains(path, data, tuple(legs["left"]))
    walk = _table(path, data, "walk", True)
    unknown_walk = sorted(set(walk) - set(WALK_KEYS))
    if unknown_walk:
        _fail(path, f"unknown key(s) walk.{', walk.'.join(unknown_walk)} (known: {', '.join(WALK_KEYS)})")
    return RobotConfig(
        name=name,  # type: ignore[arg-type]
        path=path.resolve(),
        urdf=files["urdf"],
        mjcf=files.get("mjcf"),
        trunk=trunk,  # type: ignore[arg-type]
        imu=_string(path, data, "imu", "", optional=True),
        feet=feet,
        sole_size=size,
        legs=legs,
        stand=stand,
        kp=kp_kd["kp"],
        kd=kp_kd["kd"],
        other_joints=other,
        package_paths=package_paths,
        sole_offset=offsets,  # type: ignore[arg-type]
        link_collisions=collisions,
        walk={str(k): _number(path, v, f"walk.{k}", positive=True) for k, v in walk.items()},
    )


def _config_path(robot: str | Path) -> Path:
    builtin = builtin_robots()
    if isinstance(robot, str) and robot in builtin:
        return builtin[robot]
    path = Path(robot)
    if path.is_dir():
        path = path / "robot.toml"
    if not path.is_file():
        names = ", ".join(builtin) or "none"
        raise RobotConfigError(f"{path}: no robot config (built-in robots: {names})")
    return path
