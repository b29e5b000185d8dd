"""Named views into a simulator's ``(N, nstate)`` state array: the clock, ``qpos`` and ``qvel`` of every robot.

Both engines keep each robot's state as one row ``[time, qpos, qvel, ...]`` (MuJoCo's ``mjSTATE_FULLPHYSICS``
order; PyBullet's engine keeps the same first columns): :class:`StateViews` is what the task reads of them.
"""

from __future__ import annotations

import numpy as np


class StateViews:
    """The clock, ``qpos``, ``qvel`` and row copies of ``self.state`` (columns ``_qpos``, ``_qvel``)."""

    state: np.ndarray
    _qpos: slice
    _qvel: slice

    @property
    def qpos(self) -> np.ndarray:
        """``(N, nq)`` view of the current positions (MuJoCo layout, wxyz quaternion)."""
        return self.state[:, self._qpos]

    @property
    def qvel(self) -> np.ndarray:
        """``(N, nv)`` view of the current velocities (MuJoCo layout: world linear, trunk angular)."""
        return self.state[:, self._qvel]

    @property
    def time(self) -> np.ndarray:
        """``(N,)`` view of each robot's simulation clock [s]."""
        return self.state[:, 0]

    def get_state(self, env_ids: np.ndarray | None = None) -> np.ndarray:
        """Copy of the states ``(n, nstate)`` of ``env_ids`` (all if None)."""
        return self.state.copy() if env_ids is None else self.state[env_ids].copy()
