"""``biped play``: run a policy (default: the shipped one) on one robot and render an MP4.

``--viewer`` drives it yourself instead, in MuJoCo's interactive viewer (``biped.apps.viewer``).
"""

from __future__ import annotations

import argparse

from biped.apps.args import add_robot_argument, number_arg, output_file_arg, policy_or_shipped
from biped.core.constants import DEFAULT_POLICY
from biped.core.validate import AT_LEAST_ONE, NON_NEGATIVE

#: Policy steps of the MP4 without ``--steps`` (10 s).
MP4_STEPS = 500


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``biped play``."""
    shipped = DEFAULT_POLICY.parent.name
    parser.add_argument("--policy", default=None,
                        help=f"policy.onnx, or a run / policy folder (default: the robot's shipped one; {shipped} for "
                             "the built-in robot)")
    add_robot_argument(parser, "the robot (the policy must be for it)")
    parser.add_argument("--video", type=output_file_arg(".mp4"), default="runs/play.mp4",
                        help="output MP4 (default runs/play.mp4)")
    parser.add_argument("--steps", type=number_arg(int, AT_LEAST_ONE), default=None,
                        help=f"policy steps (default {MP4_STEPS} = 10 s; with --viewer: until the window is closed, "
                             "--steps caps the session)")
    parser.add_argument("--command", type=number_arg(float), nargs=3, default=None, metavar=("VX", "VY", "WZ"),
                        help="fixed command (default: sampled; with --viewer: the initial command, default 0 0 0)")
    parser.add_argument("--seed", type=number_arg(int, NON_NEGATIVE), default=0)
    parser.add_argument("--viewer", action="store_true",
                        help="drive it yourself in MuJoCo's interactive viewer (needs a display; no MP4): arrow keys "
                             "vx / vy, Q / E turn, space stops")


def run(args: argparse.Namespace) -> int:
    """Roll the policy out on one robot, render the MP4 and print falls and tracking errors (or ``--viewer``)."""
    if args.viewer:
        from biped.apps.viewer import play_in_viewer

        return play_in_viewer(policy_or_shipped(args.policy, args.robot), args.command, args.seed, args.steps,
                              args.robot)
    from biped.eval.policy import OnnxPolicy, resolve_policy  # local: `biped play --help` loads no simulator
    from biped.eval.rollout import rollout_policy
    from biped.viz.video import render_video

    steps = MP4_STEPS if args.steps is None else args.steps
    path, task_cfg, _ = resolve_policy(policy_or_shipped(args.policy, args.robot), args.robot)
    policy = OnnxPolicy(path)
    task, qpos, records = rollout_policy(policy, task_cfg, steps, args.command, args.seed)
    video = render_video(task.model, qpos, args.video, every=1)
    err = records["tracking_abs_err"].mean(axis=0)
    print(f"{video}: {steps} steps, falls {int(records['fell'].sum())}, mean |err| vx {err[0]:.3f} m/s, "
          f"vy {err[1]:.3f} m/s, wz {err[2]:.3f} rad/s")
    task.close()
    return 0
