"""``biped stress``: a policy through named perturbations (``biped.eval.stress``): metrics.json, report.md, stress.png.

biped stress --policy models/policies/omni-v3 --episodes 50 --out runs/stress/v3
biped stress --policy models/policies/omni-v2 --episodes 50 --out runs/stress/v2 --baseline runs/stress/v3
biped stress --policy models/policies/omni-v3 --engine pybullet --out runs/stress/v3-pybullet --baseline runs/stress/v3
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from biped.apps.args import add_robot_argument, number_arg, policy_or_shipped
from biped.core.constants import POLICY_DIR
from biped.core.io import jsonable, save_json
from biped.core.periods import CONTROL_DT
from biped.core.validate import AT_LEAST_ONE, NON_NEGATIVE
from biped.sim.engines import ENGINES, require_engine


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``biped stress``."""
    from biped.eval.stress import STRESS_STEPS, stress_conditions

    parser.add_argument("--policy", default=None,
                        help=f"policy.onnx, or a run / policy folder (default: the robot's shipped one; "
                             f"{POLICY_DIR.name} for the built-in robot)")
    add_robot_argument(parser, "the robot (the policy must be for it)")
    parser.add_argument("--conditions", default=None, metavar="A,B,...",
                        help=f"comma-separated conditions (default: all): {', '.join(stress_conditions())}")
    parser.add_argument("--episodes", type=number_arg(int, AT_LEAST_ONE), default=20,
                        help="robots per condition (default 20)")
    parser.add_argument("--steps", type=number_arg(int, AT_LEAST_ONE), default=STRESS_STEPS,
                        help=f"policy steps per continuous episode (default {STRESS_STEPS} = "
                             f"{STRESS_STEPS * CONTROL_DT:.0f} s)")
    parser.add_argument("--seed", type=number_arg(int, NON_NEGATIVE), default=0, help="command schedule and reset seed")
    parser.add_argument("--engine", default=ENGINES[0], metavar="{" + ",".join(ENGINES) + "}",
                        help="physics engine (default mujoco); pybullet: the second opinion, the optional extra "
                             "pip install -e '.[sim2sim]' (docs/analysis.md)")
    parser.add_argument("--baseline", default=None, metavar="DIR",
                        help="another policy's stress output: shown beside this one in the table and figure; "
                             "the same policy's in the other engine: also sim2sim.md, side by side with its flags")
    parser.add_argument("--out", default="runs/stress", help="output folder (default runs/stress)")
    parser.add_argument("--no-figures", action="store_true", help="metrics.json and report.md only")
    parser.add_argument("--json", action="store_true", help="print metrics.json to stdout")


def run(args: argparse.Namespace) -> int:
    """Run ``biped stress``; one-line errors (exit 2) for bad names, folders and files."""
    from biped.eval.sim2sim import compare_engines
    from biped.eval.stress import read_stress, run_stress
    from biped.viz.sim2sim import write_sim2sim_report
    from biped.viz.stress import plot_stress, write_stress_report

    t0 = time.perf_counter()
    require_engine(args.engine)  # one line (an unknown name, or PyBullet missing) before any work
    names = None if args.conditions is None else [n.strip() for n in args.conditions.split(",") if n.strip()]
    if names is not None and not names:
        raise ValueError("--conditions: give at least one condition name")
    baseline = read_stress(args.baseline, baseline=True) if args.baseline is not None else None
    result = run_stress(policy_or_shipped(args.policy, args.robot), names, args.episodes, args.steps, args.seed,
                        progress=None if args.json else print, robot=args.robot, engine=args.engine)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    result.pop("nominal_analyses")
    other_engine = baseline is not None and baseline.get("engine", ENGINES[0]) != result["engine"]
    if other_engine:  # the same test in two engines: side by side, with the sim-to-real flags
        first, second = (baseline, result) if result["engine"] != ENGINES[0] else (result, baseline)
        comparison = compare_engines(first, second)
        result["sim2sim_flags"] = comparison["flags"]
        write_sim2sim_report(out, comparison)
    save_json(out / "metrics.json", result)
    figures = [] if args.no_figures else [plot_stress(out, result, baseline)]
    write_stress_report(out, result, figures, baseline)
    if args.json:
        print(json.dumps(jsonable(result)))
        return 0
    worst = max(result["conditions"], key=lambda r: r["episodes_with_fall"])
    print(f"{out}/metrics.json, report.md{' and stress.png' if figures else ''} written "
          f"({time.perf_counter() - t0:.0f} s); most falls: {worst['name']} "
          f"({worst['episodes_with_fall']}/{args.episodes} episodes)")
    return 0
