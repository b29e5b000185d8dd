r"""Pushes: a horizontal force at the trunk for a set duration, once in each window of an episode after the first.

An episode's steps fall into windows of ``I = push_interval_steps`` (the evaluation's commands switch
every ``I`` steps too). Window ``w ≥ 1`` gets one push, which starts after episode step

.. math::

    k_w = w I - 1 + o_w, \qquad o_w = \begin{cases} \lfloor u_w I \rfloor,\ u_w \sim U[0, 1) & \texttt{random} \\
    0 & \texttt{switch} \end{cases}

so a ``switch`` push lands exactly on a command switch and a ``random`` one at any phase of the
command (``DomainRandomizationConfig.push_phase``). A push that falls due at the end of a policy step
starts with the next step's first physics substep and lasts ``round(push_duration / dt)`` substeps, across
as many policy steps as it takes; the simulator applies it through ``xfrc_applied``
(``BatchedSim(push_body=...)``). Magnitude and direction are drawn per push from
``DomainRandomizationConfig`` (``push_force``, ``push_direction``); with ``push_ramp_steps = R`` the largest
magnitude grows with each robot's policy steps ``n`` taken so far (a push curriculum),

.. math::

    F_{max}(n) = F_{low} + (F_{high} - F_{low}) \min(1, n / R).

:attr:`Pushes.started` counts the pushes
each robot received, from the step they first act in: a robot that falls before a window's push is never
pushed in it, and a push due after an episode's last step never acts.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from biped.sim.randomization import DomainRandomizationConfig, push_forces


def pushes_per_episode(steps: int, interval: int) -> int:
    """The pushes in an episode of ``steps`` policy steps: one in each whole ``interval``-step window after the first.

    A robot that stays up gets them all, at either phase (a part window at the end may hold one more).
    """
    if steps < 0 or interval < 1:
        raise ValueError(f"need steps >= 0 and interval >= 1, got {steps}, {interval}")
    return max(0, steps // interval - 1)


class Pushes:
    """The push schedule of ``num_envs`` robots and the force each one is under."""

    def __init__(self, cfg: DomainRandomizationConfig, num_envs: int, substeps: int, dt: float) -> None:
        self.cfg = cfg
        self.enabled = cfg.pushes()
        self.substeps = substeps
        self.duration = max(1, round(cfg.push_duration / dt))  # [substeps]
        self.remaining = np.zeros(num_envs, dtype=np.int64)  # substeps of the current push still to come
        self.force = np.zeros((num_envs, 3))  # [N], world frame
        self.window = np.ones(num_envs, dtype=np.int64)  # the window of each robot's next push
        self.due = np.full(num_envs, -1, dtype=np.int64)  # the episode step it starts after (-1: not drawn)
        self.started = np.zeros(num_envs, dtype=np.int64)  # pushes that acted on each robot
        self.acting = np.zeros(num_envs, dtype=bool)  # a push acted during the robot's last step
        self.steps = np.zeros(num_envs, dtype=np.int64)  # policy steps each robot took, over all its episodes

    def forces(self, rows: slice) -> np.ndarray | None:
        """``(n, substeps, 3)`` forces [N] for the next step of ``rows`` (None when pushes are off); advances them."""
        if not self.enabled:
            return None
        remaining = self.remaining[rows]
        self.acting[rows] = remaining > 0
        self.started[rows] += remaining == self.duration  # a push counts once it acts, not when it falls due
        active = np.arange(self.substeps)[None, :] < remaining[:, None]
        out = active[..., None] * self.force[rows][:, None, :]
        self.remaining[rows] = np.maximum(remaining - self.substeps, 0)
        return out

    def _draw_due(self, ids: np.ndarray, rng: np.random.Generator) -> None:
        """Draw when the next push of robots ``ids`` starts (:math:`k_w`)."""
        interval = self.cfg.push_interval_steps
        offset = np.floor(rng.uniform(size=len(ids)) * interval).astype(np.int64) if self.cfg.push_phase == "random" \
            else np.zeros(len(ids), dtype=np.int64)
        self.due[ids] = self.window[ids] * interval - 1 + offset

    def schedule(self, episode_step: np.ndarray, rows: slice, rng: np.random.Generator) -> None:
        """Start the pushes of ``rows`` that fall due after their ``episode_step`` (before it is advanced)."""
        if not self.enabled:
            return
        self.steps[rows] += 1
        first = rows.indices(len(self.remaining))[0]
        undrawn = first + np.flatnonzero(self.due[rows] < 0)
        if len(undrawn):
            self._draw_due(undrawn, rng)
        due = first + np.flatnonzero(episode_step == self.due[rows])
        if len(due):
            self.force[due] = push_forces(len(due), rng, self.cfg, self.largest(due))
            self.remaining[due] = self.duration
            self.window[due] += 1
            self._draw_due(due, rng)

    def largest(self, ids: np.ndarray | slice) -> np.ndarray:
        """``(n,)`` the largest push magnitude [N] robots ``ids`` may get now (:math:`F_{max}(n)`)."""
        low, high = self.cfg.push_force
        ramp = self.cfg.push_ramp_steps
        progress = np.ones(len(self.steps[ids])) if ramp == 0 else np.minimum(1.0, self.steps[ids] / ramp)
        return low + (high - low) * progress

    def acting_force(self, rows: slice | np.ndarray) -> np.ndarray:
        """``(n, 3)`` world-frame force [N] of the push that acted on ``rows`` during their last step (0: none)."""
        return self.force[rows] * self.acting[rows][:, None]

    def reset(self, ids: np.ndarray) -> None:
        """Robots ``ids`` start an episode unpushed, their first push in the second window."""
        self.acting[ids] = False
        self.remaining[ids] = 0
        self.force[ids] = 0.0
        self.window[ids] = 1
        self.due[ids] = -1

    _STATE = ("remaining", "force", "window", "due", "started")
    #: state added since the first checkpoints (the privileged critic's push, the push curriculum's steps)
    _LATER = ("acting", "steps")

    def state_dict(self) -> dict[str, np.ndarray]:
        """The pushes in progress and to come, and which acted in the last step."""
        return {name: getattr(self, name).copy() for name in (*self._STATE, *self._LATER)}

    def load_state_dict(self, state: Mapping[str, np.ndarray]) -> None:
        """Restore :meth:`state_dict`."""
        for name in self._STATE:
            current = getattr(self, name)
            if name not in state:
                raise KeyError(f"pushes.{name}")
            if np.shape(state[name]) != current.shape:
                raise ValueError(f"size mismatch for pushes.{name}: {np.shape(state[name])} vs {current.shape}")
            setattr(self, name, np.array(state[name], dtype=current.dtype))
        for name in self._LATER:  # a checkpoint from before them has none: no push acted, no step counted
            current, value = getattr(self, name), state.get(name)
            if value is not None and np.shape(value) != current.shape:
                raise ValueError(f"size mismatch for pushes.{name}: {np.shape(value)} vs {current.shape}")
            setattr(self, name, np.zeros_like(current) if value is None else np.array(value, dtype=current.dtype))
