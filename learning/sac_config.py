"""Hyper-parameters of the entropy-regularised actor-critic (:class:`learning.sac.SAC`), checked at construction."""

from __future__ import annotations

from dataclasses import dataclass

from learning.critics import CRITIC_KINDS
from learning.networks import CRITIC_DTYPES
from learning.replay import BASELINE_RULES
from learning.validation import check_finite, check_int

REPLAY_KINDS = ("hetero", "uniform")


@dataclass(frozen=True)
class SACConfig:
    """Hyper-parameters of the entropy-regularised actor-critic; paper values (§5.1) where it gives them.

    Attributes:
        num_steps: steps per env between updates (512; × 64 envs = 32,768 samples = one round).
        batch_size: transitions per gradient step.
        utd_ratio: update-to-data ratio in samples: each round makes
            ``round(utd_ratio · num_steps · num_envs / batch_size)`` gradient steps, i.e. every collected
            transition is drawn ``utd_ratio`` times on average. 5 at batch 1024 = 160 steps, 4.4 s per update
            on one CPU thread here with bf16 critics (about 1.1× what 96 fp32 steps cost); 10 M samples at 5
            walked from 3.4 M samples and fell 16 times in the omni evaluation, against 6.3 M and 49 at 3
            (docs/results.md).
        learning_rate: Adam step size of actor and critics (3e-4).
        alpha_learning_rate: Adam step size on log ϑ (3e-4: at most about 0.05 in log ϑ per 160-step round;
            3e-3 before #42 took ϑ to its target within three rounds, docs/method.md).
        gamma: discount (0.98).
        n_step: steps summed in each critic target (1: the one-step target of Eq. 7). n > 1 stores
            ``R = Σ_{k<m} γ^k r`` and bootstraps with ``γ^m`` (:mod:`learning.nstep`), as recent
            massively parallel off-policy methods do; at most ``num_steps``. 3 by measurement (#42):
            walked after 1.15 and 1.08 M samples against 1.80 and 1.70 M at 1 (docs/method.md).
        tau: Polyak factor of the target critics, ``θ_targ ← (1 − τ) θ_targ + τ θ``.
        init_alpha: initial entropy coefficient ϑ.
        fixed_alpha: keep ϑ at this value (the ``--fixed-entropy`` ablation); None tunes it by Eq. 8.
        target_entropy: the entropy ϑ steers toward (Eq. 8's ϱ); None gives SAC's −|A|. 0 by measurement:
            −|A| walked later than 0 and −5 (docs/method.md, #42).
        hidden: hidden widths of actor and both critics (2 × 256).
        warmup_steps: steps per env with uniform random actions in [−b, b] (``action_bound``) before the policy acts.
        replay: ``"hetero"`` (§4.4) or ``"uniform"`` (the ``--no-replay`` ablation).
        replay_capacity: transitions kept in all; hetero splits it evenly between LOW and HIGH pools.
        replay_high_prob: the paper's α of §4.4, the share of each minibatch drawn from the HIGH pool.
        replay_baseline_rule: how the hetero baseline sample moves each round (see learning/replay.py).
        replay_obs_scale: divide Eq. 11's state difference by the observation std (False: Eq. 11 raw).
        inference_threads: torch threads while collecting (one was faster than two on this machine).
        update_threads: torch threads during the update (None: all cores). One: on this shared 2-core
            machine two threads made a gradient step 6-12× slower (docs/method.md).
        critic_dtype: precision of both critics' (and their targets') hidden layers: ``"float32"``,
            ``"bfloat16"``, or ``"auto"`` (bfloat16 on a CPU that multiplies it natively, else float32);
            their output layers and the actor stay float32 (docs/learning.md).
        critic: ``"mlp"`` (SAC's, with target critics), ``"layernorm"`` (DroQ's) or ``"batchnorm"``
            (CrossQ's, no target network; ``tau`` is then unused): :mod:`learning.critics`.
        critic_dropout: dropout after each hidden Linear of ``"layernorm"`` critics (DroQ: 0.01).
        adam_beta1: Adam's first-moment decay for actor, critics and ϑ (0.9; CrossQ: 0.5).
        actor_delay: the actor and ϑ step once per this many critic steps (1; CrossQ: 3).
        action_bound: half-width of the actor's action box inside the env's [−1, 1], one for all
            dimensions or one per dimension (1: the whole box).
        init_std: the actor's initial σ (pre-tanh) with μ ≈ 0; None keeps torch's initialisation (σ ≈ 1).
        mean_action_envs: the last this many envs act with the mean action ``b · tanh(μ)`` (after the
            warm-up) and are stored like the others; the runner marks their episodes ``mean_action``
            so that the curriculum's gate judges the policy, not its exploration noise.
        symmetry_coef: weight of the mirror loss on the actor's pre-squash mean (0: none;
            :mod:`learning.symmetry`, as PPO's); it needs the env's mirror maps.
    """

    num_steps: int = 512
    batch_size: int = 1024
    utd_ratio: float = 5.0
    learning_rate: float = 3e-4
    alpha_learning_rate: float = 3e-4
    gamma: float = 0.98
    n_step: int = 3
    tau: float = 0.005
    init_alpha: float = 0.2
    fixed_alpha: float | None = None
    target_entropy: float | None = 0.0
    hidden: tuple[int, ...] = (256, 256)
    warmup_steps: int = 512
    replay: str = "hetero"
    replay_capacity: int = 262_144
    replay_high_prob: float = 0.6
    replay_baseline_rule: str = "mean_distance"
    replay_obs_scale: bool = True
    inference_threads: int = 1
    update_threads: int | None = 1
    critic_dtype: str = "auto"
    critic: str = "mlp"
    critic_dropout: float = 0.0
    adam_beta1: float = 0.9
    actor_delay: int = 1
    action_bound: float | tuple[float, ...] = 1.0
    init_std: float | None = None
    mean_action_envs: int = 0
    symmetry_coef: float = 0.0

    def __post_init__(self) -> None:
        check_finite(self)
        if self.critic_dtype not in CRITIC_DTYPES:
            raise ValueError(f"SACConfig.critic_dtype must be one of {sorted(CRITIC_DTYPES)}, "
                             f"got {self.critic_dtype!r}")
        if self.critic not in CRITIC_KINDS:
            raise ValueError(f"SACConfig.critic must be one of {CRITIC_KINDS}, got {self.critic!r}")
        for name in ("num_steps", "batch_size", "n_step", "replay_capacity", "inference_threads", "actor_delay"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"SACConfig.{name} must be an integer >= 1, got {value!r}")
        if self.n_step > self.num_steps:
            raise ValueError(f"SACConfig.n_step must be <= num_steps = {self.num_steps}, got {self.n_step!r}")
        if not (0.0 <= self.critic_dropout < 1.0 and 0.0 <= self.adam_beta1 < 1.0):
            raise ValueError(f"SACConfig.critic_dropout and adam_beta1 must be in [0, 1), "
                             f"got {self.critic_dropout!r} and {self.adam_beta1!r}")
        bounds = self.action_bound if isinstance(self.action_bound, tuple) else (self.action_bound,)
        if not bounds or any(isinstance(b, bool) or not isinstance(b, (int, float)) or not 0.0 < b <= 1.0
                             for b in bounds):
            raise ValueError(f"SACConfig.action_bound must be in (0, 1] (one, or one per action), "
                             f"got {self.action_bound!r}")
        if self.init_std is not None and not 0.0 < self.init_std <= 1.0:
            raise ValueError(f"SACConfig.init_std must be in (0, 1] or None, got {self.init_std!r}")
        check_int("SACConfig", "mean_action_envs", self.mean_action_envs, 0)
        if self.symmetry_coef < 0:
            raise ValueError(f"SACConfig.symmetry_coef must be >= 0, got {self.symmetry_coef!r}")
        if self.warmup_steps < 0:
            raise ValueError(f"SACConfig.warmup_steps must be >= 0, got {self.warmup_steps!r}")
        if self.update_threads is not None and self.update_threads < 1:
            raise ValueError(f"SACConfig.update_threads must be >= 1 or None, got {self.update_threads!r}")
        for name in ("utd_ratio", "learning_rate", "alpha_learning_rate", "init_alpha"):
            if not getattr(self, name) > 0:
                raise ValueError(f"SACConfig.{name} must be > 0, got {getattr(self, name)!r}")
        if not 0.0 < self.gamma <= 1.0:
            raise ValueError(f"SACConfig.gamma must be in (0, 1], got {self.gamma!r}")
        if not 0.0 < self.tau <= 1.0:
            raise ValueError(f"SACConfig.tau must be in (0, 1], got {self.tau!r}")
        if self.fixed_alpha is not None and not self.fixed_alpha >= 0:
            raise ValueError(f"SACConfig.fixed_alpha must be >= 0 or None, got {self.fixed_alpha!r}")
        if not self.hidden or any(w < 1 for w in self.hidden):
            raise ValueError(f"SACConfig.hidden must be non-empty positive widths, got {self.hidden!r}")
        if self.replay not in REPLAY_KINDS:
            raise ValueError(f"SACConfig.replay must be one of {REPLAY_KINDS}, got {self.replay!r}")
        if not 0.0 <= self.replay_high_prob <= 1.0:
            raise ValueError(f"SACConfig.replay_high_prob must be in [0, 1], got {self.replay_high_prob!r}")
        if self.replay_baseline_rule not in BASELINE_RULES:
            raise ValueError(f"SACConfig.replay_baseline_rule must be one of {BASELINE_RULES}, "
                             f"got {self.replay_baseline_rule!r}")
        if self.replay == "hetero" and self.replay_capacity < 2:
            raise ValueError(f"SACConfig.replay_capacity must be >= 2 for two pools, got {self.replay_capacity}")

    def replay_bytes(self, obs_dim: int, action_dim: int) -> int:
        """The replay's arrays in bytes: ``replay_capacity`` float32 rows of (s, a, r, s', done, time-out[, γ^m])."""
        floats = 2 * obs_dim + action_dim + 3 + (self.n_step > 1)
        return 4 * floats * self.replay_capacity

    def gradient_steps(self, num_envs: int) -> int:
        """Gradient steps per round: ``max(1, round(utd_ratio · num_steps · num_envs / batch_size))``."""
        return max(1, round(self.utd_ratio * self.num_steps * num_envs / self.batch_size))
