"""A sweep block's ``tuned``: the best settings of a finished tuning, read from its ``tune.json``."""

import json
import math

import pytest

from biped.apps.sweep_plan import read_sweep
from biped.apps.tuned import set_dotted, tuned_overrides

BEST = {"learner.learning_rate": 2.5e-4, "learner.epochs": 7, "parts.curriculum.threshold": 0.7}


def _tune_file(tmp_path, complete=2, params=None, name="tune.json"):
    """A ``tune.json`` as ``biped tune`` writes it: two trials per method, ``clppo`` tuned (``ppo`` by default too)."""
    params = BEST if params is None else params
    entry = {"complete": complete, "trials": [],
             "best": {"number": 1, "params": params, "value": 0.03} if complete else None}
    ppo = {**entry, "best": {"number": 0, "params": {"learner.learning_rate": 4e-4}, "value": 0.1}}
    data = {"name": "t", "objective": "falls_then_tracking", "trials_per_method": 2, "seeds": [10],
            "methods": {"clppo": entry, "ppo": ppo}}
    path = tmp_path / name
    path.write_text(json.dumps(data))
    return path


def test_the_best_parameters_become_nested_overrides(tmp_path):
    got = tuned_overrides(_tune_file(tmp_path), "clppo")
    assert got == {"learner": {"learning_rate": 2.5e-4, "epochs": 7}, "task": {},
                   "parts": {"curriculum": {"threshold": 0.7}}}


def test_what_the_tuning_held_fixed_comes_with_the_best_parameters(tmp_path):
    path = _tune_file(tmp_path)
    data = json.loads(path.read_text())
    data["methods"]["clppo"]["fixed"] = {"learner": {"mean_action_envs": 8}, "parts": {"curriculum": {"sigma": 1.0}}}
    path.write_text(json.dumps(data))
    got = tuned_overrides(path, "clppo")
    assert got["learner"] == {"mean_action_envs": 8, "learning_rate": 2.5e-4, "epochs": 7}
    assert got["parts"] == {"curriculum": {"sigma": 1.0, "threshold": 0.7}}
    data["methods"]["clppo"]["fixed"] = {"task": {"nthread": 1}}
    path.write_text(json.dumps(data))
    with pytest.raises(ValueError, match="fixed settings must be learner and parts tables"):
        tuned_overrides(path, "clppo")


def test_setting_a_dotted_key_leaves_a_shared_table_as_it_was():
    shared = {"curriculum": {"sigma": 1.5}}
    overrides = {"parts": shared}
    set_dotted(overrides, ("parts", "curriculum", "threshold"), 0.7)
    assert overrides == {"parts": {"curriculum": {"sigma": 1.5, "threshold": 0.7}}}
    assert shared == {"curriculum": {"sigma": 1.5}}


@pytest.mark.parametrize(("kwargs", "method", "message"), [
    ({"complete": 1}, "clppo", "the tuning of 'clppo' is not finished (1 of 2 trials complete)"),
    ({"complete": 0}, "clppo", "not finished (0 of 2"),
    ({}, "mppo", "no tuned method 'mppo' (tuned: clppo, ppo)"),
    ({"params": {"learning_rate": 1e-3}}, "clppo", "'learning_rate' is not learner.KEY"),
    ({"params": {"parts.threshold": 0.5}}, "clppo", "'parts.threshold' is not learner.KEY"),
    ({"params": {"learner.clip": math.nan}}, "clppo", "'learner.clip' must be finite"),
])
def test_an_unfinished_or_odd_tuning_is_refused_in_one_line(tmp_path, kwargs, method, message):
    path = _tune_file(tmp_path, **kwargs)
    with pytest.raises(ValueError) as err:
        tuned_overrides(path, method)
    assert message in str(err.value) and str(path) in str(err.value) and "\n" not in str(err.value)


def test_a_file_that_is_no_tuning_is_refused(tmp_path):
    with pytest.raises(ValueError, match="no such tune file"):
        tuned_overrides(tmp_path / "missing.json", "ppo")
    (tmp_path / "other.json").write_text(json.dumps({"methods": {}}))
    with pytest.raises(ValueError, match="not a tune file"):
        tuned_overrides(tmp_path / "other.json", "ppo")


SWEEP = """
steps = 64
seeds = [0]
envs = 4
cpus_per_trial = 1

[[grid]]
algos = ["ppo", "clppo"]
tuned = "{tune}"
task = {{episode_steps = 12, reference_dataset = "none"}}
learner = {{num_steps = 8{extra}}}
"""


def test_each_algorithm_of_a_block_trains_with_its_own_best_settings(tmp_path):
    tune = _tune_file(tmp_path)
    (tmp_path / "s.toml").write_text(SWEEP.format(tune=tune, extra=""))
    trials = {t.method: t.settings for t in read_sweep(tmp_path / "s.toml").trials}
    assert trials["ppo"].learner["learning_rate"] == 4e-4 and trials["ppo"].learner["num_steps"] == 8
    assert trials["clppo"].learner["learning_rate"] == 2.5e-4 and trials["clppo"].learner["epochs"] == 7
    assert trials["clppo"].parts == {"curriculum": {"threshold": 0.7}}


def test_a_key_set_by_the_block_and_by_its_tuning_is_refused(tmp_path):
    tune = _tune_file(tmp_path)
    (tmp_path / "s.toml").write_text(SWEEP.format(tune=tune, extra=", learning_rate = 1e-3"))
    with pytest.raises(ValueError, match=r"grid\[0\]: learner.learning_rate is set by the block and by its tuning"):
        read_sweep(tmp_path / "s.toml")
    (tmp_path / "u.toml").write_text(SWEEP.format(tune=_tune_file(tmp_path, complete=1, name="u.json"), extra=""))
    with pytest.raises(ValueError, match=r"grid\[0\].tuned \(ppo\): .*not finished"):
        read_sweep(tmp_path / "u.toml")
