"""Checkpoint files: written atomically, loaded without running code, the newest readable one found.

A checkpoint is a ``torch.save`` of nested dicts of tensors, numpy arrays and plain Python values. It is
read with ``torch.load(weights_only=True)``: torch's restricted unpickler, which builds only tensors,
containers and the globals of :data:`SAFE_GLOBALS` (the numpy array reconstructors). A crafted file that
asks for any other global (``os.system``, a class with a ``__reduce__``) is refused with a one-line
:class:`CheckpointError` before anything is built; nothing in it runs. Before that, the CRC-32 of every
member of the zip archive is checked (torch does not), so a bit flipped on disk or in transfer is a
clear error instead of silently damaged weights.

Writes serialise to memory first, check the free space of the target file system, write a temporary file
beside the target, ``fsync`` it and rename it into place, so a crash, a kill or a full disk leaves either
the old file set or the new one, never a partial file under a checkpoint's name.
"""

from __future__ import annotations

import io
import os
import shutil
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
import torch

CHECKPOINT_FORMAT = "biped-omni-checkpoint"
CHECKPOINT_VERSION = 1
CHECKPOINT_KEYS = ("format", "version", "algo_name", "algo", "parts", "env", "runner", "config")
#: Learner entries a weights file keeps: networks, normaliser and ϑ; no optimiser, rollout, replay or env state.
WEIGHT_KEYS = ("model", "actor", "critic", "critic_target", "normalizer", "log_alpha")
WEIGHTS_FORMAT = "biped-omni-weights"
#: What a run started from another run's checkpoint takes over: the weights and the optimiser moments.
INIT_KEYS = (*WEIGHT_KEYS, "optimizer", "actor_optimizer", "critic_optimizer", "alpha_optimizer", "learning_rate")
#: The only globals a checkpoint may name: numpy's array and scalar reconstructors (data, no behaviour).
#: ``bytes`` comes from numpy's pickled dtypes and random-generator states.
_multiarray = (np._core if hasattr(np, "_core") else np.core).multiarray  # numpy 2 / numpy 1.26
SAFE_GLOBALS = (_multiarray._reconstruct, _multiarray.scalar, np.ndarray, np.dtype, bytes,
                *{type(np.dtype(c)) for c in "?bBhHiIlLqQefdgFDGSUV"})
#: Free space kept beyond a file's own size when writing [bytes].
FREE_SPACE_MARGIN = 16 * 2**20


class CheckpointError(ValueError):
    """A checkpoint file that cannot be used; the message names the file and the problem."""


def _reason(err: BaseException) -> str:
    text = str(err).strip()
    return " ".join(text.split())[:200] if text else type(err).__name__


