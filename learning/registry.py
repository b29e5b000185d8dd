"""The algorithms, by name: each is a learner plus episode-level parts (no copied scripts).

| name    | learner | parts                                   |
|---------|---------|-----------------------------------------|
| `ppo`   | PPO     | –                                       |
| `clppo` | PPO     | curriculum (Eq. 13-18, Algorithm 1)     |
| `mppo`  | PPO     | initial-state agent (Eq. 9-10)          |
| `ours`  | SAC     | initial-state agent, curriculum; heterogeneous replay (Eq. 7-12) |

Ablations switch pieces off: ``no_replay`` (a uniform buffer), ``no_init_agent``, ``no_curriculum``,
``fixed_entropy`` (a fixed ϑ).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from learning.curriculum import CurriculumConfig
from learning.init_state import InitStateConfig, InitStatePart
from learning.parts import CurriculumPart

if TYPE_CHECKING:  # the learners load torch: imported where they are built, so the names load light (CLI help)
    import numpy as np

    from learning.protocols import EpisodePart, Learner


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
    "mppo": AlgorithmSpec("mppo", "ppo", ("init_state",), "PPO + initial-state agent"),
    "ours": AlgorithmSpec("ours", "sac", ("init_state", "curriculum"),
                          "entropy-regularised actor-critic + initial-state agent + heterogeneous replay + curriculum"),
}

ABLATIONS = ("no_replay", "no_init_agent", "no_curriculum", "fixed_entropy")

#: Curriculum used by the registered algorithms: the config's own defaults (one definition of them).
CURRICULUM = CurriculumConfig()



def _learner_configs() -> dict[str, type]:
    from learning.ppo import PPOConfig
    from learning.sac import SACConfig

    return {"ppo": PPOConfig, "sac": SACConfig}


def get_algorithm(name: str) -> AlgorithmSpec:
    """Look an algorithm up; an unknown name gives a one-line error listing the known ones."""
    if name not in ALGORITHMS:
        raise ValueError(f"unknown algorithm '{name}' (known: {', '.join(ALGORITHMS)})")
    return ALGORITHMS[name]


def ablate(spec: AlgorithmSpec, ablations: Mapping[str, Any] | None) -> tuple[AlgorithmSpec, dict[str, Any]]:
    """Apply ablations to ``spec``: the reduced spec and the learner overrides they imply.

    ``ablations`` maps a name of :data:`ABLATIONS` to True (or, for ``fixed_entropy``, the fixed ϑ).
    """
    ablations = dict(ablations or {})
    bad = sorted(set(ablations) - set(ABLATIONS))
    if bad:
        raise ValueError(f"unknown ablation '{bad[0]}' (known: {', '.join(ABLATIONS)})")
    dropped = {"init_state"} if ablations.get("no_init_agent") else set()
    dropped |= {"curriculum"} if ablations.get("no_curriculum") else set()
    parts = tuple(p for p in spec.parts if p not in dropped)
    overrides: dict[str, Any] = {}
    if ablations.get("no_replay") or ablations.get("fixed_entropy") is not None:
        if spec.learner != "sac":
            raise ValueError(f"{spec.name}: no_replay / fixed_entropy apply to the entropy-regularised learner only")
        if ablations.get("no_replay"):
            overrides["replay"] = "uniform"
        if ablations.get("fixed_entropy") is not None:
            overrides["fixed_alpha"] = float(ablations["fixed_entropy"])
    name = spec.name + "".join(f"-{a.replace('_', '-')}" for a in ABLATIONS if ablations.get(a) not in (None, False))
    return AlgorithmSpec(name, spec.learner, parts, spec.description), overrides


#: 1 in this many envs acts with the mean action where a curriculum judges the policy (8 of 64, as tuned)
CURRICULUM_GATE_SHARE = 8


def derived_defaults(spec: AlgorithmSpec, num_envs: int) -> dict[str, Any]:
    """The learner settings that follow from the algorithm and the run's size (an override replaces them).

    A curriculum is judged on mean-action episodes: the last ``num_envs // CURRICULUM_GATE_SHARE`` envs
    act with the mean action and only their episodes gate a level (below that many envs none do, and the
    gate reads the sampled-action episodes). Exploration noise otherwise decides the gate: with it CLPPO
    never left level 0 in five tuning trials (docs/comparison.md).
    """
    if not isinstance(num_envs, int) or isinstance(num_envs, bool) or num_envs < 1:
        raise ValueError(f"num_envs must be an integer >= 1, got {num_envs!r}")
    return {"mean_action_envs": num_envs // CURRICULUM_GATE_SHARE} if "curriculum" in spec.parts else {}


def learner_config_class(spec: AlgorithmSpec) -> type:
    """The config dataclass of ``spec``'s learner (``PPOConfig``, ``SACConfig``)."""
    return _learner_configs()[spec.learner]


def learner_config(spec: AlgorithmSpec, overrides: Mapping[str, Any] | None = None) -> Any:
    """The learner's config with ``overrides`` (unknown keys raise a one-line error naming them)."""
    cls = _learner_configs()[spec.learner]
    known = {f.name for f in dataclasses.fields(cls)}
    overrides = dict(overrides or {})
    bad = sorted(set(overrides) - known)
    if bad:
        raise ValueError(f"{spec.name} config: unknown key '{bad[0]}' (known: {', '.join(sorted(known))})")
    values = {k: tuple(v) if isinstance(v, list) else v for k, v in overrides.items()}
    return cls(**values)


def build(spec: AlgorithmSpec, obs_dim: int, action_dim: int, num_envs: int, seed: int,
          learner_overrides: Mapping[str, Any] | None = None, device: str | None = None,
          part_options: Mapping[str, Any] | None = None,
          num_initial_states: int | None = None,
          mirror: tuple[np.ndarray, ...] | None = None,
          actor_obs_dim: int | None = None) -> tuple[Learner, list[EpisodePart]]:
    """Build the learner and the parts of ``spec``.

    ``num_initial_states``: the env's start bank size; ``mirror``: the env's mirror maps (the learners' symmetry loss);
    ``actor_obs_dim``: the env's actor prefix of the observation (an asymmetric critic; None: all of it).
    """
    from learning.ppo import PPO
    from learning.sac import SAC

    cfg = learner_config(spec, learner_overrides)
    if spec.learner == "ppo":
        learner: Learner = PPO(obs_dim, action_dim, num_envs, cfg, seed=seed, device=device, mirror=mirror,
                               actor_obs_dim=actor_obs_dim)
    elif spec.learner == "sac":
        learner = SAC(obs_dim, action_dim, num_envs, cfg, seed=seed, device=device, actor_obs_dim=actor_obs_dim,
                      mirror=mirror)
    else:  # pragma: no cover - guarded by the registry
        raise ValueError(f"unknown learner '{spec.learner}'")
    options = dict(part_options or {})
    parts: list[EpisodePart] = []
    for part in spec.parts:
        if part == "curriculum":
            parts.append(CurriculumPart(options.get("curriculum", dataclasses.replace(CURRICULUM, seed=seed))))
        elif part == "init_state":
            if not num_initial_states:
                raise ValueError(f"{spec.name}: the env offers no initial-state candidates for the initial-state agent")
            config = options.get("init_state", InitStateConfig(seed=seed + 1))
            parts.append(InitStatePart(num_initial_states, config))
        else:  # pragma: no cover - guarded by the registry
            raise ValueError(f"unknown part '{part}'")
    return learner, parts
