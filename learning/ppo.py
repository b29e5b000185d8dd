"""Proximal policy optimisation (clipped surrogate, clipped value loss, entropy bonus, optional adaptive KL).

Public surface, as in rsl_rl: :meth:`PPO.act`, :meth:`PPO.process_step`, :meth:`PPO.update`,
:meth:`PPO.state_dict` / :meth:`PPO.load_state_dict`. The runner owns the loop.
"""

from __future__ import annotations

import copy
import math
import threading
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from learning.networks import CRITIC_DTYPES, ActorCritic, DeterministicPolicy, check_actor_obs_dim, critic_hidden_dtype
from learning.protocols import mean_action_rows
from learning.storage import Batch, RolloutStorage
from learning.symmetry import mirror_tensors, symmetry_loss
from learning.threads import update_threads
from learning.validation import check_finite, check_int


@dataclass(frozen=True)
class PPOConfig:
    """PPO hyper-parameters; defaults are the paper's (§5.1) where it gives them.

    Attributes:
        num_steps: steps per env between updates (512; × 64 envs = 32,768 samples).
        learning_rate: Adam step size (3e-4).
        gamma: discount (0.98).
        lam: GAE λ.
        clip: surrogate and value clipping ε.
        epochs: passes over each rollout.
        num_minibatches: minibatches per pass.
        value_coef: weight of the value loss.
        entropy_coef: weight of the entropy bonus.
        max_grad_norm: gradient clipping.
        desired_kl: adaptive learning rate toward this KL per update (None: fixed rate).
        hidden: hidden layer widths of actor and critic (2 × 256).
        init_std: initial action standard deviation.
        inference_threads: torch threads while collecting (one was faster than two here).
        update_threads: torch threads during the update (None: all cores).
        critic_dtype: precision of the critic's hidden layers in the value regression: ``"float32"``,
            ``"bfloat16"``, or ``"auto"`` (bfloat16 on a CPU that multiplies it natively, else float32).
            The actor, the likelihood ratios and the values behind GAE stay float32.
        symmetry_coef: weight of the mirror loss (0: none), which asks the policy to act mirrored in mirrored
            states: ``mean |μ(M_o s) − M_a μ(s)|²`` with the env's mirror maps (``PPO(mirror=...)``;
            docs/learning.md).
        async_update: learn from each rollout in a background thread while the next one is collected by
            the policy of the update before (one iteration of policy lag, as in APPO; docs/learning.md).
            Torch then runs one thread in each of collection and update.
        mean_action_envs: the last this many envs act with the mean action μ(s); they are left out of the
            update (their actions are not drawn from π) and the runner marks their episodes ``mean_action``,
            so that the curriculum's gate judges the policy, not its exploration noise.
    """

    num_steps: int = 512
    learning_rate: float = 3e-4
    gamma: float = 0.98
    lam: float = 0.95
    clip: float = 0.2
    epochs: int = 5
    num_minibatches: int = 4
    value_coef: float = 1.0
    entropy_coef: float = 0.0
    max_grad_norm: float = 1.0
    desired_kl: float | None = None
    hidden: tuple[int, ...] = (256, 256)
    init_std: float = 0.5
    inference_threads: int = 1
    update_threads: int | None = None
    critic_dtype: str = "auto"
    symmetry_coef: float = 0.0
    async_update: bool = False
    mean_action_envs: int = 0

    def __post_init__(self) -> None:
        check_finite(self)
        check_int("PPOConfig", "mean_action_envs", self.mean_action_envs, 0)
        if not isinstance(self.async_update, bool):
            raise ValueError(f"PPOConfig.async_update must be true or false, got {self.async_update!r}")
        if self.critic_dtype not in CRITIC_DTYPES:
            raise ValueError(f"PPOConfig.critic_dtype must be one of {sorted(CRITIC_DTYPES)}, "
                             f"got {self.critic_dtype!r}")
        for name in ("num_steps", "epochs", "num_minibatches"):
            if getattr(self, name) < 1:
                raise ValueError(f"PPOConfig.{name} must be >= 1, got {getattr(self, name)}")
        if not 0.0 < self.gamma <= 1.0 or not 0.0 <= self.lam <= 1.0:
            raise ValueError(f"PPOConfig.gamma/lam must be in (0, 1] / [0, 1], got {self.gamma}/{self.lam}")
        if self.symmetry_coef < 0:
            raise ValueError(f"PPOConfig.symmetry_coef must be >= 0, got {self.symmetry_coef}")
        if not (self.learning_rate > 0 and self.clip > 0):
            raise ValueError("PPOConfig.learning_rate and clip must be > 0")
        if not self.hidden or any(w < 1 for w in self.hidden):
            raise ValueError(f"PPOConfig.hidden must be non-empty positive widths, got {self.hidden!r}")


