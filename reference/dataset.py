"""Reference dataset: many planned, generated and validated walks, saved as npz arrays plus JSON metadata.

Layout of a dataset directory::

    reference.npz   per-sample arrays of all trajectories concatenated (``offsets`` delimits them),
                    per-footstep arrays (``footstep_offsets``), per-trajectory arrays
    reference.json  format, version, robot-model hash, parameters, package versions, validation stats,
                    rejected goals, and the sha256 of reference.npz

:func:`generate_dataset` writes one, :func:`load_dataset` reads and checks it (version, robot hash, shapes,
checksum), and :class:`ReferenceDataset` serves reset states to the walking task: ``sample`` draws
``(traj_idx, time_idx)`` pairs and ``state`` returns MuJoCo ``qpos`` / ``qvel`` with the command, phase
and upcoming footsteps of each sample.

``biped reference --goals 800 --seed 0 --out DIR`` (``biped.apps.reference``) writes one from the command line.
"""

from __future__ import annotations

import hashlib
import io
import json
import math
import os
import platform
import time
import zipfile
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np

from biped.core.constants import MJCF_ROBOT_PATH, URDF_PATH
from biped.core.io import jsonable, one_line, save_json, write_atomic
from biped.core.kinematics import pinocchio_to_mujoco
from reference.walk import WalkConfig, WalkGenerationError, WalkGenerator, WalkTrajectory, WalkValidation

__all__ = [
    "DATASET_FORMAT",
    "DATASET_VERSION",
    "DatasetError",
    "ReferenceDataset",
    "ReferenceSample",
    "default_dataset_dir",
    "generate_dataset",
    "load_dataset",
    "load_or_generate",
    "robot_hash",
]

DATASET_FORMAT = "biped-omni reference dataset"
DATASET_VERSION = 1
NPZ_NAME = "reference.npz"
JSON_NAME = "reference.json"

#: Per-sample arrays: name → trailing shape. Floats are stored as float32 (float64 for time).
SAMPLE_FIELDS: dict[str, tuple[int, ...]] = {
    "t": (),
    "q": (10,),
    "qd": (10,),
    "base_pos": (3,),
    "base_quat": (4,),
    "base_vel": (6,),
    "feet_pos": (2, 3),
    "feet_yaw": (2,),
    "com": (3,),
    "com_vel": (3,),
    "zmp_planned": (2,),
    "zmp": (2,),
    "zmp_lipm": (2,),
    "contact": (2,),
    "support": (),
    "phase": (),
    "command": (3,),
    "next_step": (),
}
_INT_FIELDS = {"support": np.int8, "next_step": np.int32, "contact": np.bool_}
#: Per-trajectory validation statistics stored as columns of ``validation``.
VALIDATION_FIELDS: tuple[str, ...] = tuple(f.name for f in fields(WalkValidation))


class DatasetError(ValueError):
    """A dataset file is missing, corrupt, or of another version or robot (one line naming the file)."""


def _sha256_files(*paths: Path) -> str:
    h = hashlib.sha256()
    for p in paths:
        h.update(Path(p).read_bytes())
    return h.hexdigest()


def robot_hash() -> str:
    """sha256 of the robot model bytes: the URDF then the MJCF robot (``robot.xml``)."""
    return _sha256_files(URDF_PATH, MJCF_ROBOT_PATH)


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


def default_dataset_dir() -> Path:
    """Default dataset dir: ``$BIPED_REFERENCE_DIR``, else ``~/.cache/biped-omni/reference-v<N>-<hash>``."""
    env = os.environ.get("BIPED_REFERENCE_DIR")
    if env:
        return Path(env)
    return Path.home() / ".cache" / "biped-omni" / f"reference-v{DATASET_VERSION}-{robot_hash()[:8]}"


# ----------------------------------------------------------------------------------------------- dataset


