"""Each algorithm's learner defaults in ``biped train``: the settings its tuning chose (#42).

``biped tune`` gave every method the same six Optuna trials on the tuning seed 10 (5 M samples, the task
with a new command every 3 s, scored on 32 ``omni`` robots; docs/sweeps.md): ``ppo`` and ``mppo`` in
``configs/tune/compare.toml``, ``clppo`` and ``ours`` again in ``configs/tune/compare-gate.toml`` with their
curriculum gated on mean-action episodes (docs/comparison.md). A method's best trial becomes its default
here, so ``biped train --algo ppo`` trains what the comparison compared. The values are copied from the
committed ``tune.json`` of each tuning, and ``tests/apps/test_train_defaults.py`` checks that they are its
best trial's, digit for digit. A run's flags and ``--learner`` come on top; a run started under other
defaults keeps its own on resume (``biped.apps.training.keep_saved_config``).
"""

from __future__ import annotations

from typing import Any

__all__ = ["TUNED_DEFAULTS", "TUNED_FROM", "tuned_defaults"]

#: algorithm → the committed tuning its defaults come from (a path from the repository root) and its trial
TUNED_FROM: dict[str, tuple[str, int]] = {
    "ppo": ("docs/data/tune-compare/tune.json", 4),
    "mppo": ("docs/data/tune-compare/tune.json", 5),
    "clppo": ("docs/data/tune-gate/tune.json", 3),
    "ours": ("docs/data/tune-gate/tune.json", 0),
}

#: algorithm → its best trial's learner settings (the tuned ones; every other setting is the learner's default)
TUNED_DEFAULTS: dict[str, dict[str, Any]] = {
    "ppo": {"learning_rate": 0.0008679003943650174, "entropy_coef": 0.008883509074791868,
            "clip": 0.1522644824900619, "epochs": 4},
    "mppo": {"learning_rate": 0.0009630137295527395, "entropy_coef": 0.00041229768957647735,
             "clip": 0.2927728609557663, "epochs": 8},
    "clppo": {"learning_rate": 0.0005227949036786694, "entropy_coef": 0.0009282529172814566,
              "clip": 0.28638507559740944, "epochs": 4},
    "ours": {"target_entropy": -4.5118649607267525, "alpha_learning_rate": 0.001138731709216906,
             "learning_rate": 0.00040064836619643974, "init_std": 0.5903948646972071},
}


def tuned_defaults(algo: str) -> dict[str, Any]:
    """The learner settings ``algo``'s tuning chose (empty where it has none); a copy, free to change."""
    return dict(TUNED_DEFAULTS.get(algo, {}))
