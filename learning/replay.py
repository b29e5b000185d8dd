"""Heterogeneous experience replay based on Euclidean distance (§4.4, Eq. 11-12), and a uniform baseline.

Reading of §4.4 (see docs/learning-components.md):

* A filter unit F collects every transition of a round (one rollout of the collector).
* At the end of the round each transition i gets the distance to the baseline sample (s_o, a_o)

      d_i = ‖s_i − s_o‖₂ + ‖a_i − a_o‖₂                                        (Eq. 11)

  (the paper's ``min(·)`` around a single expression is read as the plain sum), optionally with the
  state difference divided per dimension by a scale (e.g. the observation std) so that one
  large-valued feature does not dominate. The threshold is the round's mean distance

      φ = (d_1 + … + d_n) / n                                                  (Eq. 12)

  and transitions with d < φ go to the LOW pool, d ≥ φ to the HIGH pool. Both pools are
  fixed-capacity FIFO ring buffers. F is then cleared.
* The baseline of the first round is the first transition of F. After each round it is updated to
  the transition of that round whose distance is closest to φ (``baseline_rule="mean_distance"``,
  a "typical" sample of the round), or, as an alternative reading, to the transition closest to
  the round's mean (state, action) (``baseline_rule="centroid"``).
* A minibatch element comes from the HIGH pool with probability α and from the LOW pool with
  1 − α; if one pool is empty, all elements come from the other.

Everything is vectorised over transitions (no per-transition Python loop). Storage is float32.
Torch tensors are accepted wherever numpy arrays are (they are moved to CPU numpy); this module
does not import torch.
"""

from __future__ import annotations

import numbers
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from learning.ring_buffer import RingBuffer, as_float32, require_keys, transition_fields
from learning.validation import check_finite, check_int

BASELINE_RULES = ("mean_distance", "centroid")


class _TransitionStore:
    """Field schema and batch validation shared by both replays."""

    def __init__(self, obs_dim: int, act_dim: int, extra_fields: Mapping[str, int | tuple[int, ...]] | None) -> None:
        self.fields = transition_fields(obs_dim, act_dim, extra_fields)
        self.obs_dim = int(obs_dim)
        self.act_dim = int(act_dim)

    def _as_batch(self, batch: Mapping[str, Any]) -> tuple[dict[str, np.ndarray], int]:
        """Validate a batch dict and convert it to float32 numpy; returns it and its length."""
        unknown = sorted(set(batch) - set(self.fields))
        if unknown:
            raise ValueError(f"add: unknown field(s) {unknown}; declare extras via extra_fields")
        require_keys(batch, tuple(self.fields), "add")
        out = {k: as_float32(batch[k]) for k in self.fields}
        n = out["obs"].shape[0] if out["obs"].ndim else -1
        for k, shape in self.fields.items():
            if out[k].shape != (n, *shape):
                raise ValueError(f"add: field {k!r} must have shape {(n, *shape)}, got {out[k].shape}")
        return out, n

    def _gather(
        self, from_high: np.ndarray, high: RingBuffer, ih: np.ndarray, low: RingBuffer, il: np.ndarray
    ) -> dict[str, np.ndarray]:
        b = from_high.shape[0]
        out = {}
        for k, shape in self.fields.items():
            arr = np.empty((b, *shape), dtype=np.float32)
            arr[from_high] = high.data[k][ih]
            arr[~from_high] = low.data[k][il]
            out[k] = arr
        return out


def _generator(rng: np.random.Generator | int | None) -> np.random.Generator:
    return rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)


@dataclass(frozen=True)
class HeteroReplayConfig:
    """Sizes and sampling share of the heterogeneous replay (§4.4).

    Attributes:
        low_capacity: transitions kept in the LOW pool (d < φ).
        high_capacity: transitions kept in the HIGH pool (d ≥ φ).
        alpha: ``α``, probability that a minibatch element comes from the HIGH pool.
        max_round_size: capacity of the filter unit F, the most transitions one round may add
            (the paper's 512 steps × 64 envs = 32768).
        baseline_rule: how the baseline sample is updated after a round: ``"mean_distance"`` (the
            transition whose d is closest to φ) or ``"centroid"`` (the one closest to the round's
            mean state and action).

    """

    low_capacity: int = 131_072
    high_capacity: int = 131_072
    alpha: float = 0.6
    max_round_size: int = 32_768
    baseline_rule: str = "mean_distance"

    def __post_init__(self) -> None:
        check_finite(self)
        check_int("HeteroReplayConfig", "low_capacity", self.low_capacity, 1)
        check_int("HeteroReplayConfig", "high_capacity", self.high_capacity, 1)
        if not (isinstance(self.alpha, numbers.Real) and 0.0 <= self.alpha <= 1.0):
            raise ValueError(f"HeteroReplayConfig.alpha must be in [0, 1], got {self.alpha!r}")
        check_int("HeteroReplayConfig", "max_round_size", self.max_round_size, 1)
        if self.baseline_rule not in BASELINE_RULES:
            raise ValueError(
                f"HeteroReplayConfig.baseline_rule must be one of {BASELINE_RULES}, got {self.baseline_rule!r}"
            )


