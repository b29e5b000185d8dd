"""Shared pieces of the fault-and-fuzz suite: bad values generated from the config dataclasses, CLI drivers.

Bad values are derived from each field's annotation and its ``BOUNDS`` (``biped.core.validate``), never
listed by hand: a new config key is fuzzed the day it is added.
"""

from __future__ import annotations

import contextlib
import dataclasses
import io
import math
import os
import subprocess
import sys
import types
import typing
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from biped.apps.cli import main
from biped.core.robots import Robot
from biped.core.validate import Bound

ROOT = Path(__file__).resolve().parents[2]
#: The task config every fault test trains on: one thread, no reference dataset (fast, hermetic).
TINY_TASK = '{"nthread": 1, "reference_dataset": null}'
#: A tiny run: 4 robots, a checkpoint every iteration (with 8-step rollouts: ``--rollout 8`` or ``TINY_LEARNER``).
TINY_TRAIN = ["--envs", "4", "--checkpoint-every", "1", "--no-progress", "--task", TINY_TASK]
TINY_LEARNER = {"num_steps": 8}


def _out_of_bound(kind: type, bound: Bound | None) -> list[Any]:
    if bound is None:
        return []
    values = []
    if bound.low is not None:
        values.append(kind(bound.low) if bound.low_open else (bound.low - 1 if kind is int else bound.low - 0.5))
    if bound.high is not None:
        values.append(kind(bound.high) if bound.high_open else (bound.high + 1 if kind is int else bound.high * 2 + 1))
    return values


def bad_for(hint: Any, bound: Bound | None = None, default: Any = None) -> list[Any]:
    """Values an annotation ``hint`` (with ``bound``) must refuse; ``default`` shapes containers' bad values."""
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if hint is Any:
        return []
    if hint is Robot:  # a value in memory, a name or a robot.toml path in a file
        return [5, [1], "no_such_robot"]
    if origin in (typing.Union, types.UnionType):
        members = [a for a in args if a is not type(None)]
        return [v for v in bad_for(members[0], bound, default) if v is not None]
    if origin is tuple:
        variadic = len(args) == 2 and args[1] is Ellipsis
        item = args[0]
        good = list(default) if default else [1] * (1 if variadic else len(args))
        values: list[Any] = ["abc", 3]
        values.append([] if variadic else good[:-1])
        for bad in bad_for(item, bound)[:3]:
            values.append([bad, *good[1:]])
        return values
    if origin is dict:
        key = next(iter(default)) if default else "x"
        return ["abc", [1.0], *({key: bad} for bad in bad_for(args[1], bound)[:3])]
    if dataclasses.is_dataclass(hint):
        return [5, "abc", {"no_such_key": 1}]
    if hint is bool:
        return ["yes", 2, None]
    if hint is str:
        return [5, [1], None]
    if hint is int:
        return [10.5, "abc", True, None, math.nan, *_out_of_bound(int, bound)]
    if hint is float:
        return [math.nan, math.inf, -math.inf, "abc", True, None, [1.0], *_out_of_bound(float, bound)]
    raise TypeError(f"bad_for: no rule for {hint!r}")


def bad_values(cls: type, prefix: str = "", instance: Any = None) -> Iterator[tuple[str, Any, str]]:
    """``(key path, bad value, field name to find in the error)`` for every field of config class ``cls``.

    Nested config dataclasses are fuzzed field by field too (``{"gait": {"swing_height": nan}}``); ``instance``
    gives the defaults where ``cls()`` cannot (a config only its factory builds).
    """
    hints = typing.get_type_hints(cls)
    bounds = getattr(cls, "BOUNDS", {})
    instance = cls() if instance is None else instance
    for f in dataclasses.fields(cls):
        hint, default = hints[f.name], getattr(instance, f.name)
        for value in bad_for(hint, bounds.get(f.name), default):
            yield prefix + f.name, value, f.name
        if dataclasses.is_dataclass(hint) and hint is not Robot:
            for sub, value, name in bad_values(hint):
                yield f"{prefix}{f.name}.{sub}", value, name


def nest(path: str, value: Any) -> dict[str, Any]:
    """``"gait.swing_height", v`` → ``{"gait": {"swing_height": v}}``."""
    head, _, rest = path.partition(".")
    return {head: nest(rest, value) if rest else value}


def case_id(case: tuple) -> str:
    """A short, readable pytest id for a ``(path, value, ...)`` case."""
    text = repr(case[1])
    return f"{case[0]}={text[:24]}"


def biped_in_process(*args: str) -> tuple[int, str]:
    """``biped *args`` in this process, with no pytest fixture needed: its exit code and its stderr.

    What a test runs here costs no interpreter start and no imports (about 4 s a ``biped train``); what it
    must interrupt runs as a :func:`biped_process`.
    """
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        try:
            code = main(list(args))
        except SystemExit as exit_:
            code = int(exit_.code or 0)
    return code, err.getvalue()


def run_cli(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str]:
    """``biped *args`` in this process: its exit code and the last line of stderr (argparse exits included)."""
    capsys.readouterr()
    code, err = biped_in_process(*args)
    assert "Traceback" not in err, err
    lines = [line for line in err.splitlines() if line.strip()]
    return code, lines[-1] if lines else ""


def assert_one_line_error(capsys: pytest.CaptureFixture[str], *args: str, naming: tuple[str, ...] = ()) -> str:
    """``biped *args`` ends with exit code 2 and one ``biped <command>: error: …`` line naming ``naming``."""
    code, line = run_cli(capsys, *args)
    assert code == 2, (args, code, line)
    assert line.startswith(f"biped {args[0]}: error:"), line
    for needle in naming:
        assert needle in line, (needle, line)
    return line


def biped_process(*args: str, **kwargs: Any) -> subprocess.Popen:
    """``python -m biped *args`` as a child process (one torch thread: two cores are shared)."""
    env = {**os.environ, "OMP_NUM_THREADS": "1", "PYTHONUNBUFFERED": "1"}
    return subprocess.Popen([sys.executable, "-m", "biped", *args], cwd=ROOT, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, **kwargs)
