"""The algorithms, by name: each is a learner plus episode-level parts (no copied scripts).

| name    | learner | parts                                   |
|---------|---------|-----------------------------------------|
| `ppo`   | PPO     | –                                       |
| `clppo` | PPO     | curriculum (Eq. 13-18, Algorithm 1)     |
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from learning.curriculum import CurriculumConfig
from learning.parts import CurriculumPart
from learning.ppo import PPO, PPOConfig
from learning.runner import EpisodePart, Learner


@dataclass(frozen=True)
class AlgorithmSpec:
    """One registered algorithm: its learner kind and its episode-level parts."""

    name: str
    learner: str
    parts: tuple[str, ...]
    description: str


ALGORITHMS: dict[str, AlgorithmSpec] = {
    "ppo": AlgorithmSpec("ppo", "ppo", (), "PPO (the paper's baseline)"),
    "clppo": AlgorithmSpec("clppo", "ppo", ("curriculum",), "PPO + discretized-Gaussian curriculum"),
}

#: Curriculum used by the registered algorithms. σ = 1.5 rather than 1: with σ = 1, Eq. 16 puts 96 % of
#: resets on the current level, which is barely a distribution (docs/learning-components.md).
CURRICULUM = CurriculumConfig(num_levels=6, sigma=1.5, threshold=0.8, window=100, min_episodes=50)

_LEARNER_CONFIGS = {"ppo": PPOConfig}


def get_algorithm(name: str) -> AlgorithmSpec:
    """Look an algorithm up; an unknown name gives a one-line error listing the known ones."""
    if name not in ALGORITHMS:
        raise ValueError(f"unknown algorithm '{name}' (known: {', '.join(ALGORITHMS)})")
    return ALGORITHMS[name]


def learner_config(spec: AlgorithmSpec, overrides: Mapping[str, Any] | None = None) -> Any:
    """The learner's config with ``overrides`` (unknown keys raise a one-line error naming them)."""
    cls = _LEARNER_CONFIGS[spec.learner]
    known = {f.name for f in dataclasses.fields(cls)}
    overrides = dict(overrides or {})
    bad = sorted(set(overrides) - known)
    if bad:
        raise ValueError(f"{spec.name} config: unknown key '{bad[0]}' (known: {', '.join(sorted(known))})")
    values = {k: tuple(v) if isinstance(v, list) else v for k, v in overrides.items()}
    return cls(**values)


def build(spec: AlgorithmSpec, obs_dim: int, action_dim: int, num_envs: int, seed: int,
          learner_overrides: Mapping[str, Any] | None = None, device: str | None = None,
          part_options: Mapping[str, Any] | None = None) -> tuple[Learner, list[EpisodePart]]:
    """Build the learner and the parts of ``spec``."""
    cfg = learner_config(spec, learner_overrides)
    if spec.learner == "ppo":
        learner: Learner = PPO(obs_dim, action_dim, num_envs, cfg, seed=seed, device=device)
    else:  # pragma: no cover - guarded by the registry
        raise ValueError(f"unknown learner '{spec.learner}'")
    options = dict(part_options or {})
    parts: list[EpisodePart] = []
    for part in spec.parts:
        if part == "curriculum":
            parts.append(CurriculumPart(options.get("curriculum", dataclasses.replace(CURRICULUM, seed=seed))))
        else:  # pragma: no cover - guarded by the registry
            raise ValueError(f"unknown part '{part}'")
    return learner, parts
