"""``biped reference``: plan footsteps, generate and validate the reference dataset, print its statistics."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING, Any

from biped.apps.args import add_robot_argument, number_arg, robot_or_builtin
from biped.core.io import json_text, save_json
from biped.core.validate import AT_LEAST_ONE, NON_NEGATIVE, UNIT

if TYPE_CHECKING:
    from reference.dataset import ReferenceDataset


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``biped reference``."""
    from reference.walk.config import OPTIMIZERS

    parser.add_argument("--goals", type=number_arg(int, AT_LEAST_ONE), default=800,
                        help="number of sampled goals (default 800)")
    parser.add_argument("--seed", type=number_arg(int, NON_NEGATIVE), default=0, help="goal sampling seed (default 0)")
    parser.add_argument(
        "--out",
        type=Path,
        default=None,
        help="output directory (default $BIPED_REFERENCE_DIR or ~/.cache/...)",
    )
    parser.add_argument(
        "--min-zmp-inside",
        type=number_arg(float, UNIT),
        default=0.0,
        help="reject walks whose full-body ZMP is inside less often than this (default 0)",
    )
    parser.add_argument(
        "--optimizer",
        choices=OPTIMIZERS,
        default="lipm",
        help="CoM the IK tracks: placo's LIPM plan (default) or a casadi/IPOPT centroidal trajectory optimisation",
    )
    parser.add_argument(
        "--workers",
        type=number_arg(int, AT_LEAST_ONE),
        default=None,
        help="worker processes (default: one per available CPU core); the dataset does not depend on it",
    )
    parser.add_argument(
        "--compare",
        type=number_arg(int, AT_LEAST_ONE),
        default=None,
        metavar="N",
        help="instead of a dataset: both optimizers on the first N sampled goals and the demo route, with PD and "
        "PD + feed-forward replays; writes compare.json to --out (default runs/reference-compare)",
    )
    parser.add_argument(
        "--audit",
        type=Path,
        default=None,
        metavar="DATASET",
        help="instead of generating: recompute the full-body ZMP of every walk of DATASET from its stored q(t) "
        "(reference.audit) and print the figures of docs/reference.md's targets",
    )
    parser.add_argument(
        "--envelope",
        action="store_true",
        help="instead of a dataset: the robot's walking envelope, the largest constant command per direction its "
        "reference walks realise (reference.envelope) and the command box inside it; writes envelope.json to "
        "--out (default runs/envelope/ROBOT)",
    )
    add_robot_argument(parser, "the robot to generate walks for")
    parser.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    parser.add_argument("--json", action="store_true", help="print the metadata's statistics as JSON")


def run(args: argparse.Namespace) -> int:
    """Run ``biped reference``: generate the dataset, print where it went and its validation statistics.

    Errors (``DatasetError`` and other ``ValueError``s) propagate: the ``biped`` CLI prints them as one
    line on stderr with exit code 2, like every other subcommand.
    """
    from reference.generate import generate_dataset
    from reference.walk.config import walk_config

    if getattr(args, "compare", None):
        return _compare(args)
    if getattr(args, "audit", None) is not None:
        return _audit(args)
    if getattr(args, "envelope", False):
        return _envelope(args)
    robot = robot_or_builtin(getattr(args, "robot", None))
    ds = generate_dataset(
        n_goals=args.goals,
        seed=args.seed,
        out_dir=args.out,
        robot=robot,
        config=walk_config(robot, optimizer=getattr(args, "optimizer", "lipm")),
        min_zmp_inside=args.min_zmp_inside,
        progress=not args.no_progress,
        workers=getattr(args, "workers", None),
    )
    meta = ds.meta
    stats, gen, rejected = meta["validation"], meta["generation"], meta["rejected"]
    assert isinstance(stats, dict) and isinstance(gen, dict) and isinstance(rejected, list)
    if getattr(args, "json", False):
        print(json_text({"path": str(ds.path), "validation": stats, "generation": gen, "rejected": len(rejected)}))
    else:
        _print_dataset(ds, stats, gen, len(rejected), args.goals)
    return 0


