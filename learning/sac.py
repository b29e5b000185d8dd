"""Entropy-regularised off-policy actor-critic ("ours", agent 1): soft actor-critic on the replay of §4.4.

The locomotion agent π(a | s, g) maximises reward plus policy entropy (Eq. 7) with an automatically
tuned coefficient ϑ (Eq. 8). It is trained from the heterogeneous replay (Eq. 11-12,
:class:`learning.replay.HeteroReplay`) or, for the ``--no-replay`` ablation, a uniform one. The
update cadence is the paper's: one round of ``num_steps`` steps × ``num_envs`` robots is collected,
the round is split into the pools, then ``gradient_steps`` minibatch steps follow (docs/method.md).
The critics are one of :mod:`learning.critics`' kinds (SAC's with target networks, DroQ's, CrossQ's
without), the actor a bounded tanh-Gaussian (:mod:`learning.squashed_gaussian`).

Public surface as :class:`learning.ppo.PPO`: :meth:`SAC.act`, :meth:`SAC.process_step`,
:attr:`SAC.ready`, :meth:`SAC.update`, :meth:`SAC.state_dict` / :meth:`SAC.load_state_dict`,
:meth:`SAC.export_policy`. The runner owns the loop.
"""

from __future__ import annotations

import copy
import math
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F

from learning.critics import TwinQ
from learning.networks import RunningNormalizer, check_actor_obs_dim, critic_hidden_dtype
from learning.nstep import NStepReturns
from learning.ppo import pick_device
from learning.protocols import mean_action_rows
from learning.replay import HeteroReplay, HeteroReplayConfig, UniformReplay, UniformReplayConfig
from learning.sac_config import REPLAY_KINDS, SACConfig
from learning.squashed_gaussian import SquashedGaussianActor, SquashedMeanPolicy, squashed_gaussian_sample
from learning.symmetry import mirror_tensors, symmetry_loss
from learning.threads import update_threads

__all__ = ["REPLAY_KINDS", "SAC", "SACConfig", "alpha_loss", "soft_q_target"]


def soft_q_target(reward: torch.Tensor, terminated: torch.Tensor, next_q1: torch.Tensor, next_q2: torch.Tensor,
                  next_log_prob: torch.Tensor, alpha: torch.Tensor | float,
                  gamma: torch.Tensor | float) -> torch.Tensor:
    """Clipped double-Q soft target ``y = r + γ (1 − terminated)(min(Q1', Q2') − ϑ log π(a'|s'))``.

    The soft value in the bracket is Eq. 7's reward-plus-entropy objective one step ahead. Time-outs
    are not terminations: a truncated episode still bootstraps from ``s'`` (its ``terminated`` is 0).
    For an n-step transition ``r`` is its discounted sum and ``gamma`` its ``γ^m``, per row.
    """
    soft_value = torch.min(next_q1, next_q2) - alpha * next_log_prob
    return reward + gamma * (1.0 - terminated) * soft_value


def alpha_loss(log_alpha: torch.Tensor, log_prob: torch.Tensor, target_entropy: float) -> torch.Tensor:
    """Eq. 8 as minimised on ``log ϑ``: ``−E[log ϑ · (log π(a|s) + H̄)]`` with ``log π`` detached.

    Its gradient ``∂/∂ log ϑ = E[−log π] − H̄`` is the policy entropy's excess over the target ``H̄``:
    gradient descent lowers ϑ when the policy is more random than ``H̄`` and raises it when less.
    """
    return -(log_alpha * (log_prob.detach() + target_entropy)).mean()


