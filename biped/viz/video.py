"""Offscreen rendering of MuJoCo states: MP4 videos (imageio-ffmpeg) and PNG frames with a montage strip.

MuJoCo reads ``MUJOCO_GL`` when it first loads its GL layer; ``biped/__init__.py`` sets ``egl`` on a
machine without a display (Mesa's software EGL works headless).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from biped.core.progress import progress_iter
from biped.core.robots import Robot
from biped.eval.trace import reference_arrays
from biped.model.scene import load_scene
from biped.viz.overlay import VideoOverlay, add_overlay_geoms, draw_caption


def offscreen_renderer(model: mujoco.MjModel, width: int, height: int) -> mujoco.Renderer:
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


def render_video(
    model: Any,
    qpos: np.ndarray,
    path: str | Path,
    fps: int = 50,
    every: int = 2,
    size: tuple[int, int] = (360, 480),
    overlay: VideoOverlay | None = None,
) -> Path:
    """Render ``qpos`` frames (``(T, nq)``, one per ``1/fps`` s) to an MP4, following the trunk.

    Shadows and reflections are off: with Mesa's software EGL they cost 4x the rest of a frame.

    Args:
        model: The ``MjModel`` (the scene).
        qpos: MuJoCo positions per frame.
        path: Output MP4.
        fps: Rate of ``qpos`` [Hz].
        every: Render every ``every``-th frame (the video plays at ``fps / every``).
        size: ``(height, width)`` [px].
        overlay: Obstacles, planned footsteps and per-frame captions to draw (:mod:`biped.viz.overlay`).

    Raises:
        RuntimeError: No offscreen OpenGL backend (one line).
    """
    import imageio_ffmpeg

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    # the encoder writes a temporary file beside the target, renamed once complete (never half a video);
    # creating it first turns an unwritable folder into one clear OSError before ffmpeg starts
    tmp = path.with_name(f".{path.stem}.{os.getpid()}.tmp{path.suffix}")
    tmp.touch()
    renderer = offscreen_renderer(model, size[1], size[0])
    data = mujoco.MjData(model)
    camera = mujoco.MjvCamera()
    camera.distance, camera.azimuth, camera.elevation = 3.0, 140.0, -15.0
    writer = imageio_ffmpeg.write_frames(str(tmp), (size[1], size[0]), fps=max(1, fps // every), quality=7,
                                         macro_block_size=8)
    writer.send(None)
    complete, sent = False, 0
    try:
        captions = overlay.captions[::every] if overlay is not None and overlay.captions is not None else None
        for i, frame in enumerate(progress_iter(qpos[::every], f"video {path.name}", "frame")):
            data.qpos[:] = frame
            mujoco.mj_forward(model, data)
            camera.lookat[:] = [frame[0], frame[1], 0.6]
            renderer.update_scene(data, camera)
            renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = False
            renderer.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = False
            if overlay is not None:
                add_overlay_geoms(renderer.scene, overlay)
            pixels = renderer.render()
            if captions is not None:
                pixels = draw_caption(pixels, captions[i])
            writer.send(np.ascontiguousarray(pixels))
            sent += 1
        complete = True
    finally:
        writer.close()
        renderer.close()
        if complete:  # ffmpeg reports a full disk on its stderr only: the file itself must hold every frame
            complete = _frames_in(tmp) == sent
        if complete:
            os.replace(tmp, path)
        else:
            tmp.unlink(missing_ok=True)
    if not complete:
        raise OSError(f"{path}: the video encoder wrote fewer than the {sent} frames (disk full?); nothing written")
    return path


def _frames_in(path: Path) -> int:
    """Frames a video file holds as ffmpeg reads it back (0: unreadable or truncated)."""
    import imageio_ffmpeg

    try:
        return int(imageio_ffmpeg.count_frames_and_secs(str(path))[0])
    except (RuntimeError, OSError, ValueError):
        return 0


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
    *,
    robot: Robot,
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
        robot: The robot the reference was made for (its scene is drawn).

    Returns:
        The frame paths (``frame_0000.png`` …), then the montage if written.

    Raises:
        RuntimeError: No offscreen GL backend.
    """
    from PIL import Image

    qpos, _, _, _ = reference_arrays(reference)
    model = load_scene(robot=robot)
    data = mujoco.MjData(model)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    renderer = offscreen_renderer(model, width, height)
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
