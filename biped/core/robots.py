"""A loaded robot: its config, what its model files say, its spec under the toolkit's names, and its size.

:func:`get_robot` is how every command finds the robot it works on (``--robot NAME|PATH``; the built-in
``mou_biped`` by default). It reads and checks the config (:mod:`biped.core.robot_config`), checks it
against the URDF (:mod:`biped.core.robot_model`), writes the working URDF with the toolkit's names
(:mod:`biped.core.robot_urdf`) to the cache when the user's names differ, and measures the robot
(:mod:`biped.core.robot_dimensions`). Its MuJoCo scene is :func:`biped.model.scene.load_scene`'s: the
config's MJCF scene where it names one, else built from the working URDF (:mod:`biped.model.from_urdf`).

A run, a dataset and a shipped policy record :attr:`Robot.name` and :attr:`Robot.content_hash`;
:func:`check_same_robot` is the one-line error for using one with another robot.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from biped.core.gait import GaitConfig
from biped.core.held_joints import HeldJoints
from biped.core.io import cache_dir, sha256_file, write_atomic
from biped.core.robot import RobotSpec
from biped.core.robot_config import (
    BUILTIN_ROBOT,
    UNNAMED_ROBOT,
    RobotConfig,
    RobotConfigError,
    builtin_robots,
    load_robot,
)
from biped.core.robot_dimensions import RobotDimensions, measure_dimensions, scaled
from biped.core.robot_envelope import CommandRange, read_command_range
from biped.core.robot_model import RobotModelFacts, check_robot_model, spec_from_robot
from biped.core.robot_urdf import foot_link_name, working_urdf

if TYPE_CHECKING:
    from biped.core.kinematics import RobotKinematics

__all__ = ["BUILTIN_ROBOT", "UNNAMED_ROBOT", "Robot", "check_same_robot", "file_hashes", "get_robot", "recorded_robot",
           "robot_cache_dir"]

#: The robot every command uses unless told otherwise.
_SIDES = ("left", "right")


def robot_cache_dir() -> Path:
    """Where working URDFs are written: ``robots/`` in :func:`biped.core.io.cache_dir`."""
    return cache_dir() / "robots"


def _canonical(cfg: RobotConfig, facts: RobotModelFacts) -> bool:
    """True when the user's URDF already uses the toolkit's names and has nothing to merge.

    Only a robot with its own MJCF scene counts (the built-in one): a scene built from the URDF also needs
    the foot links' names, which only the working URDF guarantees.
    """
    legs = all(joint == f"{side}_{role}" for side in _SIDES for role, joint in cfg.legs[side].items())
    feet = all(cfg.feet[side] == f"{side}_foot" and not any(cfg.sole_offset[side]) for side in _SIDES)
    names = legs and feet and cfg.trunk == "trunk" and cfg.imu in (None, "imu")
    return names and not facts.other_joints and cfg.mjcf is not None


def _renamed_spec(spec: RobotSpec) -> RobotSpec:
    joints = tuple(dataclasses.replace(j, name=f"{j.side}_{j.kind}") for j in spec.joints)
    pose = {f"{j.side}_{j.kind}": spec.nominal_pose[j.name] for j in spec.joints}
    return dataclasses.replace(spec, joints=joints, nominal_pose=pose)


@dataclass(frozen=True, eq=False, repr=False)  # equality and repr below: by content hash, by ref
class Robot:
    """One robot, ready for every layer above the model (see the module docstring).

    Attributes:
        config: The robot config (the user's names).
        facts: What :func:`~biped.core.robot_model.check_robot_model` read from the user's URDF.
        spec: Joints in toolkit order under the toolkit's names (``left_knee_pitch``).
        dims: The robot's size in the standing pose.
        urdf: The working URDF (toolkit names), every other joint fixed at the stand: the kinematic model
            Pinocchio and placo read.
        content_hash: sha256 of the config and the model files it names.
        scene_urdf: The physics model's working URDF: ``urdf`` itself unless joints are held, which it keeps.
        held: The joints the physics holds by PD (:mod:`biped.core.held_joints`; empty unless
            ``other_joints = "hold"``).
    """

    config: RobotConfig
    facts: RobotModelFacts
    spec: RobotSpec
    dims: RobotDimensions
    urdf: Path
    content_hash: str
    scene_urdf: Path
    held: HeldJoints

    @property
    def name(self) -> str:
        """The config's robot name."""
        return self.config.name

    @property
    def is_builtin(self) -> bool:
        """Whether this is a built-in robot's own config (by name or by the path of its ``robot.toml``)."""
        shipped = builtin_robots().get(self.name)
        return shipped is not None and shipped.resolve() == self.config.path

    @property
    def ref(self) -> str:
        """What finds this robot again from a file: a built-in robot's name, else its ``robot.toml`` path.

        What configs, runs, datasets and policies write; :func:`get_robot` reads it back (the content hash
        they record beside it decides whether the files are still the same).
        """
        return self.name if self.is_builtin else str(self.config.path)

    def __repr__(self) -> str:
        return f"Robot({self.ref!r})"

    def __eq__(self, other: object) -> bool:
        """The same robot: the same config and model files (the content hash decides, by name or by path)."""
        return isinstance(other, Robot) and other.content_hash == self.content_hash

    def __hash__(self) -> int:
        return hash(self.content_hash)

    @property
    def roles(self) -> tuple[str, ...]:
        """Leg roles in toolkit order (5 or 6)."""
        return self.config.roles

    @property
    def foot_bodies(self) -> dict[str, str]:
        """MuJoCo bodies whose geoms are the soles, by side.

        The foot links of an MJCF scene; the sole frames' bodies of a scene built from the URDF.
        """
        if self.config.mjcf is not None:
            return {side: foot_link_name(side) for side in _SIDES}
        return {side: f"{side}_foot" for side in _SIDES}

    @functools.cached_property
    def command_range(self) -> CommandRange | None:
        """The box of its measured walking envelope (``envelope.json`` beside the config), None if not measured.

        Read on first use (:mod:`biped.core.robot_envelope`), so that a stale envelope stops only what asks for
        it, not the measurement that replaces it.

        Raises:
            RobotConfigError: The file is unusable or was measured for other model files (one line).
        """
        try:
            return read_command_range(self.config.path.parent, self.content_hash)
        except ValueError as err:
            raise RobotConfigError(str(err)) from None

    @functools.cached_property
    def gait(self) -> GaitConfig:
        """The walking gait at this robot's size, the task's and the reference's alike.

        The built-in robot's, its swing height scaled by the length scale (``robot_dimensions.scaled``),
        unless the config's ``[walk] swing_height`` sets it.
        """
        gait = scaled(GaitConfig(), self.dims, lengths=("swing_height",))
        swing = self.config.walk.get("swing_height")
        return gait if swing is None else dataclasses.replace(gait, swing_height=swing)

    def kinematics(self) -> RobotKinematics:
        """A fresh Pinocchio model of the working URDF, joints in toolkit order."""
        from biped.core.kinematics import RobotKinematics

        return RobotKinematics(self.urdf, self.spec.joint_names)


def _mjcf_includes(cfg: RobotConfig) -> tuple[Path, ...]:
    """The files the config's MJCF scene includes (none without one)."""
    if cfg.mjcf is None:
        return ()
    return tuple(cfg.mjcf.parent / name for name in re.findall(r'<include\s+file="([^"]+)"', cfg.mjcf.read_text()))


def _content_hash(cfg: RobotConfig) -> str:
    """The config's hash, extended with the files its MJCF includes."""
    h = hashlib.sha256(cfg.content_hash().encode())
    for path in _mjcf_includes(cfg):
        h.update(path.read_bytes())
    return h.hexdigest()


@functools.cache
def _load(path: Path, stamps: tuple[tuple[int, int], ...]) -> Robot:
    """The robot of config ``path`` as its files are at ``stamps`` (the cache key: an edit loads it again)."""
    del stamps
    cfg = load_robot(path)
    facts = check_robot_model(cfg)
    spec = _renamed_spec(spec_from_robot(cfg, facts))
    content_hash = _content_hash(cfg)
    folder = robot_cache_dir() / f"{cfg.name}-{content_hash[:12]}"
    urdf = cfg.urdf if _canonical(cfg, facts) else _write_working(folder / "robot.urdf", working_urdf(cfg))
    held = HeldJoints(spec.num_joints)
    scene_urdf = urdf
    if cfg.other_joints == "hold" and facts.other_joints:
        held = HeldJoints(spec.num_joints, facts.other_joints,
                          tuple(float(cfg.stand.get(name, 0.0)) for name in facts.other_joints))
        scene_urdf = _write_working(folder / "scene.urdf", working_urdf(cfg, hold=True))
    try:
        dims = measure_dimensions(urdf, spec)
    except ValueError as err:
        raise RobotConfigError(f"{cfg.path}: {err}") from None
    _check_walk(cfg, dims)
    return Robot(cfg, facts, spec, dims, urdf, content_hash, scene_urdf, held)


def _check_walk(cfg: RobotConfig, dims: RobotDimensions) -> None:
    """``[walk]``'s sizes within the robot's: a swing below the leg's length, a CoM below its standing height."""
    limits = {"swing_height": ("the leg length", dims.leg_length), "com_height": ("the standing CoM height",
                                                                             dims.stand_com_height)}
    for key, value in cfg.walk.items():
        what, limit = limits[key]
        if not value < limit:
            raise RobotConfigError(f"{cfg.path}: 'walk.{key}' must be below {what} {limit:.4g} m, got {value!r}")


def _write_working(path: Path, text: str) -> Path:
    """``path`` holding ``text``, written (atomically) only if it does not already."""
    if not path.is_file() or path.read_text() != text:
        write_atomic(path, text)
    return path


#: ``(name or path as given, working folder) -> (config path, its files, their stamps)``: what a name resolved to.
_RESOLVED: dict[tuple[str, str], tuple[Path, tuple[Path, ...], tuple[tuple[int, int], ...]]] = {}


def _stamps(files: tuple[Path, ...]) -> tuple[tuple[int, int], ...]:
    """``(mtime [ns], size [bytes])`` of each file: changed when a file is edited or replaced."""
    return tuple((st.st_mtime_ns, st.st_size) for st in (f.stat() for f in files))


def get_robot(robot: str | Path | Robot) -> Robot:
    """The robot named by a built-in name, a ``robot.toml`` or its folder (or the robot itself).

    Loaded once per process and per version of its files: a name or path asked again costs a ``stat`` of the
    config and its model files (no parse), and an edited file is loaded again.

    Raises:
        RobotConfigError: The config or its model is unusable (one line naming the file).
    """
    if isinstance(robot, Robot):
        return robot
    key = (str(robot), os.getcwd())
    hit = _RESOLVED.get(key)
    if hit is not None:
        path, files, stamps = hit
        try:
            if _stamps(files) == stamps:
                return _load(path, stamps)
        except OSError:
            pass  # a file went away: resolve again (and fail in one line if it is gone)
    cfg = load_robot(robot)
    files = (*(f for f in (cfg.path, cfg.urdf, cfg.mjcf) if f is not None), *_mjcf_includes(cfg))
    stamps = _stamps(files)
    _RESOLVED[key] = (cfg.path, files, stamps)
    return _load(cfg.path, stamps)


def file_hashes(cfg: RobotConfig) -> dict[str, str]:
    """sha256 of each file of a robot by role (``config``, ``urdf``, ``mjcf``): what a mismatch names."""
    files = (("config", cfg.path), ("urdf", cfg.urdf), ("mjcf", cfg.mjcf))
    return {role: sha256_file(p) for role, p in files if p is not None}


def recorded_robot(name: object, config: object = None) -> str:
    """What to load for a robot a run or dataset recorded: its recorded config where it still is, else its name.

    A robot given by path records its config's name (``odd``), which no lookup knows, and its ``robot.toml``,
    which finds it again; the file comes first, since a robot given by path may carry a built-in robot's name.
    Falls back to ``name`` (a built-in name, or an error naming it); the recorded hash then decides.
    """
    if isinstance(config, str) and Path(config).is_file():
        return config
    return str(name)


def _names_robot(recorded: object, robot: Robot) -> bool:
    """Whether a recorded name or path is ``robot`` (its config's name, its config file or its folder)."""
    text = str(recorded)
    if text == robot.name:
        return True
    path = Path(text)
    path = path / "robot.toml" if path.is_dir() else path
    return path.is_file() and path.resolve() == robot.config.path.resolve()


def check_same_robot(what: str, recorded_name: object, recorded_hash: object, robot: Robot,
                     recorded_files: object = None) -> None:
    """Refuse a run, dataset or policy made for another robot (or other model files).

    The content hash decides: the same files are the same robot, by whatever name or path either side gave
    it. Without a recorded hash the names (or paths) are compared.

    Raises:
        ValueError: One line naming ``what``, both robots and, where recorded, which of the files differ.
    """
    if recorded_hash is not None and recorded_hash == robot.content_hash:
        return
    if not _names_robot(recorded_name, robot):
        raise ValueError(f"{what}: made for robot {str(recorded_name)!r}, not {robot.name!r} "
                         f"({robot.config.path}); pass --robot with the robot it was made for")
    if recorded_hash is not None:
        now = file_hashes(robot.config)
        changed = ([role for role, h in now.items() if recorded_files.get(role) != h]
                   if isinstance(recorded_files, dict) else [])
        which = f"its {' and '.join(changed)} changed" if changed else "its config or model files changed"
        raise ValueError(f"{what}: made for other model files of {robot.name!r}: {which} since (hash "
                         f"{str(recorded_hash)[:12]}…, now {robot.content_hash[:12]}…); regenerate or retrain it")
