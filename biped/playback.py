"""Replay reference walks in MuJoCo: kinematic frames for pictures, and open-loop PD tracking.

Neither is a pass/fail gate. The kinematic replay sets ``qpos`` and calls ``mj_forward`` (no dynamics) and
renders PNG frames offscreen with ``mujoco.Renderer`` (``MUJOCO_GL=egl``; Mesa's software EGL works on a
headless machine). The PD replay starts from the reference's first state and sends the reference joint
angles as position-actuator targets every 20 ms (10 physics steps of 2 ms, the scene's PD gains), without
any feedback: it measures how long the robot stays up (trunk height > 0.5 m, tilt < 45°).

    python -m biped.playback --goal 0.5 0.3 0.4 --frames DIR      # plan, generate, render, replay
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from biped.constants import MJCF_SCENE_PATH

# MuJoCo reads MUJOCO_GL when it first loads its GL layer; set a headless default before importing it.
os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco  # noqa: E402

__all__ = ["ReplayResult", "kinematic_frames", "pd_replay", "reference_arrays"]

#: The robot counts as fallen below this trunk height [m] or beyond this tilt [rad].
FALL_HEIGHT = 0.5
FALL_TILT = math.radians(45.0)


def reference_arrays(reference: object) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """MuJoCo ``qpos (T, 17)``, ``qvel (T, 16)``, joint targets ``(T, 10)`` and the period [s] of a reference.

    Args:
        reference: A ``reference.walk.WalkTrajectory``, or ``(ReferenceDataset, traj_idx)``.
    """
    if isinstance(reference, tuple):
        dataset, traj_idx = reference
        n = int(dataset.lengths[int(traj_idx)])
        idx = np.arange(n)
        qpos, qvel = dataset.state(np.full(n, int(traj_idx)), idx)
        return qpos, qvel, qpos[:, 7:].copy(), float(dataset.dt)
    qpos = np.asarray(reference.qpos())  # type: ignore[attr-defined]
    qvel = np.asarray(reference.qvel())  # type: ignore[attr-defined]
    return qpos, qvel, qpos[:, 7:].copy(), float(reference.dt)  # type: ignore[attr-defined]


def _renderer(model: mujoco.MjModel, width: int, height: int) -> mujoco.Renderer:
    """An offscreen renderer on EGL, with a clear error when no GL backend can be loaded."""
    backend = os.environ.get("MUJOCO_GL", "").lower()
    try:
        if backend == "egl":
            # if mujoco was imported before MUJOCO_GL was set, its renderer picked GLFW (needs an X display):
            # hand it the EGL context class instead
            from mujoco.egl import GLContext
            from mujoco.rendering.classic import gl_context

            gl_context.GLContext = GLContext
        return mujoco.Renderer(model, height=height, width=width)
    except Exception as exc:  # noqa: BLE001 - backends raise ImportError, RuntimeError, FatalError, ...
        text = " ".join(str(exc).split()) or type(exc).__name__
        raise RuntimeError(
            f"offscreen rendering is unavailable (MUJOCO_GL={backend or 'unset'}): {text}. "
            "Set MUJOCO_GL=egl (Mesa software EGL works headless) before starting Python."
        ) from None


def kinematic_frames(
    reference: object,
    out_dir: str | Path,
    stride: int = 5,
    width: int = 640,
    height: int = 480,
    distance: float = 2.4,
    azimuth: float = 135.0,
    elevation: float = -15.0,
    montage: int = 6,
    model_path: str | Path = MJCF_SCENE_PATH,
) -> list[Path]:
    """Render a kinematic replay (``qpos`` set, ``mj_forward``) to PNG frames, plus a montage strip.

    Args:
        reference: A ``WalkTrajectory`` or ``(ReferenceDataset, traj_idx)``.
        out_dir: Output directory (created).
        stride: Render every ``stride``-th sample.
        width: Frame width [px].
        height: Frame height [px].
        distance: Camera distance to the trunk [m].
        azimuth: Camera azimuth [deg].
        elevation: Camera elevation [deg].
        montage: Number of frames in ``montage.png`` (0: none).
        model_path: MuJoCo scene.

    Returns:
        The frame paths (``frame_0000.png`` …), then the montage if written.

    Raises:
        RuntimeError: No offscreen GL backend.
    """
    from PIL import Image

    qpos, _, _, _ = reference_arrays(reference)
    model = mujoco.MjModel.from_xml_path(str(model_path))
    data = mujoco.MjData(model)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    renderer = _renderer(model, width, height)
    camera = mujoco.MjvCamera()
    camera.type = mujoco.mjtCamera.mjCAMERA_FREE
    camera.distance, camera.azimuth, camera.elevation = distance, azimuth, elevation
    paths, images = [], []
    try:
        for k, i in enumerate(range(0, len(qpos), max(1, stride))):
            data.qpos[:] = qpos[i]
            mujoco.mj_forward(model, data)
            camera.lookat[:] = (data.qpos[0], data.qpos[1], 0.55)
            renderer.update_scene(data, camera=camera)
            image = renderer.render()
            path = out / f"frame_{k:04d}.png"
            Image.fromarray(image).save(path)
            paths.append(path)
            images.append(image)
    finally:
        renderer.close()
    if montage and images:
        pick = np.linspace(0, len(images) - 1, min(montage, len(images))).round().astype(int)
        strip = np.concatenate([images[j][:, width // 6 : width - width // 6] for j in pick], axis=1)
        path = out / "montage.png"
        Image.fromarray(strip).save(path)
        paths.append(path)
    return paths


@dataclass(frozen=True)
class ReplayResult:
    """Outcome of an open-loop PD replay.

    Attributes:
        duration_s: Replayed time: the reference plus the hold at its last target [s].
        survived_s: Time until the first fall (``duration_s`` if it never fell) [s].
        fell: Whether it fell.
        reason: ``"height"`` or ``"tilt"`` when it fell, else ``""``.
        reference_s: Duration of the reference itself [s].
        trunk_height_min: Lowest trunk height before the fall [m].
        tilt_max: Largest trunk tilt before the fall [rad].
        drift_xy: Horizontal trunk distance to the reference at the end (or at the fall) [m].
        joint_rms: RMS joint tracking error before the fall [rad].
    """

    duration_s: float
    survived_s: float
    fell: bool
    reason: str
    reference_s: float
    trunk_height_min: float
    tilt_max: float
    drift_xy: float
    joint_rms: float

    def as_dict(self) -> dict[str, object]:
        """Plain dict (JSON-ready)."""
        return asdict(self)


def _tilt(quat_wxyz: np.ndarray) -> float:
    """Angle between the trunk z axis and the world z axis [rad]."""
    w, x, y, _ = quat_wxyz
    zz = 1.0 - 2.0 * (x * x + y * y)  # R[2, 2]
    return math.acos(max(-1.0, min(1.0, zz)))


def pd_replay(
    reference: object,
    hold_s: float = 1.0,
    substeps: int = 10,
    model_path: str | Path = MJCF_SCENE_PATH,
) -> ReplayResult:
    """Open-loop PD tracking of a reference in MuJoCo from its first state, at the scene's default gains.

    Every reference period (20 ms) the position actuators get the reference joint angles, then
    ``substeps`` physics steps run (10 × 2 ms). After the reference ends its last targets are held for
    ``hold_s``. The replay stops at the first fall (trunk below 0.5 m or tilted more than 45°).

    Args:
        reference: A ``WalkTrajectory`` or ``(ReferenceDataset, traj_idx)``.
        hold_s: Hold time at the final targets [s].
        substeps: Physics steps per reference sample.
        model_path: MuJoCo scene.
    """
    qpos, qvel, targets, dt = reference_arrays(reference)
    model = mujoco.MjModel.from_xml_path(str(model_path))
    if abs(model.opt.timestep * substeps - dt) > 1e-9:
        raise ValueError(
            f"{model_path}: timestep {model.opt.timestep} s x {substeps} substeps != reference period {dt} s"
        )
    data = mujoco.MjData(model)
    data.qpos[:] = qpos[0]
    data.qvel[:] = qvel[0]
    mujoco.mj_forward(model, data)
    n_ref = len(qpos)
    n_total = n_ref + int(round(hold_s / dt))
    height_min, tilt_max, sq_err, count = math.inf, 0.0, 0.0, 0
    fell_at, reason = None, ""
    k = 0
    for k in range(n_total):
        i = min(k, n_ref - 1)
        data.ctrl[:] = targets[i]
        for _ in range(substeps):
            mujoco.mj_step(model, data)
        j = min(k + 1, n_ref - 1)  # the state after this step corresponds to reference sample k + 1
        height, tilt = float(data.qpos[2]), _tilt(data.qpos[3:7])
        if height < FALL_HEIGHT or tilt > FALL_TILT:
            fell_at, reason = (k + 1) * dt, "height" if height < FALL_HEIGHT else "tilt"
            break
        height_min, tilt_max = min(height_min, height), max(tilt_max, tilt)
        sq_err += float(np.sum((data.qpos[7:] - qpos[j, 7:]) ** 2))
        count += targets.shape[1]
    j = min(k + 1, n_ref - 1)
    drift = float(np.hypot(*(data.qpos[:2] - qpos[j, :2])))
    duration = n_total * dt
    return ReplayResult(
        duration_s=duration,
        survived_s=duration if fell_at is None else fell_at,
        fell=fell_at is not None,
        reason=reason,
        reference_s=(n_ref - 1) * dt,
        trunk_height_min=height_min,
        tilt_max=tilt_max,
        drift_xy=drift,
        joint_rms=math.sqrt(sq_err / count) if count else math.nan,
    )


def main(argv: list[str] | None = None) -> int:
    """Plan to a goal, generate the walk, optionally render frames, and PD-replay it."""
    parser = argparse.ArgumentParser(prog="python -m biped.playback", description=main.__doc__)
    parser.add_argument("--goal", type=float, nargs=3, default=(0.6, 0.3, 0.5), metavar=("X", "Y", "THETA"))
    parser.add_argument("--dataset", type=Path, default=None, help="replay walks of this dataset instead")
    parser.add_argument("--walks", type=int, default=20, help="dataset walks to PD-replay (default 20)")
    parser.add_argument("--frames", type=Path, default=None, help="render kinematic frames into this dir")
    args = parser.parse_args(argv)
    if args.dataset is not None:
        from reference.dataset import load_dataset

        ds = load_dataset(args.dataset)
        results = [pd_replay((ds, i)) for i in range(min(args.walks, ds.n_trajectories))]
        survived = np.array([r.survived_s for r in results])
        ref = np.array([r.reference_s for r in results])
        fell = sum(r.fell for r in results)
        print(
            f"PD replay of {len(results)} walks at the scene gains: {fell} fell; survived "
            f"{survived.mean():.2f} s on average (median {np.median(survived):.2f} s) of walks lasting "
            f"{ref.mean():.2f} s (+1 s hold)"
        )
        if args.frames is not None:
            print("\n".join(str(p) for p in kinematic_frames((ds, 0), args.frames)))
        return 0
    from reference.footsteps import plan
    from reference.walk import generate_walk

    walk = generate_walk(plan((0.0, 0.0, 0.0), args.goal))
    if args.frames is not None:
        paths = kinematic_frames(walk, args.frames)
        print(f"wrote {len(paths)} images to {args.frames}")
    result = pd_replay(walk)
    state = f"fell ({result.reason}) at {result.survived_s:.2f} s" if result.fell else "stayed up"
    print(
        f"PD replay ({walk.duration:.2f} s walk + 1 s hold): {state}; trunk height min "
        f"{result.trunk_height_min:.3f} m, tilt max {math.degrees(result.tilt_max):.1f} deg, "
        f"drift {100 * result.drift_xy:.1f} cm, joint RMS {result.joint_rms:.3f} rad"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
