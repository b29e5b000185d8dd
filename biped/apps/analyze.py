"""``biped analyze``: evaluate a policy or a reference dataset and write ``metrics.json``, ``report.md`` and figures.

The evaluation itself is ``biped.eval`` (it writes nothing); this module writes its outputs with
``biped.viz`` and puts run folders and analyze outputs side by side (``--compare``).
"""

from __future__ import annotations

import argparse
import math
import time
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from biped.apps.args import add_robot_argument, json_object_arg, number_arg
from biped.core.io import json_text, save_json
from biped.core.validate import AT_LEAST_ONE, NON_NEGATIVE

if TYPE_CHECKING:
    from biped.core.robots import Robot
    from biped.eval.analysis import TraceAnalysis
    from biped.eval.scenarios import Scenario


def analyze_policy(
    policy_path: str | Path,
    scenario: str | Scenario = "straight",
    episodes: int = 3,
    steps: int = 1800,
    seed: int = 0,
    out_dir: str | Path | None = None,
    run_dir: str | Path | None = None,
    figures: bool = True,
    task_overrides: dict[str, Any] | None = None,
    robot: Robot | None = None,
) -> dict[str, Any]:
    """Roll a policy out on a scenario, analyse it and (with ``out_dir``) write metrics, report and figures.

    Args:
        policy_path: ``policy.onnx``, or a run / policy folder holding it (and its ``config.json``).
        scenario: A scenario name or object.
        episodes: Robots, batched in one task.
        steps: Policy steps per robot (1800 = 3 rounds of 600).
        seed: Task and scenario seed.
        out_dir: Output folder (nothing is written if None).
        run_dir: Training run folder whose ``metrics.csv`` is plotted (default: the policy's folder if it has one).
        figures: Write the PNG figures.
        task_overrides: Task config keys on top of the policy's training config.
        robot: The robot the policy must be for (None: the one it records).

    Returns:
        The metrics dict (also in ``out_dir/metrics.json``).

    Raises:
        FileNotFoundError: No policy file (one line).
        ValueError: Not an ONNX policy, or its sizes do not fit the task (one line).
    """
    from biped.eval.analysis import analyze_trace
    from biped.eval.evaluate import evaluate_policy
    from biped.eval.trace import reference_trace
    from biped.viz.figures import plot_reference_overlay

    metrics, analyses, sc = evaluate_policy(policy_path, scenario, episodes, steps, seed, task_overrides, robot=robot)
    if run_dir is None and Path(policy_path).is_dir() and (Path(policy_path) / "metrics.csv").is_file():
        run_dir = policy_path
    if out_dir is not None:
        grid = sc.route.grid if sc.route is not None else None
        extra = []
        if figures and sc.route is not None:  # the route's reference walk under the policy's COM and ZMP
            reference = analyze_trace(reference_trace(sc.route.walk))
            extra.append(plot_reference_overlay(analyses[0], reference, Path(out_dir) / "reference_overlay.png", grid))
        write_analysis(Path(out_dir), metrics, analyses, grid, run_dir, figures,
                       title=f"Policy on scenario `{sc.name}`", extra_figures=extra)
    return metrics


def init_state_probabilities(run_dir: str | Path) -> np.ndarray | None:
    """The initial-state agent's learned probabilities over the start bank, from a run's newest checkpoint.

    None when the run has no checkpoint or no initial-state agent (``ppo``, ``clppo``); an unreadable newest
    checkpoint raises ``learning.checkpoint.CheckpointError`` (one line). The uniform
    share is :class:`learning.init_state.InitStateConfig`'s default, as ``biped train`` uses it.
    """
    from learning.checkpoint import checkpoint_files, load_checkpoint
    from learning.init_state import InitStateConfig, sampling_probabilities

    files = checkpoint_files(run_dir)
    if not files:
        return None
    part = (load_checkpoint(files[-1]).get("parts") or {}).get("init_state")  # read only: nothing renamed
    if not isinstance(part, dict) or "logits" not in part:
        return None
    logits = np.asarray(part["logits"], dtype=np.float64)
    return sampling_probabilities(logits, InitStateConfig().uniform_mix)


