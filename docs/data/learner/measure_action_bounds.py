"""The action range a walking PPO policy uses: ``python docs/data/learner/measure_action_bounds.py``.

Raffin ("Getting SAC to work on a massively parallel simulator") bounds SAC's actions by the 2.5-97.5 %
percentiles of a trained PPO policy's actions. Here the action is a joint-target increment (Eq. 19) already
clipped to [−1, 1] for every learner, so the question is how much of that box a walking policy uses. Prints
``action_bounds.json``: omni-v2 (PPO) on its own task config, 64 robots × 1,200 steps from the stand with a
new uniform command every 150 steps, percentiles over all steps of the mean action μ(s) and of the sampled
action μ + σ ξ with its trained σ (``policy.pt``), per joint and overall.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from biped.eval.policy import OnnxPolicy, resolve_policy
from biped.eval.rollout import evaluation_config
from biped.task.walking import OmniWalkTask
from learning.checkpoint import load_networks

POLICY = Path("models/policies/omni-v2")
ENVS, STEPS, RESAMPLE = 64, 1200, 150


def main() -> None:
    """Roll omni-v2 out and write the percentiles."""
    path, task_cfg, _ = resolve_policy(POLICY)
    policy = OnnxPolicy(path)
    std = np.exp(load_networks(POLICY / "policy.pt")["algo"]["model"]["actor.log_std"].numpy())
    cfg = evaluation_config(task_cfg, ENVS, 1, 0, STEPS + 1, {"command_resample_steps": RESAMPLE})
    task = OmniWalkTask(cfg)
    obs = task.reset()
    rng = np.random.default_rng(0)
    means, samples, falls = [], [], 0
    for _ in range(STEPS):
        mu = policy(obs)
        means.append(mu)
        samples.append(np.clip(mu + std * rng.standard_normal(mu.shape), -1.0, 1.0))
        obs, _, terminated, _, _ = task.step(mu)
        falls += int(terminated.sum())
    mean, sampled = np.concatenate(means), np.concatenate(samples)
    report = {
        "policy": str(POLICY), "robots": ENVS, "steps": STEPS, "command_resample_steps": RESAMPLE, "falls": falls,
        "joints": list(task.spec.joint_names) if hasattr(task.spec, "joint_names") else None,
        "sigma": std.round(4).tolist(),
        "mean_action_p2.5": np.percentile(mean, 2.5, axis=0).round(4).tolist(),
        "mean_action_p97.5": np.percentile(mean, 97.5, axis=0).round(4).tolist(),
        "mean_action_abs_p95_all": float(np.percentile(np.abs(mean), 95)),
        "mean_action_abs_p99_all": float(np.percentile(np.abs(mean), 99)),
        "sampled_abs_p95_all": float(np.percentile(np.abs(sampled), 95)),
        "sampled_share_clipped": float(np.mean(np.abs(sampled) >= 1.0)),
    }
    out = Path(__file__).with_name("action_bounds.json")
    out.write_text(json.dumps(report, indent=1) + "\n")
    print(json.dumps(report, indent=1))


if __name__ == "__main__":
    main()
