"""The push curriculum: the largest push grows with each robot's steps, by hand; old checkpoints still load."""

import numpy as np
import pytest

from biped.sim.randomization import DomainRandomizationConfig
from biped.task.pushes import Pushes, pushes_per_episode


def _pushes(ramp, n=4, low=50.0, high=200.0, phase="random"):
    cfg = DomainRandomizationConfig(enabled=True, push_interval_steps=10, push_force=(low, high), push_ramp_steps=ramp,
                                    push_phase=phase)
    return Pushes(cfg, n, 5, 0.004)


def _run(pushes, steps, rng):
    magnitudes = []
    for k in range(steps):
        ceiling = pushes.largest(slice(None)).copy()
        before = pushes.remaining.copy()
        pushes.schedule(np.full(len(before), k), slice(None), rng)
        started = pushes.remaining > before
        magnitudes += [(m, c) for m, c in zip(np.linalg.norm(pushes.force[started], axis=1), ceiling[started],
                                              strict=True)]
        pushes.forces(slice(None))
    return magnitudes


def test_the_largest_push_grows_linearly_over_the_ramp_then_stays():
    pushes = _pushes(100)
    pushes.steps[:] = [0, 50, 100, 400]
    np.testing.assert_allclose(pushes.largest(slice(None)), [50.0, 125.0, 200.0, 200.0])
    np.testing.assert_allclose(_pushes(0).largest(slice(None)), 200.0)  # no ramp: the whole range at once
    drawn = _run(_pushes(300), 300, np.random.default_rng(0))
    # each push under the ceiling of its step (the step count advances first: +1 step of slack)
    assert drawn and all(50.0 <= m <= c + 150.0 / 300 + 1e-9 for m, c in drawn)
    early = [m for m, _ in drawn[:8]]
    assert max(early) < 125.0  # the first pushes, in the first 100 steps, stay small


def test_a_checkpoint_from_before_the_curriculum_loads_with_no_step_counted():
    pushes = _pushes(100)
    _run(pushes, 30, np.random.default_rng(1))
    state = pushes.state_dict()
    assert (state["steps"] == 30).all()
    old = {k: v for k, v in state.items() if k not in ("steps", "acting")}
    restored = _pushes(100)
    restored.load_state_dict(old)
    assert (restored.steps == 0).all() and not restored.acting.any()
    restored.load_state_dict(state)
    np.testing.assert_array_equal(restored.steps, pushes.steps)


@pytest.mark.parametrize("phase", ["random", "switch"])
def test_an_episode_holds_a_push_in_each_window_after_the_first(phase):
    # 60 steps in windows of 10: windows 1..5 each push once, whatever the phase drawn; the task's order in
    # each step (OmniWalkTask.step_async, step_wait): this step's forces, then the schedule at its episode step
    pushes, rng = _pushes(0, n=64, phase=phase), np.random.default_rng(1)
    for k in range(60):
        pushes.forces(slice(None))
        pushes.schedule(np.full(64, k), slice(None), rng)
    assert pushes_per_episode(60, 10) == 5
    np.testing.assert_array_equal(pushes.started, 5)
    assert pushes_per_episode(1800, 150) == 11 and pushes_per_episode(5, 10) == 0
    with pytest.raises(ValueError):
        pushes_per_episode(10, 0)

