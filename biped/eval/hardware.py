r"""Sim-to-real hints: what a rollout asks of the actuators and the soles, flagged where hardware would object.

From the policy traces of an evaluation (samples that end a policy step, falls included):

* per joint, the 99th percentile of ``|τ|`` (the actuator torque averaged over the step's substeps;
  with the share of steps within 1 % of the limit) and of ``|q̇|`` against the Table 1 limits, of the
  mechanical power ``|τ q̇|`` [W], and of the target rate ``|Δq_target| / Δt`` [rad/s] (how fast the
  policy moves the PD set-point);
* the whole robot's positive mechanical power,

  .. math::

      P = \sum_j \max(τ_j \dot q_j, 0)  \quad [\mathrm{W}],

  mean and p99;
* the soles' vertical speed over the step that ends at each touch-down (the impact velocity) and
  the peak normal force on one sole over the robot's weight ``m g``;
* the ZMP's margin to the support polygon's edge (p5 and median, from :mod:`biped.eval.summary`).

Each is flagged against :class:`HintThresholds`; the thresholds are judgement, written in
docs/analysis.md, not physics.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from biped.core.constants import GRAVITY
from biped.core.robot import RobotSpec
from biped.eval.analysis import TraceAnalysis


@dataclass(frozen=True)
class HintThresholds:
    """Where a hint becomes a flag.

    Attributes:
        limit_share: p99 torque or velocity above this share of its Table 1 limit: the actuator saturates.
        target_rate_share: p99 target rate above this share of the joint's velocity limit: the policy
            moves its set-point faster than the motor can follow.
        zmp_margin: median ZMP margin below this [m]: the gait relies on the sole's edge.
        impact_velocity: p95 touch-down speed above this [m/s]: hard landings.
        contact_force_ratio: peak normal force on one sole above this many body weights.
    """

    limit_share: float = 0.9
    target_rate_share: float = 1.0
    zmp_margin: float = 0.01
    impact_velocity: float = 0.5
    contact_force_ratio: float = 3.0


def _p(x: np.ndarray, q: float) -> float:
    return float(np.percentile(x, q)) if len(x) else float("nan")


def _pooled(analyses: Sequence[TraceAnalysis], name: str) -> np.ndarray:
    """A per-sample trace field over all traces, at the samples that end a step."""
    return np.concatenate([getattr(a.trace, name)[a.valid] for a in analyses])


def _target_rates(analyses: Sequence[TraceAnalysis]) -> np.ndarray:
    """``(M, J)`` |Δq_target| / Δt over the steps within a segment [rad/s]."""
    rates = []
    for a in analyses:
        tr = a.trace
        same = (tr.segment[1:] == tr.segment[:-1]) & a.valid[1:]
        rates.append(np.abs(np.diff(tr.q_target, axis=0))[same] / tr.dt)
    return np.concatenate(rates)


def _impact_velocities(analyses: Sequence[TraceAnalysis]) -> np.ndarray:
    """Downward sole speed over the step that ends at each touch-down [m/s]."""
    speeds = []
    for a in analyses:
        k, side = a.td_index, a.td_side
        ok = (k > 0) & (a.trace.segment[np.maximum(k - 1, 0)] == a.trace.segment[k])
        # a difference over one step: the ground's height cancels on tiles (a height above the ground would
        # jump at a tile's edge); on a slope it keeps the sole's glide along it, tan θ times its horizontal speed
        z = a.p_world_feet[:, :, 2]
        speeds.append(np.maximum(z[k[ok] - 1, side[ok]] - z[k[ok], side[ok]], 0.0) / a.trace.dt)
    return np.concatenate(speeds) if speeds else np.zeros(0)


def hardware_hints(analyses: Sequence[TraceAnalysis], zmp_margin_p5: float, zmp_margin_median: float,
                   spec: RobotSpec | None = None, thresholds: HintThresholds | None = None) -> dict[str, Any]:
    """The sim-to-real hints of policy traces that recorded ``torque`` and ``q_target``; see the module.

    ``zmp_margin_p5`` / ``zmp_margin_median`` [m] are the evaluation's headline ZMP margins.
    Returns ``{"joints": {name: {...}}, "robot": {...}, "flags": [one line each], "thresholds": {...}}``.

    Raises:
        ValueError: A trace lacks torque or joint targets (a reference replay), one line.
    """
    if spec is None and not analyses:
        raise ValueError("hardware hints need at least one policy trace (or the robot's spec)")
    spec = spec or analyses[0].trace.robot.spec
    limits = thresholds or HintThresholds()
    missing = [a.trace.name for a in analyses if a.trace.torque is None or a.trace.q_target is None]
    if missing:
        raise ValueError(f"hardware hints need policy traces with torque and joint targets; {missing[0]} has none")
    torque = _pooled(analyses, "torque")
    qd = np.concatenate([a.trace.qvel[a.valid, 6:] for a in analyses])
    power = torque * qd
    rates = _target_rates(analyses)
    peak_torque, max_velocity = spec.array("peak_torque"), spec.array("max_velocity")
    flags: list[str] = []
    joints: dict[str, dict[str, float]] = {}
    for j, name in enumerate(spec.joint_names):
        row = {
            "torque_p99": _p(np.abs(torque[:, j]), 99), "torque_limit": float(peak_torque[j]),
            "velocity_p99": _p(np.abs(qd[:, j]), 99), "velocity_limit": float(max_velocity[j]),
            "power_p99": _p(np.abs(power[:, j]), 99), "target_rate_p99": _p(rates[:, j], 99),
        }
        row["torque_share"] = row["torque_p99"] / row["torque_limit"]
        row["saturated_frac"] = float(np.mean(np.abs(torque[:, j]) >= 0.99 * peak_torque[j])) if len(torque) else 0.0
        row["velocity_share"] = row["velocity_p99"] / row["velocity_limit"]
        joints[name] = row
        if row["torque_share"] > limits.limit_share:
            flags.append(f"{name}: p99 torque {row['torque_p99']:.0f} N·m is {row['torque_share']:.0%} of its "
                         f"{row['torque_limit']:.0f} N·m limit: the actuator saturates "
                         f"({row['saturated_frac']:.1%} of steps at the limit)")
        if row["velocity_share"] > limits.limit_share:
            flags.append(f"{name}: p99 speed {row['velocity_p99']:.1f} rad/s is {row['velocity_share']:.0%} of its "
                         f"{row['velocity_limit']:.1f} rad/s limit")
        if row["target_rate_p99"] > limits.target_rate_share * row["velocity_limit"]:
            flags.append(f"{name}: the target moves at {row['target_rate_p99']:.1f} rad/s (p99), faster than the "
                         f"joint's {row['velocity_limit']:.1f} rad/s limit")
    total_power = np.maximum(power, 0.0).sum(axis=1)
    impacts = _impact_velocities(analyses)
    weight = spec.total_mass * GRAVITY
    forces = [a.trace.foot_force[a.valid] for a in analyses if a.trace.foot_force is not None]
    peak_force = float(np.max(np.concatenate(forces))) / weight if forces else float("nan")
    robot = {
        "power_mean_W": float(total_power.mean()) if len(total_power) else float("nan"),
        "power_p99_W": _p(total_power, 99),
        "impact_velocity_median": _p(impacts, 50), "impact_velocity_p95": _p(impacts, 95),
        "touchdowns": int(len(impacts)),
        "peak_contact_force_over_weight": peak_force,
        "zmp_margin_p5": float(zmp_margin_p5), "zmp_margin_median": float(zmp_margin_median),
        "samples": int(len(torque)),
    }
    if robot["zmp_margin_median"] < limits.zmp_margin:
        flags.append(f"median ZMP margin {100 * robot['zmp_margin_median']:.1f} cm is under "
                     f"{100 * limits.zmp_margin:.0f} cm: the gait relies on the sole's edge")
    if robot["impact_velocity_p95"] > limits.impact_velocity:
        flags.append(f"touch-downs at {robot['impact_velocity_p95']:.2f} m/s (p95), over "
                     f"{limits.impact_velocity:.2f} m/s: hard landings")
    if peak_force > limits.contact_force_ratio:
        flags.append(f"peak sole force {peak_force:.1f} body weights, over {limits.contact_force_ratio:.1f}")
    return {"joints": joints, "robot": robot, "flags": flags, "thresholds": asdict(limits)}


def second_engine_flags(reference: Sequence[dict[str, Any]], second: Sequence[dict[str, Any]],
                        engine: str) -> list[str]:
    """One flag per stress condition the policy walks in MuJoCo and falls in the second engine under.

    ``reference``, ``second``: the ``conditions`` rows of two stress results (``biped.eval.stress``), MuJoCo's and
    ``engine``'s, paired by name: a row with no fall in the first and one in the second is a flag, in the
    second's order. A policy that fits MuJoCo's contacts rather than walking is what it points at.
    """
    walks = {r["name"] for r in reference if r.get("episodes_with_fall") == 0}
    return [f"walks in MuJoCo, falls in {engine} under {r['name']} ({r['episodes_with_fall']} episodes with a fall): "
            "the gait leans on MuJoCo's contact model" for r in second
            if r["name"] in walks and (r.get("episodes_with_fall") or 0) > 0]
