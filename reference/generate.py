"""Generating a reference dataset: plan footsteps to sampled goals, generate and validate the walks, save them.

:func:`generate_dataset` writes a dataset folder (``reference.dataset`` reads it); :func:`load_or_generate`
loads one, generating it first where it is missing or stale.
"""

from __future__ import annotations

import os
import platform
import time
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np

from biped.core.cores import usable_cores
from biped.core.io import jsonable, one_line
from biped.core.memory import check_memory
from biped.core.processes import die_with_parent
from biped.core.progress import progress_bar
from biped.core.robots import Robot, file_hashes, get_robot
from reference.dataset import (
    DATASET_FORMAT,
    DATASET_VERSION,
    JSON_NAME,
    DatasetError,
    ReferenceDataset,
    default_dataset_dir,
    load_dataset,
    save_dataset,
)
from reference.walk import WalkConfig, WalkGenerationError, WalkGenerator, WalkTrajectory, walk_config

#: memory one generated walk holds until the dataset is saved [bytes]: the 800-goal dataset's 38.6 MB on
#: disk is about 48 kB a walk; the trajectory objects in memory hold about twice that
BYTES_PER_WALK = 100_000


def _package_versions() -> dict[str, str]:
    versions = {"python": platform.python_version()}
    for name in ("numpy", "scipy", "placo", "pinocchio", "mujoco"):
        try:
            module = __import__(name)
            versions[name] = str(getattr(module, "__version__", "unknown"))
        except ImportError:  # pragma: no cover - all are dependencies
            versions[name] = "missing"
    try:
        from importlib.metadata import version

        versions["placo"] = version("placo")
        versions["pin"] = version("pin")
    except Exception:  # noqa: BLE001 - metadata lookup is best effort
        pass
    return versions


def _cpu_seconds() -> float:
    """CPU time of this process and its finished worker processes [s]."""
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


def _summary(trajs: list[WalkTrajectory]) -> dict[str, float]:
    """Aggregate validation statistics (sample-weighted shares, worst-case errors)."""
    if not trajs:
        return {}
    n = np.array([w.validation.samples for w in trajs], dtype=np.float64)

    def weighted(name: str) -> float:
        return float(np.sum(n * np.array([getattr(w.validation, name) for w in trajs])) / n.sum())

    def worst(name: str, fn: object = max) -> float:
        return float(fn(getattr(w.validation, name) for w in trajs))  # type: ignore[operator]

    return {
        "trajectories": len(trajs),
        "samples": int(n.sum()),
        "duration_s": float(sum(w.duration for w in trajs)),
        "zmp_planned_inside": weighted("zmp_planned_inside"),
        "zmp_lipm_inside_before": weighted("zmp_lipm_inside_before"),
        "zmp_lipm_inside": weighted("zmp_lipm_inside"),
        "zmp_inside_before": weighted("zmp_inside_before"),
        "zmp_inside": weighted("zmp_inside"),
        "zmp_inside_min": worst("zmp_inside", min),
        "trajectories_zmp_inside_95": float(np.mean([w.validation.zmp_inside >= 0.95 for w in trajs])),
        # medians: a few walks whose IK saturates have ZMP spikes of metres that swamp any mean
        "zmp_error_rms_median_before": float(np.median([w.validation.zmp_error_rms_before for w in trajs])),
        "zmp_error_rms_median": float(np.median([w.validation.zmp_error_rms for w in trajs])),
        "landing_error_max": worst("landing_error_max"),
        "landing_yaw_error_max": worst("landing_yaw_error_max"),
        "foot_position_residual_max": worst("foot_position_residual_max"),
        "foot_tilt_max": worst("foot_tilt_max"),
        "com_residual_max": worst("com_residual_max"),
        "joint_limit_violation_max": worst("joint_limit_violation_max"),
        "velocity_ratio_max": worst("velocity_ratio_max"),
        "contact_feasible": weighted("contact_feasible"),
        "contact_feasible_min": worst("contact_feasible", min),
        "friction_use_max": worst("friction_use_max"),
        "cop_margin_min": worst("cop_margin_min", min),
        "torque_within": weighted("torque_within"),
        "torque_ratio_max": worst("torque_ratio_max"),
        "feasible_samples": float(np.mean(np.concatenate([w.feasible for w in trajs]))),
    }


#: Planner bounds of the repair pass: a walk the default plan makes infeasible is re-planned with turns of at
#: most this much per step [rad] (the infeasible steps are long, wide and turned inward at once; docs/reference.md).
REPAIR_TURN = 0.15


def _repair_planner(pcfg: Any) -> Any:  # noqa: ANN401 - a PlannerConfig (reference.footsteps imports late)
    """The planner config of the repair pass: ``pcfg`` with the turn per step bounded by :data:`REPAIR_TURN`."""
    import dataclasses

    lo = max(pcfg.dtheta_min, -REPAIR_TURN)
    hi = min(pcfg.dtheta_max, REPAIR_TURN)
    return dataclasses.replace(pcfg, dtheta_min=lo, dtheta_max=hi)  # type: ignore[type-var]