def _print_dataset(ds: ReferenceDataset, stats: dict[str, Any], gen: dict[str, Any], rejected: int,
                   goals: int) -> None:
    """What ``biped reference`` made: where, how much, how fast, and its validation in four lines."""
    from reference.dataset import JSON_NAME

    meta = ds.meta
    folder = Path(ds.path or ".")
    size = sum((folder / name).stat().st_size for name in (JSON_NAME, str(meta["npz_file"])))
    print(
        f"robot {meta['robot']}: wrote {ds.path} ({ds.n_trajectories} walks, {ds.n_samples} samples at "
        f"{1 / ds.dt:g} Hz, "
        f"{stats['duration_s']:.0f} s of gait, {size / 1e6:.1f} MB) in {gen['wall_s']:.1f} s "
        f"({gen['realtime_ratio_cpu']:.0f}x real time per core); "
        f"{rejected} of {goals} goals rejected"
    )
    print(
        f"ZMP inside the support polygon: planned {stats['zmp_planned_inside']:.3f}; point-mass (LIPM) "
        f"{stats['zmp_lipm_inside_before']:.3f} -> {stats['zmp_lipm_inside']:.3f}; full-body "
        f"{stats['zmp_inside_before']:.3f} -> {stats['zmp_inside']:.3f} after correction "
        f"(worst walk {stats['zmp_inside_min']:.3f}; "
        f"{100 * stats['trajectories_zmp_inside_95']:.0f}% of walks >= 0.95)"
    )
    print(
        f"landing error max {1000 * stats['landing_error_max']:.2f} mm, "
        f"yaw {stats['landing_yaw_error_max']:.3f} rad; foot tilt max {stats['foot_tilt_max']:.3f} rad; "
        f"CoM residual max {1000 * stats['com_residual_max']:.1f} mm; "
        f"joint limit excess {stats['joint_limit_violation_max']:.1e} rad; "
        f"velocity {stats['velocity_ratio_max']:.2f}x limit"
    )
    print(
        f"dynamics: contact forces realise {100 * stats['contact_feasible']:.1f} % of the samples (worst walk "
        f"{100 * stats['contact_feasible_min']:.1f} %; friction use max {stats['friction_use_max']:.2f}); "
        f"feed-forward torques within Table 1 on {100 * stats['torque_within']:.1f} % (max "
        f"{stats['torque_ratio_max']:.2f}x); {100 * stats['feasible_samples']:.1f} % of the samples are reset "
        f"states (ZMP inside, forces feasible); {len(meta.get('repaired', []))} walks re-planned"
    )


def _compare(args: argparse.Namespace) -> int:
    """``biped reference --compare N``: the two optimizers side by side (``biped.eval.reference_compare``)."""
    from biped.eval.reference_compare import compare_optimizers
    from reference.walk.config import OPTIMIZERS

    result = compare_optimizers(args.compare, args.seed, robot=robot_or_builtin(getattr(args, "robot", None)))
    out = Path(args.out) if args.out is not None else Path("runs/reference-compare")
    path = save_json(out / "compare.json", result, indent=1)
    if getattr(args, "json", False):
        print(json_text(result))
        return 0
    rows = (
        ("walks (failed)", lambda e: f"{e['walks']} ({e['failed']})"),
        ("ZMP inside before / after the QP", lambda e: f"{e['zmp_inside_before']:.3f} / {e['zmp_inside']:.3f}"),
        ("QP passes per walk", lambda e: f"{e['qp_passes_mean']:.2f}"),
        ("contact forces feasible", lambda e: f"{100 * e['contact_feasible']:.1f} %"),
        ("torques within Table 1", lambda e: f"{100 * e['torque_within']:.1f} % (max {e['torque_ratio_max']:.2f}x)"),
        ("real time per core", lambda e: f"{e['realtime_per_core']:.1f}x"),
        ("walks fell: PD / PD + FF", lambda e: f"{e['replay_pd']['fell']} / {e['replay_pd_ff']['fell']}"),
        ("time up: PD / PD + FF [s]", lambda e: f"{e['replay_pd']['survived_s_mean']:.2f} / "
         f"{e['replay_pd_ff']['survived_s_mean']:.2f} of {e['replay_pd']['reference_s_mean']:.2f}"),
        ("demo route: PD / PD + FF [s]", lambda e: f"{e['route']['pd']['survived_s_mean']:.2f} / "
         f"{e['route']['pd_ff']['survived_s_mean']:.2f} of {e['route']['reference_s']:.2f}"),
    )
    names = [n for n in OPTIMIZERS if result[n].get("walks")]
    print(f"| {args.compare} plans | " + " | ".join(names) + " |")
    print("|---|" + "---|" * len(names))
    for label, fmt in rows:
        print(f"| {label} | " + " | ".join(fmt(result[n]) for n in names) + " |")
    if "optimisation_s_mean" in result.get("centroidal", {}):
        c = result["centroidal"]
        print(f"centroidal optimisation: {c['optimisation_s_mean']:.2f} s per walk, "
              f"{c['optimisation_realtime']:.1f}x real time")
    print(f"wrote {path}")
    return 0


