r"""The mirror loss both learners share: a policy asked to act mirrored in mirrored states.

The env gives its mirror as permutations with signs, :math:`(M x)_i = s_i \, x_{p_i}` for observations and
actions (the learner knows nothing of what they mean). At normalised observations :math:`z` of raw states
:math:`s`, the loss is

.. math::

    L_{sym} = \frac{1}{B\,|A|} \sum_b \bigl\| \mu\bigl(\mathrm{norm}(M_o s_b)\bigr) - M_a \, \mu(z_b) \bigr\|^2,

with gradients through both sides (Mittal et al.'s symmetry loss, as in PPO's ``symmetry_coef``); the
entropy-regularised learner applies it to its pre-squash mean.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import torch

from learning.networks import RunningNormalizer

__all__ = ["mirror_tensors", "symmetry_loss"]

#: the mirror as tensors: (obs_index, obs_sign, action_index, action_sign)
Mirror = tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]


def mirror_tensors(mirror: tuple[np.ndarray, ...] | None, obs_dim: int, action_dim: int, device: torch.device,
                   who: str) -> Mirror:
    """The env's mirror maps as tensors, checked: permutations of the right sizes with signs ±1.

    Raises:
        ValueError: No maps, or maps of the wrong sizes (one line naming ``who``, the config asking for them).
    """
    if mirror is None:
        raise ValueError(f"{who}.symmetry_coef > 0 needs the env's mirror maps (mirror=...)")
    obs_index, obs_sign, action_index, action_sign = (np.asarray(m) for m in mirror)
    for name, index, sign, n in (("observation", obs_index, obs_sign, obs_dim),
                                 ("action", action_index, action_sign, action_dim)):
        if sorted(index.tolist()) != list(range(n)) or sign.shape != (n,) or not np.all(np.abs(sign) == 1.0):
            raise ValueError(f"{who}: the {name} mirror must be a permutation of {n} entries with signs ±1")
    return (torch.as_tensor(obs_index, dtype=torch.long, device=device),
            torch.as_tensor(obs_sign, dtype=torch.float32, device=device),
            torch.as_tensor(action_index, dtype=torch.long, device=device),
            torch.as_tensor(action_sign, dtype=torch.float32, device=device))


def symmetry_loss(mean: Callable[[torch.Tensor], torch.Tensor], normalizer: RunningNormalizer,
                  normalized_obs: torch.Tensor, mu: torch.Tensor, mirror: Mirror) -> torch.Tensor:
    """:math:`L_{sym}` of the mean ``mean`` (normalised obs → mean action) with ``mu = mean(normalized_obs)``."""
    obs_index, obs_sign, action_index, action_sign = mirror
    raw = normalizer.denormalize(normalized_obs)
    mirrored = normalizer(raw[:, obs_index] * obs_sign)
    return ((mean(mirrored) - mu[:, action_index] * action_sign) ** 2).mean()
