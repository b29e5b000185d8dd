"""Gymnasium front ends of the walking task: a batched ``VectorEnv`` and a single-robot ``Env``.

``gymnasium.make("biped:BipedOmni-v0")`` imports ``biped``, whose ``__init__`` registers the id
(string entry points: nothing heavy is imported until the env is made);
``gymnasium.make_vec("biped:BipedOmni-v0", num_envs=N, vectorization_mode="vector_entry_point")``
gives the batched env without per-robot wrappers.

Actions (both envs): finite real numbers of exactly the action space's shape; values outside the
action space's bounds [-1, 1] are clipped to them, as the task does (``OmniWalkTask.step``), not
rejected. A wrong shape, a non-real dtype (strings, objects, complex) or a NaN/inf is a one-line
``ValueError`` naming the expected shape; stepping or resetting a closed env is a ``RuntimeError``.
"""

from __future__ import annotations

import os
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv

from biped.task.config import TaskConfig, default_config
from biped.task.starts import InitialStates
from biped.task.walking import OmniWalkTask

#: Finite observation bounds (gymnasium warns on infinite ones); no physical observation comes near them.
OBS_BOUND = 1e3


def _spaces(task: OmniWalkTask) -> tuple[gym.spaces.Box, gym.spaces.Box]:
    obs = gym.spaces.Box(-OBS_BOUND, OBS_BOUND, shape=(task.obs_dim,), dtype=np.float32)
    act = gym.spaces.Box(-1.0, 1.0, shape=(task.action_dim,), dtype=np.float32)
    return obs, act


def _check_action(action: Any, space: gym.spaces.Box, who: str) -> np.ndarray:
    """``action`` as a float64 array of ``space.shape``, or a one-line ValueError saying what is wrong.

    Finite values outside the space's bounds pass: the task clips them to [-1, 1].
    """
    try:
        arr = np.asarray(action)
    except (TypeError, ValueError) as err:  # ragged nested lists and the like
        raise ValueError(f"{who}: action must be an array of shape {space.shape}, got {type(action).__name__} "
                         f"({str(err).splitlines()[0]})") from None
    given = f"{type(action).__name__} of shape {arr.shape}, dtype {arr.dtype}"
    if arr.dtype.kind not in "biuf":
        raise ValueError(f"{who}: action must be real numbers of shape {space.shape}, got {given}")
    if arr.shape != space.shape:
        raise ValueError(f"{who}: action must have shape {space.shape} (the action space's), got {given}")
    bad = ~np.isfinite(arr)
    if bad.any():
        index = tuple(int(i) for i in np.argwhere(bad)[0])
        raise ValueError(f"{who}: action must be finite, got {arr[index]} at index {index} of shape {arr.shape}")
    return arr.astype(np.float64)


def _config(owner: str, overrides: dict[str, Any]) -> TaskConfig:
    """The task config of an env built from keyword overrides, which name its robot (``gymnasium.make``'s do)."""
    if "robot" not in overrides:
        raise ValueError(f"{owner}: name the robot (robot='mou_biped', a built-in name or a robot.toml path) "
                         "or pass config=")
    return default_config(**overrides)


