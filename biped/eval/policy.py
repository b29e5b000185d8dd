"""A trained policy as a callable: an exported ``policy.onnx`` on onnxruntime, and where to find it and its task."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np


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




def check_policy(policy: Callable[[np.ndarray], np.ndarray], obs: np.ndarray, action_dim: int) -> None:
    """One-line errors for a policy whose input or output size does not fit the task."""
    obs_dim = getattr(policy, "obs_dim", obs.shape[1])
    where = getattr(policy, "path", "policy")
    if obs_dim != obs.shape[1]:
        raise ValueError(
            f"{where}: policy expects {obs_dim} observations, the task gives {obs.shape[1]} "
            "(policy and task config do not match)"
        )
    out = np.asarray(policy(obs))
    if out.shape != (obs.shape[0], action_dim):
        raise ValueError(f"{where}: policy outputs shape {out.shape[1:]}, the task needs ({action_dim},) actions")


