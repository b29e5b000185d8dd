"""Run a policy (ONNX) in MuJoCo and render it offscreen to an MP4 (``biped play``)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from biped.task import InitialStates, OmniWalkTask, config_from_dict


class OnnxPolicy:
    """An exported ``policy.onnx`` (raw observation → action, normaliser inside) on onnxruntime."""

    def __init__(self, path: Path | str) -> None:
        import onnxruntime

        self.path = Path(path)
        if not self.path.is_file():
            raise FileNotFoundError(f"{self.path}: policy file not found")
        try:
            self.session = onnxruntime.InferenceSession(str(self.path), providers=["CPUExecutionProvider"])
        except Exception as err:  # noqa: BLE001 - onnxruntime raises its own exception types
            raise ValueError(f"{self.path}: not a loadable ONNX policy ({str(err).splitlines()[0][:120]})") from None
        self.obs_dim = int(self.session.get_inputs()[0].shape[1])

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        """Actions for ``(N, obs_dim)`` observations."""
        if obs.shape[1] != self.obs_dim:
            raise ValueError(f"{self.path}: policy expects {self.obs_dim} observations, the task gives {obs.shape[1]}")
        return self.session.run(None, {"obs": obs.astype(np.float32)})[0]


def resolve_policy(path: Path | str) -> tuple[Path, dict[str, Any]]:
    """A policy file, or a run / policy folder holding ``policy.onnx`` (and its ``config.json``)."""
    path = Path(path)
    if path.is_dir():
        path = path / "policy.onnx"
    config_path = path.parent / "config.json"
    task_cfg = json.loads(config_path.read_text()).get("task", {}) if config_path.is_file() else {}
    return path, task_cfg


def rollout_policy(policy: OnnxPolicy, task_overrides: dict[str, Any], steps: int, command: np.ndarray | None,
                   seed: int = 0) -> tuple[OmniWalkTask, np.ndarray, dict[str, np.ndarray]]:
    """One robot for ``steps`` policy steps; returns the task, qpos per step and per-step records."""
    keep = {k: v for k, v in task_overrides.items() if k not in ("num_envs", "nthread", "seed", "episode_steps")}
    cfg = config_from_dict({**keep, "num_envs": 1, "nthread": 1, "seed": seed, "episode_steps": steps + 1,
                            "reference_dataset": None})
    task = OmniWalkTask(cfg)
    if command is not None:
        init = task.default_initial_states(1)
        init = InitialStates(init.qpos, init.qvel, np.asarray(command, dtype=np.float64)[None], init.gait_time)
        obs = task.reset(initial_states=init)
    else:
        obs = task.reset()
    qpos, records = [task.sim.qpos[0].copy()], {"command": [], "tracking_abs_err": [], "fell": []}
    for _ in range(steps):
        obs, _, terminated, _, info = task.step(policy(obs))
        qpos.append(task.sim.qpos[0].copy())
        records["command"].append(task.command[0].copy())
        records["tracking_abs_err"].append(info["tracking_abs_err"][0])
        records["fell"].append(bool(terminated[0]))
    return task, np.array(qpos), {k: np.array(v) for k, v in records.items()}


def render_video(
    model: Any,
    qpos: np.ndarray,
    path: str | Path,
    fps: int = 50,
    every: int = 2,
    size: tuple[int, int] = (360, 480),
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

    Raises:
        RuntimeError: No offscreen OpenGL backend (one line).
    """
    import imageio_ffmpeg
    import mujoco

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        renderer = mujoco.Renderer(model, *size)
    except Exception as err:  # noqa: BLE001 - MuJoCo raises FatalError without a GL platform
        raise RuntimeError(f"cannot render {path}: no OpenGL backend (set MUJOCO_GL=egl): {err}") from None
    data = mujoco.MjData(model)
    camera = mujoco.MjvCamera()
    camera.distance, camera.azimuth, camera.elevation = 3.0, 140.0, -15.0
    writer = imageio_ffmpeg.write_frames(str(path), (size[1], size[0]), fps=max(1, fps // every), quality=7,
                                         macro_block_size=8)
    writer.send(None)
    try:
        for frame in qpos[::every]:
            data.qpos[:] = frame
            mujoco.mj_forward(model, data)
            camera.lookat[:] = [frame[0], frame[1], 0.6]
            renderer.update_scene(data, camera)
            renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = False
            renderer.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = False
            writer.send(np.ascontiguousarray(renderer.render()))
    finally:
        writer.close()
        renderer.close()
    return path

