"""Evaluations end to end, writing nothing: a policy on a scenario, and the walks of a reference dataset."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np

from biped.core.memory import release_freed_memory
from biped.core.progress import progress_iter
from biped.core.robots import UNNAMED_ROBOT, Robot
from biped.eval.analysis import TraceAnalysis, analyze_trace
from biped.eval.hardware import hardware_hints
from biped.eval.policy import OnnxPolicy, resolve_policy
from biped.eval.reference_overlay import reference_overlay
from biped.eval.replay import pd_replay, replay_summary
from biped.eval.rollout import rollout_scenario
from biped.eval.scenarios import Scenario, get_scenario, training_scenario
from biped.eval.start_coverage import start_coverage
from biped.eval.summary import summarize
from biped.eval.trace import reference_trace
from biped.eval.tracking import tracking_summary
from biped.task.config import config_from_dict, default_config
from reference.audit import audit_summary, audit_walk
from reference.dataset import load_dataset


def evaluate_policy(
    policy_path: str | Path,
    scenario: str | Scenario = "straight",
    episodes: int = 3,
    steps: int = 1800,
    seed: int = 0,
    task_overrides: dict[str, Any] | None = None,
    conditions: dict[str, Any] | None = None,
    robot: Robot | None = None,
) -> tuple[dict[str, Any], list[TraceAnalysis], Scenario]:
    """Roll a policy out on a scenario and analyse it: ``(metrics, analyses, scenario)``; writes nothing.

    ``task_overrides`` go on top of the policy's training task config (e.g. ``{"physics_dt": 0.002}``
    to evaluate a policy trained at 250 Hz physics at the paper's 500 Hz); ``conditions`` are task keys applied
    after the training run's own randomization and terrain are dropped (a stress condition). The robot is
    the policy's (``robot``, if given, must be it); a named scenario is sized for it, and ``training`` is
    read from the policy's task config (its command box and ``command_resample_steps``).

    Raises:
        FileNotFoundError: No policy file (one line).
        ValueError: Not an ONNX policy, or its sizes do not fit the task (one line).
    """
    t0 = time.perf_counter()
    onnx_path, task_cfg, robot = resolve_policy(policy_path, robot)
    policy = OnnxPolicy(onnx_path)
    task = {**(task_cfg or {}), **(task_overrides or {}), "robot": robot}
    if scenario == "training":  # the policy's own training commands, from its task config
        trained = config_from_dict(task)
        sc = training_scenario(trained.command_low, trained.command_high, trained.command_resample_steps, seed)
    else:
        sc = get_scenario(scenario, seed, robot=robot) if isinstance(scenario, str) else scenario
    traces = rollout_scenario(policy, sc, episodes, steps, task, seed, conditions=conditions)
    release_freed_memory()  # the rollout's world, before the next evaluation of this process builds its own
    analyses = [analyze_trace(tr) for tr in traces]
    metrics = summarize(analyses, episodes)
    if sc.random_every or sc.has_switches:
        metrics["tracking"] = tracking_summary(analyses, sc.command_range)
    metrics["hardware"] = hardware_hints(analyses, metrics["zmp_margin_p5"], metrics["zmp_margin_median"])
    if sc.route is not None:  # the route's reference walk: the policy's COM and ZMP against its
        route_trace = reference_trace(sc.route.walk, robot=robot)
        metrics["reference_overlay"] = reference_overlay(analyses[0], analyze_trace(route_trace))
    metrics["source"] = {"kind": "policy", "path": str(onnx_path), "obs_dim": int(policy.obs_dim),
                         "robot": task_cfg.get("robot", UNNAMED_ROBOT)}
    metrics["scenario"] = sc.as_dict()
    metrics["seed"] = seed
    metrics["task_overrides"] = dict(task_overrides or {})
    metrics["conditions"] = dict(conditions or {})
    metrics["wall_time_s"] = time.perf_counter() - t0
    return metrics, analyses, sc


def evaluate_reference(
    dataset_path: str | Path, episodes: int = 3, init_probabilities: np.ndarray | None = None,
    robot: Robot | None = None,
) -> tuple[dict[str, Any], list[TraceAnalysis]]:
    """Analyse the first ``episodes`` walks of a reference dataset: kinematic replay, with PD replay falls.

    ZMP, COM, feet and landings come from the kinematic replay (centroidal ZMP beside the placo ZMP);
    ``falls`` counts the walks whose open-loop PD replay (``biped.eval.replay.pd_replay``) fell;
    ``pd_ff_replay`` is the same replay with the reference's feed-forward torques and velocities.
    ``feasibility`` holds the dataset's dynamic checks (contact forces, torques), the independent audit of
    the analysed walks (``reference.audit``) and the start coverage (``biped.eval.start_coverage``, with the
    initial-state agent's probabilities when given). Writes nothing.

    Raises:
        reference.dataset.DatasetError: Missing or invalid dataset (a ``ValueError``, one line).
    """
    t0 = time.perf_counter()
    path = Path(dataset_path)
    if not path.exists():
        raise FileNotFoundError(f"{path}: no such reference dataset folder")
    dataset = load_dataset(path, robot=robot)  # ``robot`` (if given) must be the dataset's
    robot = dataset.robot
    count = min(max(1, episodes), dataset.n_trajectories)
    analyses, replays, ff_replays, audits = [], [], [], []
    kin, spec = robot.kinematics(), robot.spec
    for i in progress_iter(range(count), "reference walks", "walk"):
        analyses.append(analyze_trace(reference_trace((dataset, i))))
        replays.append(pd_replay((dataset, i))[1])
        ff_replays.append(pd_replay((dataset, i), feedforward=True)[1])
        audits.append(audit_walk(kin, dataset.trajectory(i), dataset.dt, spec.sole_size, spec.array("max_velocity")))
    metrics = summarize(analyses, count)
    metrics["falls"] = int(sum(r.fell for r in replays))
    metrics["falls_source"] = "open-loop PD-tracked replay"
    metrics["pd_replay"] = replay_summary(replays)
    metrics["pd_ff_replay"] = replay_summary(ff_replays)
    stats = dataset.meta.get("validation") or {}
    metrics["feasibility"] = {
        "dataset": {k: stats.get(k) for k in FEASIBILITY_KEYS if k in stats},
        "audit": {"walks": count, **audit_summary(audits)},
        "coverage": start_coverage(dataset, default_config(robot), probabilities=init_probabilities),
    }
    metrics["source"] = {"kind": "reference", "path": str(path), "n_trajectories": dataset.n_trajectories,
                         "robot": robot.name}
    metrics["scenario"] = None
    metrics["wall_time_s"] = time.perf_counter() - t0
    return metrics, analyses


#: Dataset-wide dynamic checks copied into ``metrics["feasibility"]["dataset"]`` (``reference.generate``).
FEASIBILITY_KEYS = (
    "trajectories", "samples", "zmp_inside", "contact_feasible", "contact_feasible_min", "friction_use_max",
    "cop_margin_min", "torque_within", "torque_ratio_max", "feasible_samples", "velocity_ratio_max",
)
