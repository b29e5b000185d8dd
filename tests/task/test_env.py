"""Gymnasium front ends: check_env passes with no warnings, the vector env steps in batch."""

import warnings

import gymnasium as gym
import numpy as np
import pytest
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


def _vec(num_envs=3, **overrides):
    return gym.make_vec("biped:BipedOmni-v0", num_envs=num_envs, vectorization_mode="vector_entry_point",
                        nthread=1, **overrides)


def test_use_after_close_is_a_clear_error_and_close_twice_is_harmless():
    env = gym.make("biped:BipedOmni-v0")
    env.reset(seed=0)
    env.close()
    env.close()
    with pytest.raises(RuntimeError, match=r"^BipedEnv: step\(\) after close\(\)$"):
        env.step(np.zeros(10, dtype=np.float32))
    with pytest.raises(RuntimeError, match=r"^BipedEnv: reset\(\) after close\(\)$"):
        env.reset()
    vec = _vec(2)
    vec.reset(seed=0)
    vec.close()
    vec.close()
    with pytest.raises(RuntimeError, match=r"^BipedVectorEnv: step\(\) after close\(\)$"):
        vec.step(np.zeros((2, 10), dtype=np.float32))
    with pytest.raises(RuntimeError, match=r"^BipedVectorEnv: reset\(\) after close\(\)$"):
        vec.reset(seed=0)


def test_step_before_reset_is_a_clear_error():
    from biped.task.env import BipedEnv

    with pytest.raises(ValueError, match="BipedEnv: name the robot"):  # built directly, no robot is assumed
        BipedEnv(nthread=1)
    env = BipedEnv(nthread=1, robot="mou_biped")
    with pytest.raises(RuntimeError, match=r"^BipedEnv: step\(\) before reset\(\)"):
        env.step(np.zeros(10, dtype=np.float32))
    env.reset(seed=0)
    env.step(np.zeros(10, dtype=np.float32))  # after a reset it steps
    env.close()
    vec = _vec(2).unwrapped
    with pytest.raises(RuntimeError, match=r"^BipedVectorEnv: step\(\) before reset\(\)"):
        vec.step(np.zeros((2, 10), dtype=np.float32))
    vec.close()


@pytest.fixture(scope="module")
def single_env():
    env = gym.make("biped:BipedOmni-v0").unwrapped
    env.reset(seed=0)
    yield env
    env.close()


BAD_ACTIONS = {
    "scalar": 0.0,
    "short": np.zeros(3),
    "batched": np.zeros((1, 10)),
    "nan": np.r_[np.zeros(9), np.nan],
    "inf": np.full(10, np.inf),
    "strings": np.array(["0"] * 10),
    "complex": np.zeros(10, dtype=complex),
    "none": None,
    "ragged": [[0.0], [0.0, 0.0]],
}


@pytest.mark.parametrize("action", BAD_ACTIONS.values(), ids=BAD_ACTIONS.keys())
def test_malformed_action_is_a_one_line_value_error_naming_the_shape(single_env, action):
    with pytest.raises(ValueError, match=r"BipedEnv\.step: .*\(10,\)") as caught:
        single_env.step(action)
    assert "\n" not in str(caught.value)


def test_vector_env_rejects_malformed_actions():
    env = _vec(2)
    env.reset(seed=0)
    for action in (0.0, np.zeros(10), np.zeros((2, 10), dtype=complex), np.full((2, 10), np.nan)):
        with pytest.raises(ValueError, match=r"BipedVectorEnv\.step: .*\(2, 10\)"):
            env.step(action)
    env.close()


def test_out_of_range_actions_are_clipped_to_the_action_space(single_env):
    low, high = single_env.action_space.low, single_env.action_space.high
    single_env.reset(seed=3)
    clipped = single_env.step(np.where(np.arange(10) % 2, 5.0 * high, 5.0 * low))
    single_env.reset(seed=3)
    bound = single_env.step(np.where(np.arange(10) % 2, high, low))
    np.testing.assert_array_equal(clipped[0], bound[0])
    assert clipped[1] == bound[1]
    single_env.step([0.5] * 10)  # a list of floats and integers are fine
    single_env.step(np.zeros(10, dtype=np.int64))


def test_vector_reset_seeds_each_sub_env_like_sync_vector_env(single_env):
    env = _vec(3, episode_steps=2)
    a, _ = env.reset(seed=[1, 2, 3])
    b, _ = env.reset(seed=[1, 99, 100])
    np.testing.assert_array_equal(a[0], b[0])
    assert not np.allclose(a[1], b[1]) and not np.allclose(a[2], b[2])
    # an int seed s seeds the sub-envs s, s + 1, ... (gymnasium.vector.SyncVectorEnv.reset)
    np.testing.assert_array_equal(env.reset(seed=5)[0], env.reset(seed=[5, 6, 7])[0])
    # sub-env i starts as the single env reset with seed[i]
    np.testing.assert_array_equal(b[2], single_env.reset(seed=100)[0])
    # autoresets draw from each sub-env's own generator: sub-env 0 depends on seed[0] only
    runs = []
    for seeds in ([1, 2, 3], [1, 99, 100]):
        env.reset(seed=seeds)
        obs = [env.step(np.zeros((3, 10), dtype=np.float32))[0] for _ in range(3)]
        runs.append(np.stack(obs))
    np.testing.assert_array_equal(runs[0][:, 0], runs[1][:, 0])
    with pytest.raises(ValueError, match="length num_envs=3, got 2"):
        env.reset(seed=[1, 2])
    with pytest.raises(ValueError, match="non-negative ints or None"):
        env.reset(seed=[1, 2, -3])
    env.close()
