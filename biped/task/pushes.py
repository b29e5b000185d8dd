"""Pushes: a horizontal force at the trunk for a set duration, every ``push_interval_steps`` of an episode.

A push that falls due at the end of a policy step starts with the next step's first physics substep and
lasts ``round(push_duration / dt)`` substeps, across as many policy steps as it takes; the simulator
applies it through ``xfrc_applied`` (``BatchedSim(push_body=...)``). Magnitude and direction are drawn
per push from ``DomainRandomizationConfig`` (``push_force``, ``push_direction``).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from biped.sim.randomization import DomainRandomizationConfig, push_forces


class Pushes:
    """The push schedule of ``num_envs`` robots and the force each one is under."""

    def __init__(self, cfg: DomainRandomizationConfig, num_envs: int, substeps: int, dt: float) -> None:
        self.cfg = cfg
        self.enabled = cfg.pushes()
        self.substeps = substeps
        self.duration = max(1, round(cfg.push_duration / dt))  # [substeps]
        self.remaining = np.zeros(num_envs, dtype=np.int64)  # substeps of the current push still to come
        self.force = np.zeros((num_envs, 3))  # [N], world frame

    def forces(self, rows: slice) -> np.ndarray | None:
        """``(n, substeps, 3)`` forces [N] for the next step of ``rows`` (None when pushes are off); advances them."""
        if not self.enabled:
            return None
        remaining = self.remaining[rows]
        active = np.arange(self.substeps)[None, :] < remaining[:, None]
        out = active[..., None] * self.force[rows][:, None, :]
        self.remaining[rows] = np.maximum(remaining - self.substeps, 0)
        return out

    def schedule(self, episode_step: np.ndarray, rows: slice, rng: np.random.Generator) -> None:
        """Start the pushes of ``rows`` that fall due after their ``episode_step`` (before it is advanced)."""
        if not self.enabled:
            return
        due = (episode_step + 1) % self.cfg.push_interval_steps == 0
        if due.any():
            ids = rows.indices(len(self.remaining))[0] + np.flatnonzero(due)
            self.force[ids] = push_forces(len(ids), rng, self.cfg)
            self.remaining[ids] = self.duration

    def reset(self, ids: np.ndarray) -> None:
        """Robots ``ids`` start an episode unpushed."""
        self.remaining[ids] = 0
        self.force[ids] = 0.0

    def state_dict(self) -> dict[str, np.ndarray]:
        """The pushes in progress."""
        return {"remaining": self.remaining.copy(), "force": self.force.copy()}

    def load_state_dict(self, state: Mapping[str, np.ndarray]) -> None:
        """Restore :meth:`state_dict`."""
        for name in ("remaining", "force"):
            current = getattr(self, name)
            if np.shape(state[name]) != current.shape:
                raise ValueError(f"size mismatch for pushes.{name}: {np.shape(state[name])} vs {current.shape}")
            setattr(self, name, np.array(state[name], dtype=current.dtype))