_HETERO_KEYS = ("fields", "low", "high", "filter", "baseline_obs", "baseline_action", "rounds", "added", "last_round")


class HeteroReplay(_TransitionStore):
    """Filter unit F plus LOW/HIGH pools, split by distance to a moving baseline (Eq. 11-12).

    Call :meth:`add` during the rollout, :meth:`end_round` once after it, then :meth:`sample` for the
    updates. Transitions of the current round are not sampleable before :meth:`end_round`.
    """

    def __init__(
        self,
        config: HeteroReplayConfig,
        obs_dim: int,
        act_dim: int,
        extra_fields: Mapping[str, int | tuple[int, ...]] | None = None,
    ) -> None:
        super().__init__(obs_dim, act_dim, extra_fields)
        self.config = config
        self.low = RingBuffer(self.fields, config.low_capacity)
        self.high = RingBuffer(self.fields, config.high_capacity)
        self.filter = RingBuffer(self.fields, config.max_round_size)
        self.baseline_obs: np.ndarray | None = None
        self.baseline_action: np.ndarray | None = None
        self.rounds = 0
        self.added = 0
        self._last_round = self._empty_round_stats()

    @staticmethod
    def _empty_round_stats() -> dict[str, float]:
        nan = float("nan")
        return {
            "round_size": 0.0,
            "phi": nan,
            "high_share": nan,
            "dist_min": nan,
            "dist_max": nan,
            "dist_std": nan,
            "baseline_index": nan,
        }

    def __len__(self) -> int:
        return self.low.size + self.high.size

    def add(self, batch: Mapping[str, Any]) -> None:
        """Put a batch of this round's transitions into the filter unit F.

        Args:
            batch: ``obs (B, obs_dim)``, ``action (B, act_dim)``, ``reward (B,)``,
                ``next_obs (B, obs_dim)``, ``done (B,)``, ``time_out (B,)`` and every declared extra
                field, as numpy arrays or torch tensors.

        """
        arrays, n = self._as_batch(batch)
        if self.filter.size + n > self.filter.capacity:
            raise ValueError(
                f"add: round exceeds max_round_size={self.filter.capacity} "
                f"({self.filter.size} + {n}); call end_round() or raise max_round_size"
            )
        self.filter.add(arrays, n)
        self.added += n

    def _check_scale(self, obs_scale: Any) -> np.ndarray | None:
        if obs_scale is None:
            return None
        scale = as_float32(obs_scale).astype(np.float64)
        if scale.shape != (self.obs_dim,) or not np.all(np.isfinite(scale)) or not np.all(scale > 0):
            raise ValueError(f"end_round: obs_scale must be finite, > 0 and of shape ({self.obs_dim},)")
        return scale

    @staticmethod
    def _distance(
        obs: np.ndarray, act: np.ndarray, s_o: np.ndarray, a_o: np.ndarray, scale: np.ndarray | None
    ) -> np.ndarray:
        """Eq. 11, d_i = ‖(s_i − s_o)/scale‖₂ + ‖a_i − a_o‖₂, computed in float64."""
        ds = obs.astype(np.float64) - s_o
        if scale is not None:
            ds /= scale
        return np.linalg.norm(ds, axis=1) + np.linalg.norm(act.astype(np.float64) - a_o, axis=1)

    def end_round(self, obs_scale: np.ndarray | None = None) -> None:
        """Split F into the pools by Eq. 11-12, update the baseline, clear F. No-op when F is empty.

        Args:
            obs_scale: optional ``(obs_dim,)`` positive per-dimension scale dividing the state
                difference in Eq. 11 (e.g. the running observation std).

        """
        scale = self._check_scale(obs_scale)
        n = self.filter.size
        if n == 0:
            return
        rows = self.filter.view()  # F is cleared every round, so rows [0, n) are in arrival order
        obs, act = rows["obs"], rows["action"]
        if self.baseline_obs is None or self.baseline_action is None:
            self.baseline_obs, self.baseline_action = obs[0].copy(), act[0].copy()  # first round: F's first sample
        d = self._distance(obs, act, self.baseline_obs, self.baseline_action, scale)  # Eq. 11
        phi = float(d.mean())  # Eq. 12
        is_high = d >= phi
        n_high = int(is_high.sum())
        self.high.add({k: v[is_high] for k, v in rows.items()}, n_high)
        self.low.add({k: v[~is_high] for k, v in rows.items()}, n - n_high)

        if self.config.baseline_rule == "mean_distance":
            j = int(np.argmin(np.abs(d - phi)))
        else:  # "centroid": the actual sample nearest to the round's mean (s, a)
            j = int(np.argmin(self._distance(obs, act, obs.mean(axis=0), act.mean(axis=0), scale)))
        self.baseline_obs, self.baseline_action = obs[j].copy(), act[j].copy()

        self._last_round = {
            "round_size": float(n),
            "phi": phi,
            "high_share": n_high / n,
            "dist_min": float(d.min()),
            "dist_max": float(d.max()),
            "dist_std": float(d.std()),
            "baseline_index": float(j),
        }
        self.rounds += 1
        self.filter.clear()

    def sample(self, batch_size: int, rng: np.random.Generator | int | None = None) -> dict[str, np.ndarray]:
        """Minibatch with each element from HIGH w.p. α and from LOW w.p. 1 − α (§4.4).

        The pool of each element is a Bernoulli(α) draw, then indices are uniform within the pool
        (with replacement). If one pool is empty every element comes from the other.

        Args:
            batch_size: number of transitions.
            rng: a ``np.random.Generator`` (advanced in place) or a seed for a fresh one.

        Returns:
            Dict of float32 arrays, one per field, each of leading size ``batch_size``.

        """
        check_int("HeteroReplay.sample", "batch_size", batch_size, 1)
        gen = _generator(rng)
        nl, nh = self.low.size, self.high.size
        if nl + nh == 0:
            raise ValueError("sample: both pools are empty; call end_round() after adding a round")
        if nh == 0:
            from_high = np.zeros(batch_size, dtype=bool)
        elif nl == 0:
            from_high = np.ones(batch_size, dtype=bool)
        else:
            from_high = gen.random(batch_size) < self.config.alpha
        k = int(from_high.sum())
        ih = gen.integers(0, nh, size=k) if k else np.zeros(0, dtype=np.int64)
        il = gen.integers(0, nl, size=batch_size - k) if batch_size - k else np.zeros(0, dtype=np.int64)
        return self._gather(from_high, self.high, ih, self.low, il)

    def memory_bytes(self) -> int:
        """Bytes preallocated for the LOW pool, the HIGH pool and the filter unit."""
        return self.low.nbytes + self.high.nbytes + self.filter.nbytes

    def stats(self) -> dict[str, float]:
        """Scalars for logging: pool sizes, and φ, high share and distance stats of the last round."""
        out = {
            "replay/low_size": float(self.low.size),
            "replay/high_size": float(self.high.size),
            "replay/filter_size": float(self.filter.size),
            "replay/rounds": float(self.rounds),
            "replay/added": float(self.added),
        }
        out.update({f"replay/{k}": v for k, v in self._last_round.items()})
        return out

    def state_dict(self) -> dict[str, Any]:
        """Pools, filter unit, baseline and counters, for a bit-identical resume."""
        return {
            "fields": dict(self.fields),
            "low": self.low.state_dict(),
            "high": self.high.state_dict(),
            "filter": self.filter.state_dict(),
            "baseline_obs": None if self.baseline_obs is None else self.baseline_obs.copy(),
            "baseline_action": None if self.baseline_action is None else self.baseline_action.copy(),
            "rounds": self.rounds,
            "added": self.added,
            "last_round": dict(self._last_round),
        }

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        """Restore from :meth:`state_dict`; a missing key or a mismatching schema is a ValueError."""
        require_keys(state, _HETERO_KEYS, "HeteroReplay.load_state_dict")
        if {k: tuple(v) for k, v in state["fields"].items()} != self.fields:
            raise ValueError(f"HeteroReplay.load_state_dict: 'fields' {state['fields']} != {self.fields}")
        bo, ba = state["baseline_obs"], state["baseline_action"]
        if (bo is None) != (ba is None):
            raise ValueError("HeteroReplay.load_state_dict: 'baseline_obs' and 'baseline_action' must both be set")
        if bo is not None and (np.shape(bo) != (self.obs_dim,) or np.shape(ba) != (self.act_dim,)):
            raise ValueError("HeteroReplay.load_state_dict: 'baseline_obs'/'baseline_action' have the wrong shape")
        require_keys(state["last_round"], tuple(self._empty_round_stats()), "HeteroReplay.load_state_dict.last_round")
        self.low.load_state_dict(state["low"], "HeteroReplay.load_state_dict.low")
        self.high.load_state_dict(state["high"], "HeteroReplay.load_state_dict.high")
        self.filter.load_state_dict(state["filter"], "HeteroReplay.load_state_dict.filter")
        self.baseline_obs = None if bo is None else as_float32(bo).copy()
        self.baseline_action = None if ba is None else as_float32(ba).copy()
        self.rounds = int(state["rounds"])
        self.added = int(state["added"])
        self._last_round = {k: float(state["last_round"][k]) for k in self._empty_round_stats()}


