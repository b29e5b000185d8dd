"""Gymnasium front ends of the walking task: a batched ``VectorEnv`` and a single-robot ``Env``.

``gymnasium.make("biped:BipedOmni-v0")`` imports ``biped``, whose ``__init__`` registers the id
(string entry points: nothing heavy is imported until the env is made);
``gymnasium.make_vec("biped:BipedOmni-v0", num_envs=N, vectorization_mode="vector_entry_point")``
gives the batched env without per-robot wrappers.
"""

from __future__ import annotations

import os
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv

from biped.task.config import TaskConfig, default_config
from biped.task.walking import OmniWalkTask

#: Finite observation bounds (gymnasium warns on infinite ones); no physical observation comes near them.
OBS_BOUND = 1e3


def _spaces(task: OmniWalkTask) -> tuple[gym.spaces.Box, gym.spaces.Box]:
    obs = gym.spaces.Box(-OBS_BOUND, OBS_BOUND, shape=(task.obs_dim,), dtype=np.float32)
    act = gym.spaces.Box(-1.0, 1.0, shape=(task.action_dim,), dtype=np.float32)
    return obs, act


class BipedVectorEnv(VectorEnv):
    """``num_envs`` robots as one numpy ``VectorEnv`` (same-step autoreset, ``final_obs`` in info)."""

    metadata = {"autoreset_mode": AutoresetMode.SAME_STEP, "render_modes": []}

    def __init__(self, num_envs: int = 64, config: TaskConfig | None = None, **overrides: Any) -> None:
        cfg = config or default_config(num_envs=num_envs, **overrides)
        self.task = OmniWalkTask(cfg)
        self.num_envs = cfg.num_envs
        self.single_observation_space, self.single_action_space = _spaces(self.task)
        self.observation_space = gym.vector.utils.batch_space(self.single_observation_space, self.num_envs)
        self.action_space = gym.vector.utils.batch_space(self.single_action_space, self.num_envs)

    def reset(
        self, *, seed: int | list[int] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Reset every robot; ``seed`` reseeds the task's generator."""
        if seed is not None:
            self.task.rng = np.random.default_rng(seed if isinstance(seed, int) else seed[0])
        return self.task.reset(), {}

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """Step all robots; ended ones are reset in the same call (``info["final_obs"]``)."""
        obs, reward, terminated, truncated, info = self.task.step(actions)
        return obs, reward, terminated, truncated, info

    def close_extras(self, **kwargs: Any) -> None:
        """Stop the simulator threads."""
        self.task.close()


class BipedEnv(gym.Env):
    """One robot of the walking task, for ``gymnasium.make`` and ``check_env``."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 50}

    def __init__(self, render_mode: str | None = None, config: TaskConfig | None = None, **overrides: Any) -> None:
        cfg = config or default_config(**{"num_envs": 1, "nthread": 1, **overrides})
        if cfg.num_envs != 1:
            raise ValueError(f"BipedEnv is one robot; got num_envs={cfg.num_envs} (use BipedVectorEnv)")
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"BipedEnv: unsupported render_mode {render_mode!r} (only 'rgb_array')")
        self.task = OmniWalkTask(cfg)
        self.observation_space, self.action_space = _spaces(self.task)
        self.render_mode = render_mode
        self._renderer = None

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Reset the robot; ``seed`` reseeds the task's generator."""
        super().reset(seed=seed)
        if seed is not None:
            self.task.rng = np.random.default_rng(seed)
        return self.task.reset()[0], {}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Step the robot; at the end of an episode the returned observation is the final one."""
        obs, reward, terminated, truncated, info = self.task.step(np.asarray(action)[None, :])
        done = bool(terminated[0] or truncated[0])
        out = info["final_obs"][0] if done else obs[0]
        terms = {name: float(value[0]) for name, value in info["reward_terms"].items()}
        return out, float(reward[0]), bool(terminated[0]), bool(truncated[0]), {"reward_terms": terms}

    def render(self) -> np.ndarray | None:
        """RGB frame of the robot (``render_mode="rgb_array"``), tracking the trunk."""
        if self.render_mode != "rgb_array":
            return None
        import mujoco

        if self._renderer is None:
            try:
                self._renderer = mujoco.Renderer(self.task.model, 480, 640)
            except Exception as err:  # noqa: BLE001 - MuJoCo raises FatalError without a GL platform
                backend = os.environ.get("MUJOCO_GL", "default")
                raise RuntimeError(f"cannot render: no OpenGL backend (MUJOCO_GL={backend}): {err}") from None
            self._render_data = mujoco.MjData(self.task.model)
        data = self._render_data
        data.qpos[:] = self.task.sim.qpos[0]
        mujoco.mj_forward(self.task.model, data)
        camera = mujoco.MjvCamera()
        camera.lookat[:] = data.qpos[:3]
        camera.distance, camera.azimuth, camera.elevation = 2.5, 120.0, -15.0
        self._renderer.update_scene(data, camera)
        return self._renderer.render()

    def close(self) -> None:
        """Release the simulator and the renderer."""
        self.task.close()
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