@dataclass(frozen=True)
class ReferenceSample:
    """One reset state of the walking task, taken from a reference trajectory.

    Attributes:
        qpos: ``(17,)`` MuJoCo positions (quaternion wxyz).
        qvel: ``(16,)`` MuJoCo velocities (world-frame linear, trunk-frame angular).
        command: ``(3,)`` (vx [m/s], vy [m/s], ωz [rad/s]) in the trunk heading frame.
        phase: Gait phase in policy steps.
        footsteps: ``(n, 3)`` the next ``n`` footsteps to land (x [m], y [m], θ [rad], world), the last one
            repeated once the plan runs out.
        footstep_sides: ``(n,)`` 0 left, 1 right.
        goal: ``(3,)`` goal midpoint pose of the plan.
        t: Time since the start of the walk [s].
    """

    qpos: np.ndarray
    qvel: np.ndarray
    command: np.ndarray
    phase: float
    footsteps: np.ndarray
    footstep_sides: np.ndarray
    goal: np.ndarray
    t: float


class ReferenceDataset:
    """Reference walks held in memory (concatenated arrays) with the reset API of the walking task.

    Args:
        arrays: Every array of ``reference.npz`` (see :data:`SAMPLE_FIELDS`, plus ``offsets``, ``footsteps``,
            ``footstep_sides``, ``footstep_offsets``, ``goal``, ``start``, ``validation``).
        meta: The JSON metadata.
        path: Directory it came from, if any.
    """

    def __init__(
        self, arrays: dict[str, np.ndarray], meta: dict[str, object], path: Path | None = None
    ) -> None:
        self.arrays = arrays
        self.meta = meta
        self.path = path
        self.offsets = arrays["offsets"]
        self.footstep_offsets = arrays["footstep_offsets"]

    # -- sizes --------------------------------------------------------------------------------------------
    @property
    def n_trajectories(self) -> int:
        """Number of trajectories."""
        return len(self.offsets) - 1

    @property
    def n_samples(self) -> int:
        """Number of samples over all trajectories."""
        return int(self.offsets[-1])

    @property
    def lengths(self) -> np.ndarray:
        """Samples per trajectory."""
        return np.diff(self.offsets)

    @property
    def dt(self) -> float:
        """Sample period [s]."""
        return float(self.meta["dt"])  # type: ignore[arg-type]

    def __len__(self) -> int:
        return self.n_trajectories

    def __getitem__(self, name: str) -> np.ndarray:
        return self.arrays[name]

    def trajectory(self, traj_idx: int) -> dict[str, np.ndarray]:
        """Views of one trajectory's per-sample arrays, plus its footsteps, footstep sides, goal and start."""
        i = int(traj_idx)
        a, b = int(self.offsets[i]), int(self.offsets[i + 1])
        out = {name: self.arrays[name][a:b] for name in SAMPLE_FIELDS}
        fa, fb = int(self.footstep_offsets[i]), int(self.footstep_offsets[i + 1])
        out["footsteps"] = self.arrays["footsteps"][fa:fb]
        out["footstep_sides"] = self.arrays["footstep_sides"][fa:fb]
        out["goal"] = self.arrays["goal"][i]
        out["start"] = self.arrays["start"][i]
        return out

    def validation(self, traj_idx: int) -> dict[str, float]:
        """Validation statistics of one trajectory."""
        row = self.arrays["validation"][int(traj_idx)]
        return {name: float(v) for name, v in zip(VALIDATION_FIELDS, row, strict=True)}

    # -- reset API ------------------------------------------------------------------------------------------
    def _flat(self, traj_idx: np.ndarray | int, time_idx: np.ndarray | int) -> np.ndarray:
        traj = np.asarray(traj_idx, dtype=np.int64)
        tidx = np.asarray(time_idx, dtype=np.int64)
        if np.any(traj < 0) or np.any(traj >= self.n_trajectories):
            raise IndexError(f"traj_idx out of range [0, {self.n_trajectories})")
        length = self.lengths[traj]
        if np.any(tidx < 0) or np.any(tidx >= length):
            raise IndexError("time_idx out of range for its trajectory")
        return self.offsets[traj] + tidx

    def sample(
        self, rng: np.random.Generator, n: int, weights: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Draw ``n`` reset points ``(traj_idx, time_idx)``.

        Args:
            rng: Random generator.
            n: Number of draws.
            weights: Optional ``(n_trajectories,)`` non-negative trajectory weights (the initial-state
                agent's distribution); None draws every sample with the same probability.

        Returns:
            ``(traj_idx, time_idx)`` int64 arrays of shape ``(n,)``.
        """
        if weights is None:
            flat = rng.integers(0, self.n_samples, size=n)
            traj = np.searchsorted(self.offsets, flat, side="right") - 1
            return traj.astype(np.int64), (flat - self.offsets[traj]).astype(np.int64)
        w = np.asarray(weights, dtype=np.float64)
        if w.shape != (self.n_trajectories,) or np.any(w < 0) or not w.sum() > 0:
            raise ValueError(f"weights must be ({self.n_trajectories},) non-negative with a positive sum")
        traj = rng.choice(self.n_trajectories, size=n, p=w / w.sum())
        time_idx = np.floor(rng.random(n) * self.lengths[traj]).astype(np.int64)
        return traj.astype(np.int64), time_idx

    def state(self, traj_idx: np.ndarray | int, time_idx: np.ndarray | int) -> tuple[np.ndarray, np.ndarray]:
        """MuJoCo ``(qpos, qvel)`` of samples: ``(17,)``/``(16,)``, or ``(n, 17)``/``(n, 16)`` when batched.

        ``qpos`` = [p_world_trunk, quat wxyz, joints], ``qvel`` = [world-frame linear velocity, trunk-frame
        angular velocity, joint rates], converted with :func:`biped.core.kinematics.pinocchio_to_mujoco`.
        """
        k = self._flat(traj_idx, time_idx)
        a = self.arrays
        q = np.concatenate([a["base_pos"][k], a["base_quat"][k], a["q"][k]], axis=-1).astype(np.float64)
        v = np.concatenate([a["base_vel"][k], a["qd"][k]], axis=-1).astype(np.float64)
        # float32 storage leaves the quaternion off unit norm by ~1e-7: renormalize
        q[..., 3:7] /= np.linalg.norm(q[..., 3:7], axis=-1, keepdims=True)
        qpos, qvel = pinocchio_to_mujoco(q, v)
        assert qvel is not None
        return qpos, qvel

    def command(self, traj_idx: np.ndarray | int, time_idx: np.ndarray | int) -> np.ndarray:
        """Equivalent command (vx [m/s], vy [m/s], ωz [rad/s]) in the trunk heading frame."""
        return self.arrays["command"][self._flat(traj_idx, time_idx)].astype(np.float64)

    def phase(self, traj_idx: np.ndarray | int, time_idx: np.ndarray | int) -> np.ndarray:
        """Gait phase in policy steps (``biped.core.gait`` convention)."""
        return self.arrays["phase"][self._flat(traj_idx, time_idx)].astype(np.float64)

    def upcoming_footsteps(
        self, traj_idx: np.ndarray | int, time_idx: np.ndarray | int, n: int = 2
    ) -> tuple[np.ndarray, np.ndarray]:
        """The next ``n`` footsteps to land, ``(..., n, 3)`` world poses and ``(..., n)`` sides.

        Once the plan runs out the last footstep is repeated.
        """
        k = self._flat(traj_idx, time_idx)
        traj = np.asarray(traj_idx, dtype=np.int64)
        first = self.footstep_offsets[traj]
        last = self.footstep_offsets[traj + 1] - 1
        nxt = first + self.arrays["next_step"][k].astype(np.int64)
        idx = np.minimum(nxt[..., None] + np.arange(n), np.asarray(last)[..., None])
        return self.arrays["footsteps"][idx].astype(np.float64), self.arrays["footstep_sides"][idx]

    def entry(self, traj_idx: int, time_idx: int, n_footsteps: int = 2) -> ReferenceSample:
        """Everything the task needs to reset from one sample."""
        qpos, qvel = self.state(traj_idx, time_idx)
        steps, sides = self.upcoming_footsteps(traj_idx, time_idx, n_footsteps)
        k = int(self._flat(traj_idx, time_idx))
        return ReferenceSample(
            qpos=qpos,
            qvel=qvel,
            command=self.arrays["command"][k].astype(np.float64),
            phase=float(self.arrays["phase"][k]),
            footsteps=steps,
            footstep_sides=sides,
            goal=self.arrays["goal"][int(traj_idx)].astype(np.float64),
            t=float(self.arrays["t"][k]),
        )

    # -- construction ---------------------------------------------------------------------------------------
    @classmethod
    def from_trajectories(cls, trajs: list[WalkTrajectory], meta: dict[str, object]) -> ReferenceDataset:
        """Concatenate walks into dataset arrays (float32 except time)."""
        if not trajs:
            raise ValueError("no trajectories to store")
        arrays: dict[str, np.ndarray] = {}
        for name in SAMPLE_FIELDS:
            dtype = _INT_FIELDS.get(name, np.float64 if name == "t" else np.float32)
            arrays[name] = np.concatenate([np.asarray(getattr(w, name)) for w in trajs]).astype(dtype)
        arrays["offsets"] = np.concatenate([[0], np.cumsum([len(w) for w in trajs])]).astype(np.int64)
        arrays["footsteps"] = np.concatenate([w.footsteps for w in trajs]).astype(np.float32)
        arrays["footstep_sides"] = np.concatenate([w.footstep_sides for w in trajs]).astype(np.int8)
        arrays["footstep_offsets"] = np.concatenate(
            [[0], np.cumsum([len(w.footsteps) for w in trajs])]
        ).astype(np.int64)
        nan3 = (math.nan, math.nan, math.nan)
        arrays["goal"] = np.array([w.goal or nan3 for w in trajs], dtype=np.float64)
        arrays["start"] = np.array([w.start or nan3 for w in trajs], dtype=np.float64)
        arrays["validation"] = np.array(
            [[getattr(w.validation, f) for f in VALIDATION_FIELDS] for w in trajs], dtype=np.float64
        )
        return cls(arrays, {**meta, "dt": trajs[0].dt})


# ----------------------------------------------------------------------------------------------- generate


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


def save_dataset(dataset: ReferenceDataset, out_dir: str | Path) -> Path:
    """Write ``reference.npz`` and ``reference.json`` into ``out_dir`` (created if needed); return it.

    Each file is written atomically (a temporary file, then a rename), the arrays first.
    """
    out = Path(out_dir)
    buffer = io.BytesIO()
    np.savez_compressed(buffer, **dataset.arrays)
    npz = buffer.getvalue()
    write_atomic(out / NPZ_NAME, npz)
    meta = dict(dataset.meta)
    meta["npz_sha256"] = hashlib.sha256(npz).hexdigest()
    meta["arrays"] = {k: {"shape": list(v.shape), "dtype": str(v.dtype)} for k, v in dataset.arrays.items()}
    save_json(out / JSON_NAME, meta, indent=1)
    dataset.meta = meta
    dataset.path = out
    return out


# ----------------------------------------------------------------------------------------------- load


def load_dataset(path: str | Path, check_robot: bool = True) -> ReferenceDataset:
    """Read and check a dataset directory (or its ``reference.json`` / ``reference.npz``).

    Checks the format name, the version, the robot hash (against the current model files), the npz
    checksum, and every array's presence, dtype kind and shape.

    Args:
        path: Dataset directory, or one of its two files.
        check_robot: Compare the robot hash with the current models.

    Raises:
        DatasetError: One line naming the offending file.
    """
    p = Path(path)
    directory = p.parent if p.suffix in (".json", ".npz") else p
    json_path, npz_path = directory / JSON_NAME, directory / NPZ_NAME
    if not json_path.is_file():
        raise DatasetError(f"{json_path}: dataset metadata not found")
    try:
        meta = json.loads(json_path.read_text())
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise DatasetError(f"{json_path}: corrupt metadata ({one_line(exc)})") from None
    if not isinstance(meta, dict) or meta.get("format") != DATASET_FORMAT:
        raise DatasetError(
            f"{json_path}: not a {DATASET_FORMAT} (format={meta.get('format')!r})"
            if isinstance(meta, dict)
            else f"{json_path}: not a {DATASET_FORMAT}"
        )
    if meta.get("version") != DATASET_VERSION:
        raise DatasetError(
            f"{json_path}: dataset version {meta.get('version')!r}, this code reads {DATASET_VERSION}; "
            "regenerate it with `biped reference`"
        )
    if check_robot:
        current = robot_hash()
        if meta.get("robot_hash") != current:
            raise DatasetError(
                f"{json_path}: robot hash {str(meta.get('robot_hash'))[:12]}… differs from the current model "
                f"{current[:12]}… ({URDF_PATH.name}, {MJCF_ROBOT_PATH.name} changed); regenerate the dataset"
            )
    if not npz_path.is_file():
        raise DatasetError(f"{npz_path}: dataset arrays not found")
    expected_sha = meta.get("npz_sha256")
    if expected_sha is not None and _sha256_files(npz_path) != expected_sha:
        raise DatasetError(f"{npz_path}: checksum mismatch (file corrupt or modified after writing)")
    try:
        with np.load(npz_path, allow_pickle=False) as npz:
            arrays = {k: npz[k] for k in npz.files}
    except (zipfile.BadZipFile, OSError, ValueError, EOFError, KeyError) as exc:
        raise DatasetError(f"{npz_path}: corrupt arrays ({one_line(exc)})") from None
    _check_arrays(npz_path, arrays)
    if "dt" not in meta:
        raise DatasetError(f"{json_path}: missing 'dt'")
    return ReferenceDataset(arrays, meta, directory)


def _check_arrays(path: Path, a: dict[str, np.ndarray]) -> None:
    def fail(why: str) -> None:
        raise DatasetError(f"{path}: {why}")

    required = (
        *SAMPLE_FIELDS,
        "offsets",
        "footsteps",
        "footstep_sides",
        "footstep_offsets",
        "goal",
        "start",
        "validation",
    )
    missing = [k for k in required if k not in a]
    if missing:
        fail(f"missing arrays {', '.join(missing)}")
    offsets, foff = a["offsets"], a["footstep_offsets"]
    if offsets.ndim != 1 or len(offsets) < 2 or offsets[0] != 0 or np.any(np.diff(offsets) <= 0):
        fail("'offsets' must start at 0 and increase strictly")
    if foff.ndim != 1 or len(foff) != len(offsets) or foff[0] != 0 or np.any(np.diff(foff) < 3):
        fail("'footstep_offsets' must match 'offsets' with >= 3 footsteps per trajectory")
    n, m, k = int(offsets[-1]), len(offsets) - 1, int(foff[-1])
    for name, shape in SAMPLE_FIELDS.items():
        if a[name].shape != (n, *shape):
            fail(f"array '{name}' has shape {a[name].shape}, expected {(n, *shape)}")
    for name, shape in (
        ("footsteps", (k, 3)),
        ("footstep_sides", (k,)),
        ("goal", (m, 3)),
        ("start", (m, 3)),
        ("validation", (m, len(VALIDATION_FIELDS))),
    ):
        if a[name].shape != shape:
            fail(f"array '{name}' has shape {a[name].shape}, expected {shape}")
    for name, arr in a.items():
        if arr.dtype.kind not in "fiub":
            fail(f"array '{name}' has dtype {arr.dtype}")
    if np.any(a["next_step"] < 0) or np.any(a["next_step"] > np.repeat(np.diff(foff), np.diff(offsets))):
        fail("'next_step' points outside its trajectory's footsteps")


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
