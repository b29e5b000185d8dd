"""Networks shared by the learners: running observation normaliser, MLPs, Gaussian actor, critic."""

from __future__ import annotations

import math

import torch
from torch import nn


def native_bf16_matmul() -> bool:
    """True where the CPU multiplies bfloat16 matrices natively (AMX tiles): there bf16 GEMMs are ~10× fp32."""
    try:
        return bool(torch.cpu._is_amx_tile_supported())
    except AttributeError:  # a torch without the probe: assume no
        return False


#: ``critic_dtype`` choices of the learners: the dtype of the critics' hidden layers (None: float32)
CRITIC_DTYPES = {"auto": None, "float32": None, "bfloat16": torch.bfloat16}


def critic_hidden_dtype(choice: str, device: torch.device) -> torch.dtype | None:
    """Resolve a learner's ``critic_dtype``: ``"auto"`` is bfloat16 on a CPU with native bf16 matmul, else None."""
    if choice == "auto":
        return torch.bfloat16 if device.type == "cpu" and native_bf16_matmul() else None
    return CRITIC_DTYPES[choice]


def forward_mixed(net: nn.Sequential, x: torch.Tensor, hidden_dtype: torch.dtype | None) -> torch.Tensor:
    """``net(x)`` with its hidden layers under ``autocast(hidden_dtype)`` and its output layer in float32.

    ``hidden_dtype`` None runs everything in float32. Keeping the last layer in float32 keeps outputs of
    O(100) (values) from being rounded to bfloat16's 1-in-256 steps.
    """
    if hidden_dtype is None:
        return net(x)
    with torch.autocast(x.device.type, dtype=hidden_dtype):
        hidden = net[:-1](x)
    return net[-1](hidden.float())