def analyze_reference(
    dataset_path: str | Path,
    episodes: int = 3,
    out_dir: str | Path | None = None,
    run_dir: str | Path | None = None,
    figures: bool = True,
    robot: Robot | None = None,
) -> dict[str, Any]:
    """Analyse the first ``episodes`` walks of a reference dataset (``biped.eval.evaluate.evaluate_reference``).

    With ``out_dir``, writes metrics, report and figures there.

    With ``run_dir``, its training curves join the figures and, for a run with an initial-state agent, the
    agent's learned start distribution joins the start-coverage table.

    Raises:
        reference.dataset.DatasetError: Missing or invalid dataset (a ``ValueError``, one line).
    """
    from biped.eval.evaluate import evaluate_reference
    from biped.viz.coverage import plot_start_coverage

    probabilities = init_state_probabilities(run_dir) if run_dir is not None else None
    metrics, analyses = evaluate_reference(dataset_path, episodes, probabilities, robot=robot)
    if out_dir is not None:
        coverage = metrics["feasibility"]["coverage"]
        extra = [plot_start_coverage(coverage, Path(out_dir) / "start_coverage.png")] if figures else []
        write_analysis(Path(out_dir), metrics, analyses, None, run_dir, figures, title="Reference walks",
                       extra_figures=extra)
    return metrics


def write_analysis(
    out: Path,
    metrics: dict[str, Any],
    analyses: Sequence[TraceAnalysis],
    grid: object = None,
    run_dir: str | Path | None = None,
    figures: bool = True,
    title: str | None = None,
    notes: Sequence[str] = (),
    extra_figures: Sequence[Path] = (),
) -> list[Path]:
    """Write ``metrics.json``, ``curves.npz``, the figures (and training curves of ``run_dir``) and ``report.md``."""
    from biped.eval.summary import save_curves
    from biped.viz.figures import analysis_figures
    from biped.viz.report import write_report
    from biped.viz.training import training_figures

    out.mkdir(parents=True, exist_ok=True)
    paths = [save_json(out / "metrics.json", metrics), save_curves(out / "curves.npz", analyses)]
    figs: list[Path] = []
    if figures:
        figs = analysis_figures(out, analyses, grid=grid)
        if run_dir is not None:
            figs += training_figures(run_dir, out)
        figs += list(extra_figures)
    paths.append(write_report(out / "report.md", metrics, figs, title=title, notes=notes))
    return paths + figs


