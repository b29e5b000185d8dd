"""A tiny batched task for learner tests: drive a 1-D point to a target (no physics, no biped)."""

from __future__ import annotations

import numpy as np


class PointTargetEnv:
    """N points on a line; action = velocity in [-1, 1]; reward = -|x - target|; 50-step episodes."""

    reward_terms = ("distance",)

    def __init__(self, num_envs: int = 16, seed: int = 0, episode_steps: int = 50) -> None:
        self.num_envs, self.obs_dim, self.action_dim = num_envs, 2, 1
        self.rng = np.random.default_rng(seed)
        self.episode_steps = episode_steps
        self.x = np.zeros(num_envs)
        self.target = np.zeros(num_envs)
        self.t = np.zeros(num_envs, dtype=np.int64)
        self.ret = np.zeros(num_envs)
        self._request = None

    def set_reset_request(self, fn):
        self._request = fn

    def _reset(self, ids):
        self.x[ids] = self.rng.uniform(-1, 1, len(ids))
        self.target[ids] = self.rng.uniform(-1, 1, len(ids))
        self.t[ids] = 0
        self.ret[ids] = 0.0

    def _obs(self):
        return np.stack([self.x, self.target], axis=1).astype(np.float32)

    def reset(self):
        self._reset(np.arange(self.num_envs))
        return self._obs()

    def step(self, actions):
        self.x = np.clip(self.x + 0.1 * np.clip(actions[:, 0], -1, 1), -2, 2)
        self.t += 1
        reward = -np.abs(self.x - self.target)
        self.ret += reward
        truncated = self.t >= self.episode_steps
        terminated = np.zeros(self.num_envs, dtype=bool)
        final = self._obs()
        info = {"reward_terms": {"distance": reward}, "final_obs": final}
        if truncated.any():
            ids = np.flatnonzero(truncated)
            info["episodes"] = {"env_ids": ids, "return": self.ret[ids].copy(), "length": self.t[ids].astype(float),
                                "completed": np.ones(len(ids), bool)}
            self._reset(ids)
        return self._obs(), reward.astype(np.float32), terminated, truncated, info

    def state_dict(self):
        return {"x": self.x.copy(), "target": self.target.copy(), "t": self.t.copy(), "ret": self.ret.copy(),
                "rng": self.rng.bit_generator.state}

    def load_state_dict(self, state):
        self.x, self.target, self.t, self.ret = (state[k].copy() for k in ("x", "target", "t", "ret"))
        self.rng.bit_generator.state = state["rng"]


def evaluate(act, num_envs: int = 64, seed: int = 123, steps: int = 50) -> float:
    """Summed mean reward of ``act(obs) -> actions`` over one ``steps``-long episode on fresh envs."""
    env = PointTargetEnv(num_envs, seed=seed)
    obs = env.reset()
    total = 0.0
    for _ in range(steps):
        obs, r, *_ = env.step(act(obs))
        total += r.mean()
    return total
