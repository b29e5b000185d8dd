"""n-step returns (learning/nstep.py): hand-computed windows, episode ends, timing, round trips, bad input."""

import numpy as np
import pytest

from learning.nstep import NStepReturns


def _step(reward, done=None, time_out=None, t=0.0):
    e = len(reward)
    return {"obs": np.full((e, 2), t, np.float32), "action": np.full((e, 1), t, np.float32),
            "reward": np.asarray(reward, np.float32),
            "next_obs": np.full((e, 2), t + 0.5, np.float32),
            "done": np.zeros(e, np.float32) if done is None else np.asarray(done, np.float32),
            "time_out": np.zeros(e, np.float32) if time_out is None else np.asarray(time_out, np.float32)}


def test_three_step_windows_by_hand():
    acc = NStepReturns(3, 0.5)
    # env 0 runs on; env 1 falls at step 1; env 2 times out at step 0.
    assert acc.push(_step([1.0, 1.0, 4.0], time_out=[0, 0, 1], t=0)) is None
    assert acc.push(_step([2.0, 2.0, 8.0], done=[0, 1, 0], t=1)) is None
    out = acc.push(_step([4.0, 9.0, 9.0], t=2))
    np.testing.assert_allclose(out["reward"], [1 + 0.5 * 2 + 0.25 * 4, 1 + 0.5 * 2, 4.0])
    np.testing.assert_allclose(out["discount"], [0.125, 0.25, 0.5])
    np.testing.assert_array_equal(out["done"], [0, 1, 0])
    np.testing.assert_array_equal(out["time_out"], [0, 0, 1])
    np.testing.assert_array_equal(out["next_obs"][:, 0], [2.5, 1.5, 0.5])  # s' of the window's last step
    np.testing.assert_array_equal(out["obs"][:, 0], [0, 0, 0])  # (s, a) of the window's first step
    # the next window starts at step 1: env 1's fall ends it at once; env 2 is a new episode from step 1.
    out = acc.push(_step([1.0, 1.0, 1.0], t=3))
    np.testing.assert_allclose(out["reward"], [2 + 0.5 * 4 + 0.25 * 1, 2.0, 8 + 0.5 * 9 + 0.25 * 1])
    np.testing.assert_allclose(out["discount"], [0.125, 0.5, 0.125])
    np.testing.assert_array_equal(out["obs"][:, 0], [1, 1, 1])


def _reference(steps, n, gamma):
    """Per env, per start: walk forward until n steps or the episode's end (the definition, looped)."""
    rows = []
    for j in range(len(steps) - n + 1):
        for e in range(len(steps[0]["reward"])):
            ret, k = 0.0, 0
            while True:
                s = steps[j + k]
                ret += gamma**k * s["reward"][e]
                if s["done"][e] or s["time_out"][e] or k == n - 1:
                    break
                k += 1
            rows.append((ret, gamma ** (k + 1), s["done"][e], s["next_obs"][e, 0]))
    return np.array(rows)


@pytest.mark.parametrize("n", [1, 2, 5])
def test_matches_the_definition_on_random_episodes(n):
    rng = np.random.default_rng(n)
    steps = [_step(rng.standard_normal(6), rng.random(6) < 0.15, rng.random(6) < 0.1, t=t) for t in range(40)]
    acc = NStepReturns(n, 0.9)
    outs = [acc.push(s) for s in steps]
    assert all(o is None for o in outs[: n - 1]) and all(len(o["reward"]) == 6 for o in outs[n - 1:])
    got = np.concatenate([np.stack([o["reward"], o["discount"], o["done"], o["next_obs"][:, 0]], 1)
                          for o in outs[n - 1:]])
    np.testing.assert_allclose(got, _reference(steps, n, 0.9), rtol=1e-5, atol=1e-6)


def test_one_step_passes_transitions_through():
    step = _step([1.5, -2.0], done=[1, 0], time_out=[0, 1])
    out = NStepReturns(1, 0.98).push(step)
    for k, v in step.items():
        np.testing.assert_array_equal(out[k], v)
    np.testing.assert_allclose(out["discount"], [0.98, 0.98])


def test_state_dict_round_trip_continues_exactly():
    rng = np.random.default_rng(0)
    steps = [_step(rng.standard_normal(3), rng.random(3) < 0.3, t=t) for t in range(8)]
    a = NStepReturns(4, 0.9)
    for s in steps[:5]:
        a.push(s)
    b = NStepReturns(4, 0.9)
    b.load_state_dict(a.state_dict())
    for s in steps[5:]:
        out_a, out_b = a.push(s), b.push(s)
        for k, v in out_a.items():
            np.testing.assert_array_equal(v, out_b[k])


def test_bad_input_is_named():
    for kwargs, words in [({"n": 0, "gamma": 0.9}, "n must"), ({"n": True, "gamma": 0.9}, "n must"),
                          ({"n": 3, "gamma": 0.0}, "gamma"), ({"n": 3, "gamma": 1.5}, "gamma"),
                          ({"n": 3, "gamma": float("nan")}, "gamma")]:
        with pytest.raises(ValueError, match=words):
            NStepReturns(**kwargs)
    acc = NStepReturns(3, 0.9)
    with pytest.raises(ValueError, match=r"missing field\(s\) \['done'\]"):
        acc.push({k: v for k, v in _step([1.0]).items() if k != "done"})
    with pytest.raises(ValueError, match="n = 2"):
        acc.load_state_dict(NStepReturns(2, 0.9).state_dict())
    with pytest.raises(ValueError, match="3 open steps"):
        acc.load_state_dict({"n": 3, "window": [_step([1.0])] * 3})
