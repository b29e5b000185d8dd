"""Transition storage (learning/ring_buffer.py): field shapes, FIFO overwrite order, state round trip, bad input."""

import numpy as np
import pytest

from learning.ring_buffer import RingBuffer, transition_fields


def _batch(rewards):
    n = len(rewards)
    return {"obs": np.zeros((n, 2), np.float32), "action": np.zeros((n, 1), np.float32),
            "reward": np.asarray(rewards, np.float32), "next_obs": np.zeros((n, 2), np.float32),
            "done": np.zeros(n, np.float32), "time_out": np.zeros(n, np.float32)}


def test_fields_core_and_extra():
    assert transition_fields(3, 2, {"discount": (), "goal": 4}) == {
        "obs": (3,), "action": (2,), "reward": (), "next_obs": (3,), "done": (), "time_out": (),
        "discount": (), "goal": (4,)}
    for extra, words in [({"obs": 1}, "clashes"), ({"x": 0}, "positive ints"), ({"x": (2, True)}, "positive ints")]:
        with pytest.raises(ValueError, match=words):
            transition_fields(3, 2, extra)


def test_ring_buffer_overwrite_order():
    fields = transition_fields(2, 1)
    buf = RingBuffer(fields, capacity=3)
    buf.add(_batch([0, 1]), 2)
    buf.add(_batch([2, 3, 4]), 3)
    np.testing.assert_array_equal(buf.view()["reward"], [3, 4, 2])  # oldest (0, 1) overwritten first
    assert buf.ptr == 2 and buf.size == 3
    np.testing.assert_array_equal(buf.oldest_first()["reward"], [2, 3, 4])
    one_shot = RingBuffer(fields, capacity=3)
    one_shot.add(_batch([0, 1, 2, 3, 4]), 5)  # same as adding one at a time
    np.testing.assert_array_equal(one_shot.view()["reward"], [3, 4, 2])
    assert one_shot.ptr == 2


def test_state_dict_round_trip_and_bad_states():
    buf = RingBuffer(transition_fields(2, 1), capacity=4)
    buf.add(_batch([5, 6, 7]), 3)
    copy = RingBuffer(transition_fields(2, 1), capacity=4)
    copy.load_state_dict(buf.state_dict())
    np.testing.assert_array_equal(copy.oldest_first()["reward"], [5, 6, 7])
    assert (copy.ptr, copy.size) == (3, 3)
    for change, words in [({"capacity": 8}, "'capacity' 8 != configured 4"), ({"size": 9}, "out of range"),
                          ({"data": {}}, "missing key 'obs'")]:
        with pytest.raises(ValueError, match=words):
            copy.load_state_dict({**buf.state_dict(), **change})