class BipedVectorEnv(VectorEnv):
    """``num_envs`` robots as one numpy ``VectorEnv`` (same-step autoreset, ``final_obs`` in info).

    Seeding follows ``gymnasium.vector.SyncVectorEnv.reset``: ``seed=s`` seeds robot ``i`` with
    ``s + i``, a list seeds robot ``i`` with ``seed[i]`` (``None`` entries: that robot is not
    reseeded), ``None`` reseeds nothing. Once seeded, every robot draws its resets (autoresets
    included) from its own generator, so robot ``i`` starts exactly as ``BipedEnv`` reset with
    ``seed[i]`` and its episodes depend only on ``seed[i]`` and its actions, except what the task's
    shared generator draws (command resampling, domain-randomization pushes): that one is reseeded
    from all the seeds together. The randomized models and action delays are drawn once, at
    construction, from ``TaskConfig.seed``. Until the first seeded reset, all robots share the task's
    generator (seeded with ``TaskConfig.seed``).
    """

    metadata = {"autoreset_mode": AutoresetMode.SAME_STEP, "render_modes": []}

    def __init__(self, num_envs: int = 64, config: TaskConfig | None = None, **overrides: Any) -> None:
        cfg = config or _config("BipedVectorEnv", {"num_envs": num_envs, **overrides})
        self.task = OmniWalkTask(cfg)
        self.num_envs = cfg.num_envs
        self.single_observation_space, self.single_action_space = _spaces(self.task)
        self.observation_space = gym.vector.utils.batch_space(self.single_observation_space, self.num_envs)
        self.action_space = gym.vector.utils.batch_space(self.single_action_space, self.num_envs)
        #: one generator per robot once a reset was seeded (None until then: the task's shared one)
        self._env_rngs: list[np.random.Generator] | None = None
        self._was_reset = False

    def reset(
        self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Reset every robot; ``seed`` seeds the robots as ``SyncVectorEnv`` does (see the class)."""
        self._check_open("reset")
        if seed is not None:
            self._seed(self._seed_list(seed))
        self._was_reset = True
        return self.task.reset(), {}

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """Step all robots; ended ones are reset in the same call (``info["final_obs"]``).

        ``actions``: ``(num_envs, J)`` finite reals; values outside [-1, 1] are clipped to it.
        """
        self._check_open("step")
        if not self._was_reset:
            raise RuntimeError("BipedVectorEnv: step() before reset(): call reset() first")
        actions = _check_action(actions, self.action_space, "BipedVectorEnv.step")
        obs, reward, terminated, truncated, info = self.task.step(actions)
        return obs, reward, terminated, truncated, info

    def close_extras(self, **kwargs: Any) -> None:
        """Stop the simulator threads (``VectorEnv.close`` calls this once)."""
        self.task.close()

    def _check_open(self, method: str) -> None:
        if self.closed:
            raise RuntimeError(f"BipedVectorEnv: {method}() after close()")

    def _seed_list(self, seed: Any) -> list[int | None]:
        """``seed`` as one seed (or None) per robot, as ``SyncVectorEnv.reset`` expands it."""
        n = self.num_envs
        if isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
            seeds: list[Any] = [int(seed) + i for i in range(n)]
        else:
            try:
                seeds = list(seed)
            except TypeError:
                raise ValueError(f"BipedVectorEnv.reset: seed must be None, an int or a list of {n} seeds, "
                                 f"got {type(seed).__name__}") from None
            if len(seeds) != n:
                raise ValueError(f"BipedVectorEnv.reset: seed list must have length num_envs={n}, got {len(seeds)}")
        for s in seeds:
            if s is not None and (isinstance(s, bool) or not isinstance(s, (int, np.integer)) or s < 0):
                raise ValueError(f"BipedVectorEnv.reset: seeds must be non-negative ints or None, got {s!r}")
        return [None if s is None else int(s) for s in seeds]

    def _seed(self, seeds: list[int | None]) -> None:
        """Per-robot generators for the seeded robots; the task's resets draw from them from now on."""
        if all(s is None for s in seeds):
            return
        if self._env_rngs is None:  # robots not seeded now continue from the task's generator
            self._env_rngs = list(self.task.rng.spawn(self.num_envs))
            self.task.initial_state_fn = self._per_env_initial_states
        for i, s in enumerate(seeds):
            if s is not None:
                self._env_rngs[i] = np.random.default_rng(s)
        entropy = [v for i, s in enumerate(seeds) if s is not None for v in (i, s)]
        self.task.rng = np.random.default_rng(np.random.SeedSequence(entropy, spawn_key=(self.num_envs,)))

    def _per_env_initial_states(self, env_ids: np.ndarray) -> InitialStates:
        """The task's default initial states, robot ``i``'s drawn from robot ``i``'s generator."""
        assert self._env_rngs is not None
        parts = [self.task.default_initial_states(1, self._env_rngs[int(i)]) for i in env_ids]
        return InitialStates(
            qpos=np.concatenate([p.qpos for p in parts]),
            qvel=np.concatenate([p.qvel for p in parts]),
            command=np.concatenate([p.command for p in parts]),
            gait_time=np.concatenate([p.gait_time for p in parts]),
        )


class BipedEnv(gym.Env):
    """One robot of the walking task, for ``gymnasium.make`` and ``check_env``.

    Actions: ``(J,)`` finite reals (the action space's shape); values outside [-1, 1] are clipped
    to it, as the task does. Anything else is a one-line ``ValueError``. After :meth:`close`,
    ``reset``, ``step`` and ``render`` raise ``RuntimeError``; closing again does nothing.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 50}

    def __init__(self, render_mode: str | None = None, config: TaskConfig | None = None, **overrides: Any) -> None:
        cfg = config or _config("BipedEnv", {"num_envs": 1, "nthread": 1, **overrides})
        if cfg.num_envs != 1:
            raise ValueError(f"BipedEnv is one robot; got num_envs={cfg.num_envs} (use BipedVectorEnv)")
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"BipedEnv: unsupported render_mode {render_mode!r} (only 'rgb_array')")
        self.task = OmniWalkTask(cfg)
        self.observation_space, self.action_space = _spaces(self.task)
        self.render_mode = render_mode
        self._renderer = None
        self._closed = False
        self._was_reset = False

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Reset the robot; ``seed`` reseeds the task's generator."""
        self._check_open("reset")
        super().reset(seed=seed)
        if seed is not None:
            self.task.rng = np.random.default_rng(seed)
        self._was_reset = True
        return self.task.reset()[0], {}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Step the robot; at the end of an episode the returned observation is the final one.

        ``action``: ``(J,)`` finite reals; values outside [-1, 1] are clipped to it.
        """
        self._check_open("step")
        if not self._was_reset:
            raise RuntimeError("BipedEnv: step() before reset(): call reset() first")
        action = _check_action(action, self.action_space, "BipedEnv.step")
        obs, reward, terminated, truncated, info = self.task.step(action[None, :])
        done = bool(terminated[0] or truncated[0])
        out = info["final_obs"][0] if done else obs[0]
        terms = {name: float(value[0]) for name, value in info["reward_terms"].items()}
        return out, float(reward[0]), bool(terminated[0]), bool(truncated[0]), {"reward_terms": terms}

    def render(self) -> np.ndarray | None:
        """RGB frame of the robot (``render_mode="rgb_array"``), tracking the trunk."""
        self._check_open("render")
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
        """Release the simulator and the renderer (a second call does nothing)."""
        if self._closed:
            return
        self._closed = True
        self.task.close()
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def _check_open(self, method: str) -> None:
        if self._closed:
            raise RuntimeError(f"BipedEnv: {method}() after close()")