class RunningNormalizer(nn.Module):
    """Running mean/variance of observations (parallel Welford), saved with the model.

    ``forward`` returns ``clip((x - mean) / sqrt(var + eps), ±clip)``; ``update`` folds in a batch.
    """

    def __init__(self, size: int, clip: float = 10.0, eps: float = 1e-8) -> None:
        super().__init__()
        self.register_buffer("mean", torch.zeros(size, dtype=torch.float64))
        self.register_buffer("var", torch.ones(size, dtype=torch.float64))
        self.register_buffer("count", torch.tensor(eps, dtype=torch.float64))
        self.clip = clip
        self.eps = eps

    @torch.no_grad()
    def update(self, x: torch.Tensor) -> None:
        """Fold a batch ``(B, size)`` into the running moments (Chan et al.'s parallel update)."""
        x = x.detach().to(torch.float64).reshape(-1, self.mean.shape[0])
        batch_var, batch_mean = torch.var_mean(x, 0, correction=0)
        n = x.shape[0]
        delta = batch_mean - self.mean
        total = self.count + n
        self.mean += delta * n / total
        m2 = self.var * self.count + batch_var * n + delta**2 * self.count * n / total
        self.var.copy_(m2 / total)
        self.count.copy_(total)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Normalise ``x`` with the current moments."""
        mean = self.mean.to(x.dtype)
        std = torch.sqrt(self.var + self.eps).to(x.dtype)
        return torch.clamp((x - mean) / std, -self.clip, self.clip)

    def denormalize(self, z: torch.Tensor) -> torch.Tensor:
        """The raw observations behind normalised ``z`` (inside the clip range, the inverse of ``forward``)."""
        return z * torch.sqrt(self.var + self.eps).to(z.dtype) + self.mean.to(z.dtype)

    def head(self, size: int) -> nn.Module:
        """A module normalising the first ``size`` entries alone with these moments (an actor's prefix)."""
        return _NormalizerHead(self, size)


class _NormalizerHead(nn.Module):
    """The first ``size`` entries of a :class:`RunningNormalizer`, for inputs of that size (it shares the moments)."""

    def __init__(self, normalizer: RunningNormalizer, size: int) -> None:
        super().__init__()
        self.normalizer, self.size = normalizer, size

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Normalise ``(B, size)`` raw observations."""
        n = self.normalizer
        mean = n.mean[: self.size].to(x.dtype)
        std = torch.sqrt(n.var[: self.size] + n.eps).to(x.dtype)
        return torch.clamp((x - mean) / std, -n.clip, n.clip)


def check_actor_obs_dim(actor_obs_dim: int | None, obs_dim: int) -> int:
    """The actor's prefix of an ``obs_dim`` observation (None: all of it), checked (one-line ``ValueError``)."""
    if actor_obs_dim is None:
        return obs_dim
    if isinstance(actor_obs_dim, bool) or not isinstance(actor_obs_dim, int) or not 1 <= actor_obs_dim <= obs_dim:
        raise ValueError(f"actor_obs_dim must be an integer in [1, obs_dim = {obs_dim}], got {actor_obs_dim!r}")
    return actor_obs_dim


def mlp(in_dim: int, hidden: tuple[int, ...], out_dim: int, activation: type[nn.Module] = nn.ELU) -> nn.Sequential:
    """``in → hidden… → out`` with ``activation`` between layers and a linear output."""
    layers: list[nn.Module] = []
    last = in_dim
    for width in hidden:
        layers += [nn.Linear(last, width), activation()]
        last = width
    layers.append(nn.Linear(last, out_dim))
    return nn.Sequential(*layers)


class GaussianActor(nn.Module):
    """Diagonal Gaussian policy π(a | s) = N(μ_θ(s), diag(σ²)) with a learned, state-independent log σ.

    It reads the first ``obs_dim`` entries of what it is given (an asymmetric critic's observation is the
    actor's followed by privileged blocks), so one normalised observation serves both networks.
    """

    def __init__(
        self, obs_dim: int, action_dim: int, hidden: tuple[int, ...] = (256, 256), init_std: float = 1.0
    ) -> None:
        super().__init__()
        self.in_dim = obs_dim
        self.mean = mlp(obs_dim, hidden, action_dim)
        self.log_std = nn.Parameter(torch.full((action_dim,), math.log(init_std)))
        with torch.no_grad():  # small initial actions: a fresh policy should not kick the robot over
            self.mean[-1].weight.mul_(0.01)
            self.mean[-1].bias.zero_()

    def mu(self, obs: torch.Tensor) -> torch.Tensor:
        """The mean action at normalised observations ``obs`` (their actor's prefix)."""
        return self.mean(obs[..., : self.in_dim])

    def distribution(self, obs: torch.Tensor) -> torch.distributions.Normal:
        """The action distribution at normalised observations ``obs``."""
        return torch.distributions.Normal(
            self.mu(obs), self.log_std.exp().expand(obs.shape[0], -1), validate_args=False
        )


class Critic(nn.Module):
    """State-value network V_φ(s)."""

    def __init__(self, obs_dim: int, hidden: tuple[int, ...] = (256, 256)) -> None:
        super().__init__()
        self.net = mlp(obs_dim, hidden, 1)

    def forward(self, obs: torch.Tensor, hidden_dtype: torch.dtype | None = None) -> torch.Tensor:
        """``(B,)`` values at normalised observations (hidden layers in ``hidden_dtype``, see :func:`forward_mixed`)."""
        return forward_mixed(self.net, obs, hidden_dtype).squeeze(-1)


class ActorCritic(nn.Module):
    """Normaliser + Gaussian actor + critic: the model PPO trains and the runner exports.

    ``actor_obs_dim`` (None: ``obs_dim``) is the actor's prefix of the observation; the critic reads it all.
    """

    def __init__(
        self, obs_dim: int, action_dim: int, hidden: tuple[int, ...] = (256, 256), init_std: float = 1.0,
        actor_obs_dim: int | None = None,
    ) -> None:
        super().__init__()
        self.normalizer = RunningNormalizer(obs_dim)
        self.actor = GaussianActor(obs_dim if actor_obs_dim is None else actor_obs_dim, action_dim, hidden, init_std)
        self.critic = Critic(obs_dim, hidden)

    def policy_mean(self, obs: torch.Tensor) -> torch.Tensor:
        """Deterministic action μ(s) from raw observations ``(B, obs_dim)``."""
        return self.actor.mu(self.normalizer(obs))


class DeterministicPolicy(nn.Module):
    """Raw actor observation ``(B, actor_obs_dim)`` → mean action, normaliser included: the exported policy."""

    def __init__(self, model: ActorCritic) -> None:
        super().__init__()
        self.normalizer = model.normalizer.head(model.actor.in_dim)
        self.mean = model.actor.mean

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        """Mean action for raw actor observations ``(B, actor_obs_dim)``."""
        return self.mean(self.normalizer(obs))
