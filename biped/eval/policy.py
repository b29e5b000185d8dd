"""A trained policy as a callable: an exported ``policy.onnx`` on onnxruntime, and where to find it and its task."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from biped.core.io import read_json, sha256_file
from biped.core.robots import UNNAMED_ROBOT, Robot, check_same_robot, get_robot, recorded_robot

#: Largest |action| a sound policy outputs: the task clips to [-1, 1], and a network whose outputs go far
#: beyond (a bit-damaged file gives 1e35) is broken, not ambitious.
MAX_ABS_ACTION = 100.0


#: The ONNX operators a policy may use: feed-forward networks, their normalisers and squashing. Control flow
#: (``Loop``, ``If``, ``Scan``), custom domains and anything else are refused before onnxruntime runs it (a
#: ``Loop`` of 2^62 trips would spin forever inside a call).
POLICY_OPS = frozenset({
    "Abs", "Add", "BatchNormalization", "Cast", "Clip", "Concat", "Constant", "Div", "Elu", "Exp", "Flatten",
    "Gather", "Gemm", "Identity", "LayerNormalization", "LeakyRelu", "Log", "MatMul", "Max", "Min", "Mul", "Neg",
    "Pow", "ReduceMean", "Relu", "Reshape", "Selu", "Shape", "Sigmoid", "Slice", "Softplus", "Split", "Sqrt",
    "Squeeze", "Sub", "Tanh", "Transpose", "Unsqueeze", "Where",
})


def check_policy_graph(path: Path) -> None:
    """Refuse an ONNX file whose graph uses an operator outside :data:`POLICY_OPS` or a subgraph (one line)."""
    import onnx

    try:
        model = onnx.load(str(path), load_external_data=False)
    except Exception as err:  # noqa: BLE001 - protobuf's and onnx's own exception types
        raise ValueError(f"{path}: not a loadable ONNX policy ({' '.join(str(err).split())[:120]})") from None
    for node in model.graph.node:
        subgraph = any(a.type in (onnx.AttributeProto.GRAPH, onnx.AttributeProto.GRAPHS) for a in node.attribute)
        if node.domain not in ("", "ai.onnx") or node.op_type not in POLICY_OPS or subgraph:
            raise ValueError(f"{path}: the policy uses the ONNX operator {node.domain or 'ai.onnx'}.{node.op_type}, "
                             "which a feed-forward policy does not (control flow and custom operators are not run)")


class OnnxPolicy:
    """An exported ``policy.onnx`` (raw observation → action, normaliser inside) on onnxruntime.

    Every call checks the actions: NaN, inf or ``|a| >`` :data:`MAX_ABS_ACTION` is a one-line ``ValueError``
    naming the file (a damaged policy is never evaluated as if it were one).
    """

    def __init__(self, path: Path | str) -> None:
        import onnxruntime

        self.path = Path(path)
        if not self.path.is_file():
            raise FileNotFoundError(f"{self.path}: policy file not found")
        check_policy_graph(self.path)
        try:
            self.session = onnxruntime.InferenceSession(str(self.path), providers=["CPUExecutionProvider"])
        except Exception as err:  # noqa: BLE001 - onnxruntime raises its own exception types
            raise ValueError(f"{self.path}: not a loadable ONNX policy ({str(err).splitlines()[0][:120]})") from None
        inputs = self.session.get_inputs()
        if len(inputs) != 1 or len(inputs[0].shape) != 2 or not isinstance(inputs[0].shape[1], int):
            raise ValueError(f"{self.path}: not a policy (expects one (batch, obs_dim) input)")
        self.obs_dim, self._input = int(inputs[0].shape[1]), inputs[0].name

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        """Actions for ``(N, obs_dim)`` observations."""
        if obs.shape[1] != self.obs_dim:
            raise ValueError(f"{self.path}: policy expects {self.obs_dim} observations, the task gives {obs.shape[1]}")
        actions = self.session.run(None, {self._input: obs.astype(np.float32)})[0]
        peak = float(np.max(np.abs(actions))) if actions.size else 0.0
        if not np.isfinite(peak) or peak > MAX_ABS_ACTION:
            raise ValueError(f"{self.path}: the policy outputs broken actions (max |a| = {peak:.3g}, a sound one "
                             f"stays within {MAX_ABS_ACTION:g}; the file may be damaged)")
        return actions


def _check_recorded_hashes(onnx_path: Path) -> None:
    """Refuse a policy whose files are not the ones its ``summary.json`` recorded (``files_sha256``).

    ``biped ship`` and ``biped train`` record them; a policy.onnx with flipped bytes or rescaled weights (a
    damaged copy, an edit) then fails here in one line instead of playing. A folder without the record
    (a hand-made one) is not checked.
    """
    summary_path = onnx_path.parent / "summary.json"
    if not summary_path.is_file():
        return
    summary = read_json(summary_path)
    recorded = summary.get("files_sha256") if isinstance(summary, dict) else None
    if not isinstance(recorded, dict):
        return
    for name, digest in recorded.items():
        file = onnx_path.parent / str(name)
        if name in ("policy.onnx", "config.json") and (not file.is_file() or sha256_file(file) != digest):
            raise ValueError(f"{file}: not the file {summary_path.name} recorded when it was written (sha256 "
                             f"{str(digest)[:12]}…): changed or damaged since; ship it again (a run's own: resume "
                             "the run, which exports it anew)")


def resolve_policy(path: Path | str, robot: Robot | None = None) -> tuple[Path, dict[str, Any], Robot]:
    """A policy file, or a run / policy folder holding ``policy.onnx`` (and its ``config.json``), its task, its robot.

    The task config names the robot the policy was trained for (the built-in one for policies older than
    robot configs); ``config.json``'s ``robot`` block also records its content hash. The robot is loaded here,
    the policy's edge: ``robot`` if given (it must be the policy's), else the one the policy records.

    Raises:
        ValueError: ``robot`` is given and is not the policy's, or the policy's robot's model files changed
            since it was trained (one line).
    """
    path = Path(path)
    if path.is_dir():
        path = path / "policy.onnx"
    config_path = path.parent / "config.json"
    if config_path.exists() and not config_path.is_file():
        raise ValueError(f"{config_path}: not a regular file (a FIFO or device), not read")
    if not config_path.is_file():
        unnamed = get_robot(UNNAMED_ROBOT)  # a bare policy file is the format's unnamed robot's
        if robot is not None and robot != unnamed:
            raise ValueError(f"{path}: no config.json beside the policy to say which robot it is for")
        return path, {}, unnamed
    _check_recorded_hashes(path)
    config = read_json(config_path)
    if not isinstance(config, dict) or "task" not in config:
        raise ValueError(f"{config_path}: no 'task' (the task the policy was trained on); a policy folder's "
                         "config.json is the run's, as biped ship writes it")
    task_cfg = config["task"]
    if not isinstance(task_cfg, dict):
        raise ValueError(f"{config_path}: 'task' must be an object")
    recorded = config.get("robot", {})
    name = task_cfg.get("robot", UNNAMED_ROBOT)
    hash_ = recorded.get("hash") if isinstance(recorded, dict) else None
    files = recorded.get("files") if isinstance(recorded, dict) else None
    known = recorded_robot(name, recorded.get("config") if isinstance(recorded, dict) else None)
    loaded = robot if robot is not None else get_robot(known)
    check_same_robot(f"policy {path}", name, hash_, loaded, files)
    return path, task_cfg, loaded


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


