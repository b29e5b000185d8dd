"""Reference dataset: many planned, generated and validated walks, saved as npz arrays plus JSON metadata.

Layout of a dataset directory::

    reference-<hash>.npz  per-sample arrays of all trajectories concatenated (``offsets`` delimits them),
                          per-footstep arrays (``footstep_offsets``), per-trajectory arrays; named by the
                          first 16 hex digits of its sha256 (``reference.npz`` before that)
    reference.json        format, version, robot-model hash, parameters, package versions, validation
                          stats, rejected goals, the npz's name and sha256

``reference.generate.generate_dataset`` writes one, :func:`load_dataset` reads and checks it (version,
robot hash, shapes, checksum), and :class:`ReferenceDataset` serves reset states to the walking task: ``sample`` draws
``(traj_idx, time_idx)`` pairs and ``state`` returns MuJoCo ``qpos`` / ``qvel`` with the command, phase
and upcoming footsteps of each sample.

``biped reference --goals 800 --seed 0 --out DIR`` (``biped.apps.reference``) writes one from the command line.
"""

from __future__ import annotations

import hashlib
import io
import math
import os
import zipfile
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np

from biped.core.io import cache_dir, one_line, read_json, save_json, sha256_file, write_atomic
from biped.core.kinematics import pinocchio_to_mujoco
from biped.core.robots import BUILTIN_ROBOT, UNNAMED_ROBOT, Robot, check_same_robot, get_robot, recorded_robot
from biped.core.validate import plain_name
from reference.walk import WalkTrajectory, WalkValidation

__all__ = [
    "DATASET_FORMAT",
    "DATASET_VERSION",
    "DatasetError",
    "ReferenceDataset",
    "ReferenceSample",
    "default_dataset_dir",
    "load_dataset",
    "robot_hash",
]

DATASET_FORMAT = "biped-omni reference dataset"
DATASET_VERSION = 2
NPZ_NAME = "reference.npz"
JSON_NAME = "reference.json"

#: Stands for the robot's number of leg joints in :data:`SAMPLE_FIELDS` (read from the arrays, checked
#: against the robot).
JOINTS = "joints"
#: Per-sample arrays: name → trailing shape. Floats are stored as float32 (float64 for time).
SAMPLE_FIELDS: dict[str, tuple[int | str, ...]] = {
    "t": (),
    "q": (JOINTS,),
    "qd": (JOINTS,),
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
    "foot_force": (2, 3),
    "cop": (2, 2),
    "torque_ff": (JOINTS,),
    "feasible": (),
}
_INT_FIELDS = {"support": np.int8, "next_step": np.int32, "contact": np.bool_, "feasible": np.bool_}
#: Per-trajectory validation statistics stored as columns of ``validation``.
VALIDATION_FIELDS: tuple[str, ...] = tuple(f.name for f in fields(WalkValidation))


class DatasetError(ValueError):
    """A dataset file is missing, corrupt, or of another version or robot (one line naming the file)."""


def robot_hash(robot: Robot) -> str:
    """The robot's content hash (``biped.core.robots``: its config and model files), what a dataset records."""
    return robot.content_hash