def _fsync_folder(folder: Path) -> None:
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:  # a platform or file system without folder handles: the rename is still atomic
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def write_atomic_bytes(data: bytes, path: Path | str) -> Path:
    """Write ``data`` to ``path`` through a temporary file, ``fsync`` and rename (no partial file, ever).

    Raises ``OSError`` (one line naming the file) when the file system lacks the space for it plus
    :data:`FREE_SPACE_MARGIN`, or when the write fails; the temporary file is removed either way.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    free = shutil.disk_usage(path.parent).free
    if free < len(data) + FREE_SPACE_MARGIN:
        raise OSError(f"{path}: not enough free space ({free / 2**20:.0f} MiB free, "
                      f"{(len(data) + FREE_SPACE_MARGIN) / 2**20:.0f} MiB needed); nothing was written")
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with tmp.open("wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
        _fsync_folder(path.parent)  # the rename itself survives a power cut
    except BaseException as err:
        tmp.unlink(missing_ok=True)
        if isinstance(err, OSError):
            raise OSError(f"{path}: cannot write ({err.strerror or _reason(err)}); the previous file is kept") from None
        raise
    return path


def remove_temporaries(folder: Path | str) -> list[Path]:
    """Delete the ``.*.tmp`` files a killed writer left in ``folder`` (call it holding the folder's lock)."""
    removed = []
    for tmp in Path(folder).glob(".*.tmp"):
        if tmp.is_file():
            tmp.unlink(missing_ok=True)
            removed.append(tmp)
    return removed


def save_checkpoint(state: dict[str, Any], path: Path | str) -> Path:
    """``torch.save`` ``state`` to ``path`` atomically (:func:`write_atomic_bytes`)."""
    buffer = io.BytesIO()
    torch.save(state, buffer)
    return write_atomic_bytes(buffer.getvalue(), path)


def _damaged_member(path: Path) -> str | None:
    """The first member of a torch zip file whose CRC-32 does not match (torch itself does not check them)."""
    if not zipfile.is_zipfile(path):
        return None  # a legacy or foreign file: the restricted unpickler judges it
    try:
        with zipfile.ZipFile(path) as archive:
            return archive.testzip()
    except (zipfile.BadZipFile, OSError, EOFError, ValueError, NotImplementedError) as err:
        return f"the archive ({_reason(err)})"


def safe_load(path: Path | str, what: str = "checkpoint") -> Any:
    """``torch.load`` with ``weights_only=True`` and :data:`SAFE_GLOBALS`: one-line errors naming the file."""
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"{what} {path}: not found")
    if path.stat().st_size == 0:
        raise CheckpointError(f"{what} {path}: empty file (0 bytes)")
    damaged = _damaged_member(path)
    if damaged:
        raise CheckpointError(f"{what} {path}: corrupt (checksum mismatch in {damaged})")
    try:
        with torch.serialization.safe_globals(list(SAFE_GLOBALS)):
            return torch.load(path, map_location="cpu", weights_only=True)
    except Exception as err:  # noqa: BLE001 - torch raises many types for a damaged or crafted file
        text = _reason(err)
        if "Unsupported global" in text or "Unsupported operand" in text:
            detail = text[text.index("Unsupported"):].split(" was not")[0]
            raise CheckpointError(f"{what} {path}: refused: it needs code to load ({detail}); only tensors, "
                                  "numpy arrays and plain values are loaded (a file from an older version or "
                                  "another tool is not read)") from None
        raise CheckpointError(f"{what} {path}: truncated or corrupt ({text[:160]})") from None


def load_checkpoint(path: Path | str) -> dict[str, Any]:
    """Read a checkpoint safely and check its format, version and keys (one-line errors naming the file)."""
    return _checked_checkpoint(safe_load(path), path)


def load_networks(path: Path | str) -> dict[str, Any]:
    """Read a checkpoint or a weights file of :func:`save_weights` (read once, checked as what it says it is)."""
    data = safe_load(path)
    if isinstance(data, dict) and data.get("format") == WEIGHTS_FORMAT:
        return _checked_weights(data, path)
    return _checked_checkpoint(data, path)


def _checked_checkpoint(data: Any, path: Path | str) -> dict[str, Any]:
    """``data`` if it is a complete checkpoint of this version (one-line errors naming ``path``)."""
    if not isinstance(data, dict) or data.get("format") != CHECKPOINT_FORMAT:
        raise CheckpointError(f"checkpoint {path}: not a {CHECKPOINT_FORMAT} file")
    missing = [key for key in CHECKPOINT_KEYS if key not in data]
    if missing:
        raise CheckpointError(f"checkpoint {path}: missing key '{missing[0]}'")
    if data["version"] != CHECKPOINT_VERSION:
        raise CheckpointError(f"checkpoint {path}: version {data['version']}, expected {CHECKPOINT_VERSION}")
    bad = first_non_finite(data["algo"], "algo")  # the learner's; a part may hold NaN for "not seen yet"
    if bad is not None:
        raise CheckpointError(f"checkpoint {path}: non-finite values in '{bad}' (a diverged run's weights are "
                              "neither resumed nor shipped)")
    return data


