"""The registry's derived learner defaults: the curriculum gate's mean-action envs follow the run's size."""

import pytest

from learning.registry import CURRICULUM_GATE_SHARE, ablate, derived_defaults, get_algorithm


@pytest.mark.parametrize(("algo", "num_envs", "expected"), [
    ("clppo", 64, {"mean_action_envs": 8}), ("ours", 64, {"mean_action_envs": 8}),
    ("ours", 20, {"mean_action_envs": 2}), ("clppo", 7, {"mean_action_envs": 0}),
    ("ppo", 64, {}), ("mppo", 64, {}),
])
def test_only_algorithms_with_a_curriculum_gate_it_on_mean_action_envs(algo, num_envs, expected):
    assert CURRICULUM_GATE_SHARE == 8
    assert derived_defaults(get_algorithm(algo), num_envs) == expected


def test_an_ablated_curriculum_takes_no_mean_action_envs():
    spec, _ = ablate(get_algorithm("ours"), {"no_curriculum": True})
    assert derived_defaults(spec, 64) == {}


@pytest.mark.parametrize("bad", [0, -8, 8.0, True, "64"])
def test_a_bad_env_count_is_refused_in_one_line(bad):
    with pytest.raises(ValueError, match="num_envs must be an integer >= 1"):
        derived_defaults(get_algorithm("clppo"), bad)