def check_device(device: str | None) -> None:
    """Raise ``ValueError`` (one line) unless ``device`` is None or a torch device this machine has."""
    if device is None:
        return
    if not isinstance(device, str):
        raise ValueError(f"device must be a string such as 'cpu' or 'cuda:0', got {device!r}")
    try:
        parsed = torch.device(device)
    except (RuntimeError, ValueError):
        raise ValueError(f"device '{device}': not a torch device (e.g. 'cpu', 'cuda', 'cuda:0')") from None
    if parsed.type == "cuda":
        if not torch.cuda.is_available():
            raise ValueError(f"device '{device}': CUDA is not available on this machine (use 'cpu' or leave it out)")
        if parsed.index is not None and parsed.index >= torch.cuda.device_count():
            raise ValueError(f"device '{device}': this machine has {torch.cuda.device_count()} CUDA device(s)")
    elif parsed.type != "cpu":
        raise ValueError(f"device '{device}': only 'cpu' and 'cuda' devices are supported")


def pick_device(device: str | None = None) -> torch.device:
    """CUDA when available (and not overridden), else CPU; a device this machine lacks is a one-line error."""
    check_device(device)
    if device:
        return torch.device(device)
    return torch.device("cuda" if torch.cuda.is_available() else "cpu")


def gaussian_log_prob_from_noise(noise: torch.Tensor, log_std: torch.Tensor) -> torch.Tensor:
    """``log N(μ + σε; μ, σ)`` summed over action dimensions: ``−½ Σ ε² − Σ log σ − (d/2) log 2π``."""
    return -0.5 * (noise**2).sum(-1) - log_std.sum() - 0.5 * noise.shape[-1] * math.log(2.0 * math.pi)


def clipped_surrogate_loss(log_probs: torch.Tensor, old_log_probs: torch.Tensor, advantages: torch.Tensor,
                           clip: float, weights: torch.Tensor | None = None) -> torch.Tensor:
    """``−E[w · min(ρ A, clip(ρ, 1 − ε, 1 + ε) A)]`` with ``ρ = π(a|s) / π_old(a|s)`` (``w`` = 1 by default).

    With a lagged update, ``π_old`` is the proximal policy (the one the update starts from) and ``w`` the
    truncated importance weight of the behaviour policy (:data:`MAX_IMPORTANCE_WEIGHT`).
    """
    ratio = torch.exp(log_probs - old_log_probs)
    surrogate = torch.min(ratio * advantages, torch.clamp(ratio, 1.0 - clip, 1.0 + clip) * advantages)
    return -(surrogate if weights is None else weights * surrogate).mean()


def clipped_value_loss(values: torch.Tensor, old_values: torch.Tensor, returns: torch.Tensor,
                       clip: float) -> torch.Tensor:
    """``E[max((V − R)², (V_old + clip(V − V_old, ±ε) − R)²)]``."""
    clipped = old_values + torch.clamp(values - old_values, -clip, clip)
    return torch.max((values - returns) ** 2, (clipped - returns) ** 2).mean()


def gaussian_kl(mu_old: torch.Tensor, sigma_old: torch.Tensor, mu: torch.Tensor, sigma: torch.Tensor) -> torch.Tensor:
    """Mean KL(π_old ‖ π) of diagonal Gaussians, summed over action dimensions."""
    kl = torch.log(sigma / sigma_old) + (sigma_old**2 + (mu_old - mu) ** 2) / (2.0 * sigma**2) - 0.5
    return kl.sum(-1).mean()


#: The statistics :meth:`PPO.update` returns (logged per iteration); a lagged update adds the mean of its
#: importance weights, ``policy/importance_weight``.
UPDATE_STATS = ("loss/surrogate", "loss/value", "policy/entropy", "policy/kl", "policy/clip_fraction", "policy/std",
                "learning_rate")
ASYNC_STATS = (*UPDATE_STATS, "policy/importance_weight")

