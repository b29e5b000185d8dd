"""Why omni-v2's response time reads shorter than omni-v1's: ``python docs/data/ground-truth/measure_response_time.py``.

Prints ``response_time.json``: for both policies, 20 continuous nominal episodes × 1,800 steps of the stress
test's command schedule, the median over command windows of the time until all three velocity errors are
within 0.1 (m/s, m/s, rad/s), read three ways: first reached (``biped.eval.tracking``'s definition), held for
0.1 s (5 samples), and reached by the velocity averaged over one gait period (0.6 s, its end).
"""

from __future__ import annotations

import json

import numpy as np

from biped.core.robots import BUILTIN_ROBOT, get_robot
from biped.eval.analysis import trace_velocities
from biped.eval.evaluate import evaluate_policy
from biped.eval.scenarios import get_scenario
from biped.eval.tracking import RESPONSE_TOLERANCE, command_windows

POLICIES = ("models/policies/omni-v1", "models/policies/omni-v2")
HOLD = 5  # samples
PERIOD = 30  # samples, the gait period


def _first(ok: np.ndarray, length: int) -> int:
    hit = np.flatnonzero(ok)
    return int(hit[0]) + 1 if len(hit) else length


def measure(policy: str) -> dict[str, float]:
    """The three medians [s] of one policy, and the toolkit's own."""
    scenario = get_scenario("omni", 0, round_steps=1800, robot=get_robot(BUILTIN_ROBOT))
    metrics, analyses, _ = evaluate_policy(policy, scenario, 20, 1800, 0)
    tolerance = np.asarray(RESPONSE_TOLERANCE)
    first, held, averaged = [], [], []
    for a in analyses:
        tr = a.trace
        velocity = trace_velocities(tr.qpos, tr.qvel)
        for w in command_windows(tr.command, a.valid):
            err = np.abs(velocity[w] - tr.command[w.start])
            n = len(err)
            ok = np.all(err <= tolerance, axis=1)
            first.append(_first(ok, n) * tr.dt)
            run = np.convolve(ok.astype(int), np.ones(HOLD, dtype=int), "valid") == HOLD
            held.append(_first(run, n) * tr.dt)
            if n > PERIOD:
                kernel = np.ones(PERIOD) / PERIOD
                mean_v = np.stack([np.convolve(velocity[w][:, i], kernel, "valid") for i in range(3)], axis=1)
                reached = np.all(np.abs(mean_v - tr.command[w.start]) <= tolerance, axis=1)
                averaged.append((_first(reached, n - PERIOD + 1) + PERIOD - 1) * tr.dt)
    return {"toolkit_response_time_median_s": metrics["tracking"]["response_time_median_s"],
            "first_reached_s": float(np.median(first)), "held_0.1s_s": float(np.median(held)),
            "gait_period_mean_s": float(np.median(averaged)), "windows": len(first)}


if __name__ == "__main__":
    print(json.dumps({p: measure(p) for p in POLICIES}, indent=1))
