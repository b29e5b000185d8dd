"""``biped model``: the robot's facts, a stand in MuJoCo, and the passive-damping table (the model check)."""

from __future__ import annotations

import argparse
import dataclasses
import math
from dataclasses import asdict

from biped.apps.args import number_arg, robot_arg, robot_or_builtin
from biped.core.io import json_text
from biped.core.validate import Bound
from biped.model.mou_biped import LEG_JOINT_KINDS, PAPER_KD, PAPER_KP, design_spec


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``biped model``."""
    parser.add_argument("--seconds", type=number_arg(float, Bound(0.0, 3600.0, low_open=True)), default=10.0,
                        help="stand duration [s] (default 10)")
    parser.add_argument("--paper-gains", action="store_true", help="also stand with the paper's kp 80 / kd 5")
    parser.add_argument("--robot", type=robot_arg, default=None, metavar="NAME|PATH",
                        help="check a robot from its config (robot.toml) and URDF: the model checks, the MuJoCo scene "
                             "built from the URDF against Pinocchio, and a stand under its PD gains (docs/robots.md)")
    parser.add_argument("--capture", action="store_true",
                        help="instead: the largest push the robot could recover from with its gait's clock, per "
                             "direction and phase (the LIPM's capturability bound, biped.eval.capturability)")
    parser.add_argument("--step-time", type=number_arg(float, Bound(0.05, 2.0)), default=None, metavar="S",
                        help="with --capture: a touchdown every S seconds instead of the gait's half period (its "
                             "double-support share kept): what a faster clock would recover from")
    parser.add_argument("--json", action="store_true", help="print one JSON object instead of text")


def run_robot(args: argparse.Namespace) -> int:
    """``biped model --robot``: a robot from its config and URDF, checked and stood (errors: one line, exit 2)."""
    # local, as in run: `biped model --help` loads neither MuJoCo nor Pinocchio
    from biped.core.robots import get_robot
    from biped.model.from_urdf import build_scene, check_scene, stand_scale
    from biped.model.from_urdf import stand_test as stand_from_urdf
    from biped.model.stand_gains import SUGGESTED_MARGIN, stand_stiffness

    robot = get_robot(robot_or_builtin(args.robot))
    cfg, facts, spec, dims = robot.config, robot.facts, robot.spec, robot.dims
    model = build_scene(robot)
    check = check_scene(robot, model)
    stand = stand_from_urdf(robot, model, args.seconds)
    stiffness = stand_stiffness(robot)
    scale = stand_scale(robot, model)
    if args.json:
        print(json_text({"robot": cfg.name, "config": str(cfg.path), "hash": robot.content_hash, "dims": asdict(dims),
                          "total_mass": facts.total_mass, "joints": list(cfg.joint_names), "roles": list(cfg.roles),
                          "other_joints": list(facts.other_joints), "scene_check": asdict(check), "stand": stand,
                          "stand_stiffness": [asdict(r) for r in stiffness], "stand_scale": scale}))
        return 0
    print(f"robot {cfg.name} ({cfg.path}): {facts.total_mass:.3f} kg, {spec.num_joints} leg joints "
          f"({', '.join(cfg.roles)}), other joints {', '.join(facts.other_joints) or 'none'} ({cfg.other_joints})")
    print(f"standing: trunk at {dims.stand_trunk_height:.3f} m, CoM at {dims.stand_com_height:.3f} m, sole "
          f"{dims.sole_forward:+.3f} m ahead and {dims.hip_lateral:.3f} m aside; leg {dims.leg_length:.3f} m "
          f"(length scale {dims.length_scale:.3f}, speed scale {dims.speed_scale:.3f})")
    names = dict(zip(spec.joint_names, cfg.joint_names, strict=True))
    w = max(20, 2 + max(len(n) for n in names.values()))
    print(f"{'joint':<{w}}{'role':<13}{'range [rad]':>18}{'torque [Nm]':>13}{'vel [rad/s]':>13}{'kp':>7}{'kd':>6}")
    for j in spec.joints:
        print(f"{names[j.name]:<{w}}{j.kind:<13}{j.lower:>+8.3f} .. {j.upper:<+7.3f}{j.peak_torque:>13.1f}"
              f"{j.max_velocity:>13.2f}{j.kp:>7.0f}{j.kd:>6.1f}")
    print(f"MuJoCo scene from the URDF vs Pinocchio over {check.poses} poses: mass {check.mass_error:.1e} kg, CoM "
          f"{check.com_error:.1e} m, soles {check.sole_error:.1e} m")
    print(f"stand {stand['seconds']:.0f} s under PD: stood; drop {100 * stand['drop_m']:.2f} cm, tilt "
          f"{math.degrees(stand['tilt_rad']):.2f} deg, drift {100 * stand['drift_m']:.2f} cm")
    print("stand margin (2 kp over m g h of the mass above each tilting joint; below 1 it falls):")
    for r in stiffness:
        note = "" if r.margin >= SUGGESTED_MARGIN else f"  thin: try kp {r.suggested_kp:.3g}"
        print(f"  {r.role:<12} kp {r.kp:>7.3g}  needs > {r.needed_kp:7.3g}  margin {r.margin:5.2f}{note}")
    print(f"measured together (MuJoCo, 3 s): it stands from every kp times {scale:.2f}, a margin of {1 / scale:.2f}"
          + ("" if 1 / scale >= SUGGESTED_MARGIN else f"  thin: try every kp times {SUGGESTED_MARGIN * scale:.2f}"))
    return 0


def run_capture(args: argparse.Namespace) -> int:
    """``biped model --capture``: the capturability bound of the robot's stress pushes (docs/analysis.md)."""
    from biped.core.robots import get_robot
    from biped.eval.capturability import CASES, capture_model, push_table, uncapturable_share
    from biped.eval.stress import PUSH_DURATION_S, PUSH_FORCES_N, PUSH_INTERVAL_STEPS, STRESS_STEPS
    from biped.task.config import push_force_scale
    from biped.task.pushes import pushes_per_episode

    robot = get_robot(robot_or_builtin(args.robot))
    model = capture_model(robot, robot.gait)
    if args.step_time is not None:
        model = dataclasses.replace(model, step_time=args.step_time,
                                    double_support=model.double_support * args.step_time / model.step_time)
    table = push_table(model, PUSH_DURATION_S)
    forces = [f * push_force_scale(robot) for f in PUSH_FORCES_N]
    share = {case: {f"{f:.4g}": sum(f <= top for top in table[case]) / len(table[case]) for f in forces}
             for case in CASES}
    pushes = pushes_per_episode(STRESS_STEPS, PUSH_INTERVAL_STEPS)
    lost = {f"{f:.4g}": uncapturable_share(model, f, PUSH_DURATION_S) for f in forces}
    episodes = {f: 1.0 - (1.0 - p) ** pushes for f, p in lost.items()}
    if args.json:
        print(json_text({"robot": robot.name, "hash": robot.content_hash, "model": asdict(model),
                         "omega": model.omega, "push_duration_s": PUSH_DURATION_S, "largest_push_n": table,
                         "stress_forces_n": forces, "share_of_phases_captured": share,
                         "uncapturable_share": lost, "pushes_per_episode": pushes,
                         "episodes_with_uncapturable_push": episodes}))
        return 0
    w_min, w_stand, w_max = model.width
    print(f"robot {robot.name}: {model.mass:.2f} kg, CoM {model.com_height:.3f} m (omega {model.omega:.2f} 1/s), a "
          f"touchdown every {model.step_time:.2f} s ({model.double_support:.2f} s double support); sole "
          f"{2 * model.sole_half[0]:.3f} x {2 * model.sole_half[1]:.3f} m; step reach {model.step_reach:.3f} m; "
          f"width {w_min:.3f} .. {w_max:.3f} m (standing {w_stand:.3f}); trunk flywheel {100 * model.flywheel[0]:.1f}"
          f" / {100 * model.flywheel[1]:.1f} cm (front / sideways)")
    print(f"largest push of {PUSH_DURATION_S} s the bound recovers from [N], by the time since the last touchdown:")
    print(f"{'phase [s]':<14}" + "".join(f"{p:>7.2f}" for p in table["phase_s"]))
    for case in CASES:
        print(f"{case:<14}" + "".join(f"{f:>7.0f}" for f in table[case]))
    for f in forces:
        key = f"{f:.4g}"
        print(f"{key} N: captured at " + ", ".join(f"{100 * share[c][key]:.0f} % of the phases {c}" for c in CASES)
              + f"; in a random direction at a random phase {100 * lost[key]:.1f} % of the pushes are not, so "
                f"{100 * episodes[key]:.0f} % of the stress episodes ({pushes} pushes) hold at least one")
    return 0


