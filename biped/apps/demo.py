"""``biped demo``: the README's main job on embedded defaults, offline, in well under 3 minutes.

1. plan footsteps from (0, 0, 0) to (2.0, 0.5, 0.8) around a box on a small grid map;
2. generate and validate the placo reference walk;
3. replay it kinematically (ZMP from centroidal dynamics beside placo's, COM, feet) and render an MP4;
4. track it open loop with the PD actuators in MuJoCo (survival, and the contact-force ZMP);
5. run the shipped policy (``models/policies/omni-v3/policy.onnx``) on the ``footsteps`` scenario along
   the same route, if it exists (otherwise say so and skip);
6. write ``report.md``, ``metrics.json``, the figures and the videos to ``runs/demo/`` (``--out``).
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from biped.apps.args import add_robot_argument, number_arg, robot_or_builtin
from biped.core.constants import DEFAULT_POLICY, SHIPPED_POLICIES
from biped.core.io import json_text, save_json, write_atomic
from biped.core.validate import AT_LEAST_ONE

if TYPE_CHECKING:
    from biped.core.robots import Robot

__all__ = ["add_arguments", "run", "run_demo_pipeline"]


def _pct(x: float | None) -> str:
    return "n/a" if x is None or not math.isfinite(x) else f"{100 * x:.1f}"


def _captions(what: str, command: np.ndarray, frames: int, dt: float) -> list[str]:
    """One caption per frame (``dt`` [s] apart): what plays, the time and the command it walks to."""
    cmd = np.asarray(command)[np.minimum(np.arange(frames), len(command) - 1)]  # the last one held past the end
    return [f"{what}  t {k * dt:4.1f} s  command vx {vx:+.2f} m/s  vy {vy:+.2f} m/s  wz {wz:+.2f} rad/s"
            for k, (vx, vy, wz) in enumerate(cmd)]


def _reference(route: Any, out: Path, log: Any, robot: Robot) -> tuple[dict[str, Any], list[Path]]:
    """Steps 1–3: the plan and walk of ``route`` saved and validated, and the walk replayed kinematically."""
    from biped.apps.analyze import write_analysis
    from biped.eval.analysis import analyze_trace
    from biped.eval.summary import summarize
    from biped.eval.trace import reference_trace
    from biped.viz.plots import plot_foot_heights, plot_top_view

    walk, plan = route.walk, route.plan
    plan.save(out / "plan.json")
    outputs = [out / "plan.json"]
    kin = analyze_trace(reference_trace(walk, "reference walk (kinematic replay)", robot=robot))
    kin_metrics = summarize([kin])
    kin_metrics["source"] = {"kind": "reference", "path": str(out / "plan.json")}
    kin_metrics["validation"] = walk.validation.as_dict()
    outputs += write_analysis(out / "reference", kin_metrics, [kin], route.grid,
                              title="Reference walk, kinematic replay")
    outputs.append(plot_top_view(walk, out / "reference" / "walk_top_view.png", route.grid,
                                 "Reference walk: footsteps, placo and full-body ZMP, CoM",
                                 sole_size=robot.dims.sole_size))
    outputs.append(plot_foot_heights(walk, out / "reference" / "walk_foot_heights.png",
                                     title="Reference walk: sole heights"))
    zmp = kin_metrics["zmp"]
    log(f"kinematic replay: centroidal ZMP inside {_pct(kin_metrics['zmp_inside_frac'])} %, margin p5 "
        f"{_pct(kin_metrics['zmp_margin_p5'])} cm; placo ZMP inside {_pct(zmp['planned']['inside_frac'])} %; "
        f"centroidal vs placo RMS {_pct(zmp['centroidal_vs_planned_rms'])} cm")
    return kin_metrics, outputs


def _pd_tracking(route: Any, out: Path, log: Any, robot: Robot) -> tuple[dict[str, Any], Any, Any, list[Path]]:
    """Step 4: the walk tracked open loop by the PD actuators, without and with its feed-forward torques."""
    from biped.apps.analyze import write_analysis
    from biped.eval.analysis import analyze_trace
    from biped.eval.replay import pd_replay, replay_summary
    from biped.eval.summary import summarize

    pd_trace, replay = pd_replay(route.walk, name="reference walk (open-loop PD tracking)", robot=robot)
    pd = analyze_trace(pd_trace)
    pd_metrics = summarize([pd])
    pd_metrics["pd_replay"] = replay_summary([replay])
    _, replay_ff = pd_replay(route.walk, feedforward=True, robot=robot)  # + the feed-forward torques, velocities
    pd_metrics["pd_ff_replay"] = replay_summary([replay_ff])
    outputs = write_analysis(out / "pd_tracking", pd_metrics, [pd], route.grid,
                             title="Reference walk, open-loop PD tracking in MuJoCo")
    state = f"fell ({replay.reason}) at {replay.survived_s:.2f} s" if replay.fell else "stayed up"
    state_ff = f"fell ({replay_ff.reason}) at {replay_ff.survived_s:.2f} s" if replay_ff.fell else "stayed up"
    log(f"open-loop PD replay ({replay.duration_s:.2f} s with the 1 s hold): {state}, with feed-forward "
        f"{state_ff}; CoP vs centroidal ZMP RMS "
        f"{_pct(pd_metrics['zmp']['centroidal_vs_contact_rms'])} cm, exact-acceleration ZMP vs CoP "
        f"{pd_metrics['zmp']['exact_vs_contact_rms']:.1e} m")
    return pd_metrics, replay, replay_ff, outputs


def _policy(policy: str | Path | None, steps: int, route: Any, out: Path,
            robot: Robot) -> tuple[dict[str, Any] | None, list[Any], str, list[Path]]:
    """Step 5: the policy on the ``footsteps`` scenario along the route; its metrics, analyses and one-line note."""
    from biped.apps.analyze import write_analysis
    from biped.eval.evaluate import evaluate_policy

    if policy is None:
        return None, [], "no policy requested (--no-policy)", []
    path = Path(policy)
    onnx = path / "policy.onnx" if path.is_dir() else path
    if not onnx.is_file():
        return None, [], f"no shipped policy at {onnx}: policy evaluation skipped", []
    metrics, analyses, _ = evaluate_policy(path, "footsteps", episodes=1, steps=steps, robot=robot)
    outputs = write_analysis(out / "policy", metrics, analyses, route.grid,
                             title="Shipped policy on the footsteps scenario")
    note = (f"policy {onnx}: {metrics['falls']} falls in {steps} steps, landing error "
            f"median {_pct(metrics['footstep_err_median'])} cm")
    return metrics, analyses, note, outputs


def _videos(route: Any, box: list[float], policy_analyses: list[Any], out: Path, log: Any,
            robot: Robot) -> tuple[list[str], list[Path]]:
    """The reference walk's MP4 and the policy's (its first 600 steps); none, with a note, without a renderer."""
    from biped.model.scene import load_scene
    from biped.viz.overlay import VideoOverlay
    from biped.viz.video import render_video

    walk, videos, outputs = route.walk, [], []
    model, sole = load_scene(robot=robot), robot.dims.sole_size
    try:
        qpos = robot.held.full(walk.qpos(), walk.qvel())[0]  # held joints at their stand
        overlay = VideoOverlay((tuple(box),), walk.footsteps, walk.footstep_sides, sole,
                               _captions("reference walk", walk.command, len(qpos), walk.dt))
        outputs.append(render_video(model, qpos, out / "demo.mp4", overlay=overlay))
        videos.append("demo.mp4")
        if policy_analyses:
            trace = policy_analyses[0].trace
            n = min(len(trace.qpos), 600)
            overlay = VideoOverlay((tuple(box),), trace.footsteps, trace.footstep_sides, sole,
                                   _captions("policy", trace.command, n, trace.dt))
            outputs.append(render_video(model, trace.physics_qpos()[:n], out / "policy.mp4", overlay=overlay))
            videos.append("policy.mp4")
    except RuntimeError as err:
        log(f"video skipped: {err}")
    return videos, outputs


def run_demo_pipeline(
    out_dir: str | Path = "runs/demo",
    policy: str | Path | None = DEFAULT_POLICY,
    video: bool = True,
    policy_steps: int = 600,
    log: Any = print,
    *,
    robot: Robot,
) -> dict[str, Any]:
    """Run the demo (see the module docstring) and return what ``metrics.json`` holds.

    Args:
        out_dir: Output folder.
        policy: Policy file or folder; skipped (with a note) if it does not exist; None skips it.
        video: Render the MP4s.
        policy_steps: Policy steps on the ``footsteps`` scenario (one 600-step round by default).
        log: Where progress lines go.
        robot: The robot (its route is sized for it; the policy must be for it).
    """
    from biped.eval.rollout import check_rollout_memory
    from biped.eval.scenarios import DEFAULT_BOX, default_route

    if policy is not None:
        check_rollout_memory(1, policy_steps)  # before the minute of planning, not after it
    t_start = time.perf_counter()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    timings: dict[str, float] = {}

    def timed(key: str, part: Any, *args: Any, **kwargs: Any) -> Any:
        t0 = time.perf_counter()
        result = part(*args, **kwargs)
        timings[key] = time.perf_counter() - t0
        return result

    route = timed("plan_and_generate_s", default_route, robot=robot)
    walk, plan = route.walk, route.plan
    failures = walk.validation.failures(length_scale=robot.dims.length_scale)
    log(f"robot {robot.name}: planned {plan.num_steps} footsteps to {tuple(round(g, 3) for g in plan.goal)} "
        f"({plan.planning_time_s:.2f} s); walk of {walk.duration:.2f} s: "
        f"{'valid' if not failures else 'INVALID: ' + '; '.join(failures)}")
    kin_metrics, outputs = timed("reference_analysis_s", _reference, route, out, log, robot)
    pd_metrics, replay, replay_ff, written = timed("pd_tracking_s", _pd_tracking, route, out, log, robot)
    outputs += written
    policy_metrics, policy_analyses, policy_note, written = timed("policy_s", _policy, policy, policy_steps, route,
                                                                  out, robot)
    if policy_metrics is None:
        del timings["policy_s"]  # nothing was evaluated
    outputs += written
    log(policy_note)
    box = [b * robot.dims.length_scale for b in DEFAULT_BOX]
    videos: list[str] = []
    if video:
        videos, written = timed("video_s", _videos, route, box, policy_analyses, out, log, robot)
        outputs += written
    wall = time.perf_counter() - t_start
    result = {
        "wall_time_s": wall,
        "timings_s": timings,
        "route": {"start": list(plan.start), "goal": list(plan.goal), "box": box,
                  "footsteps": plan.num_steps, "walk_duration_s": walk.duration},
        "validation": walk.validation.as_dict(),
        "validation_failures": failures,
        "pd_replay": replay.as_dict(),
        "pd_ff_replay": replay_ff.as_dict(),
        "reference": kin_metrics,
        "pd_tracking": pd_metrics,
        "policy": policy_metrics,
        "policy_note": policy_note,
        "videos": videos,
    }
    outputs.append(save_json(out / "metrics.json", result))
    outputs.append(_write_demo_report(out / "report.md", result))
    log(f"demo finished in {wall:.1f} s; outputs in {out}/:")
    for p in sorted({q.relative_to(out) for q in outputs if q.is_relative_to(out)}):
        log(f"  {p}")
    return result


def _pose(p: list[float]) -> str:
    return ", ".join(f"{v:.3g}" for v in p)


def _write_demo_report(path: Path, result: dict[str, Any]) -> Path:
    """The demo's top-level ``report.md``: what ran, the headline numbers, links to the sub-reports."""
    v = result["validation"]
    ref, pdm, pol = result["reference"], result["pd_tracking"], result["policy"]
    r = result["route"]
    rp = result["pd_replay"]
    fell = f"fell ({rp['reason']}) at {rp['survived_s']:.2f} s" if rp["fell"] else "stayed up"
    rf = result["pd_ff_replay"]
    fell_ff = f"fell ({rf['reason']}) at {rf['survived_s']:.2f} s" if rf["fell"] else "stayed up"
    lines = [
        "# biped demo",
        "",
        f"Wall time {result['wall_time_s']:.1f} s. Route: from ({_pose(r['start'])}) to ({_pose(r['goal'])}) "
        f"around the box x ∈ [{r['box'][0]:g}, {r['box'][1]:g}], y ∈ [{r['box'][2]:g}, {r['box'][3]:g}] m: "
        f"{r['footsteps']} footsteps, a {r['walk_duration_s']:.2f} s walk.",
        "",
        "## Reference walk",
        "",
        f"Validation: {'passed' if not result['validation_failures'] else '; '.join(result['validation_failures'])}"
        f" (landing error max {100 * v['landing_error_max']:.2f} cm, foot tilt max {v['foot_tilt_max']:.2f} rad, "
        f"velocity ratio max {v['velocity_ratio_max']:.2f}).",
        "",
        "| | kinematic replay | open-loop PD tracking |",
        "|---|---|---|",
        f"| ZMP used for the headline | {ref['zmp_source']} | {pdm['zmp_source']} |",
        f"| ZMP inside the support polygon [%] | {_pct(ref['zmp_inside_frac'])} | {_pct(pdm['zmp_inside_frac'])} |",
        f"| ZMP margin p5 / median [cm] | {_pct(ref['zmp_margin_p5'])} / {_pct(ref['zmp_margin_median'])} | "
        f"{_pct(pdm['zmp_margin_p5'])} / {_pct(pdm['zmp_margin_median'])} |",
        f"| placo ZMP inside [%] | {_pct(ref['zmp']['planned']['inside_frac'])} | |",
        f"| centroidal vs placo ZMP, RMS / p95 [cm] | {_pct(ref['zmp']['centroidal_vs_planned_rms'])} / "
        f"{_pct(ref['zmp']['centroidal_vs_planned_p95'])} | |",
        f"| centroidal (50 Hz differences) vs the walk's own full-body ZMP, RMS [cm] | "
        f"{_pct(ref['zmp']['centroidal_vs_stored_rms'])} | |",
        f"| centroidal vs contact ZMP (CoP), RMS [cm] | | {_pct(pdm['zmp']['centroidal_vs_contact_rms'])} |",
        f"| foot height RMS vs the gait function [cm] | {_pct(ref['foot_height_rms'])} | "
        f"{_pct(pdm['foot_height_rms'])} |",
        f"| landing error median vs planned footsteps [cm] | {_pct(ref['footstep_err_median'])} | "
        f"{_pct(pdm['footstep_err_median'])} |",
        f"| falls | | {pdm['falls']} ({fell}; with the feed-forward torques and velocities: {fell_ff}) |",
        "",
        "Details: [reference/report.md](reference/report.md) (kinematic replay, with `walk_top_view.png` and "
        "`walk_foot_heights.png` from `biped.viz.plots`), [pd_tracking/report.md](pd_tracking/report.md).",
        "",
        "## Policy",
        "",
        result["policy_note"],
    ]
    if pol:
        lines += [
            "",
            f"Falls {pol['falls']}; tracking |err| vx {pol['vx_abs_err']:.3f} m/s, vy {pol['vy_abs_err']:.3f} m/s, "
            f"ωz {pol['wz_abs_err']:.3f} rad/s; ZMP inside {_pct(pol['zmp_inside_frac'])} %; landing error median "
            f"{_pct(pol['footstep_err_median'])} cm. Details: [policy/report.md](policy/report.md).",
        ]
    if result["videos"]:
        lines += ["", "## Videos", ""] + [f"- [{name}]({name})" for name in result["videos"]]
    lines += ["", "## Timings [s]", "", "| step | s |", "|---|---|"]
    lines += [f"| {k.removesuffix('_s').replace('_', ' ')} | {t:.1f} |" for k, t in result["timings_s"].items()]
    write_atomic(path, "\n".join(lines) + "\n")
    return path


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``biped demo``."""
    parser.add_argument("--out", default="runs/demo", help="output folder (default runs/demo)")
    parser.add_argument("--policy", default=None,
                        help=f"policy to evaluate (default: the robot's shipped one if it exists; "
                             f"{DEFAULT_POLICY.parent.name} for the built-in robot)")
    add_robot_argument(parser, "the robot to run the pipeline on")
    parser.add_argument("--no-policy", action="store_true", help="skip the policy evaluation")
    parser.add_argument("--policy-steps", type=number_arg(int, AT_LEAST_ONE), default=600,
                        help="policy steps on the footsteps scenario")
    parser.add_argument("--no-video", action="store_true", help="skip the MP4s")
    parser.add_argument("--json", action="store_true", help="print metrics.json to stdout at the end")


def run(args: argparse.Namespace) -> int:
    """Run ``biped demo``; raises ``ValueError`` with a one-line message on bad arguments (exit 2)."""
    robot = robot_or_builtin(args.robot)
    if args.policy is not None:
        policy = Path(args.policy)
        onnx = policy / "policy.onnx" if policy.is_dir() else policy
        if not args.no_policy and not onnx.is_file():
            raise FileNotFoundError(f"--policy {args.policy}: no policy.onnx there (a typo? --no-policy skips it)")
    else:  # the robot's shipped policy; skipped with a note where there is none
        policy = SHIPPED_POLICIES.get(robot.name, Path(f"models/policies/{robot.name}"))
    result = run_demo_pipeline(args.out, None if args.no_policy else policy, not args.no_video,
                               args.policy_steps, log=(lambda *_: None) if args.json else print, robot=robot)
    if args.json:
        print(json_text(result))
    return 0