def _envelope(args: argparse.Namespace) -> int:
    """``biped reference --envelope``: each direction's largest speed and the command box, from the task's range."""
    from biped.core.robots import get_robot
    from biped.task.config import command_box
    from reference.envelope import measure_envelope

    robot = robot_or_builtin(getattr(args, "robot", None))  # a name or a path, as given: both load it
    result = measure_envelope(robot, command_box(robot))
    out = Path(args.out) if args.out is not None else Path("runs/envelope") / get_robot(robot).name
    path = save_json(out / "envelope.json", result, indent=1)
    if getattr(args, "json", False):
        print(json_text({k: result[k] for k in ("robot", "axes", "box")}))
        return 0
    units = {"turn_left": "rad/s", "turn_right": "rad/s"}
    print(f"robot {get_robot(robot).name}: the largest constant command its reference walks realise, per direction")
    for name, speed in result["axes"].items():
        limit = [p for p in result["probes"][name] if not p["feasible"]]
        why = f" (beyond: {limit[0]['failures'][0][:90]})" if limit else " (the largest probed)"
        print(f"  {name:<10} {speed:.3f} {units.get(name, 'm/s')}{why}")
    box = result["box"]
    print("command box (vx [m/s], vy [m/s], ωz [rad/s]): " + ", ".join(
        f"[{lo:.3f}, {hi:.3f}]" for lo, hi in zip(box["low"], box["high"], strict=True))
        + " (the task's range clipped to the axes, then per axis × "
        + ", ".join(f"{f:.3f}" for f in box["factors"]) + " for feasible corners)")
    print(f"wrote {path}")
    return 0


def _audit(args: argparse.Namespace) -> int:
    """``biped reference --audit DATASET``: the targets' figures recomputed from the stored walks alone."""
    from biped.core.robots import get_robot
    from reference.audit import audit_summary, audit_walk
    from reference.dataset import load_dataset

    ds = load_dataset(args.audit, robot=getattr(args, "robot", None))
    robot = get_robot(ds.robot)
    kin, spec = robot.kinematics(), robot.spec
    audits = [audit_walk(kin, ds.trajectory(i), ds.dt, spec.sole_size, spec.array("max_velocity"))
              for i in range(ds.n_trajectories)]
    s = {"walks": ds.n_trajectories, **audit_summary(audits)}
    if getattr(args, "json", False):
        print(json_text(s))
        return 0
    print(f"{s['walks']} walks, {s['samples']} samples: full-body ZMP (recomputed from stored q(t) at "
          f"{1 / ds.dt:g} Hz) inside {100 * s['zmp_inside']:.2f} %, margin p5 {100 * s['zmp_margin_p5']:.2f} cm, "
          f"worst outside {100 * s['zmp_outside_max']:.2f} cm; stored vs recomputed RMS "
          f"{100 * s['stored_zmp_error_rms']:.4f} cm, max {100 * s['stored_zmp_error_max']:.4f} cm "
          f"({s['stored_zmp_error_over_5cm']} over 5 cm); joint velocity max {s['velocity_ratio_max']:.3f}x "
          f"Table 1 (p99 {s['velocity_ratio_p99']:.3f}x)")
    return 0