class SAC:
    """Soft actor-critic with automatic entropy tuning, fed by the heterogeneous replay.

    Args:
        obs_dim: observation size.
        action_dim: action size (actions live in [−1, 1]).
        num_envs: robots per step.
        cfg: hyper-parameters.
        seed: seeds the initialisation, the action/reparameterisation noise and replay sampling.
        device: torch device (default: CUDA if available).
        replay: a ready replay (anything with HeteroReplay's interface); None builds the one
            ``cfg.replay`` names, its filter unit sized to one round.
        actor_obs_dim: the actor's prefix of the observation (None: all of it); the critics read it all
            (an asymmetric critic), and the exported policy takes the prefix alone.
        mirror: ``(obs_index, obs_sign, action_index, action_sign)``: the env's mirror (needed when
            ``cfg.symmetry_coef`` > 0, :mod:`learning.symmetry`).
    """

    name = "sac"

    def __init__(self, obs_dim: int, action_dim: int, num_envs: int, cfg: SACConfig | None = None, seed: int = 0,
                 device: str | None = None, replay: HeteroReplay | UniformReplay | None = None,
                 actor_obs_dim: int | None = None, mirror: tuple[np.ndarray, ...] | None = None) -> None:
        self.cfg = cfg = cfg or SACConfig()
        self.device = pick_device(device)
        self.mirror = (None if cfg.symmetry_coef == 0.0
                       else mirror_tensors(mirror, obs_dim, action_dim, self.device, "SACConfig"))
        self.num_envs, self.obs_dim, self.action_dim = num_envs, obs_dim, action_dim
        torch.manual_seed(seed)
        torch.set_flush_denormal(True)  # denormal gradients slow CPU updates several-fold
        self.normalizer = RunningNormalizer(obs_dim).to(self.device)
        if isinstance(cfg.action_bound, tuple) and len(cfg.action_bound) != action_dim:
            raise ValueError(f"SACConfig.action_bound has {len(cfg.action_bound)} values for {action_dim} actions")
        if cfg.mean_action_envs >= num_envs:
            raise ValueError(f"SACConfig.mean_action_envs must be < num_envs = {num_envs}, got {cfg.mean_action_envs}")
        self.actor = SquashedGaussianActor(check_actor_obs_dim(actor_obs_dim, obs_dim), action_dim, cfg.hidden,
                                           cfg.action_bound, cfg.init_std).to(self.device)
        self.critic = TwinQ(obs_dim, action_dim, cfg.hidden, critic_hidden_dtype(cfg.critic_dtype, self.device),
                            cfg.critic, cfg.critic_dropout).to(self.device)
        self.critic_target = (copy.deepcopy(self.critic).requires_grad_(False).eval()
                              if self.critic.has_target else None)
        betas = (cfg.adam_beta1, 0.999)
        self.actor_optimizer = torch.optim.Adam(self.actor.parameters(), lr=cfg.learning_rate, betas=betas)
        self.critic_optimizer = torch.optim.Adam(self.critic.parameters(), lr=cfg.learning_rate, betas=betas)
        init_alpha = cfg.fixed_alpha if cfg.fixed_alpha is not None else cfg.init_alpha
        # log ϑ keeps ϑ > 0 without a constraint; a fixed ϑ = 0 (no entropy term) is log 0 = −inf.
        self.log_alpha = torch.tensor(math.log(init_alpha) if init_alpha > 0 else -math.inf, device=self.device,
                                      requires_grad=cfg.fixed_alpha is None)
        self.alpha_optimizer = (torch.optim.Adam([self.log_alpha], lr=cfg.alpha_learning_rate, betas=betas)
                                if cfg.fixed_alpha is None else None)
        self.target_entropy = float(-action_dim if cfg.target_entropy is None else cfg.target_entropy)
        # n = 1 adds nothing: its transitions and checkpoints are those of the one-step learner.
        self.nstep = NStepReturns(cfg.n_step, cfg.gamma) if cfg.n_step > 1 else None
        self.replay = replay if replay is not None else self._build_replay(num_envs)
        self.generator = torch.Generator(device="cpu").manual_seed(seed)
        self.rng = np.random.default_rng(seed)
        self.gradient_steps = cfg.gradient_steps(num_envs)
        self.total_steps = 0  # steps per env so far (act calls)
        self.steps_in_round = 0
        self.updates = 0
        self._pending: tuple[np.ndarray, np.ndarray] | None = None  # (s, a) of the step's groups so far
        self._outcomes: list[list[np.ndarray]] = []  # (r, s', done, time-out) of the step's groups so far

    def _build_replay(self, num_envs: int) -> HeteroReplay | UniformReplay:
        cfg = self.cfg
        extra = {"discount": ()} if self.nstep is not None else None
        if cfg.replay == "uniform":
            return UniformReplay(UniformReplayConfig(cfg.replay_capacity), self.obs_dim, self.action_dim, extra)
        half = cfg.replay_capacity // 2
        hetero = HeteroReplayConfig(low_capacity=half, high_capacity=cfg.replay_capacity - half,
                                    alpha=cfg.replay_high_prob, max_round_size=cfg.num_steps * num_envs,
                                    baseline_rule=cfg.replay_baseline_rule)
        return HeteroReplay(hetero, self.obs_dim, self.action_dim, extra)

    # -- acting -----------------------------------------------------------------------------------------
    def _tensor(self, x: np.ndarray) -> torch.Tensor:
        return torch.as_tensor(np.asarray(x, dtype=np.float32), device=self.device)

    def _noise(self, *shape: int) -> torch.Tensor:
        # Drawn on the CPU generator whatever the device, so a CUDA run and its resume see the same noise.
        return torch.randn(shape, generator=self.generator).to(self.device)

    @property
    def critic_hidden_dtype(self) -> torch.dtype | None:
        """The critics' hidden-layer dtype that ``cfg.critic_dtype`` resolved to on this machine (None: float32)."""
        return self.critic.hidden_dtype

    @property
    def alpha(self) -> float:
        """The current entropy coefficient ϑ."""
        return float(self.log_alpha.detach().exp())

    @torch.no_grad()
    def act(self, obs: np.ndarray, envs: slice = slice(None)) -> np.ndarray:
        """Sample ``a = b · tanh(μ + σ ξ)`` for raw observations ``(n, obs_dim)`` of ``envs`` (uniform in warm-up).

        The envs of :attr:`mean_action_envs` take ``b · tanh(μ)`` instead. Remembers (s, a) until
        :meth:`process_step` of the same ``envs``.
        """
        torch.set_num_threads(self.cfg.inference_threads)
        obs = np.array(obs, dtype=np.float32)  # a copy: the env may reuse its buffer
        x = self._tensor(obs)
        self.normalizer.update(x)
        if self.total_steps < self.cfg.warmup_steps:
            uniform = torch.rand((len(obs), self.action_dim), generator=self.generator) * 2.0 - 1.0
            actions = uniform.to(self.device) * self.actor.bound
        else:
            mu, log_std = self.actor(self.normalizer(x))
            bound = self.actor.bound
            actions, _ = squashed_gaussian_sample(mu, log_std, self._noise(len(obs), self.action_dim), bound)
            rows = mean_action_rows(envs, self.num_envs, self.cfg.mean_action_envs)
            if rows is not None:
                actions[rows] = bound * torch.tanh(mu[rows])  # the actor's mean action, from the same pass
        actions = actions.cpu().numpy()
        self._pending = (obs, actions) if self._pending is None else (np.concatenate([self._pending[0], obs]),
                                                                      np.concatenate([self._pending[1], actions]))
        if envs.indices(self.num_envs)[1] == self.num_envs:  # the group that ends at the last env ends the step
            self.total_steps += 1
        return actions

    @property
    def mean_action_envs(self) -> int:
        """How many envs, the last ones, act with the mean action (the runner marks their episodes)."""
        return self.cfg.mean_action_envs

    @torch.no_grad()
    def act_inference(self, obs: np.ndarray) -> np.ndarray:
        """Deterministic ``b · tanh(μ(s))`` (evaluation), no recording."""
        return self.actor.mean_action(self.normalizer(self._tensor(obs))).cpu().numpy()

    def process_step(self, rewards: np.ndarray, terminated: np.ndarray, truncated: np.ndarray,
                     info: dict[str, Any], envs: slice = slice(None)) -> None:
        """Complete the transitions of the last :meth:`act` of ``envs``; with the last group, add the step's.

        ``next_obs`` is ``info["final_obs"]``, the observation before any autoreset, for every env;
        ``done`` is ``terminated`` only, ``time_out`` is ``truncated`` (bootstrapped, see :func:`soft_q_target`).
        With ``n_step`` > 1 the replay gets each step's transitions ``n_step − 1`` steps later, summed.
        Groups of envs come in order (the runner's); the replay gets one step of all envs at a time.
        """
        if self._pending is None:
            raise RuntimeError("SAC.process_step: no pending act(); call act() first")
        outcome = [np.asarray(rewards, dtype=np.float32), np.asarray(info["final_obs"], dtype=np.float32),
                   np.asarray(terminated, dtype=np.float32), np.asarray(truncated, dtype=np.float32)]
        self._outcomes.append(outcome)
        if envs.indices(self.num_envs)[1] != self.num_envs:
            return
        obs, actions = self._pending
        reward, next_obs, done, time_out = (np.concatenate(parts) for parts in zip(*self._outcomes, strict=True))
        step = {"obs": obs, "action": actions, "reward": reward, "next_obs": next_obs, "done": done,
                "time_out": time_out}
        transitions = step if self.nstep is None else self.nstep.push(step)
        if transitions is not None:
            self.replay.add(transitions)
        self._pending, self._outcomes = None, []
        self.steps_in_round += 1

    @property
    def ready(self) -> bool:
        """True once a round of ``num_steps`` steps per env is in the replay's filter unit."""
        return self.steps_in_round >= self.cfg.num_steps

    # -- learning ---------------------------------------------------------------------------------------
    def _obs_scale(self) -> np.ndarray | None:
        if not self.cfg.replay_obs_scale:
            return None
        return torch.sqrt(self.normalizer.var + self.normalizer.eps).cpu().numpy()

    def _batch(self) -> dict[str, torch.Tensor]:
        raw = self.replay.sample(self.cfg.batch_size, self.rng)
        batch = {k: torch.from_numpy(v).to(self.device) for k, v in raw.items()}
        batch["obs"] = self.normalizer(batch["obs"])
        batch["next_obs"] = self.normalizer(batch["next_obs"])
        return batch

    def _discount(self, batch: dict[str, torch.Tensor]) -> torch.Tensor | float:
        return batch["discount"] if "discount" in batch else self.cfg.gamma  # γ^m of n-step windows

    def soft_target(self, batch: dict[str, torch.Tensor], noise: torch.Tensor) -> torch.Tensor:
        """Eq. 7's soft Bellman target from the target critics, ``a' = b · tanh(μ(s') + σ(s') · noise)``.

        For critics with target networks (``"mlp"``, ``"layernorm"``); CrossQ's come from :meth:`_critic_loss`.
        """
        if self.critic_target is None:
            raise RuntimeError("SAC.soft_target: batchnorm critics have no target network")
        with torch.no_grad():
            next_action, next_log_prob = self.actor.sample(batch["next_obs"], noise)
            q1, q2 = self.critic_target(batch["next_obs"], next_action)
            return soft_q_target(batch["reward"], batch["done"], q1, q2, next_log_prob, self.log_alpha.exp(),
                                 self._discount(batch))

    def _critic_loss(self, batch: dict[str, torch.Tensor], noise: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Both critics' squared Bellman error on the batch and Q1(s, a)."""
        if self.critic_target is not None:
            target = self.soft_target(batch, noise)
            q1, q2 = self.critic(batch["obs"], batch["action"])
        else:  # CrossQ: (s, a) and (s', a') through the critics as one batch, in training mode
            with torch.no_grad():
                next_action, next_log_prob = self.actor.sample(batch["next_obs"], noise)
            (q1, q2), (next_q1, next_q2) = self.critic.joint(batch["obs"], batch["action"], batch["next_obs"],
                                                             next_action)
            target = soft_q_target(batch["reward"], batch["done"], next_q1, next_q2, next_log_prob,
                                   self.log_alpha.detach().exp(), self._discount(batch))
        return F.mse_loss(q1, target) + F.mse_loss(q2, target), q1

    def _actor_and_alpha_step(self, obs: torch.Tensor, noise: torch.Tensor) -> dict[str, torch.Tensor]:
        """Actor: maximise E[min Q(s, a) − ϑ log π(a|s)] (Eq. 7); then ϑ by Eq. 8 on log ϑ.

        The critics are frozen, so their weight gradients are not computed at all (a third of the
        backward pass); batchnorm critics are read with their running statistics.
        """
        alpha = self.log_alpha.detach().exp()
        self.critic.requires_grad_(False)
        self.critic.train(self.critic.has_target)
        mu, log_std = self.actor(obs)
        action, log_prob = squashed_gaussian_sample(mu, log_std, noise, self.actor.bound)
        q1_pi, q2_pi = self.critic(obs, action)
        actor_loss = (alpha * log_prob - torch.min(q1_pi, q2_pi)).mean()
        stats = {}
        if self.mirror is not None:
            symmetry = symmetry_loss(lambda z: self.actor(z)[0], self.normalizer, obs, mu, self.mirror)
            actor_loss = actor_loss + self.cfg.symmetry_coef * symmetry
            stats["loss/symmetry"] = symmetry.detach()
        self.actor_optimizer.zero_grad(set_to_none=True)
        actor_loss.backward()
        self.actor_optimizer.step()
        self.critic.requires_grad_(True)
        self.critic.train()
        if self.alpha_optimizer is not None:
            a_loss = alpha_loss(self.log_alpha, log_prob, self.target_entropy)
            self.alpha_optimizer.zero_grad(set_to_none=True)
            a_loss.backward()
            self.alpha_optimizer.step()
        else:
            a_loss = torch.full((), math.nan)
        return {**stats, "loss/actor": actor_loss.detach(), "loss/alpha": a_loss.detach(),
                "policy/entropy": -log_prob.detach().mean(), "policy/std": log_std.detach().exp().mean()}

    def _gradient_step(self, index: int) -> dict[str, torch.Tensor]:
        """Critic step ``index`` of the run; the actor and ϑ follow on every ``actor_delay``-th."""
        batch = self._batch()
        noise = self._noise(2, self.cfg.batch_size, self.action_dim)
        if self.cfg.critic_dropout > 0:  # nn.Dropout draws from torch's global generator: seed it from ours
            torch.manual_seed(int(torch.randint(2**62, (), generator=self.generator)))
        q_loss, q1 = self._critic_loss(batch, noise[0])
        self.critic_optimizer.zero_grad(set_to_none=True)
        q_loss.backward()
        self.critic_optimizer.step()
        stats = {"loss/q": q_loss.detach(), "q/mean": q1.detach().mean()}
        if index % self.cfg.actor_delay == 0:
            stats.update(self._actor_and_alpha_step(batch["obs"], noise[1]))
        if self.critic_target is not None:
            with torch.no_grad():
                for p_targ, p in zip(self.critic_target.parameters(), self.critic.parameters(), strict=True):
                    p_targ.lerp_(p, self.cfg.tau)
        return stats

    def update(self, last_obs: np.ndarray | None = None) -> dict[str, float]:
        """End the round (split it into the pools, §4.4) and make ``gradient_steps`` SAC steps.

        ``last_obs`` is unused: every transition already carries its own next observation.
        """
        del last_obs
        torch.set_num_threads(update_threads(self.cfg.update_threads))
        self.replay.end_round(obs_scale=self._obs_scale())
        totals: dict[str, torch.Tensor] = {}
        counts: dict[str, int] = {}
        for i in range(self.gradient_steps):
            for key, value in self._gradient_step(self.updates * self.gradient_steps + i).items():
                totals[key] = totals[key] + value if key in totals else value
                counts[key] = counts.get(key, 0) + 1
        self.steps_in_round = 0
        self.updates += 1
        # Means over the update's gradient steps, read once (one device sync per update, not per step).
        stats = {key: float(value) / counts[key] for key, value in totals.items()}
        stats["policy/alpha"] = self.alpha
        stats["policy/target_entropy"] = self.target_entropy
        stats["perf/gradient_steps"] = float(self.gradient_steps)
        stats.update(self.replay.stats())
        stats["replay/memory_bytes"] = float(self.replay.memory_bytes())
        return stats

    # -- persistence ------------------------------------------------------------------------------------
    def export_policy(self) -> torch.nn.Module:
        """Raw observation → ``tanh(μ)``, normaliser inside, as a CPU copy (for ONNX; training is untouched)."""
        return copy.deepcopy(SquashedMeanPolicy(self.normalizer, self.actor)).cpu().eval()

    def state_dict(self) -> dict[str, Any]:
        """Networks, targets, optimisers, log ϑ, normaliser, generators, replay, counters, pending (s, a), n-step."""
        return {
            "actor": self.actor.state_dict(),
            "critic": self.critic.state_dict(),
            "critic_target": None if self.critic_target is None else self.critic_target.state_dict(),
            "normalizer": self.normalizer.state_dict(),
            "actor_optimizer": self.actor_optimizer.state_dict(),
            "critic_optimizer": self.critic_optimizer.state_dict(),
            "log_alpha": self.log_alpha.detach().cpu().clone(),
            "alpha_optimizer": None if self.alpha_optimizer is None else self.alpha_optimizer.state_dict(),
            "generator": self.generator.get_state(),
            "rng": copy.deepcopy(self.rng.bit_generator.state),
            "replay": self.replay.state_dict(),
            "total_steps": self.total_steps,
            "steps_in_round": self.steps_in_round,
            "updates": self.updates,
            "pending": None if self._pending is None else (self._pending[0].copy(), self._pending[1].copy()),
            "nstep": None if self.nstep is None else self.nstep.state_dict(),
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore :meth:`state_dict`."""
        nstep = state.get("nstep")  # absent in checkpoints from before n-step returns: n = 1
        if (nstep is None) != (self.nstep is None):
            raise ValueError("SAC.load_state_dict: n_step differs between the checkpoint and this config")
        self.actor.load_state_dict(state["actor"])
        self.critic.load_state_dict(state["critic"])
        if (state["critic_target"] is None) != (self.critic_target is None):
            raise ValueError("SAC.load_state_dict: the critic kind (target network or none) differs from the config")
        if self.critic_target is not None:
            self.critic_target.load_state_dict(state["critic_target"])
        self.normalizer.load_state_dict(state["normalizer"])
        self.actor_optimizer.load_state_dict(state["actor_optimizer"])
        self.critic_optimizer.load_state_dict(state["critic_optimizer"])
        if (state["alpha_optimizer"] is None) != (self.alpha_optimizer is None):
            raise ValueError("SAC.load_state_dict: fixed_alpha differs between the checkpoint and this config")
        with torch.no_grad():
            self.log_alpha.copy_(torch.as_tensor(state["log_alpha"]))
        if self.alpha_optimizer is not None:
            self.alpha_optimizer.load_state_dict(state["alpha_optimizer"])
        self.generator.set_state(state["generator"])
        self.rng.bit_generator.state = copy.deepcopy(state["rng"])
        self.replay.load_state_dict(state["replay"])
        self.total_steps = int(state["total_steps"])
        self.steps_in_round = int(state["steps_in_round"])
        self.updates = int(state["updates"])
        pending = state["pending"]
        self._pending = None if pending is None else (np.array(pending[0]), np.array(pending[1]))
        self._outcomes = []
        if self.nstep is not None:
            self.nstep.load_state_dict(nstep)