def run(args: argparse.Namespace) -> int:
    """Print the robot's facts and stand it; exit 1 if it fell."""
    from biped.model.checks import damping_table, robot_facts, stand_test

    if getattr(args, "capture", False):
        return run_capture(args)
    if getattr(args, "step_time", None) is not None:
        raise ValueError("--step-time is an option of --capture")
    if getattr(args, "robot", None) is not None:
        return run_robot(args)
    spec = design_spec()
    facts = robot_facts()
    stand = stand_test(spec, args.seconds)
    paper = None
    if args.paper_gains:
        paper_spec = design_spec({k: PAPER_KP for k in LEG_JOINT_KINDS}, {k: PAPER_KD for k in LEG_JOINT_KINDS})
        paper = stand_test(paper_spec, args.seconds)
    if args.json:
        out = {
            "facts": {**asdict(facts), "p_world_com_stand": facts.p_world_com_stand.tolist()},
            "stand": asdict(stand),
            "stand_paper_gains": asdict(paper) if paper else None,
            "damping": damping_table(),
        }
        print(json_text(out))
        return 0 if stand.stood else 1
    print(f"robot: {facts.total_mass:.3f} kg, {facts.standing_height:.3f} m tall (straight legs), "
          f"{facts.actuated_dof} actuated leg joints (+10 locked upper-body joints)")
    print(f"stand pose: trunk at {facts.stand_trunk_height:.4f} m, CoM at "
          f"({facts.p_world_com_stand[0]:+.4f}, {facts.p_world_com_stand[1]:+.4f}, {facts.p_world_com_stand[2]:.4f}) m")
    print(f"{'joint':<20}{'range [rad]':>18}{'torque [Nm]':>13}{'vel [rad/s]':>13}{'kp':>7}{'kd':>6}")
    for j in spec.joints:
        print(f"{j.name:<20}{j.lower:>+8.3f} .. {j.upper:<+7.3f}{j.peak_torque:>13.1f}{j.max_velocity:>13.2f}"
              f"{j.kp:>7.0f}{j.kd:>6.0f}")
    for label, result in (("default gains", stand), ("paper gains kp 80 / kd 5", paper)):
        if result is None:
            continue
        if result.stood:
            print(f"stand {result.seconds:.0f} s ({label}): stood; drift {100 * result.drift_xy:.2f} cm horizontal, "
                  f"{100 * result.drift_z:+.2f} cm vertical, {100 * result.late_drift:.3f} cm in the last half, "
                  f"tilt {math.degrees(result.tilt):.2f} deg")
        else:
            print(f"stand {result.seconds:.0f} s ({label}): FELL at {result.fell_at:.2f} s")
    return 0 if stand.stood else 1