#: Truncation ρ̄ of the behaviour policy's importance weights ``π_prox / π_behaviour`` in a lagged update
#: (V-trace's ρ̄ = 1): a sample the learner already favours more than the behaviour policy did counts once.
MAX_IMPORTANCE_WEIGHT = 1.0


class PPO:
    """PPO on a batched env with ``num_envs`` robots.

    Args:
        obs_dim: observation size.
        action_dim: action size.
        num_envs: robots per step.
        cfg: hyper-parameters.
        seed: seeds the model initialisation, action noise and minibatch order.
        device: torch device (default: CUDA if available).
        mirror: ``(obs_index, obs_sign, action_index, action_sign)``: the env's mirror as permutations with
            signs, ``(M x)_i = sign_i · x[index_i]`` (needed when ``cfg.symmetry_coef`` > 0).
        actor_obs_dim: the actor's prefix of the observation (None: all of it); the critic reads it all
            (an asymmetric critic), and the exported policy takes the prefix alone.
    """

    name = "ppo"

    def __init__(self, obs_dim: int, action_dim: int, num_envs: int, cfg: PPOConfig | None = None, seed: int = 0,
                 device: str | None = None, mirror: tuple[np.ndarray, ...] | None = None,
                 actor_obs_dim: int | None = None) -> None:
        self.cfg = cfg = cfg or PPOConfig()
        learned = (num_envs - cfg.mean_action_envs) * cfg.num_steps  # the transitions of a rollout it learns from
        if learned < cfg.num_minibatches:
            raise ValueError(f"PPOConfig.num_minibatches = {cfg.num_minibatches} exceeds the {learned} transitions "
                             f"of a rollout ({num_envs - cfg.mean_action_envs} learning envs x num_steps = "
                             f"{cfg.num_steps}; mean_action_envs = {cfg.mean_action_envs}): a minibatch would be empty")
        self.device = pick_device(device)
        self.mirror = None if cfg.symmetry_coef == 0.0 else mirror_tensors(mirror, obs_dim, action_dim, self.device,
                                                                                  "PPOConfig")
        torch.manual_seed(seed)
        torch.set_flush_denormal(True)  # denormal gradients slow CPU updates several-fold
        self.model = ActorCritic(obs_dim, action_dim, cfg.hidden, cfg.init_std,
                                 check_actor_obs_dim(actor_obs_dim, obs_dim)).to(self.device)
        self.critic_hidden_dtype = critic_hidden_dtype(cfg.critic_dtype, self.device)
        self.optimizer = torch.optim.Adam(self.model.parameters(), lr=cfg.learning_rate)
        self.learning_rate = cfg.learning_rate
        self.storage = RolloutStorage(cfg.num_steps, num_envs, obs_dim, action_dim, self.device)
        self.generator = torch.Generator(device="cpu").manual_seed(seed)
        self.num_envs, self.obs_dim, self.action_dim = num_envs, obs_dim, action_dim
        if cfg.async_update:
            # The behaviour model acts while ``model`` learns from the previous rollout in ``_learning``;
            # the update shuffles with its own generator, so the two threads share no state.
            self.behaviour = copy.deepcopy(self.model)
            self._learning = RolloutStorage(cfg.num_steps, num_envs, obs_dim, action_dim, self.device)
            self.update_generator = torch.Generator(device="cpu").manual_seed(seed + 1)
            self._thread: threading.Thread | None = None
            self._result: dict[str, Any] = {}  # the background update's stats or error
            self._pending_stats: dict[str, float] = {}  # a finished update's stats, not yet returned
            self._launched = False  # an update has run: from then on the two models differ
        else:
            self.behaviour, self.update_generator = self.model, self.generator

    # -- acting -----------------------------------------------------------------------------------------
    def _tensor(self, x: np.ndarray) -> torch.Tensor:
        return torch.as_tensor(np.asarray(x, dtype=np.float32), device=self.device)

    @torch.no_grad()
    def act(self, obs: np.ndarray, envs: slice = slice(None)) -> np.ndarray:
        """Sample actions for raw observations ``(n, obs_dim)`` of ``envs`` and record them for the update."""
        threads = 1 if self.cfg.async_update else self.cfg.inference_threads
        if torch.get_num_threads() != threads:
            torch.set_num_threads(threads)
        x = self._tensor(obs)
        self.behaviour.normalizer.update(x)
        x = self.behaviour.normalizer(x)
        actor = self.behaviour.actor
        mean = actor.mu(x)
        std = actor.log_std.exp().expand_as(mean)
        noise = torch.randn(mean.shape, generator=self.generator).to(self.device)
        actions = mean + std * noise
        rows = mean_action_rows(envs, self.num_envs, self.cfg.mean_action_envs)
        if rows is not None:
            actions[rows] = mean[rows]
        # V(s_t) is filled in at update time, in one batch: the critic does not change during a rollout.
        self.storage.add_policy_output(x, actions, gaussian_log_prob_from_noise(noise, actor.log_std), None, mean, std,
                                       envs)
        return actions.cpu().numpy()

    @property
    def mean_action_envs(self) -> int:
        """How many envs, the last ones, act with the mean action (the runner marks their episodes)."""
        return self.cfg.mean_action_envs

    @torch.no_grad()
    def act_inference(self, obs: np.ndarray) -> np.ndarray:
        """Deterministic mean actions (evaluation), no recording."""
        self._finish_learning_keep_stats()
        return self.model.policy_mean(self._tensor(obs)).cpu().numpy()

    @torch.no_grad()
    def process_step(self, rewards: np.ndarray, terminated: np.ndarray, truncated: np.ndarray,
                     info: dict[str, Any], envs: slice = slice(None)) -> None:
        """Record the outcome of the last :meth:`act` of ``envs``; time-outs are bootstrapped with V(final_obs)."""
        r = self._tensor(rewards)
        truncated_t = torch.as_tensor(np.asarray(truncated), device=self.device)
        if truncated_t.any():
            final = self.behaviour.normalizer(self._tensor(info["final_obs"]))
            r = r + self.cfg.gamma * self.behaviour.critic(final) * truncated_t.float()
        dones = torch.as_tensor(np.asarray(terminated) | np.asarray(truncated), device=self.device).float()
        self.storage.add_outcome(r, dones, envs)

    @property
    def ready(self) -> bool:
        """True when a full rollout is stored and :meth:`update` should run."""
        return self.storage.full

    # -- learning ---------------------------------------------------------------------------------------
    def update(self, last_obs: np.ndarray) -> dict[str, float]:
        """One PPO update on the stored rollout; returns the losses and statistics to log.

        With ``async_update`` the update of this rollout starts in the background and the statistics
        returned are those of the previous rollout's update (NaN the first time: nothing was learned yet).
        """
        if not self.cfg.async_update:
            torch.set_num_threads(update_threads(self.cfg.update_threads))
            return self._learn(self.storage, self._last_values(last_obs), self.generator)
        stats = self._finish_learning()
        self._sync_behaviour()
        last_values = self._last_values(last_obs)
        self.storage, self._learning = self._learning, self.storage
        self._launched = True
        # not a daemon: an interpreter that exits waits for the update instead of killing it inside torch
        self._thread = threading.Thread(target=self._learn_in_background, args=(last_values,), name="ppo-update")
        self._thread.start()
        return stats

    @torch.no_grad()
    def _last_values(self, last_obs: np.ndarray) -> torch.Tensor:
        """V(s_T) of the observations after the rollout, for GAE's bootstrap."""
        return self.model.critic(self.model.normalizer(self._tensor(last_obs)))

    def _learn_in_background(self, last_values: torch.Tensor) -> None:
        try:
            self._result = {"stats": self._learn(self._learning, last_values, self.update_generator)}
        except BaseException as err:  # noqa: BLE001 - re-raised on the collecting thread by _finish_learning
            self._result = {"error": err}

    def _finish_learning(self) -> dict[str, float]:
        """Wait for the background update (if one runs) and return its statistics; re-raise its error."""
        if not self.cfg.async_update:
            return {}
        if self._thread is not None:
            self._thread.join()
            self._thread = None
        result, self._result = self._result, {}
        if "error" in result:
            raise result["error"]
        stats, self._pending_stats = result.get("stats", self._pending_stats), {}
        return stats or dict.fromkeys(ASYNC_STATS, math.nan)  # nothing learned yet: the same keys, no values

    def _sync_behaviour(self) -> None:
        """The behaviour model takes the learned networks; the learner takes the normaliser collection moved."""
        self.model.normalizer.load_state_dict(self.behaviour.normalizer.state_dict())
        self.behaviour.load_state_dict(self.model.state_dict())

    def _learn(self, storage: RolloutStorage, last_values: torch.Tensor,
               generator: torch.Generator) -> dict[str, float]:
        """Epochs of clipped-surrogate minibatch steps on ``storage``; the statistics to log."""
        cfg = self.cfg
        with torch.no_grad():
            storage.values.copy_(self.model.critic(storage.obs.reshape(-1, self.obs_dim)).reshape(
                storage.values.shape))
        storage.compute_returns(last_values, cfg.gamma, cfg.lam)
        weights = self._decouple(storage) if cfg.async_update else None
        sums = {"surrogate": 0.0, "value": 0.0, "entropy": 0.0, "kl": 0.0, "clip_fraction": 0.0, "symmetry": 0.0}
        count = 0
        for batch in storage.minibatches(cfg.num_minibatches, cfg.epochs, generator,
                                         self.num_envs - cfg.mean_action_envs):
            self._minibatch_step(batch, weighted=weights is not None, sums=sums)
            count += 1
        storage.clear()
        return self._update_stats(sums, count, weights)

    def _minibatch_step(self, batch: Batch, weighted: bool, sums: dict[str, float]) -> None:
        """One gradient step of the clipped surrogate, value and entropy (and mirror) losses; adds to ``sums``."""
        cfg = self.cfg
        dist = self.model.actor.distribution(batch.obs)
        log_probs = dist.log_prob(batch.actions).sum(-1)
        entropy = dist.entropy().sum(-1).mean()
        adv = (batch.advantages - batch.advantages.mean()) / (batch.advantages.std() + 1e-8)
        with torch.no_grad():
            kl = gaussian_kl(batch.mu, batch.sigma, dist.mean, dist.stddev)
        if cfg.desired_kl is not None:
            self._adapt_learning_rate(float(kl))
        surrogate = clipped_surrogate_loss(log_probs, batch.log_probs, adv, cfg.clip,
                                           batch.weights if weighted else None)
        values = self.model.critic(batch.obs, self.critic_hidden_dtype)
        value_loss = clipped_value_loss(values, batch.values, batch.returns, cfg.clip)
        loss = surrogate + cfg.value_coef * value_loss - cfg.entropy_coef * entropy
        if self.mirror is not None:
            symmetry = symmetry_loss(self.model.actor.mu, self.model.normalizer, batch.obs, dist.mean, self.mirror)
            loss = loss + cfg.symmetry_coef * symmetry
            sums["symmetry"] += float(symmetry.detach())
        self.optimizer.zero_grad()
        loss.backward()
        # Clip actor and critic apart: returns here are O(100), and one global norm would let the
        # critic's large gradients shrink the actor's step to almost nothing.
        torch.nn.utils.clip_grad_norm_(self.model.actor.parameters(), cfg.max_grad_norm)
        torch.nn.utils.clip_grad_norm_(self.model.critic.parameters(), cfg.max_grad_norm)
        self.optimizer.step()
        with torch.no_grad():
            ratio = torch.exp(log_probs - batch.log_probs)
            clip_fraction = ((ratio - 1.0).abs() > cfg.clip).float().mean()
        for key, value in (("surrogate", surrogate), ("value", value_loss), ("entropy", entropy), ("kl", kl),
                           ("clip_fraction", clip_fraction)):
            sums[key] += float(value.detach())

    def _adapt_learning_rate(self, kl: float) -> None:
        """The adaptive step size toward ``desired_kl``: ÷1.5 above twice it, ×1.5 below half, in [1e-5, 1e-2]."""
        desired = self.cfg.desired_kl
        if kl > 2.0 * desired:
            self.learning_rate = max(1e-5, self.learning_rate / 1.5)
        elif kl < 0.5 * desired:
            self.learning_rate = min(1e-2, self.learning_rate * 1.5)
        for group in self.optimizer.param_groups:
            group["lr"] = self.learning_rate

    def _update_stats(self, sums: dict[str, float], count: int, weights: float | None) -> dict[str, float]:
        """The update's logged means over its ``count`` minibatch steps, the policy's σ and the step size."""
        stats = {f"loss/{k}": v / count for k, v in sums.items() if k in ("surrogate", "value")}
        if self.mirror is not None:
            stats["loss/symmetry"] = sums["symmetry"] / count
        stats.update({
            "policy/entropy": sums["entropy"] / count,
            "policy/kl": sums["kl"] / count,
            "policy/clip_fraction": sums["clip_fraction"] / count,
            "policy/std": float(self.model.actor.log_std.detach().exp().mean()),
            "learning_rate": self.learning_rate,
        })
        if weights is not None:
            stats["policy/importance_weight"] = weights
        return stats

    @torch.no_grad()
    def _decouple(self, storage: RolloutStorage) -> float:
        r"""Make a rollout of the behaviour policy learnable from the model's current policy (decoupled PPO).

        The rollout was collected one update ago; the model has moved since, and clipping around the
        behaviour policy would leave it almost no room. As in decoupled PPO (Hilton et al. 2022), the
        ratio is taken against the *proximal* policy, the model at the start of this update, and each
        sample is weighted by the behaviour policy's importance weight, truncated at ρ̄:

        .. math::

            L = -\mathbb{E}_{\pi_b}\Big[\min\big(\bar\rho, \tfrac{\pi_{prox}}{\pi_b}\big)
                \min\big(r A, \operatorname{clip}(r, 1 \pm ε) A\big)\Big], \quad r = \frac{\pi_θ}{\pi_{prox}}.

        The stored log-probabilities, means and σ become the proximal policy's (the KL and the clip
        fraction are then measured from it). Returns the weights' mean.
        """
        flat_obs = storage.obs.reshape(-1, self.obs_dim)
        dist = self.model.actor.distribution(flat_obs)
        shape = storage.log_probs.shape
        proximal = dist.log_prob(storage.actions.reshape(flat_obs.shape[0], -1)).sum(-1).reshape(shape)
        storage.weights.copy_(torch.exp(proximal - storage.log_probs).clamp(max=MAX_IMPORTANCE_WEIGHT))
        storage.log_probs.copy_(proximal)
        storage.mu.copy_(dist.mean.reshape(storage.mu.shape))
        storage.sigma.copy_(dist.stddev.reshape(storage.sigma.shape))
        return float(storage.weights.mean())

    # -- persistence ------------------------------------------------------------------------------------
    def export_policy(self) -> torch.nn.Module:
        """Raw actor observation → mean action, normaliser inside (for ONNX); the newest learned networks."""
        self._finish_learning_keep_stats()
        return DeterministicPolicy(self.model)

    def _finish_learning_keep_stats(self) -> None:
        """Let a background update finish; its statistics stay for the next :meth:`update` to return."""
        if self.cfg.async_update:
            self._pending_stats = self._finish_learning()

    def state_dict(self) -> dict[str, Any]:
        """Model (with normaliser), optimiser, generator, learning rate and the partial rollout.

        With ``async_update``: a running update is finished first, and the behaviour model, the update's
        generator and the statistics not yet returned are saved too, so a resume continues exactly.
        """
        self._finish_learning_keep_stats()
        state = {
            "model": self.model.state_dict(),
            "optimizer": self.optimizer.state_dict(),
            "generator": self.generator.get_state(),
            "learning_rate": self.learning_rate,
            "storage": self.storage.state_dict(),
        }
        if self.cfg.async_update:
            # before the first update the behaviour model is the model (None: so fine-tuning from another
            # run's weights, which loads them into a fresh learner's state, acts with them too)
            state["async"] = {"behaviour": self.behaviour.state_dict() if self._launched else None,
                              "update_generator": self.update_generator.get_state(),
                              "pending_stats": dict(self._pending_stats)}
        return state

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore :meth:`state_dict` (a checkpoint of the other ``async_update`` mode is refused)."""
        if ("async" in state) != self.cfg.async_update:
            raise ValueError("async_update differs from the checkpoint's (a run keeps its update mode)")
        self._finish_learning()
        self.model.load_state_dict(state["model"])
        self.optimizer.load_state_dict(state["optimizer"])
        self.generator.set_state(state["generator"])
        self.learning_rate = float(state["learning_rate"])
        for group in self.optimizer.param_groups:
            group["lr"] = self.learning_rate
        self.storage.load_state_dict(state["storage"])
        if self.cfg.async_update:
            extra = state["async"]
            self._launched = extra["behaviour"] is not None
            self.behaviour.load_state_dict(extra["behaviour"] if self._launched else state["model"])
            self.update_generator.set_state(extra["update_generator"])
            self._pending_stats = {str(k): float(v) for k, v in extra["pending_stats"].items()}
