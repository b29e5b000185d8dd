"""ONNX export of a policy (normaliser inside), verified against torch in onnxruntime."""

from __future__ import annotations

import os
import warnings
from pathlib import Path

import numpy as np
import torch


def export_onnx(policy: torch.nn.Module, obs_dim: int, path: Path | str) -> Path:
    """Write ``policy`` (raw observation ``(B, obs_dim)`` → action ``(B, A)``) to ``path`` as ONNX, atomically.

    The export goes to a temporary file beside ``path`` that replaces it only when complete.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    policy = policy.cpu().eval()
    try:
        _export(policy, obs_dim, tmp)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return path


def _export(policy: torch.nn.Module, obs_dim: int, path: Path) -> None:
    with warnings.catch_warnings():
        # torch 2.9+ prefers the torch.export-based exporter, which needs onnxscript; the TorchScript one
        # is enough for an MLP and needs nothing extra.
        warnings.simplefilter("ignore", DeprecationWarning)
        torch.onnx.export(
            policy,
            (torch.zeros(1, obs_dim),),
            str(path),
            dynamo=False,
            input_names=["obs"],
            output_names=["action"],
            dynamic_axes={"obs": {0: "batch"}, "action": {0: "batch"}},
            opset_version=17,
        )


def verify_onnx(policy: torch.nn.Module, path: Path | str, obs_dim: int, samples: int = 1000, seed: int = 0,
                obs_scale: float = 3.0) -> float:
    """Max |torch − onnxruntime| over ``samples`` random observations (the target is ≤ 1e-5)."""
    import onnxruntime

    rng = np.random.default_rng(seed)
    obs = (rng.standard_normal((samples, obs_dim)) * obs_scale).astype(np.float32)
    session = onnxruntime.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    onnx_out = session.run(["action"], {"obs": obs})[0]
    with torch.no_grad():
        torch_out = policy.cpu().eval()(torch.from_numpy(obs)).numpy()
    return float(np.abs(onnx_out - torch_out).max())
