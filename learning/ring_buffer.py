"""Transition storage: the fields a transition has, and a fixed-capacity FIFO ring buffer of them.

Every replay (:mod:`learning.replay`) keeps its transitions in :class:`RingBuffer` s: preallocated float32
arrays, one per field, so adding and sampling never allocate per transition. A transition has the
:data:`CORE_FIELDS` and any extra fields a learner declares (e.g. the n-step ``discount``,
:mod:`learning.nstep`).
"""

from __future__ import annotations

import numbers
from collections.abc import Mapping
from typing import Any

import numpy as np

from learning.validation import check_int

#: Fields every transition has, with their per-transition shapes relative to (obs_dim, act_dim).
CORE_FIELDS = ("obs", "action", "reward", "next_obs", "done", "time_out")


def as_float32(x: Any) -> np.ndarray:
    """Numpy float32 view/copy of a numpy array or a (possibly CUDA) torch tensor."""
    if hasattr(x, "detach"):  # torch.Tensor, without importing torch
        x = x.detach().cpu().numpy()
    return np.asarray(x, dtype=np.float32)


def require_keys(state: Mapping[str, Any], keys: tuple[str, ...], where: str) -> None:
    """Raise ``ValueError`` naming ``where`` and the first of ``keys`` that ``state`` lacks."""
    for key in keys:
        if key not in state:
            raise ValueError(f"{where}: missing key {key!r}")


def transition_fields(
    obs_dim: int, act_dim: int, extra_fields: Mapping[str, int | tuple[int, ...]] | None = None
) -> dict[str, tuple[int, ...]]:
    """Per-transition shapes of the stored fields: the core six plus ``extra_fields``.

    An extra field given as an int ``k`` has shape ``(k,)``; ``()`` is a scalar per transition.
    """
    check_int("transition_fields", "obs_dim", obs_dim, 1)
    check_int("transition_fields", "act_dim", act_dim, 1)
    fields: dict[str, tuple[int, ...]] = {
        "obs": (int(obs_dim),),
        "action": (int(act_dim),),
        "reward": (),
        "next_obs": (int(obs_dim),),
        "done": (),
        "time_out": (),
    }
    for name, shape in (extra_fields or {}).items():
        if name in fields:
            raise ValueError(f"transition_fields: extra field {name!r} clashes with a core field")
        shape = (shape,) if isinstance(shape, numbers.Integral) else tuple(shape)
        if any(isinstance(s, bool) or not isinstance(s, numbers.Integral) or s < 1 for s in shape):
            raise ValueError(f"transition_fields: extra field {name!r} needs a shape of positive ints, got {shape}")
        fields[str(name)] = tuple(int(s) for s in shape)
    return fields


class RingBuffer:
    """Fixed-capacity FIFO store of transitions in preallocated float32 arrays.

    Adding a batch of m rows is equivalent to adding them one at a time: row j of the batch lands at
    ``(ptr + j) % capacity`` and, once full, the oldest rows are overwritten first. Used for both
    pools of :class:`HeteroReplay`, its filter unit, and :class:`UniformReplay`.
    """

    def __init__(self, fields: Mapping[str, tuple[int, ...]], capacity: int) -> None:
        check_int("RingBuffer", "capacity", capacity, 1)
        self.fields = {k: tuple(v) for k, v in fields.items()}
        self.capacity = int(capacity)
        self.data = {k: np.zeros((self.capacity, *shape), dtype=np.float32) for k, shape in self.fields.items()}
        self.ptr = 0  # next row to write
        self.size = 0

    @property
    def nbytes(self) -> int:
        """Bytes held by the preallocated arrays."""
        return sum(a.nbytes for a in self.data.values())

    def add(self, batch: Mapping[str, np.ndarray], n: int) -> None:
        """Append ``n`` rows; ``batch`` must hold every field as float32 of shape ``(n, *shape)``."""
        if n == 0:
            return
        j = np.arange(max(0, n - self.capacity), n)  # rows that survive this add
        idx = (self.ptr + j) % self.capacity
        for k, arr in self.data.items():
            arr[idx] = batch[k][j]
        self.ptr = (self.ptr + n) % self.capacity
        self.size = min(self.size + n, self.capacity)

    def take(self, idx: np.ndarray) -> dict[str, np.ndarray]:
        """Rows ``idx`` (storage order, each < ``size``) of every field, as new arrays."""
        return {k: arr[idx] for k, arr in self.data.items()}

    def view(self) -> dict[str, np.ndarray]:
        """The filled rows in storage order (views, not copies)."""
        return {k: arr[: self.size] for k, arr in self.data.items()}

    def oldest_first(self) -> dict[str, np.ndarray]:
        """The filled rows from oldest to newest (copies)."""
        start = self.ptr if self.size == self.capacity else 0
        return self.take((start + np.arange(self.size)) % self.capacity)

    def clear(self) -> None:
        """Forget all rows (the memory stays allocated)."""
        self.ptr = 0
        self.size = 0

    def state_dict(self) -> dict[str, Any]:
        """Capacity, pointers and copies of the filled rows."""
        return {
            "capacity": self.capacity,
            "ptr": self.ptr,
            "size": self.size,
            "data": {k: arr[: self.size].copy() for k, arr in self.data.items()},
        }

    def load_state_dict(self, state: Mapping[str, Any], where: str = "RingBuffer") -> None:
        """Restore from :meth:`state_dict`; capacity and field shapes must match this buffer."""
        require_keys(state, ("capacity", "ptr", "size", "data"), where)
        if int(state["capacity"]) != self.capacity:
            raise ValueError(f"{where}: 'capacity' {state['capacity']} != configured {self.capacity}")
        size, ptr = int(state["size"]), int(state["ptr"])
        if not (0 <= size <= self.capacity and 0 <= ptr < self.capacity):
            raise ValueError(f"{where}: 'size'/'ptr' out of range for capacity {self.capacity}")
        data = state["data"]
        require_keys(data, tuple(self.fields), f"{where}.data")
        for k, shape in self.fields.items():
            if np.shape(data[k]) != (size, *shape):
                raise ValueError(f"{where}.data: {k!r} must have shape {(size, *shape)}, got {np.shape(data[k])}")
        for k, arr in self.data.items():
            arr[:size] = data[k]
            arr[size:] = 0.0
        self.size, self.ptr = size, ptr
