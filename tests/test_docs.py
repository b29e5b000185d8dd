"""Every config key a user can set has a row in the docs: a config dataclass's fields, and robot.toml's keys.

A config class is a dataclass named ``*Config`` or ``*Settings``, or one with ``BOUNDS``, anywhere in the three
packages; each is found by walking the packages (a new one fails here until it is given a docs file), and
each of its fields needs a table row ``| `name` |`` (or ``| `prefix.name` |``) in that file.
"""

from __future__ import annotations

import dataclasses
import importlib
import pkgutil
import re
from pathlib import Path

import pytest

DOCS = Path(__file__).resolve().parents[1] / "docs"

#: Where each config class's keys are documented, and the prefix its keys are written with there.
CLASS_DOCS: dict[str, tuple[str, str]] = {
    "biped.task.config.TaskConfig": ("task.md", ""),
    "biped.model.terrain.TerrainConfig": ("task.md", "terrain."),
    "biped.sim.randomization.DomainRandomizationConfig": ("task.md", "domain_randomization."),
    "biped.task.rewards.RewardKernels": ("task.md", "kernels."),
    "biped.core.gait.GaitConfig": ("task.md", "gait."),
    "biped.apps.train_settings.TrainSettings": ("learning.md", "settings."),
    "learning.runner.RunnerConfig": ("learning.md", "runner."),
    "learning.ppo.PPOConfig": ("learning.md", ""),
    "learning.sac_config.SACConfig": ("learning.md", ""),
    "learning.replay.HeteroReplayConfig": ("learning.md", "replay."),
    "learning.replay.UniformReplayConfig": ("learning.md", "replay."),
    "learning.curriculum.CurriculumConfig": ("learning.md", "curriculum."),
    "learning.init_state.InitStateConfig": ("learning.md", "init_state."),
    "reference.walk.config.WalkConfig": ("reference.md", ""),
    "reference.dynamics.centroidal.CentroidalConfig": ("reference.md", "centroidal."),
    "reference.dynamics.contact_wrench.ContactWrenchConfig": ("reference.md", "contact_wrench."),
    "reference.envelope.EnvelopeConfig": ("reference.md", "envelope."),
    "reference.footsteps.config.PlannerConfig": ("footsteps.md", ""),
    # robot.toml is read key by key, not field by field: its keys are checked below
    "biped.core.robot_config.RobotConfig": ("robots.md", None),
}


def config_classes() -> dict[str, type]:
    """Every config dataclass of ``biped``, ``reference`` and ``learning``, by its dotted name."""
    found = {}
    for package in ("biped", "reference", "learning"):
        for info in pkgutil.walk_packages(importlib.import_module(package).__path__, f"{package}."):
            if info.name.endswith("__main__"):
                continue
            module = importlib.import_module(info.name)
            for name, obj in vars(module).items():
                if (isinstance(obj, type) and dataclasses.is_dataclass(obj) and obj.__module__ == module.__name__
                        and (name.endswith(("Config", "Settings")) or "BOUNDS" in vars(obj))):
                    found[f"{obj.__module__}.{name}"] = obj
    return found


CLASSES = config_classes()


def _rows(doc: str) -> set[str]:
    """The keys of a docs file's table rows: the backticked name that opens a row."""
    return set(re.findall(r"^\|\s*`([^`]+)`", (DOCS / doc).read_text(), flags=re.M))


def test_every_config_class_has_a_docs_file():
    assert set(CLASSES) - set(CLASS_DOCS) == set(), "add the new config class to CLASS_DOCS and document its keys"
    assert set(CLASS_DOCS) - set(CLASSES) == set(), "a class in CLASS_DOCS is gone: remove it"


@pytest.mark.parametrize("name", sorted(n for n, (_, prefix) in CLASS_DOCS.items() if prefix is not None))
def test_every_field_of_a_config_class_has_a_row(name):
    doc, prefix = CLASS_DOCS[name]
    rows = _rows(doc)
    missing = [f.name for f in dataclasses.fields(CLASSES[name]) if f"{prefix}{f.name}" not in rows]
    assert missing == [], f"{name}: no row '| `{prefix}KEY` |' in docs/{doc} for {missing}"


def test_every_robot_toml_key_is_in_the_format_block():
    from biped.core import robot_config

    text = (DOCS / "robots.md").read_text()
    block = text[text.index("## The format"):]
    block = block[block.index("```toml"): block.index("```", block.index("```toml") + 7)]
    keys = set(re.findall(r"^([a-z_]+)\s*=", block, flags=re.M)) | set(re.findall(r"^\[([a-z_]+)", block, flags=re.M))
    assert set(robot_config._KEYS) - keys == set()
