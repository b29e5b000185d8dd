r"""The tanh-squashed Gaussian policy of the entropy-regularised learner: density, reparameterised draw, networks.

An action is :math:`a = \tanh(u)`, :math:`u \sim \mathcal N(\mu_\theta(s), \operatorname{diag}\sigma_\theta(s)^2)`.
An action bound :math:`b \in (0, 1]^{|A|}` narrows the box to :math:`a = b \odot \tanh(u)` (``b = 1``: the
env's whole [−1, 1]). By the change of variables the log-density, summed over the action's dimensions, is

.. math::

    \log \pi(a \mid s) = \sum_i \left[\log \mathcal N(u_i; \mu_i, \sigma_i) - \log(1 - \tanh^2 u_i)
    - \log b_i\right],

so that Eq. 7's entropy :math:`-\log \pi(a \mid s)` is that of the squashed action, the one the env sees.
The deployed policy is the mean action :math:`b \odot \tanh(\mu_\theta(s))` (:class:`SquashedMeanPolicy`).
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import nn

from learning.networks import RunningNormalizer, mlp

#: Bounds on the actor's log σ: below −5 the tanh-Gaussian is numerically a point mass, above 2 it is
#: a coin flip between ±1 (CleanRL / SpinningUp use the same window).
LOG_STD_MIN, LOG_STD_MAX = -5.0, 2.0
_LOG_SQRT_2PI = 0.5 * math.log(2.0 * math.pi)


def tanh_log_det_jacobian(u: torch.Tensor) -> torch.Tensor:
    """``log(1 − tanh(u)²)`` per element, in the overflow-free form ``2 (log 2 − u − softplus(−2u))``."""
    return 2.0 * (math.log(2.0) - u - F.softplus(-2.0 * u))


def squashed_gaussian_log_prob(u: torch.Tensor, mu: torch.Tensor, log_std: torch.Tensor) -> torch.Tensor:
    """``log π(a|s)`` of ``a = tanh(u)``, ``u ~ N(μ, σ²)`` (diagonal), summed over action dimensions.

    Change of variables: ``log π(a) = Σ_i [log N(u_i; μ_i, σ_i) − log(1 − tanh(u_i)²)]``, so that
    Eq. 7's ``ε(π) = −log π(a|s)`` is the entropy of the *squashed* action, the one the env sees.
    """
    z = (u - mu) * torch.exp(-log_std)
    gaussian = -0.5 * z.pow(2) - log_std - _LOG_SQRT_2PI
    return (gaussian - tanh_log_det_jacobian(u)).sum(-1)


def squashed_gaussian_sample(mu: torch.Tensor, log_std: torch.Tensor, noise: torch.Tensor,
                             bound: torch.Tensor | float = 1.0) -> tuple[torch.Tensor, torch.Tensor]:
    """Reparameterised draw ``a = b · tanh(μ + σ ξ)`` with ``ξ = noise``, ``b = bound``; returns ``(a, log π(a|s))``."""
    u = mu + torch.exp(log_std) * noise
    gaussian = -0.5 * noise.pow(2) - log_std - _LOG_SQRT_2PI  # (u − μ)/σ = ξ exactly
    log_prob = (gaussian - tanh_log_det_jacobian(u)).sum(-1)
    if isinstance(bound, torch.Tensor):
        log_prob = log_prob - torch.log(bound).sum()
    elif bound != 1.0:
        log_prob = log_prob - mu.shape[-1] * math.log(bound)
    return bound * torch.tanh(u), log_prob


class SquashedGaussianActor(nn.Module):
    """π(a | s) = b · tanh(N(μ_θ(s), diag σ_θ(s)²)), a state-dependent σ bounded to [e^−5, e^2].

    ``bound``: the action box's half-widths ``b`` (one per dimension, or one for all), in (0, 1].
    ``init_std``: start with σ ≈ this everywhere and μ ≈ 0 (the heads' weights scaled by 0.01, as in
    RSL-RL-SAC's small initial σ); None keeps torch's default initialisation (σ ≈ 1). It reads the first
    ``obs_dim`` entries of what it is given (an asymmetric critic's observation is longer).
    """

    def __init__(self, obs_dim: int, action_dim: int, hidden: tuple[int, ...] = (256, 256),
                 bound: float | tuple[float, ...] = 1.0, init_std: float | None = None) -> None:
        super().__init__()
        self.in_dim = obs_dim
        self.trunk = mlp(obs_dim, hidden[:-1], hidden[-1], nn.ReLU)
        self.trunk.append(nn.ReLU())
        self.mu = nn.Linear(hidden[-1], action_dim)
        self.log_std = nn.Linear(hidden[-1], action_dim)
        # not saved with the weights: the run's config sets it, so older checkpoints load unchanged
        self.register_buffer("bound", torch.broadcast_to(torch.as_tensor(bound, dtype=torch.float32),
                                                         (action_dim,)).clone(), persistent=False)
        if init_std is not None:
            with torch.no_grad():
                for head in (self.mu, self.log_std):
                    head.weight.mul_(0.01)
                self.mu.bias.zero_()
                self.log_std.bias.fill_(math.log(init_std))

    def sample(self, obs: torch.Tensor, noise: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Reparameterised ``(a, log π(a|s))`` at normalised ``obs`` with standard-normal ``noise``."""
        mu, log_std = self(obs)
        return squashed_gaussian_sample(mu, log_std, noise, self.bound)

    def mean_action(self, obs: torch.Tensor) -> torch.Tensor:
        """The deterministic action ``b · tanh(μ(s))`` at normalised ``obs``."""
        return self.bound * torch.tanh(self.mu(self.trunk(obs[..., : self.in_dim])))

    def forward(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """``(μ, log σ)`` at normalised observations ``obs``."""
        h = self.trunk(obs[..., : self.in_dim])
        return self.mu(h), torch.clamp(self.log_std(h), LOG_STD_MIN, LOG_STD_MAX)


class SquashedMeanPolicy(nn.Module):
    """Raw actor observation → ``b · tanh(μ(normalised obs))``, normaliser included: the exported policy."""

    def __init__(self, normalizer: RunningNormalizer, actor: SquashedGaussianActor) -> None:
        super().__init__()
        self.normalizer = normalizer.head(actor.in_dim)
        self.trunk = actor.trunk
        self.mu = actor.mu
        self.register_buffer("bound", actor.bound.clone(), persistent=False)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        """Deterministic action in the actor's box (inside [−1, 1]) for raw actor observations ``(B, in_dim)``."""
        return self.bound * torch.tanh(self.mu(self.trunk(self.normalizer(obs))))
