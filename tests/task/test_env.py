"""Gymnasium front ends: check_env passes with no warnings, the vector env steps in batch."""

import warnings

import gymnasium as gym
import numpy as np
from gymnasium.utils.env_checker import check_env


def test_single_env_passes_check_env_without_warnings():
    env = gym.make("biped:BipedOmni-v0")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped)
    assert [str(w.message) for w in caught] == []
    env.close()


def test_vector_env_batches_and_autoresets():
    env = gym.make_vec("biped:BipedOmni-v0", num_envs=4, vectorization_mode="vector_entry_point",
                       episode_steps=3, nthread=1)
    obs, _ = env.reset(seed=0)
    assert obs.shape == (4, env.single_observation_space.shape[0])
    for _ in range(3):
        obs, reward, term, trunc, info = env.step(np.zeros((4, 10), dtype=np.float32))
    assert (term | trunc).all() and "final_obs" in info
    assert reward.shape == (4,) and np.all(np.isfinite(obs))
    env.close()
