"""``biped ship``: a run's policy, from one checkpoint, into a small folder that the other commands take.

The folder (``policy.onnx``, ``policy.pt``, ``config.json``, ``summary.json``, ``metrics.csv``) is built
beside its target and swapped in only once complete, so a failure or Ctrl-C leaves the old folder as it
was. Everything in it comes from one checkpoint, the run's newest readable one: the ONNX is exported from
that checkpoint's networks (not copied from the run, whose ``policy.onnx`` may be older after a killed
resume), ``metrics.csv`` stops at its iteration, and ``summary.json`` names it with its SHA-256.
"""

from __future__ import annotations

import argparse
import contextlib
import csv
import dataclasses
import io
import os
import shutil
import sys
from pathlib import Path
from typing import Any

from biped.apps.args import add_robot_argument
from biped.core.constants import DEFAULT_POLICY, SHIPPED_POLICIES
from biped.core.io import read_json, save_json, sha256_file, write_atomic
from biped.core.progress import progress_bar

#: What a shipped policy folder holds.
SHIPPED_FILES = ("policy.onnx", "policy.pt", "config.json", "summary.json", "metrics.csv")


def _sizes(config: dict[str, Any]) -> tuple[int, int]:
    """Observation and action sizes of a run, derived from its observation layout (one joint target per joint)."""
    layout = config.get("obs_layout")
    if not isinstance(layout, dict) or "joint_pos" not in layout:
        raise ValueError("checkpoint config: no 'obs_layout' with 'joint_pos' (not a biped run)")
    start, stop = layout["joint_pos"]
    return max(int(s) for _, s in layout.values()), int(stop) - int(start)


def _policy_from(data: dict[str, Any]) -> tuple[Any, int]:
    """The export module of a checkpoint's learner and its input size (the actor's part of the observation)."""
    from biped.task.privileged import actor_obs_dim  # local (as every heavy import here): `ship --help` is quick
    from learning.registry import ablate, build, get_algorithm

    config = data["config"]
    settings = config["settings"]
    spec, _ = ablate(get_algorithm(settings["algo"]), settings.get("ablations", {}))
    obs_dim, action_dim = _sizes(config)
    layout = {name: slice(int(a), int(b)) for name, (a, b) in config["obs_layout"].items()}
    actor = actor_obs_dim(layout)
    exported = dict(config["learner"])
    if "symmetry_coef" in exported:  # the export needs no loss, so no mirror
        exported["symmetry_coef"] = 0.0
    learner, _ = build(dataclasses.replace(spec, parts=()), obs_dim, action_dim, int(settings["num_envs"]),
                       int(settings["seed"]), exported, device="cpu", actor_obs_dim=actor)
    learner.load_state_dict(data["algo"])
    return learner.export_policy(), actor


def _metrics_until(source: Path, iteration: int, target: Path) -> dict[str, str]:
    """Copy ``source``'s rows up to ``iteration`` into ``target``; return the last row kept."""
    from learning.runner import metrics_until

    text = metrics_until(source, iteration)
    write_atomic(target, text)
    rows = list(csv.DictReader(io.StringIO(text)))
    return rows[-1] if rows else {}


def _number(text: str) -> float | str:
    try:
        return float(text)
    except ValueError:
        return text


def _swap_in(staging: Path, out_dir: Path) -> None:
    """Replace ``out_dir`` by the complete ``staging`` folder (two renames; the old one is removed after)."""
    old = out_dir.with_name(f".{out_dir.name}.old-{os.getpid()}")
    if out_dir.exists():
        out_dir.rename(old)
    try:
        staging.rename(out_dir)
    except OSError:
        if old.exists() and not out_dir.exists():
            old.rename(out_dir)
        raise
    shutil.rmtree(old, ignore_errors=True)


