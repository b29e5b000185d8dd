r"""What the actor sees: the observation preset, the modelled velocity estimate, sensor noise and latency.

Presets (:data:`OBSERVATION_PRESETS`) choose the blocks of ``biped.task.observation`` and where the trunk's
linear velocity comes from:

=================  ==================================================================================
``paper``          the paper's blocks (§4.6), with the simulator's exact trunk velocity
``measurable``     the same blocks, but the velocity is a modelled estimate (below): what a robot's
                   state estimator gives. The height input is above the ground under the trunk in
                   every preset, and the path offset and footsteps are relative to the trunk (leg
                   odometry over a few steps).
``proprioceptive`` without ``trunk_lin_vel`` and ``trunk_target_pos``: IMU, encoders, the previous
                   targets, the command, the clock and the footsteps only
=================  ==================================================================================

The velocity estimate is a first-order low-pass of the true velocity plus white measurement noise,
as a Kalman filter fusing the IMU with leg kinematics behaves to first order:

.. math::

    \hat v_t = \hat v_{t-1} + \alpha \, (v_t + \epsilon_t - \hat v_{t-1}), \qquad
    \alpha = \frac{\Delta t}{\tau + \Delta t}, \quad \epsilon_t \sim \mathcal N(0, \sigma^2 I),

with the estimate's steady-state noise :math:`\sigma \sqrt{\alpha / (2 - \alpha)}` (0.06 m/s at the
defaults). Domain randomization adds Gaussian noise per block and delays each robot's whole observation by
whole policy steps.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from biped.sim.randomization import DomainRandomizationConfig, delays

#: Observation presets: name → (blocks left out, whether the velocity is the modelled estimate).
OBSERVATION_PRESETS: dict[str, tuple[tuple[str, ...], bool]] = {
    "paper": ((), False),
    "measurable": ((), True),
    "proprioceptive": (("trunk_lin_vel", "trunk_target_pos"), False),
}


class Sensing:
    """Turns the exact observation blocks of ``num_envs`` robots into what their sensors report.

    Args:
        preset: a key of :data:`OBSERVATION_PRESETS`.
        velocity_tau: time constant τ of the velocity estimate [s].
        velocity_noise: σ of the velocity estimate's measurement noise [m/s].
        dr: noise per block and observation delays (off unless ``dr.enabled``).
        num_envs: robots.
        dt: policy period [s].
        rng: the task's generator (delays are drawn here; noise at every step).
    """

    def __init__(self, preset: str, velocity_tau: float, velocity_noise: float, dr: DomainRandomizationConfig,
                 num_envs: int, dt: float, rng: np.random.Generator) -> None:
        self.dropped, self.estimates_velocity = OBSERVATION_PRESETS[preset]
        self.alpha = dt / (velocity_tau + dt)
        self.velocity_noise = velocity_noise
        self.noise = dr.noise()
        self.rng = rng
        self.delay = delays(num_envs, rng, dr.observation_delay_steps, dr.enabled)
        self.v_estimate = np.zeros((num_envs, 3))
        self.history = np.zeros((num_envs, int(self.delay.max(initial=0)) + 1, 0), dtype=np.float32)

    def kept(self, terms: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
        """The blocks of ``terms`` this preset reports, in order (their values untouched)."""
        return {name: block for name, block in terms.items() if name not in self.dropped}

    def blocks(self, terms: Mapping[str, np.ndarray], rows: slice | np.ndarray, reset: bool) -> dict[str, np.ndarray]:
        """The reported blocks of the robots ``rows``: estimate in, blocks dropped, noise added.

        ``reset``: these robots start an episode (the estimate starts at the true velocity).
        """
        out = self.kept(terms)
        if self.estimates_velocity:
            v = terms["trunk_lin_vel"]
            if self.velocity_noise > 0.0:
                v = v + self.rng.normal(0.0, self.velocity_noise, v.shape)
            if reset:
                self.v_estimate[rows] = terms["trunk_lin_vel"]
            else:
                self.v_estimate[rows] += self.alpha * (v - self.v_estimate[rows])
            out["trunk_lin_vel"] = self.v_estimate[rows].copy()
        for name, std in self.noise.items():
            if name in out:
                out[name] = out[name] + self.rng.normal(0.0, std, out[name].shape)
        return out

    def delayed(self, obs: np.ndarray, rows: slice | np.ndarray, reset: bool) -> np.ndarray:
        """The observation each robot of ``rows`` receives now: ``obs`` of ``delay`` steps ago."""
        if self.history.shape[1] == 1:
            return obs
        if self.history.shape[2] != obs.shape[1]:
            self.history = np.zeros((len(self.delay), self.history.shape[1], obs.shape[1]), dtype=np.float32)
        if reset:
            self.history[rows] = obs[:, None]
        else:
            self.history[rows] = np.roll(self.history[rows], 1, axis=1)
            self.history[rows, 0] = obs
        delay = self.delay[rows]
        return self.history[rows][np.arange(len(delay)), delay]

    def state_dict(self) -> dict[str, np.ndarray]:
        """The estimate, the delays and the observation history."""
        return {"v_estimate": self.v_estimate.copy(), "delay": self.delay.copy(), "history": self.history.copy()}

    def load_state_dict(self, state: Mapping[str, np.ndarray]) -> None:
        """Restore :meth:`state_dict`."""
        for name in ("v_estimate", "delay", "history"):
            current = getattr(self, name)
            value = np.asarray(state[name])
            if value.shape[:1] != current.shape[:1] or value.ndim != current.ndim:
                raise ValueError(f"size mismatch for sensing.{name}: {value.shape} vs {current.shape}")
            setattr(self, name, np.array(value, dtype=current.dtype))
