r"""A short history of what the actor observed, so that latency and a push can be told from the state.

With ``TaskConfig.observation_history = H`` the actor's observation at step ``t`` is its report at ``t``
followed by its reports at ``t - 1, …, t - H`` (each as the sensors gave it: noised and delayed):

.. math::

    o^{hist}_t = (o_t, o_{t-1}, \dots, o_{t-H}),

a reset filling the past with the first report of the episode. The blocks of the past reports are named
``NAME@-k`` (``joint_pos@-1``), so the layout, the mirror and the sizes are derived from the report's own
blocks (:func:`history_layout`).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

__all__ = ["ObservationHistory", "history_layout", "past_block"]


def past_block(name: str) -> str:
    """The block a history block repeats (``joint_pos@-1`` → ``joint_pos``; a current block is itself)."""
    return name.split("@-", 1)[0]


def history_layout(layout: Mapping[str, slice], steps: int) -> dict[str, slice]:
    """The layout of a report ``layout`` followed by ``steps`` past reports, blocks ``NAME@-k`` for the k-th."""
    size = max((s.stop for s in layout.values()), default=0)
    out = dict(layout)
    for k in range(1, steps + 1):
        out |= {f"{name}@-{k}": slice(s.start + k * size, s.stop + k * size) for name, s in layout.items()}
    return out


class ObservationHistory:
    """The last ``steps`` reports of ``num_envs`` robots (the newest first), stacked after the current one."""

    def __init__(self, num_envs: int, steps: int) -> None:
        if isinstance(steps, bool) or not isinstance(steps, int) or steps < 0:
            raise ValueError(f"observation_history must be an integer >= 0, got {steps!r}")
        self.steps = steps
        self.past = np.zeros((num_envs, steps, 0), dtype=np.float32)

    def stacked(self, obs: np.ndarray, rows: slice | np.ndarray, reset: bool) -> np.ndarray:
        """``(n, (steps + 1) · d)``: the reports ``obs`` of ``rows`` and their past; then remember ``obs``."""
        if self.steps == 0:
            return obs
        if self.past.shape[2] != obs.shape[1]:
            self.past = np.zeros((self.past.shape[0], self.steps, obs.shape[1]), dtype=np.float32)
        past = np.repeat(obs[:, None], self.steps, axis=1) if reset else self.past[rows]
        out = np.concatenate([obs, past.reshape(len(obs), -1)], axis=1)
        self.past[rows] = np.concatenate([obs[:, None], past[:, :-1]], axis=1)
        return out

    def state_dict(self) -> dict[str, np.ndarray]:
        """The remembered reports."""
        return {"past": self.past.copy()}

    def load_state_dict(self, state: Mapping[str, np.ndarray] | None) -> None:
        """Restore :meth:`state_dict` (None: a checkpoint from before the history, which had none)."""
        if self.steps == 0:
            return
        if state is None or "past" not in state:
            raise KeyError("history")
        past = np.asarray(state["past"], dtype=np.float32)
        if past.shape[:2] != self.past.shape[:2]:
            raise ValueError(f"size mismatch for history.past: {past.shape} vs {self.past.shape[:2]} + (d,)")
        self.past = past.copy()
