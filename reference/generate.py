"""Generating a reference dataset: plan footsteps to sampled goals, generate and validate the walks, save them.

:func:`generate_dataset` writes a dataset folder (``reference.dataset`` reads it); :func:`load_or_generate`
loads one, generating it first where it is missing or stale.
"""

from __future__ import annotations

import platform
import time
from pathlib import Path

import numpy as np

from biped.core.constants import MJCF_ROBOT_PATH, URDF_PATH
from biped.core.io import jsonable, one_line
from reference.dataset import (
    DATASET_FORMAT,
    DATASET_VERSION,
    JSON_NAME,
    DatasetError,
    ReferenceDataset,
    default_dataset_dir,
    load_dataset,
    robot_hash,
    save_dataset,
)
from reference.walk import WalkConfig, WalkGenerationError, WalkGenerator, WalkTrajectory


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
) -> ReferenceDataset:
    """Plan, generate, validate and save reference walks to ``n_goals`` sampled goals.

    Goals come from ``reference.footsteps.sample_goals(n_goals, seed=seed)``, plans from
    ``reference.footsteps.plan``. A goal is rejected (and listed in the metadata) when planning or walk
    generation fails, when a trajectory fails :meth:`WalkValidation.failures` (landing error > 1 cm, joint
    limits, velocity limits), or when its full-body ZMP inside share is below ``min_zmp_inside``.

    Args:
        n_goals: Number of goals to sample.
        seed: Goal sampling seed.
        out_dir: Where to write ``reference.npz`` and ``reference.json`` (None: :func:`default_dataset_dir`).
        config: Walk parameters.
        planner_config: A ``reference.footsteps.PlannerConfig`` (the planner's default if None).
        start: Start midpoint pose (x [m], y [m], θ [rad]).
        min_zmp_inside: Reject trajectories whose full-body ZMP is inside less often than this [-].
        progress: Show a tqdm progress bar.

    Returns:
        The dataset (also written to ``out_dir``).

    Raises:
        DatasetError: Nothing could be generated.
    """
    from reference import footsteps

    config = config or WalkConfig()
    out = Path(out_dir) if out_dir is not None else default_dataset_dir()
    goals = footsteps.sample_goals(n_goals, seed=seed)
    generator = WalkGenerator(config)
    pcfg = planner_config if planner_config is not None else footsteps.PlannerConfig()
    trajs: list[WalkTrajectory] = []
    rejected: list[dict[str, object]] = []
    t0 = time.perf_counter()
    cpu0 = time.process_time()
    iterator = enumerate(goals)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(goals), desc="reference walks", unit="goal", leave=False)
    for i, goal in iterator:
        reason = None
        try:
            plan = footsteps.plan(start, goal, None, pcfg)
            walk = generator.generate(plan)
            fails = walk.validation.failures()
            if walk.validation.zmp_inside < min_zmp_inside:
                fails.append(f"full-body ZMP inside {walk.validation.zmp_inside:.3f} < {min_zmp_inside:.3f}")
            if fails:
                reason = "; ".join(fails)
            else:
                trajs.append(walk)
        except (footsteps.PlanningError, WalkGenerationError) as exc:
            reason = f"{type(exc).__name__}: {one_line(exc)}"
        if reason is not None:
            rejected.append({"index": i, "goal": [float(g) for g in goal], "reason": reason})
        if bar is not None:
            bar.update(1)
            bar.set_postfix(kept=len(trajs), rejected=len(rejected))
    if bar is not None:
        bar.close()
    wall, cpu = time.perf_counter() - t0, time.process_time() - cpu0
    if not trajs:
        raise DatasetError(f"{out}: no trajectory could be generated ({len(rejected)} goals rejected)")
    stats = _summary(trajs)
    meta: dict[str, object] = {
        "format": DATASET_FORMAT,
        "version": DATASET_VERSION,
        "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "robot_hash": robot_hash(),
        "robot_files": [str(Path(URDF_PATH).name), str(Path(MJCF_ROBOT_PATH).name)],
        "parameters": {
            "n_goals": int(n_goals),
            "seed": int(seed),
            "start": [float(s) for s in start],
            "min_zmp_inside": float(min_zmp_inside),
            "walk": config.as_dict(),
            "planner": jsonable(pcfg),
        },
        "packages": _package_versions(),
        "validation": stats,
        "generation": {
            "wall_s": wall,
            "cpu_s": cpu,
            "realtime_ratio_cpu": stats["duration_s"] / cpu if cpu > 0 else None,
        },
        "rejected": rejected,
    }
    dataset = ReferenceDataset.from_trajectories(trajs, meta)
    save_dataset(dataset, out)
    return dataset


def load_or_generate(
    path: str | Path | None = None, progress: bool = True, **kwargs: object
) -> ReferenceDataset:
    """Load the dataset at ``path`` (default :func:`default_dataset_dir`), generating it first if absent.

    A dataset of another version or robot is regenerated; a corrupt one raises :class:`DatasetError`.
    ``kwargs`` go to :func:`generate_dataset`.
    """
    directory = Path(path) if path is not None else default_dataset_dir()
    if (directory / JSON_NAME).is_file():
        try:
            return load_dataset(directory)
        except DatasetError as exc:
            stale = "version" in str(exc) or "robot hash" in str(exc)
            if not stale:
                raise
    return generate_dataset(out_dir=directory, progress=progress, **kwargs)  # type: ignore[arg-type]