def compare_dirs(dirs: Sequence[str | Path], out_dir: str | Path) -> dict[str, Any]:
    """Put run folders (``metrics.csv``) and analyze outputs (``metrics.json``) side by side.

    Writes ``compare.md`` (a table), ``compare.json`` and overlaid curves (``compare_training.png`` for run
    folders, ``compare_analysis.png`` for analyze outputs) into ``out_dir``.

    Raises:
        FileNotFoundError: A folder is missing or holds neither file (one line).
    """
    from biped.viz.report import write_compare

    entries = []
    for d in dirs:
        p = Path(d)
        if not p.is_dir():
            raise FileNotFoundError(f"{p}: no such folder")
        if not (p / "metrics.json").is_file() and not (p / "metrics.csv").is_file():
            raise FileNotFoundError(f"{p}: neither a run folder (metrics.csv) nor an analyze output (metrics.json)")
        entries.append(p)
    return write_compare(entries, Path(out_dir))


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``biped analyze``."""
    from biped.eval.scenarios import SCENARIOS

    src = parser.add_mutually_exclusive_group()
    src.add_argument("--policy", default=None, help="policy.onnx, or a run / policy folder holding it")
    src.add_argument("--reference", default=None, metavar="DATASET", help="reference dataset folder: analyse its walks")
    src.add_argument("--compare", nargs="+", default=None, metavar="DIR",
                     help="run folders and/or analyze outputs to put side by side, or sweep folders "
                          "(biped sweep): their methods across seeds, with rliable's IQM, intervals and P(X > Y)")
    parser.add_argument("--scenario", choices=SCENARIOS, default="straight", help="policy scenario (default straight)")
    parser.add_argument("--episodes", type=number_arg(int, AT_LEAST_ONE), default=3,
                        help="robots, batched (policy), or walks (reference); default 3")
    parser.add_argument("--steps", type=number_arg(int, AT_LEAST_ONE), default=1800,
                        help="policy steps per episode (default 1800 = 3 x 600)")
    parser.add_argument("--seed", type=number_arg(int, NON_NEGATIVE), default=0)
    parser.add_argument("--methods", nargs="+", default=None, metavar="METHOD",
                        help="sweep folders: compare only these methods, in this order (default: all)")
    parser.add_argument("--reps", type=number_arg(int, AT_LEAST_ONE), default=2000,
                        help="sweep folders: bootstrap resamples of each interval (default 2000)")
    parser.add_argument("--run", default=None, metavar="DIR", help="training run folder: plot its metrics.csv")
    parser.add_argument("--task", type=json_object_arg, default={}, metavar="JSON",
                        help="policy: task config overrides on top of its training config (JSON or file)")
    parser.add_argument("--out", default=None, help="output folder (default runs/analyze/<scenario|reference|compare>)")
    parser.add_argument("--no-figures", action="store_true", help="metrics.json and report.md only")
    parser.add_argument("--json", action="store_true", help="print metrics.json to stdout")
    add_robot_argument(parser, "the robot the policy or dataset must be for")


def _fmt(value: Any, scale: float = 1.0, digits: int = 3, unit: str = "") -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "n/a"
    return f"{value * scale:.{digits}f}{' ' + unit if unit else ''}"


def run(args: argparse.Namespace) -> int:
    """Run ``biped analyze``; raises ``ValueError`` / ``FileNotFoundError`` with one-line messages (exit 2)."""
    from biped.viz.sweep_report import compare_sweep
    from biped.viz.training import training_figures

    t0 = time.perf_counter()
    if args.episodes < 1 or args.steps < 1:
        raise ValueError(f"--episodes and --steps must be >= 1, got {args.episodes} and {args.steps}")
    if args.run is not None and not (Path(args.run) / "metrics.csv").is_file():
        raise FileNotFoundError(f"{args.run}: not a run folder (no metrics.csv)")
    sweeps = [(Path(d) / "sweep.json").is_file() for d in args.compare or []]
    if any(sweeps) and not all(sweeps):
        raise ValueError("--compare: give sweep folders only, or run folders and analyze outputs only; "
                         f"{args.compare[sweeps.index(False)]} is not a sweep folder")
    if args.compare and all(sweeps):
        out = Path(args.out or Path(args.compare[0]) / "compare")
        result = compare_sweep(args.compare, out, reps=args.reps, methods=args.methods)
        if args.json:
            print(json_text(result))
        else:
            n = len(result["methods"])
            print(f"compared {n} method{'s' if n != 1 else ''} across seeds: {out / 'compare.md'}")
        return 0
    if args.methods is not None:
        raise ValueError("--methods picks methods of sweep folders: give --compare SWEEP...")
    if args.compare:
        out = Path(args.out or "runs/analyze/compare")
        result = compare_dirs(args.compare, out)
        if args.json:
            print(json_text(result))
        else:
            print(f"compared {len(args.compare)} folders: {out / 'compare.md'}")
        return 0
    if args.policy is None and args.reference is None:
        if args.run is None:
            raise ValueError("give --policy PATH, --reference DATASET, --compare DIR... or --run DIR")
        out = Path(args.out or "runs/analyze/training")
        figs = training_figures(args.run, out)
        print("\n".join(str(p) for p in figs))
        return 0
    if args.policy is not None:
        out = Path(args.out or f"runs/analyze/{args.scenario}")
        metrics = analyze_policy(args.policy, args.scenario, args.episodes, args.steps, args.seed, out, args.run,
                                 not args.no_figures, args.task, robot=args.robot)
    else:
        out = Path(args.out or "runs/analyze/reference")
        metrics = analyze_reference(args.reference, args.episodes, out, args.run, not args.no_figures,
                                    robot=args.robot)
    if args.json:
        print(json_text(metrics))
        return 0
    print(f"{out}/metrics.json, report.md and figures written ({time.perf_counter() - t0:.1f} s)")
    what = "episodes" if args.policy is not None else "open-loop PD replays of the reference walks (no policy)"
    print(f"falls {metrics['falls']} in {metrics['episodes']} {what}; |err| vx "
          f"{_fmt(metrics['vx_abs_err'], unit='m/s')}, vy {_fmt(metrics['vy_abs_err'], unit='m/s')}, wz "
          f"{_fmt(metrics['wz_abs_err'], unit='rad/s')}")
    print(f"ZMP ({metrics['zmp_source']}) inside {_fmt(metrics['zmp_inside_frac'], 100, 1, '%')}, margin p5 "
          f"{_fmt(metrics['zmp_margin_p5'], 100, 1, 'cm')}, median {_fmt(metrics['zmp_margin_median'], 100, 1, 'cm')}; "
          f"foot height RMS {_fmt(metrics['foot_height_rms'], 100, 1, 'cm')}; landing error median "
          f"{_fmt(metrics['footstep_err_median'], 100, 1, 'cm')}; sway switch/straight "
          f"{_fmt(metrics['sway_switch_over_straight'], 1, 2)}")
    return 0
