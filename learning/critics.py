r"""The twin soft Q critics of the entropy-regularised learner, and how each kind makes its Bellman target.

Three kinds (``SACConfig.critic``):

- ``"mlp"``: Linear-ReLU layers with Polyak-averaged target critics, SAC's own (Haarnoja et al. 2018).
- ``"layernorm"``: Linear-[Dropout]-LayerNorm-ReLU with target critics, DroQ's (Hiraoka et al. 2022), meant
  for many gradient steps per sample (an update-to-data ratio of 10-20).
- ``"batchnorm"``: BatchNorm on the input and after each hidden Linear and no target network, CrossQ's
  (Bhatt et al. 2024). Current and next state-actions go through the critics as one batch, so both are
  normalised by the same statistics; the next half is then detached to make the target

  .. math::

      y = r + \gamma^m (1 - d) \left[\min_i Q_i(s', a') - \vartheta \log \pi(a' \mid s')\right],
      \qquad (Q(s, a), Q(s', a')) = Q\left(\begin{bmatrix} s & a \\ s' & a' \end{bmatrix}\right).

  The actor reads the critics in evaluation mode (running statistics). Torch has BatchNorm, not the
  Batch Renormalization of CrossQ's final version; the running statistics move by ``bn_momentum``
  (0.01, flax's 0.99) per step.
"""

from __future__ import annotations

import torch
from torch import nn

from learning.networks import forward_mixed

CRITIC_KINDS = ("mlp", "layernorm", "batchnorm")


def critic_mlp(in_dim: int, hidden: tuple[int, ...], kind: str, dropout: float = 0.0,
               bn_momentum: float = 0.01) -> nn.Sequential:
    """``in → hidden… → 1`` of the critic ``kind`` (see the module docstring); the output layer is a bare Linear."""
    if kind not in CRITIC_KINDS:
        raise ValueError(f"critic kind must be one of {CRITIC_KINDS}, got {kind!r}")
    layers: list[nn.Module] = [nn.BatchNorm1d(in_dim, momentum=bn_momentum)] if kind == "batchnorm" else []
    last = in_dim
    for width in hidden:
        layers.append(nn.Linear(last, width))
        if kind == "layernorm":
            if dropout > 0:
                layers.append(nn.Dropout(dropout))
            layers.append(nn.LayerNorm(width))
        elif kind == "batchnorm":
            layers.append(nn.BatchNorm1d(width, momentum=bn_momentum))
        layers.append(nn.ReLU())
        last = width
    layers.append(nn.Linear(last, 1))
    return nn.Sequential(*layers)


class TwinQ(nn.Module):
    """Two independent critics Q_φ1(s, a), Q_φ2(s, a) (clipped double Q) of one ``kind``."""

    def __init__(self, obs_dim: int, action_dim: int, hidden: tuple[int, ...] = (256, 256),
                 hidden_dtype: torch.dtype | None = None, kind: str = "mlp", dropout: float = 0.0,
                 bn_momentum: float = 0.01) -> None:
        super().__init__()
        self.kind = kind
        self.q1 = critic_mlp(obs_dim + action_dim, hidden, kind, dropout, bn_momentum)
        self.q2 = critic_mlp(obs_dim + action_dim, hidden, kind, dropout, bn_momentum)
        self.hidden_dtype = hidden_dtype  # see networks.forward_mixed; not saved: a run's config sets it

    @property
    def has_target(self) -> bool:
        """Whether this kind bootstraps from Polyak-averaged target critics (all but ``"batchnorm"``)."""
        return self.kind != "batchnorm"

    def forward(self, obs: torch.Tensor, action: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """``(Q1, Q2)``, each ``(B,)``, at normalised observations and actions in the action box."""
        x = torch.cat([obs, action], dim=-1)
        return (forward_mixed(self.q1, x, self.hidden_dtype).squeeze(-1),
                forward_mixed(self.q2, x, self.hidden_dtype).squeeze(-1))

    def joint(self, obs: torch.Tensor, action: torch.Tensor, next_obs: torch.Tensor,
              next_action: torch.Tensor) -> tuple[tuple[torch.Tensor, torch.Tensor], tuple[torch.Tensor, torch.Tensor]]:
        """CrossQ's pass: ``((Q1, Q2)(s, a), (Q1, Q2)(s', a'))`` from one batch of both, the second detached."""
        n = obs.shape[0]
        q1, q2 = self(torch.cat([obs, next_obs]), torch.cat([action, next_action]))
        return (q1[:n], q2[:n]), (q1[n:].detach(), q2[n:].detach())
