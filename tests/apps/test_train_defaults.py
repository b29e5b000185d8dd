"""``biped train``'s tuned defaults are the committed tunings' best trials, and a run trains with them."""

from pathlib import Path

import pytest

from biped.apps.train_defaults import TUNED_DEFAULTS, TUNED_FROM, tuned_defaults
from biped.apps.train_settings import TrainSettings
from biped.apps.training import keep_saved_config
from biped.apps.tuned import tuned_overrides
from biped.core.io import read_json
from learning.registry import ALGORITHMS, derived_defaults, get_algorithm

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("algo", sorted(TUNED_DEFAULTS))
def test_each_tuned_default_is_its_tunings_best_trial(algo):
    path, trial = TUNED_FROM[algo]
    best = tuned_overrides(ROOT / path, algo)  # refuses a tuning that is not finished
    assert read_json(ROOT / path)["methods"][algo]["best"]["number"] == trial
    assert best["task"] == {} and best["parts"] == {}
    # what the tuning held fixed is what the run's size derives (the curriculum gate), the rest is tuned
    fixed = dict(best["learner"])
    tuned = {key: fixed.pop(key) for key in TUNED_DEFAULTS[algo]}
    assert tuned == TUNED_DEFAULTS[algo]
    assert fixed == {k: v for k, v in derived_defaults(get_algorithm(algo), 64).items() if k in fixed}


def test_the_table_names_known_algorithms_and_hands_out_copies():
    assert set(TUNED_DEFAULTS) == set(TUNED_FROM) <= set(ALGORITHMS)
    assert tuned_defaults("no-such-algo") == {}
    tuned_defaults("ppo")["epochs"] = 99
    assert TUNED_DEFAULTS["ppo"]["epochs"] != 99


def test_a_run_takes_them_under_its_own_overrides_and_an_older_run_keeps_its_values():
    task = {"nthread": 1, "reference_dataset": None}
    ppo = TrainSettings(algo="ppo", total_samples=64, num_envs=4, task=task, learner={"epochs": 2})
    saved = {"learner": {"learning_rate": 3e-4, "epochs": 2, "clip": 0.2, "entropy_coef": 0.0}}
    pinned, names = keep_saved_config(ppo, saved)  # started before the tuned defaults
    assert pinned.learner == {"epochs": 2, "learning_rate": 3e-4, "clip": 0.2, "entropy_coef": 0.0}
    assert sorted(names) == ["learner.clip", "learner.entropy_coef", "learner.learning_rate"]
    current = {"learner": {**TUNED_DEFAULTS["ppo"], "epochs": 2}}
    assert keep_saved_config(ppo, current)[1] == []  # a run started with them: nothing to pin
