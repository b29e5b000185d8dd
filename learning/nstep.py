r"""n-step returns for the off-policy learner: one-step transitions of a batch of envs in, n-step ones out.

For the transition that starts at step j of one env, the window is the next n steps of the same episode:

.. math::

    m = \min(n, \text{steps until the episode ends, inclusive}), \qquad
    R_j = \sum_{k=0}^{m-1} \gamma^k r_{j+k}, \qquad
    y_j = R_j + \gamma^m (1 - d_{j+m-1}) \, V(s'_{j+m-1}),

where an episode ends at a termination ``d`` or a time-out, ``s'`` is the observation *before* any
autoreset (so a time-out still bootstraps from where the robot was) and ``V`` is the learner's soft
value. n = 1 is the one-step target. Each transition carries its own ``discount`` γ^m, so windows cut
short by an episode end need nothing else from the learner.

The window of step j is complete n − 1 steps later, so :meth:`NStepReturns.push` of step t returns the
transitions that started at step t − n + 1, for every env at once: always ``num_envs`` rows, after the
first n − 1 pushes. Nothing is emitted twice and nothing is lost across a checkpoint
(:meth:`NStepReturns.state_dict` holds the n − 1 steps still open).

The sum is uncorrected for the policy having changed since the steps were taken (no importance
weights) and leaves out the entropy bonuses of the intermediate steps, as the massively parallel
off-policy methods that use it do; docs/learning-components.md gives the reasons and the measurement.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from learning.ring_buffer import CORE_FIELDS
from learning.validation import check_int


class NStepReturns:
    """Turns one step of all envs at a time into n-step transitions, n − 1 steps later.

    Args:
        n: steps per window (1: transitions pass through, with ``discount = γ``).
        gamma: discount per step, in (0, 1].
    """

    def __init__(self, n: int, gamma: float) -> None:
        check_int("NStepReturns", "n", n, 1)
        if not 0.0 < gamma <= 1.0:
            raise ValueError(f"NStepReturns.gamma must be in (0, 1], got {gamma!r}")
        self.n, self.gamma = int(n), float(gamma)
        self._window: list[dict[str, np.ndarray]] = []  # the last steps, oldest first, at most n

    def push(self, step: Mapping[str, np.ndarray]) -> dict[str, np.ndarray] | None:
        """Add one step of every env (the replay's six core fields); return the completed window's transitions.

        Returns None while fewer than n steps have been pushed, else the transitions that started n − 1
        steps ago with their n-step ``reward``, ``next_obs``, ``done``, ``time_out`` and ``discount``.
        """
        missing = [k for k in CORE_FIELDS if k not in step]
        if missing:
            raise ValueError(f"NStepReturns.push: missing field(s) {missing}")
        self._window.append({k: np.asarray(step[k], dtype=np.float32) for k in CORE_FIELDS})
        if len(self._window) < self.n:
            return None
        window, self._window = self._window, self._window[1:]
        return self._combine(window)

    def _combine(self, window: list[dict[str, np.ndarray]]) -> dict[str, np.ndarray]:
        first = window[0]
        ended = np.stack([np.maximum(s["done"], s["time_out"]) for s in window])  # (n, E): episode ends at k
        # live[k]: step j + k belongs to the episode of step j (no end among steps j .. j + k − 1).
        live = np.ones_like(ended)
        live[1:] = np.cumprod(1.0 - ended[:-1], axis=0)
        powers = self.gamma ** np.arange(self.n, dtype=np.float64)[:, None]
        rewards = np.stack([s["reward"] for s in window])
        m = live.sum(axis=0).astype(np.int64)  # steps in the window, 1 .. n
        last = m - 1  # the window's last step, per env
        envs = np.arange(len(m))
        pick = {k: np.stack([s[k] for s in window])[last, envs] for k in ("next_obs", "done", "time_out")}
        return {"obs": first["obs"], "action": first["action"],
                "reward": (powers * live * rewards).sum(axis=0).astype(np.float32), **pick,
                "discount": (self.gamma ** m).astype(np.float32)}

    def state_dict(self) -> dict[str, Any]:
        """The steps whose windows are still open (copies)."""
        return {"n": self.n, "window": [{k: v.copy() for k, v in s.items()} for s in self._window]}

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        """Restore :meth:`state_dict`; a checkpoint of another n is refused."""
        if int(state["n"]) != self.n:
            raise ValueError(f"NStepReturns.load_state_dict: the checkpoint has n = {state['n']}, this config {self.n}")
        window = list(state["window"])
        if len(window) >= self.n:
            raise ValueError(f"NStepReturns.load_state_dict: {len(window)} open steps, at most {self.n - 1} expected")
        self._window = [{k: np.asarray(s[k], dtype=np.float32) for k in CORE_FIELDS} for s in window]