def _alive(pid: int) -> bool:
    """Whether process ``pid`` runs (this one included)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's
        return True
    return True


def _clean_leftovers(out_dir: Path) -> list[str]:
    """Remove what killed ships left beside ``out_dir`` (``.NAME.staging-PID``, ``.NAME.old-PID`` of dead PIDs).

    A ship killed between its two renames left no ``out_dir`` and the previous policy as ``.NAME.old-PID``:
    that one is put back. Returns what was done, one phrase each.
    """
    done = []
    for kind in ("old", "staging"):  # the previous policy first: it is what out_dir held
        for path in sorted(out_dir.parent.glob(f".{out_dir.name}.{kind}-*")):
            pid = path.name.rpartition("-")[2]
            if not pid.isdigit() or _alive(int(pid)):
                continue
            if kind == "old" and not out_dir.exists():
                path.rename(out_dir)
                done.append(f"restored {out_dir.name} from {path.name}")
            else:
                shutil.rmtree(path, ignore_errors=True)
                done.append(f"removed {path.name}")
    return done


def ship_policy(run_dir: Path | str, out_dir: Path | str, replace: bool = False) -> list[Path]:
    """Write :data:`SHIPPED_FILES` of ``run_dir``'s newest readable checkpoint into ``out_dir``, atomically.

    Holds the run's lock (a run still training is refused). An ``out_dir`` that holds more than a
    shipped policy (an evaluation of the policy it held, say) is replaced only with ``replace``: the
    whole folder is swapped, and what it held goes. Errors are one line naming the folder.
    """
    from learning.checkpoint import newest_readable_checkpoint, save_weights
    from learning.export import export_onnx, verify_onnx
    from learning.interrupts import DeferredSignals
    from learning.run_lock import RunLock

    run_dir, out_dir = Path(run_dir), Path(out_dir)
    if not (run_dir / "config.json").is_file() or not (run_dir / "metrics.csv").is_file():
        raise FileNotFoundError(f"{run_dir}: not a training run (config.json or metrics.csv missing)")
    if out_dir.exists() and not out_dir.is_dir():
        raise NotADirectoryError(f"{out_dir}: exists and is not a folder")
    extra = sorted(p.name for p in out_dir.iterdir() if p.name not in SHIPPED_FILES) if out_dir.is_dir() else []
    if extra and not replace:
        raise FileExistsError(f"{out_dir}: also holds {', '.join(extra[:5])}{' ...' if len(extra) > 5 else ''}, "
                              "which ship does not write; move them, or pass --replace to replace the folder")
    with RunLock(run_dir), contextlib.closing(progress_bar(4, "ship", "stage")) as bar:
        bar.set_postfix_str("reading the newest checkpoint")
        found = newest_readable_checkpoint(run_dir, set_aside=False)  # a reader renames nothing
        if found is None:
            raise FileNotFoundError(f"{run_dir}: not a finished run (no checkpoint)")
        checkpoint, data, _ = found
        out_dir.parent.mkdir(parents=True, exist_ok=True)
        for line in _clean_leftovers(out_dir):
            print(f"biped ship: {line} (left by a killed ship)", file=sys.stderr)
        staging = out_dir.with_name(f".{out_dir.name}.staging-{os.getpid()}")
        shutil.rmtree(staging, ignore_errors=True)
        staging.mkdir()
        try:
            bar.update()
            bar.set_postfix_str("rebuilding its policy")
            try:
                policy, obs_dim = _policy_from(data)
            except (KeyError, TypeError, ValueError, RuntimeError) as err:
                raise ValueError(f"checkpoint {checkpoint}: cannot rebuild its policy ({type(err).__name__}: "
                                 f"{' '.join(str(err).split())[:200]})") from None
            bar.update()
            bar.set_postfix_str("exporting ONNX")
            onnx_path = export_onnx(policy, obs_dim, staging / "policy.onnx")
            bar.update()
            bar.set_postfix_str("writing the policy folder")
            save_weights(data, staging / "policy.pt")
            save_json(staging / "config.json", data["config"])
            iteration, samples = int(data["runner"]["iteration"]), int(data["runner"]["samples"])
            last = _metrics_until(run_dir / "metrics.csv", iteration, staging / "metrics.csv")
            save_json(staging / "summary.json", {"checkpoint": checkpoint.name,
                       "checkpoint_sha256": sha256_file(checkpoint),
                       "iteration": iteration, "samples": samples,
                       "last": {k: _number(v) for k, v in last.items() if v not in ("", None)},
                       "onnx_max_abs_diff": verify_onnx(policy, onnx_path, obs_dim),
                       "files_sha256": {name: sha256_file(staging / name) for name in SHIPPED_FILES
                                        if name != "summary.json"}})
            with DeferredSignals():
                _swap_in(staging, out_dir)
        finally:
            shutil.rmtree(staging, ignore_errors=True)
    return [out_dir / name for name in SHIPPED_FILES]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``biped ship``."""
    parser.add_argument("run", help="training run folder")
    parser.add_argument("--out", default=None,
                        help=f"policy folder to write (default: the run's robot's shipped one; "
                             f"{DEFAULT_POLICY.parent.name} for the built-in robot)")
    add_robot_argument(parser, "the robot the run must be for")
    parser.add_argument("--replace", action="store_true",
                        help="replace an --out folder that holds more than a policy (its other files go)")


def run(args: argparse.Namespace) -> int:
    """Ship a run's policy and list what was written."""
    from biped.core.robots import UNNAMED_ROBOT, check_same_robot, get_robot

    config_path = Path(args.run) / "config.json"
    config = read_json(config_path) if config_path.is_file() else {}
    name = config.get("task", {}).get("robot", UNNAMED_ROBOT) if isinstance(config, dict) else UNNAMED_ROBOT
    recorded = config.get("robot", {}) if isinstance(config, dict) else {}
    robot = get_robot(args.robot if args.robot is not None else name)
    check_same_robot(f"run {args.run}", name, recorded.get("hash") if isinstance(recorded, dict) else None, robot)
    out = args.out
    if out is None:
        if robot.name not in SHIPPED_POLICIES:
            raise ValueError(f"robot {robot.name!r} has no shipped policy folder; pass --out")
        out = str(SHIPPED_POLICIES[robot.name])
    for path in ship_policy(args.run, out, replace=args.replace):
        print(f"{path} ({path.stat().st_size / 1e6:.2f} MB)")
    return 0
