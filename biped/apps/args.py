"""Argument types shared by the ``biped`` subcommands' parsers."""

from __future__ import annotations

import argparse
import json
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

from biped.core.io import TooDeep, parse_json
from biped.core.validate import Bound, value_problem

if TYPE_CHECKING:
    from biped.core.robots import Robot


def _file_text(text: str) -> str:
    """The content of the file ``text`` names, or ``text`` itself where it names no file."""
    path = Path(text)
    try:
        if not path.is_file():
            return text
    except (OSError, ValueError):  # a name too long for the file system, or with a NUL byte: not a file
        return text
    try:
        return path.read_text()
    except (OSError, UnicodeDecodeError) as err:
        raise argparse.ArgumentTypeError(f"{text}: unreadable ({getattr(err, 'strerror', None) or err})") from None


def json_object_arg(text: str) -> dict:
    """A JSON object given inline or as a file path (``argparse`` type; bad input is a one-line error).

    Text that starts with ``{`` is inline JSON, never a path: a long object is not a file name to look up.
    """
    inline = text.lstrip().startswith("{")
    try:
        value = parse_json(text if inline else _file_text(text))
    except json.JSONDecodeError as err:
        raise argparse.ArgumentTypeError(f"not JSON ({err.msg} at line {err.lineno})") from None
    except TooDeep as err:
        raise argparse.ArgumentTypeError(str(err)) from None
    if not isinstance(value, dict):
        raise argparse.ArgumentTypeError("expected a JSON object")
    return value


def number_arg(kind: type, bound: Bound | None = None) -> Callable[[str], float | int]:
    """``argparse`` type: an ``int`` or a finite ``float`` within ``bound``.

    ``nan``, ``inf``, ``10.5`` for an integer or ``0`` where ``>= 1`` is asked are one-line errors naming the flag.
    """
    def parse(text: str) -> float | int:
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"must be {'an integer' if kind is int else 'a number'}{' ' + bound.describe() if bound else ''}, "
                f"got {text!r}") from None
        problem = value_problem(kind, value, bound)
        if problem:
            raise argparse.ArgumentTypeError(problem)
        return value

    parse.__name__ = kind.__name__
    parse.kind, parse.bound = kind, bound  # type: ignore[attr-defined] - read by the fault tests
    return parse


def output_file_arg(*suffixes: str) -> Callable[[str], Path]:
    """``argparse`` type: a file to write, ending in one of ``suffixes``, that is not an existing folder."""
    def parse(text: str) -> Path:
        path = Path(text)
        if path.is_dir():
            raise argparse.ArgumentTypeError(f"{text} is a folder; give a file name ending in {' or '.join(suffixes)}")
        if path.suffix.lower() not in suffixes:
            raise argparse.ArgumentTypeError(f"{text}: the file name must end in {' or '.join(suffixes)}")
        return path

    parse.__name__ = "file"
    return parse


def add_robot_argument(parser: argparse.ArgumentParser, what: str = "the robot") -> None:
    """``--robot NAME|PATH``: a built-in robot's name or a ``robot.toml`` (or its folder); checked when parsed."""
    parser.add_argument("--robot", type=robot_arg, default=None, metavar="NAME|PATH",
                        help=f"{what}: a built-in robot's name or a robot.toml path (default mou_biped; "
                             "docs/robots.md)")


def robot_or_builtin(robot: Robot | None) -> Robot:
    """The robot a command was given, else the built-in robot: the one place a command picks a robot itself."""
    from biped.core.robots import BUILTIN_ROBOT, get_robot

    return get_robot(BUILTIN_ROBOT) if robot is None else robot


def robot_arg(text: str) -> Robot:
    """``argparse`` type of ``--robot``: the robot a name or a path names, loaded once here (bad: one line)."""
    from biped.core.robots import RobotConfigError, get_robot

    try:
        return get_robot(text)
    except RobotConfigError as err:
        raise argparse.ArgumentTypeError(str(err)) from None


def policy_or_shipped(policy: str | None, robot: Robot | None) -> str:
    """The ``--policy`` given, else the shipped policy of ``--robot`` (the built-in robot's by default).

    Raises:
        ValueError: The robot has no shipped policy (one line).
    """
    from biped.core.constants import SHIPPED_POLICIES

    if policy is not None:
        return policy
    name = robot_or_builtin(robot).name
    folder = SHIPPED_POLICIES.get(name)
    if folder is None or not (folder / "policy.onnx").is_file():
        raise ValueError(f"robot {name!r} has no shipped policy; pass --policy (a run or policy folder)")
    return str(folder)