_WORKER: dict[str, object] = {}


def _init_pool_worker(parent: int, *args: Any) -> None:  # noqa: ANN401 - _init_worker's arguments
    """A pool worker's start: it dies with its parent ``parent`` (a killed ``biped reference`` leaves none)."""
    die_with_parent(parent=parent)
    _init_worker(*args)


def _init_worker(config: WalkConfig, pcfg: object, start: tuple[float, float, float], min_zmp_inside: float) -> None:
    _WORKER.update(
        generator=WalkGenerator(config), pcfg=pcfg, repair=_repair_planner(pcfg), start=start,
        min_inside=min_zmp_inside, length_scale=config.robot.dims.length_scale,
    )


def _one_goal(goal: np.ndarray) -> tuple[WalkTrajectory | None, str | None, bool]:
    """Plan and generate one goal in a worker: ``(walk, rejection reason, repaired)``.

    A walk that fails its checks is re-planned once with the repair planner (:data:`REPAIR_TURN`).
    """
    from reference import footsteps

    generator: WalkGenerator = _WORKER["generator"]  # type: ignore[assignment]
    start, min_inside = _WORKER["start"], float(_WORKER["min_inside"])  # type: ignore[arg-type]
    reason = None
    for attempt, pcfg in enumerate((_WORKER["pcfg"], _WORKER["repair"])):
        try:
            walk = generator.generate(footsteps.plan(start, goal, None, pcfg))
        except (footsteps.PlanningError, WalkGenerationError) as exc:
            reason = f"{type(exc).__name__}: {one_line(exc)}"
            continue
        fails = walk.validation.failures(length_scale=float(_WORKER["length_scale"]),  # type: ignore[arg-type]
                                         min_zmp_inside=min_inside)
        if not fails:
            return walk, None, attempt > 0
        reason = "; ".join(fails)
    return None, reason, False