def first_non_finite(tree: Any, prefix: str = "") -> str | None:  # noqa: ANN401 - nested dicts and lists
    """The dotted path of the first floating tensor or array holding NaN or ±inf in ``tree`` (None: all finite)."""
    stack = [(prefix, tree)]
    while stack:
        path, item = stack.pop()
        if isinstance(item, dict):
            stack.extend((f"{path}.{k}" if path else str(k), v) for k, v in item.items())
        elif isinstance(item, (list, tuple)):
            stack.extend((f"{path}[{i}]", v) for i, v in enumerate(item))
        elif torch.is_tensor(item) and item.is_floating_point() and not bool(torch.isfinite(item).all()):
            return path
        elif isinstance(item, np.ndarray) and item.dtype.kind == "f" and not np.isfinite(item).all():
            return path
    return None


def checkpoint_files(run_dir: Path | str) -> list[Path]:
    """A run folder's ``checkpoints/ckpt_*.pt``, oldest first (the names sort by iteration)."""
    return sorted((Path(run_dir) / "checkpoints").glob("ckpt_*.pt"))


def latest_checkpoint(run_dir: Path | str) -> Path | None:
    """The newest ``checkpoints/ckpt_*.pt`` of a run folder, or None."""
    files = checkpoint_files(run_dir)
    return files[-1] if files else None


def newest_readable_checkpoint(run_dir: Path | str, set_aside: bool = True
                               ) -> tuple[Path, dict[str, Any], list[str]] | None:
    """The newest checkpoint of ``run_dir`` that loads, its content, and why each newer one was skipped.

    With ``set_aside`` (the run itself, resuming) each unreadable newer file is renamed to ``<name>.corrupt``
    (kept for inspection, never pruned into the good ones' place); a reader (``biped ship``) leaves them.
    None when the run has no checkpoint, neither readable nor set aside; :class:`CheckpointError` when none
    loads, or when only set-aside ones are left (a run is never started over on top of them).
    """
    skipped: list[str] = []
    files = checkpoint_files(run_dir)
    for path in reversed(files):
        try:
            return path, load_checkpoint(path), skipped
        except CheckpointError as err:
            skipped.append(str(err))
            if set_aside:
                path.replace(path.with_name(path.name + ".corrupt"))
    if files:
        raise CheckpointError(f"{Path(run_dir) / 'checkpoints'}: no readable checkpoint ({skipped[0]})")
    corrupt = sorted((Path(run_dir) / "checkpoints").glob("ckpt_*.pt.corrupt"))
    if corrupt:
        raise CheckpointError(f"{Path(run_dir) / 'checkpoints'}: only set-aside checkpoints ({corrupt[-1].name} "
                              f"and {len(corrupt) - 1} more); not starting the run over on top of them: move "
                              "them away to start again")
    return None


def save_weights(data: dict[str, Any], path: Path | str) -> Path:
    """Write the networks (and normaliser) of checkpoint content ``data`` to ``path`` atomically.

    Keeps :data:`WEIGHT_KEYS` of the learner's state, the algorithm name, the run config and the sample count:
    the small file a policy ships with, not a resume point (``biped train --resume`` needs the checkpoint).
    """
    weights = {k: v for k, v in data["algo"].items() if k in WEIGHT_KEYS}
    if not weights:
        raise CheckpointError(f"checkpoint: no network weights (none of {', '.join(WEIGHT_KEYS)})")
    return save_checkpoint({"format": WEIGHTS_FORMAT, "version": CHECKPOINT_VERSION, "algo_name": data["algo_name"],
                            "algo": weights, "samples": int(data["runner"]["samples"]), "config": data["config"]},
                           path)


def load_weights(path: Path | str) -> dict[str, Any]:
    """Read a weights file of :func:`save_weights` safely (one-line errors naming the file)."""
    return _checked_weights(safe_load(path, "weights file"), path)


def _checked_weights(data: Any, path: Path | str) -> dict[str, Any]:
    """``data`` if it is a weights file's content (one-line error naming ``path``)."""
    if not isinstance(data, dict) or data.get("format") != WEIGHTS_FORMAT or "algo" not in data:
        raise CheckpointError(f"weights file {path}: not a {WEIGHTS_FORMAT} file")
    bad = first_non_finite(data["algo"], "algo")
    if bad is not None:
        raise CheckpointError(f"weights file {path}: non-finite values in '{bad}'")
    return data