@dataclass(frozen=True)
class UniformReplayConfig:
    """Size of the plain uniform replay used for the ``--no-replay`` ablation.

    Attributes:
        capacity: transitions kept (FIFO). Use ``low_capacity + high_capacity`` of the heterogeneous
            config for a like-for-like ablation.

    """

    capacity: int = 262_144

    def __post_init__(self) -> None:
        check_int("UniformReplayConfig", "capacity", self.capacity, 1)


_UNIFORM_KEYS = ("fields", "buffer", "rounds", "added")


class UniformReplay(_TransitionStore):
    """One FIFO ring buffer sampled uniformly, with the interface of :class:`HeteroReplay`.

    :meth:`add` writes straight into the buffer (there is no filter unit), and :meth:`end_round` only
    counts rounds; in the usual collect → ``end_round`` → update loop both replays see the same data.
    """

    def __init__(
        self,
        config: UniformReplayConfig,
        obs_dim: int,
        act_dim: int,
        extra_fields: Mapping[str, int | tuple[int, ...]] | None = None,
    ) -> None:
        super().__init__(obs_dim, act_dim, extra_fields)
        self.config = config
        self.buffer = RingBuffer(self.fields, config.capacity)
        self.rounds = 0
        self.added = 0

    def __len__(self) -> int:
        return self.buffer.size

    def add(self, batch: Mapping[str, Any]) -> None:
        """Append a batch (same fields as :meth:`HeteroReplay.add`) to the ring buffer."""
        arrays, n = self._as_batch(batch)
        self.buffer.add(arrays, n)
        self.added += n

    def end_round(self, obs_scale: np.ndarray | None = None) -> None:
        """Count the round; ``obs_scale`` is accepted for interface compatibility and ignored."""
        del obs_scale
        self.rounds += 1

    def sample(self, batch_size: int, rng: np.random.Generator | int | None = None) -> dict[str, np.ndarray]:
        """Minibatch of ``batch_size`` transitions drawn uniformly with replacement."""
        check_int("UniformReplay.sample", "batch_size", batch_size, 1)
        if self.buffer.size == 0:
            raise ValueError("sample: the buffer is empty")
        return self.buffer.take(_generator(rng).integers(0, self.buffer.size, size=batch_size))

    def memory_bytes(self) -> int:
        """Bytes preallocated for the ring buffer."""
        return self.buffer.nbytes

    def stats(self) -> dict[str, float]:
        """Scalars for logging: buffer size and counters."""
        return {
            "replay/size": float(self.buffer.size),
            "replay/rounds": float(self.rounds),
            "replay/added": float(self.added),
        }

    def state_dict(self) -> dict[str, Any]:
        """Buffer and counters, for a bit-identical resume."""
        return {
            "fields": dict(self.fields),
            "buffer": self.buffer.state_dict(),
            "rounds": self.rounds,
            "added": self.added,
        }

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        """Restore from :meth:`state_dict`; a missing key or a mismatching schema is a ValueError."""
        require_keys(state, _UNIFORM_KEYS, "UniformReplay.load_state_dict")
        if {k: tuple(v) for k, v in state["fields"].items()} != self.fields:
            raise ValueError(f"UniformReplay.load_state_dict: 'fields' {state['fields']} != {self.fields}")
        self.buffer.load_state_dict(state["buffer"], "UniformReplay.load_state_dict.buffer")
        self.rounds = int(state["rounds"])
        self.added = int(state["added"])