def _walk_to_goals(goals: np.ndarray, initargs: tuple[object, ...], workers: int,
                   progress: bool) -> tuple[list[WalkTrajectory], list[dict[str, object]], list[int]]:
    """Each goal planned, walked and validated, in ``workers`` spawned processes or this one, in goal order.

    Returns the kept walks, the rejected goals (index, goal, reason) and the indices of the repaired ones.
    """
    trajs: list[WalkTrajectory] = []
    rejected: list[dict[str, object]] = []
    repaired: list[int] = []
    bar = progress_bar(len(goals), "reference walks", "goal") if progress else None
    if workers == 1:
        _init_worker(*initargs)
        results: object = map(_one_goal, goals)
        pool = None
    else:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        # spawned, not forked: the caller (a training run) may hold threads (torch, MuJoCo) a fork would copy
        context = multiprocessing.get_context("spawn")
        pool = ProcessPoolExecutor(workers, mp_context=context, initializer=_init_pool_worker,
                                   initargs=(os.getpid(), *initargs))
        results = pool.map(_one_goal, goals, chunksize=max(1, len(goals) // (8 * workers)))
    try:
        for i, (walk, reason, was_repaired) in enumerate(results):  # type: ignore[arg-type]
            if walk is not None:
                trajs.append(walk)
                if was_repaired:
                    repaired.append(i)
            else:
                rejected.append({"index": i, "goal": [float(g) for g in goals[i]], "reason": reason})
            if bar is not None:
                bar.update(1)
                bar.set_postfix(kept=len(trajs), rejected=len(rejected))
    finally:
        if pool is not None:
            pool.shutdown()
    if bar is not None:
        bar.close()
    return trajs, rejected, repaired


def _nothing_generated(out: Path, rejected: list[dict[str, object]]) -> DatasetError:
    """The one-line error for a run that kept no walk: how many goals were rejected and the commonest reason."""
    reasons = Counter(str(r["reason"]) for r in rejected)
    reason, count = reasons.most_common(1)[0] if reasons else ("none given", 0)
    return DatasetError(f"{out}: no trajectory could be generated ({len(rejected)} goals rejected; the most "
                        f"common reason, {count} of {len(rejected)}: {reason})")


def _metadata(robot: Robot, parameters: dict[str, object], stats: dict[str, object],
              generation: dict[str, object], repaired: list[int],
              rejected: list[dict[str, object]]) -> dict[str, object]:
    """The dataset's ``reference.json``: format, the robot and its files, the run's parameters and results."""
    return {
        "format": DATASET_FORMAT,
        "version": DATASET_VERSION,
        "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "robot": robot.name,
        "robot_hash": robot.content_hash,
        "robot_config": str(robot.config.path),
        "robot_files": file_hashes(robot.config),
        "parameters": parameters,
        "packages": _package_versions(),
        "validation": stats,
        "generation": generation,
        "repaired": repaired,
        "rejected": rejected,
    }


def generate_dataset(
    n_goals: int = 800,
    seed: int = 0,
    out_dir: str | Path | None = None,
    config: WalkConfig | None = None,
    planner_config: object = None,
    start: tuple[float, float, float] = (0.0, 0.0, 0.0),
    min_zmp_inside: float = 0.0,
    progress: bool = True,
    workers: int | None = None,
    *,
    robot: Robot | str,
) -> ReferenceDataset:
    """Plan, generate, validate and save reference walks to ``n_goals`` sampled goals.

    Goals come from ``reference.footsteps.sample_goals(n_goals, seed=seed)`` in the box sized for the robot
    (``reference.footsteps.goal_box``), plans from
    ``reference.footsteps.plan``. A walk that fails :meth:`WalkValidation.failures` (landing error, joint
    limits, velocity limits, the full-body ZMP outside its supports, contact forces that cannot realise it,
    torques over the limits) or whose full-body ZMP inside share is below ``min_zmp_inside`` is re-planned
    once with turns of at most :data:`REPAIR_TURN` per step; if that fails too the goal is rejected (and
    listed in the metadata). The result does not depend on ``workers``.

    Args:
        n_goals: Number of goals to sample.
        seed: Goal sampling seed.
        out_dir: Where to write ``reference.npz`` and ``reference.json`` (None: :func:`default_dataset_dir`).
        config: Walk parameters.
        planner_config: A ``reference.footsteps.PlannerConfig`` (the planner's default if None).
        start: Start midpoint pose (x [m], y [m], θ [rad]).
        min_zmp_inside: Reject trajectories whose full-body ZMP is inside less often than this [-].
        progress: Show a tqdm progress bar (on a terminal only).
        workers: Worker processes (None: one per CPU core the process may use; 1: in this process).
        robot: The robot (or what :func:`~biped.core.robots.get_robot` takes: resolved here, once);
            ``config``, if given, must be for it.

    Returns:
        The dataset (also written to ``out_dir``).

    Raises:
        DatasetError: Nothing could be generated.
        ValueError: ``workers`` is not a positive int.
    """
    from reference import footsteps

    if workers is None:
        workers = usable_cores()
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers must be an int >= 1, got {workers!r}")
    robot = get_robot(robot)
    config = config or walk_config(robot)
    if config.robot != robot:
        raise ValueError(f"generate_dataset: the walk config is for robot {config.robot!r}, not {robot!r}")
    out = Path(out_dir) if out_dir is not None else default_dataset_dir(robot)
    if isinstance(n_goals, bool) or not isinstance(n_goals, int) or n_goals < 1:
        raise ValueError(f"n_goals must be an int >= 1, got {n_goals!r}")
    # the walks are held until saved, then saved together: about BYTES_PER_WALK each, twice while saving
    check_memory(2 * n_goals * BYTES_PER_WALK, f"a dataset of {n_goals:,} walks")
    goals = footsteps.sample_goals(n_goals, *footsteps.goal_box(robot), seed=seed)
    pcfg = planner_config if planner_config is not None else footsteps.planner_config(robot)
    t0 = time.perf_counter()
    cpu0 = _cpu_seconds()
    initargs = (config, pcfg, tuple(float(v) for v in start), float(min_zmp_inside))
    trajs, rejected, repaired = _walk_to_goals(goals, initargs, workers, progress)
    wall, cpu = time.perf_counter() - t0, _cpu_seconds() - cpu0
    if not trajs:
        raise _nothing_generated(out, rejected)
    stats = _summary(trajs)
    parameters = {
        "n_goals": int(n_goals),
        "seed": int(seed),
        "start": [float(s) for s in start],
        "min_zmp_inside": float(min_zmp_inside),
        "walk": config.as_dict(),
        "planner": jsonable(pcfg),
    }
    generation = {
        "wall_s": wall,
        "cpu_s": cpu,
        "realtime_ratio_cpu": stats["duration_s"] / cpu if cpu > 0 else None,
        "workers": workers,
    }
    meta = _metadata(robot, parameters, stats, generation, repaired, rejected)
    dataset = ReferenceDataset.from_trajectories(trajs, meta)
    save_dataset(dataset, out)
    return dataset


def load_or_generate(path: str | Path | None = None, progress: bool = True, *, robot: Robot | str,
                     **kwargs: object) -> ReferenceDataset:
    """Load ``robot``'s dataset at ``path`` (default :func:`default_dataset_dir`), generating it first if absent.

    A dataset of another version or of older model files is regenerated; one of another robot or a corrupt
    one raises :class:`DatasetError`. ``kwargs`` go to :func:`generate_dataset`. ``robot`` as there.
    """
    robot = get_robot(robot)
    directory = Path(path) if path is not None else default_dataset_dir(robot)
    if (directory / JSON_NAME).is_file():
        try:
            return load_dataset(directory, robot=robot)
        except DatasetError as exc:
            stale = "version" in str(exc) or "other model files" in str(exc)
            if not stale:
                raise
    return generate_dataset(out_dir=directory, progress=progress, robot=robot, **kwargs)  # type: ignore[arg-type]
