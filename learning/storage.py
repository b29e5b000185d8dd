"""On-policy rollout storage and generalised advantage estimation with time-out bootstrapping."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, fields

import torch


def gae(
    rewards: torch.Tensor,
    values: torch.Tensor,
    dones: torch.Tensor,
    last_values: torch.Tensor,
    gamma: float,
    lam: float,
) -> tuple[torch.Tensor, torch.Tensor]:
    """Generalised advantage estimation over a ``(T, N)`` rollout.

    ``δ_t = r_t + γ (1 − done_t) V(s_{t+1}) − V(s_t)``, ``A_t = δ_t + γλ (1 − done_t) A_{t+1}``,
    returns ``R_t = A_t + V(s_t)``. Time-outs are not dones here: the caller has already added
    ``γ V(s_final)`` to their rewards and marked them done (see :meth:`RolloutStorage.add`).

    Args:
        rewards: ``(T, N)``.
        values: ``(T, N)`` V(s_t).
        dones: ``(T, N)`` 1 where the episode ended after step t (fall or time-out).
        last_values: ``(N,)`` V(s_T) after the last step.
        gamma: discount γ.
        lam: GAE λ.

    Returns:
        ``(advantages, returns)``, both ``(T, N)``.
    """
    steps = rewards.shape[0]
    advantages = torch.zeros_like(rewards)
    next_adv = torch.zeros_like(last_values)
    next_values = last_values
    for t in reversed(range(steps)):
        not_done = 1.0 - dones[t]
        delta = rewards[t] + gamma * not_done * next_values - values[t]
        next_adv = delta + gamma * lam * not_done * next_adv
        advantages[t] = next_adv
        next_values = values[t]
    return advantages, advantages + values


@dataclass
class Batch:
    """One minibatch of flattened transitions."""

    obs: torch.Tensor
    actions: torch.Tensor
    log_probs: torch.Tensor
    values: torch.Tensor
    advantages: torch.Tensor
    returns: torch.Tensor
    mu: torch.Tensor
    sigma: torch.Tensor
    weights: torch.Tensor


class RolloutStorage:
    """``num_steps × num_envs`` transitions of the current policy, preallocated on ``device``."""

    def __init__(self, num_steps: int, num_envs: int, obs_dim: int, action_dim: int, device: torch.device) -> None:
        self.num_steps, self.num_envs = num_steps, num_envs
        shape = (num_steps, num_envs)
        self.obs = torch.zeros(*shape, obs_dim, device=device)
        self.actions = torch.zeros(*shape, action_dim, device=device)
        self.log_probs = torch.zeros(shape, device=device)
        self.values = torch.zeros(shape, device=device)
        self.rewards = torch.zeros(shape, device=device)
        self.dones = torch.zeros(shape, device=device)
        self.mu = torch.zeros(*shape, action_dim, device=device)
        self.sigma = torch.zeros(*shape, action_dim, device=device)
        self.advantages = torch.zeros(shape, device=device)
        self.returns = torch.zeros(shape, device=device)
        #: per-transition weights of the surrogate (1; the truncated importance weights of a lagged update)
        self.weights = torch.ones(shape, device=device)
        self.step = 0

    @property
    def full(self) -> bool:
        """True when ``num_steps`` transitions are stored."""
        return self.step >= self.num_steps

    def add_policy_output(
        self, obs: torch.Tensor, actions: torch.Tensor, log_probs: torch.Tensor, values: torch.Tensor | None,
        mu: torch.Tensor, sigma: torch.Tensor, envs: slice = slice(None),
    ) -> None:
        """Record what the policy saw and did at the current step for ``envs`` (``values`` may come later)."""
        if self.full:
            raise RuntimeError("RolloutStorage is full: call compute_returns() and clear() first")
        t = self.step
        self.obs[t, envs], self.actions[t, envs], self.log_probs[t, envs] = obs, actions, log_probs
        if values is not None:
            self.values[t, envs] = values
        self.mu[t, envs], self.sigma[t, envs] = mu, sigma

    def add_outcome(self, rewards: torch.Tensor, dones: torch.Tensor, envs: slice = slice(None)) -> None:
        """Record the step's rewards (time-outs already bootstrapped) and dones for ``envs``.

        The step is complete, and the storage advances, with the group that ends at the last env.
        """
        self.rewards[self.step, envs], self.dones[self.step, envs] = rewards, dones
        if envs.indices(self.num_envs)[1] == self.num_envs:
            self.step += 1

    def compute_returns(self, last_values: torch.Tensor, gamma: float, lam: float) -> None:
        """Fill ``advantages`` and ``returns`` with :func:`gae`."""
        self.advantages, self.returns = gae(self.rewards, self.values, self.dones, last_values, gamma, lam)

    def clear(self) -> None:
        """Start a new rollout."""
        self.step = 0

    def minibatches(self, num_minibatches: int, epochs: int, generator: torch.Generator,
                    learn_envs: int | None = None) -> Iterator[Batch]:
        """Shuffled minibatches over the transitions of the first ``learn_envs`` envs (None: all), ``epochs`` times."""
        envs = self.num_envs if learn_envs is None else learn_envs
        total = self.num_steps * envs
        size = total // num_minibatches
        flat = {f.name: getattr(self, f.name)[:, :envs].reshape(total, *getattr(self, f.name).shape[2:])
                for f in fields(Batch)}
        for _ in range(epochs):
            order = torch.randperm(total, generator=generator).to(self.obs.device)
            for k in range(num_minibatches):
                idx = order[k * size:(k + 1) * size]
                yield Batch(**{name: tensor[idx] for name, tensor in flat.items()})

    def state_dict(self) -> dict[str, torch.Tensor | int]:
        """Everything stored (a checkpoint mid-rollout resumes exactly)."""
        names = ("obs", "actions", "log_probs", "values", "rewards", "dones", "mu", "sigma")
        return {**{n: getattr(self, n).clone() for n in names}, "step": self.step}

    def load_state_dict(self, state: dict[str, torch.Tensor | int]) -> None:
        """Restore :meth:`state_dict`."""
        for name, value in state.items():
            if name == "step":
                self.step = int(value)
            else:
                getattr(self, name).copy_(value)