def default_dataset_dir(robot: Robot) -> Path:
    """Default dataset dir: ``reference-v<N>-<robot>-<hash>`` in :func:`biped.core.io.cache_dir`.

    ``$BIPED_REFERENCE_DIR`` replaces it for the built-in robot.
    """
    env = os.environ.get("BIPED_REFERENCE_DIR")
    if env and robot.is_builtin and robot.name == BUILTIN_ROBOT:
        return Path(env)
    name = f"reference-v{DATASET_VERSION}-{robot.name}-{robot.content_hash[:8]}"
    return cache_dir() / name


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
        robot: The robot it is for (None: the one its metadata records, loaded here).
    """

    def __init__(
        self, arrays: dict[str, np.ndarray], meta: dict[str, object], path: Path | None = None,
        robot: Robot | None = None,
    ) -> None:
        self.arrays = arrays
        self.meta = meta
        self.path = path
        self.robot = robot if robot is not None else get_robot(recorded_robot(meta.get("robot", UNNAMED_ROBOT),
                                                                              meta.get("robot_config")))
        self.offsets = arrays["offsets"]
        self.footstep_offsets = arrays["footstep_offsets"]
        # the samples a reset may start from (full-body ZMP inside, contact forces feasible),
        # and where each trajectory's run of them starts in that list
        self.feasible_idx = np.flatnonzero(arrays["feasible"])
        self._feasible_start = np.searchsorted(self.feasible_idx, self.offsets)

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

        Only feasible samples (``feasible``: full-body ZMP inside, contact forces that realise the motion)
        are drawn, so every reset is a state the robot can be in.

        Args:
            rng: Random generator.
            n: Number of draws.
            weights: Optional ``(n_trajectories,)`` non-negative trajectory weights (the initial-state
                agent's distribution); None draws every feasible sample with the same probability.

        Returns:
            ``(traj_idx, time_idx)`` int64 arrays of shape ``(n,)``.

        Raises:
            ValueError: Bad weights, or weight on trajectories without a feasible sample.
        """
        if weights is None:
            flat = self.feasible_idx[rng.integers(0, len(self.feasible_idx), size=n)]
            traj = np.searchsorted(self.offsets, flat, side="right") - 1
            return traj.astype(np.int64), (flat - self.offsets[traj]).astype(np.int64)
        w = np.asarray(weights, dtype=np.float64)
        if w.shape != (self.n_trajectories,) or not np.all(np.isfinite(w)) or np.any(w < 0) or not w.sum() > 0:
            raise ValueError(f"weights must be ({self.n_trajectories},) finite, non-negative with a positive sum")
        count = np.diff(self._feasible_start)
        if np.any((w > 0) & (count == 0)):
            raise ValueError("weights put probability on a trajectory without a feasible sample")
        traj = rng.choice(self.n_trajectories, size=n, p=w / w.sum())
        pick = self._feasible_start[traj] + np.floor(rng.random(n) * count[traj]).astype(np.int64)
        flat = self.feasible_idx[pick]
        return traj.astype(np.int64), (flat - self.offsets[traj]).astype(np.int64)

    def state(self, traj_idx: np.ndarray | int, time_idx: np.ndarray | int) -> tuple[np.ndarray, np.ndarray]:
        """MuJoCo ``(qpos, qvel)`` of samples: ``(17,)``/``(16,)``, or ``(n, 7 + J)``/``(n, 6 + J)`` when batched.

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
        return cls(arrays, {**meta, "dt": trajs[0].dt}, robot=trajs[0].robot)


def npz_name(sha256: str) -> str:
    """The arrays' file name for arrays of this sha256: ``reference-<16 hex>.npz`` (content-addressed)."""
    return f"reference-{sha256[:16]}.npz"


def save_dataset(dataset: ReferenceDataset, out_dir: str | Path) -> Path:
    """Write the arrays and ``reference.json`` into ``out_dir`` (created if needed); return it.

    The arrays go to a file named by their hash (:func:`npz_name`), then ``reference.json``, which names it,
    replaces the old one in one rename; only then are the previous arrays removed. Killed at any moment,
    the folder holds a consistent pair: the old dataset or the new one.
    """
    out = Path(out_dir)
    buffer = io.BytesIO()
    np.savez_compressed(buffer, **dataset.arrays)
    npz = buffer.getvalue()
    meta = dict(dataset.meta)
    meta["npz_sha256"] = hashlib.sha256(npz).hexdigest()
    meta["npz_file"] = npz_name(meta["npz_sha256"])
    write_atomic(out / meta["npz_file"], npz)
    meta["arrays"] = {k: {"shape": list(v.shape), "dtype": str(v.dtype)} for k, v in dataset.arrays.items()}
    save_json(out / JSON_NAME, meta, indent=1)
    for old in [out / NPZ_NAME, *out.glob("reference-*.npz")]:  # the previous arrays, now named by nothing
        if old.name != meta["npz_file"]:
            old.unlink(missing_ok=True)
    dataset.meta = meta
    dataset.path = out
    return out


# ----------------------------------------------------------------------------------------------- load


