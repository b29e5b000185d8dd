"""Does the ``zmp_margin`` reward read the ZMP the analysis measures? ``omni-v2`` walking, both at every step.

    python docs/data/zmp_reward/agreement.py   # writes docs/data/zmp_reward/agreement.json

The reward's margin comes from the last physics step's foot CoP sensors (``SensorReadout.zmp_margin``,
through the task's ``zmp_margin`` term with a 5 cm d*, so the term times 5 cm is the margin up to ±5 cm);
the analysis's from the contact forces of an ``mj_forward`` at the state after the step
(``biped.eval.contact_zmp.ContactZmp``, the CoP of ``biped analyze`` and ``biped stress``), on the same
soles' polygon. 16 robots on flat ground, a command from the robot's range held per robot, 600 steps.
"""

from pathlib import Path

import numpy as np

from biped.core.io import save_json
from biped.core.support import support_margins
from biped.eval.contact_zmp import ContactZmp
from biped.eval.policy import OnnxPolicy, resolve_policy
from biped.eval.rollout import evaluation_config
from biped.task.walking import OmniWalkTask

HERE = Path(__file__).parent
ROOT = HERE.parents[2]
D_STAR, ROBOTS, STEPS, SETTLE = 0.05, 16, 600, 100  # [m], robots, policy steps, steps left out at the start


def _analysis_margins(task: OmniWalkTask, cops: list[ContactZmp]) -> np.ndarray:
    """``(N,)`` the analysis's margin at the task's current states [m] (NaN in flight)."""
    n = task.num_envs
    sensors = task.sim.sensors_at(task.sim.qpos, task.sim.qvel)
    readout = task.readout
    T = readout.T_world_soles(sensors)
    controls = task.robot.held.controls(task.q_target)
    out = np.full(n, np.nan)
    for i, cop in enumerate(cops):
        p, load = cop(task.sim.qpos[i], task.sim.qvel[i], controls[i])
        contact = load > task.cfg.contact_force_threshold
        if contact.any() and np.all(np.isfinite(p)):
            out[i] = support_margins(p[None], T[i : i + 1], contact[None], readout.sole_size)[0]
    return out


def main() -> None:
    """Roll ``omni-v2`` out and write both margins' statistics."""
    onnx, task_cfg, robot = resolve_policy(ROOT / "models" / "policies" / "omni-v2")
    scales = {**task_cfg.get("reward_scales", {}), "zmp_margin": 1.0}
    kernels = {**task_cfg.get("kernels", {}), "zmp_margin": D_STAR}
    cfg = evaluation_config({**task_cfg, "robot": robot, "reward_scales": scales, "kernels": kernels},
                            ROBOTS, 1, 0, STEPS + 1)
    task, policy = OmniWalkTask(cfg), OnnxPolicy(onnx)
    cops = [ContactZmp(m, cfg.contact_force_threshold) for m in task.sim.models]
    obs = task.reset()
    reward_side, analysis_side, falls = [], [], 0
    for k in range(STEPS):
        obs, _, terminated, _, info = task.step(policy(obs))
        falls += int(terminated.sum())
        if k >= SETTLE:
            reward_side.append(D_STAR * info["reward_terms"]["zmp_margin"])
            analysis_side.append(np.clip(_analysis_margins(task, cops), -D_STAR, D_STAR))
    reward_m, analysis_m = np.concatenate(reward_side), np.concatenate(analysis_side)
    both = np.isfinite(analysis_m)  # the reward pays 0 in flight, where the analysis has no margin
    diff = reward_m[both] - analysis_m[both]
    result = {
        "policy": "omni-v2", "robots": ROBOTS, "steps": STEPS, "settle_steps": SETTLE, "falls": falls,
        "d_star_m": D_STAR, "samples": int(both.sum()),
        "reward_margin_median_cm": float(100 * np.median(reward_m[both])),
        "analysis_margin_median_cm": float(100 * np.median(analysis_m[both])),
        "reward_inside_frac": float(np.mean(reward_m[both] > 0.0)),
        "analysis_inside_frac": float(np.mean(analysis_m[both] > 0.0)),
        "difference_median_cm": float(100 * np.median(diff)),
        "difference_abs_p50_cm": float(100 * np.median(np.abs(diff))),
        "difference_abs_p90_cm": float(100 * np.percentile(np.abs(diff), 90)),
        "correlation": float(np.corrcoef(reward_m[both], analysis_m[both])[0, 1]),
    }
    save_json(HERE / "agreement.json", result)
    print(result)


if __name__ == "__main__":
    main()
