"""The ``biped`` command line: each subcommand is one ``biped.apps`` module with ``add_arguments`` and ``run``.

A subcommand's module is imported only when that subcommand is asked for, so ``biped --help`` and
``biped model`` do not load torch, placo or matplotlib.
Every error a subcommand raises is printed as one line on stderr with exit code 2 (1 for Ctrl-C before a
safe point could be reached); ``--debug`` shows the traceback instead.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Callable, Collection
from dataclasses import dataclass
from types import ModuleType

from biped.core.io import one_line


@dataclass(frozen=True)
class _Command:
    help: str
    module: str  # a biped.apps module
    add_arguments: str = "add_arguments"
    run: str = "run"

    def load(self) -> tuple[Callable[[argparse.ArgumentParser], None], Callable[[argparse.Namespace], int]]:
        module: ModuleType = importlib.import_module(f"biped.apps.{self.module}")
        return getattr(module, self.add_arguments), getattr(module, self.run)


_COMMANDS: dict[str, _Command] = {
    "demo": _Command("the main job: plan, generate, validate, play and analyse a walk (runs/demo/)", "demo"),
    "model": _Command("print the robot's facts and stand it in MuJoCo (model check)", "model"),
    "reference": _Command("plan footsteps, generate and validate ZMP-feasible reference gaits (dataset)", "reference"),
    "train": _Command("train a policy (ppo, clppo, ...) with checkpoints and exact resume", "train"),
    "ship": _Command("a run's policy (ONNX, weights, config, curves) from one checkpoint into a policy folder",
                     "ship"),
    "play": _Command("run a policy in MuJoCo and render an MP4", "play"),
    "analyze": _Command("ZMP / COM / feet / tracking analysis of a policy or a reference dataset; --compare runs",
                        "analyze"),
    "stress": _Command("a policy through named perturbations (pushes, latency, noise, terrain, model errors)",
                       "stress"),
    "sweep": _Command("a grid of trials (train, then analyze) on Ray, resumable; pip install -e '.[cluster]'",
                      "sweep"),
    "tune": _Command("the same Optuna search budget for every method on tuning seeds; their best settings",
                     "tune"),
    "bench": _Command("measure throughput against its targets (prints ratios)", "bench.command"),
}


def build_parser(commands: Collection[str] | None = None) -> argparse.ArgumentParser:
    """Build the ``biped`` argument parser: every subcommand listed, the options of ``commands`` (None: all)."""
    parser = argparse.ArgumentParser(prog="biped", description="Omnidirectional biped walking toolkit.")
    parser.add_argument("--debug", action="store_true", help="show the traceback of an error")
    sub = parser.add_subparsers(dest="subcommand", metavar="COMMAND", required=True)
    for name, command in _COMMANDS.items():
        subparser = sub.add_parser(name, help=command.help, description=command.help)
        if commands is None or name in commands:
            add_arguments, _ = command.load()
            add_arguments(subparser)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``biped`` console script."""
    argv = sys.argv[1:] if argv is None else argv
    asked = [a for a in argv if a in _COMMANDS][:1]
    args = build_parser(asked).parse_args(argv)
    _, run = _COMMANDS[args.subcommand].load()
    try:
        return run(args)
    except KeyboardInterrupt:
        if args.debug:
            raise
        print(f"biped {args.subcommand}: interrupted", file=sys.stderr)
        return 1
    except Exception as err:  # noqa: BLE001 - every error ends as one line (the traceback with --debug)
        if args.debug:
            raise
        print(f"biped {args.subcommand}: error: {_message(err)}", file=sys.stderr)
        return 2


def _message(err: Exception) -> str:
    """One line for any error: its text, with the type where the text alone would not say what went wrong."""
    text = one_line(err)
    if isinstance(err, OSError) and err.strerror and err.filename:
        return f"{err.filename}: {err.strerror}"
    if isinstance(err, MemoryError):
        return text if text != "MemoryError" else "out of memory (ask for fewer envs, episodes or steps)"
    if isinstance(err, (ValueError, FileNotFoundError, RuntimeError, OSError)):
        return text
    return f"{type(err).__name__}: {text}"