def load_dataset(path: str | Path, check_robot: bool = True, robot: Robot | str | None = None) -> ReferenceDataset:
    """Read and check a dataset directory (or its ``reference.json`` / ``reference.npz``).

    Checks the format name, the version, the robot hash (against the current model files), the npz
    checksum, and every array's presence, dtype kind and shape.

    Args:
        path: Dataset directory, or one of its two files.
        check_robot: Compare the robot and its hash with ``robot``'s current model files.
        robot: The robot the dataset must be for (None: the one it records).

    Raises:
        DatasetError: One line naming the offending file.
    """
    p = Path(path)
    directory = p.parent if p.suffix in (".json", ".npz") else p
    json_path = directory / JSON_NAME
    if not json_path.is_file():
        raise DatasetError(f"{json_path}: dataset metadata not found")
    meta = read_json(json_path, DatasetError, "corrupt metadata")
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
    recorded = meta.get("robot", UNNAMED_ROBOT)
    try:
        loaded = get_robot(robot if robot is not None else recorded_robot(recorded, meta.get("robot_config")))
        if check_robot:
            check_same_robot(str(json_path), recorded, meta.get("robot_hash"), loaded, meta.get("robot_files"))
    except ValueError as err:
        raise DatasetError(f"{json_path}: {err}" if str(json_path) not in str(err) else str(err)) from None
    npz_file = meta.get("npz_file", NPZ_NAME)  # datasets written before it was named by its hash
    try:
        plain_name(f"{json_path}: npz_file", npz_file)
    except ValueError as err:
        raise DatasetError(str(err)) from None
    npz_path = directory / npz_file
    if not npz_path.is_file():
        raise DatasetError(f"{npz_path}: dataset arrays not found")
    expected_sha = meta.get("npz_sha256")
    if expected_sha is not None and sha256_file(npz_path) != expected_sha:
        raise DatasetError(f"{npz_path}: checksum mismatch (file corrupt or modified after writing)")
    try:
        with np.load(npz_path, allow_pickle=False) as npz:
            arrays = {k: npz[k] for k in npz.files}
    except (zipfile.BadZipFile, OSError, ValueError, EOFError, KeyError) as exc:
        raise DatasetError(f"{npz_path}: corrupt arrays ({one_line(exc)})") from None
    _check_arrays(npz_path, arrays, loaded.spec.num_joints, loaded.dims.sole_size)
    dt = meta.get("dt")
    if isinstance(dt, bool) or not isinstance(dt, (int, float)) or not math.isfinite(dt) or dt <= 0:
        raise DatasetError(f"{json_path}: 'dt' must be a finite number > 0 [s], got {dt!r}")
    return ReferenceDataset(arrays, meta, directory, loaded)


def _check_arrays(path: Path, a: dict[str, np.ndarray], joints: int, sole_size: tuple[float, float]) -> None:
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
        expected = (n, *(joints if d == JOINTS else d for d in shape))
        if a[name].shape != expected:
            fail(f"array '{name}' has shape {a[name].shape}, expected {expected}")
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
        if arr.dtype.kind == "f" and not np.all(np.isfinite(arr)):
            fail(f"array '{name}' holds NaN or inf (at flat index {int(np.flatnonzero(~np.isfinite(arr))[0])})")
    if np.any(a["next_step"] < 0) or np.any(a["next_step"] > np.repeat(np.diff(foff), np.diff(offsets))):
        fail("'next_step' points outside its trajectory's footsteps")
    for name in ("contact", "feasible"):
        if a[name].dtype != np.bool_:
            fail(f"array '{name}' must be bool, got {a[name].dtype}")
    fz = a["foot_force"][..., 2]
    if np.any(fz < -1e-3):
        fail(f"'foot_force' pulls on the floor (vertical force {float(fz.min()):.3g} N < 0)")
    if np.any(~a["contact"] & (np.abs(a["foot_force"]).max(axis=-1) > 1e-3)):
        fail("'foot_force' is non-zero on a foot out of contact")
    # a foot's CoP lies on its sole: within the sole's half diagonal of the sole centre, plus 2 cm for a
    # tilted sole (corners up to ~1 cm above or below the centre shift the CoP by that height x F_xy / F_z)
    reach = np.linalg.norm(a["cop"] - a["feet_pos"][..., :2], axis=-1)
    if np.any(reach > 0.5 * math.hypot(*sole_size) + 0.02):
        fail(f"'cop' lies {float(reach.max()):.3f} m from its sole centre, off the sole")
