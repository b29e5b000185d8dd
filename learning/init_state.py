"""The initial-state agent (agent 2 of §4.3): a learned distribution p_ω(s0) over the env's start bank.

The env owns a bank of K candidate initial states (reference-dataset entries binned by gait, phase and
command) and tells K; this part only ever sees indices. Each reset draws ``start_index ~ q_ω`` with

    q_ω(k) = (1 − ε) softmax(ω)_k + ε / K,                                       (floor)

and, with ``learn_perturbation``, a perturbation scale ``x ~ LogNormal(m, s²)``, ``m = log σ_p``, in the
env's units (``biped.task.vec_env.TaskEnv``: the std of the joint-position noise added to the start [rad]).
Agent 2 shares agent 1's reward (Eq. 10): its objective is the episode return G, and it climbs Eq. 9's
score-function gradient once per round,

    ∇_ω J = E_episodes[∇_ω log q_ω(k) (G − b)] + β ∇_ω H(softmax ω),             (Eq. 9 + entropy bonus)

with b a running mean of returns. See docs/method.md for the readings behind each choice.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from learning.validation import check_finite

OPTIMIZERS = ("adam", "sgd")
_STATE_KEYS = ("logits", "log_perturbation", "baseline", "rng", "optimizer", "pending", "updates", "episodes_seen")


def _softmax(logits: np.ndarray) -> np.ndarray:
    z = np.exp(logits - logits.max())
    return z / z.sum()


def sampling_probabilities(logits: np.ndarray, uniform_mix: float) -> np.ndarray:
    """``q_ω = (1 − ε) softmax(ω) + ε / K``: every candidate keeps at least ``ε / K``."""
    k = logits.shape[0]
    return (1.0 - uniform_mix) * _softmax(logits) + uniform_mix / k


def score_function_gradient(logits: np.ndarray, indices: np.ndarray, returns: np.ndarray, baseline: float,
                            uniform_mix: float = 0.0) -> np.ndarray:
    """Eq. 9 with a baseline: ``mean_i ∇_ω log q_ω(k_i) (G_i − b)``, a (K,) ascent direction.

    For the mixture ``q = (1 − ε) p + ε/K`` with ``p = softmax(ω)``:
    ``∇_ω log q_k = (1 − ε) (p_k / q_k) (e_k − p)``, which is the familiar ``e_k − p`` at ε = 0.
    """
    p = _softmax(logits)
    q = (1.0 - uniform_mix) * p + uniform_mix / logits.shape[0]
    indices = np.asarray(indices, dtype=np.int64)
    adv = np.asarray(returns, dtype=np.float64) - baseline
    weight = (1.0 - uniform_mix) * p[indices] / q[indices] * adv  # (n,)
    grad = np.bincount(indices, weights=weight, minlength=logits.shape[0]) - weight.sum() * p
    return grad / max(len(indices), 1)


def entropy_gradient(logits: np.ndarray) -> np.ndarray:
    """``∇_ω H(softmax(ω)) = −p ⊙ (log p + H)``: the entropy bonus's ascent direction."""
    p = _softmax(logits)
    log_p = np.log(np.maximum(p, 1e-300))
    return -p * (log_p + float(-(p * log_p).sum()))


@dataclass(frozen=True)
class InitStateConfig:
    """Settings of the initial-state agent.

    Attributes:
        learning_rate: step size on ω (and on log σ_p).
        optimizer: ``"adam"`` (scale-free in the return's units; the default) or ``"sgd"`` (plain ascent).
        baseline_decay: b ← decay · b + (1 − decay) · mean(G of the round), after the round's step.
        initial_baseline: b before any data; None uses the first round's mean return.
        entropy_coef: β, weight of the entropy bonus β ∇H(softmax(ω)) added to Eq. 9's gradient.
        uniform_mix: ε, share of every draw taken uniformly over the K candidates (a hard floor ε / K).
        return_key: the ``episodes`` field used as G (the env's undiscounted ``return`` by default).
        learn_perturbation: also learn a perturbation scale σ_p and send ``perturbation`` in requests.
        init_perturbation: σ_p at the start, in the env's units (TaskEnv: joint noise std [rad]; 0.05 rad).
        perturbation_spread: s, the log-normal's fixed log-space standard deviation per episode.
        max_perturbation: σ_p stays within a factor ``max_perturbation`` of ``init_perturbation``.
        adam_betas: Adam's (β1, β2).
        seed: seed of the sampling generator.
    """

    learning_rate: float = 0.05
    optimizer: str = "adam"
    baseline_decay: float = 0.9
    initial_baseline: float | None = None
    entropy_coef: float = 0.01
    uniform_mix: float = 0.05
    return_key: str = "return"
    learn_perturbation: bool = False
    init_perturbation: float = 0.05
    perturbation_spread: float = 0.3
    max_perturbation: float = 4.0
    adam_betas: tuple[float, float] = (0.9, 0.999)
    seed: int | None = None

    def __post_init__(self) -> None:
        check_finite(self)
        def bad(field: str, rule: str) -> ValueError:
            return ValueError(f"InitStateConfig.{field} must be {rule}, got {getattr(self, field)!r}")

        if not (isinstance(self.learning_rate, (int, float)) and self.learning_rate > 0):
            raise bad("learning_rate", "> 0")
        if self.optimizer not in OPTIMIZERS:
            raise bad("optimizer", f"one of {OPTIMIZERS}")
        if not 0.0 <= self.baseline_decay < 1.0:
            raise bad("baseline_decay", "in [0, 1)")
        if self.initial_baseline is not None and not math.isfinite(self.initial_baseline):
            raise bad("initial_baseline", "finite or None")
        if not self.entropy_coef >= 0.0:
            raise bad("entropy_coef", ">= 0")
        if not 0.0 <= self.uniform_mix <= 1.0:
            raise bad("uniform_mix", "in [0, 1]")
        if not self.init_perturbation > 0.0:
            raise bad("init_perturbation", "> 0")
        if not self.perturbation_spread > 0.0:
            raise bad("perturbation_spread", "> 0")
        if not self.max_perturbation >= 1.0:
            raise bad("max_perturbation", ">= 1")
        if len(self.adam_betas) != 2 or not all(0.0 <= b < 1.0 for b in self.adam_betas):
            raise bad("adam_betas", "two numbers in [0, 1)")


class InitStatePart:
    """p_ω(s0) as a runner :class:`learning.runner.EpisodePart` named ``init_state``.

    Args:
        num_candidates: K, the size of the env's start bank.
        config: settings.
    """

    name = "init_state"

    def __init__(self, num_candidates: int, config: InitStateConfig | None = None) -> None:
        if isinstance(num_candidates, bool) or not isinstance(num_candidates, (int, np.integer)) or num_candidates < 1:
            raise ValueError(f"InitStatePart.num_candidates must be an integer >= 1, got {num_candidates!r}")
        self.config = cfg = config or InitStateConfig()
        self.num_candidates = int(num_candidates)
        self.logits = np.zeros(self.num_candidates)  # ω, uniform start
        self.log_perturbation = math.log(cfg.init_perturbation)  # m = log σ_p
        self.baseline: float | None = cfg.initial_baseline
        self.rng = np.random.default_rng(cfg.seed)
        self._adam = {"m": np.zeros(self.num_candidates + 1), "v": np.zeros(self.num_candidates + 1), "t": 0}
        self._pending: dict[str, list[np.ndarray]] = {"start_index": [], "return": [], "perturbation": []}
        self.updates = 0
        self.episodes_seen = 0
        self._last = {"episodes": 0.0, "mean_return": math.nan, "grad_norm": math.nan}

    # -- the distribution --------------------------------------------------------------------------------
    def probabilities(self) -> np.ndarray:
        """q_ω over the K candidates (what :meth:`request` samples from)."""
        return sampling_probabilities(self.logits, self.config.uniform_mix)

    def marginals(self, shape: tuple[int, ...]) -> list[np.ndarray]:
        """Marginals of q_ω when the bank is a C-order grid of ``shape`` (e.g. gait × phase × command)."""
        if int(np.prod(shape)) != self.num_candidates:
            raise ValueError(f"marginals: shape {shape} has {int(np.prod(shape))} cells, not K={self.num_candidates}")
        grid = self.probabilities().reshape(shape)
        axes = range(len(shape))
        return [grid.sum(axis=tuple(a for a in axes if a != i)) for i in axes]

    @property
    def perturbation_scale(self) -> float:
        """σ_p = exp(m), the median perturbation scale."""
        return math.exp(self.log_perturbation)

    def entropy(self) -> float:
        """H(q_ω) in nats (log K when uniform)."""
        q = self.probabilities()
        return float(-(q * np.log(np.maximum(q, 1e-300))).sum())

    # -- the EpisodePart protocol -----------------------------------------------------------------------
    def request(self, env_ids: np.ndarray) -> dict[str, np.ndarray]:
        """``start_index ~ q_ω`` for each reset (and ``perturbation`` ≥ 0 when learned); nothing stored per env."""
        n = len(env_ids)
        out = {"start_index": self.rng.choice(self.num_candidates, size=n, p=self.probabilities()).astype(np.int64)}
        if self.config.learn_perturbation:
            z = self.rng.standard_normal(n)
            out["perturbation"] = np.exp(self.log_perturbation + self.config.perturbation_spread * z)
        return out

    def on_episodes(self, episodes: dict[str, np.ndarray]) -> None:
        """Keep (start_index, G[, perturbation]) of the ended episodes the part started (index ≥ 0)."""
        cfg = self.config
        for key in ("start_index", cfg.return_key) + (("perturbation",) if cfg.learn_perturbation else ()):
            if key not in episodes:
                raise ValueError(f"init_state: ended episodes lack '{key}' (the env must echo the reset request)")
        index = np.asarray(episodes["start_index"], dtype=np.int64)
        valid = index >= 0  # episodes begun before the part was installed carry −1
        if np.any(index[valid] >= self.num_candidates):
            raise ValueError(f"init_state: start_index {int(index.max())} out of range for K={self.num_candidates}")
        self._pending["start_index"].append(index[valid])
        self._pending["return"].append(np.asarray(episodes[cfg.return_key], dtype=np.float64)[valid])
        if cfg.learn_perturbation:
            self._pending["perturbation"].append(np.asarray(episodes["perturbation"], dtype=np.float64)[valid])

    def _step(self, grad: np.ndarray) -> np.ndarray:
        """Ascent step on θ = (ω, m) along ``grad``; returns the change."""
        cfg = self.config
        if cfg.optimizer == "sgd":
            return cfg.learning_rate * grad
        b1, b2 = cfg.adam_betas
        a = self._adam
        a["t"] += 1
        a["m"] = b1 * a["m"] + (1.0 - b1) * grad
        a["v"] = b2 * a["v"] + (1.0 - b2) * grad**2
        m_hat = a["m"] / (1.0 - b1 ** a["t"])
        v_hat = a["v"] / (1.0 - b2 ** a["t"])
        return cfg.learning_rate * m_hat / (np.sqrt(v_hat) + 1e-8)

    def gradient(self, indices: np.ndarray, returns: np.ndarray, perturbations: np.ndarray | None,
                 baseline: float) -> np.ndarray:
        """The round's ascent direction on (ω, m): Eq. 9 with baseline, plus β ∇H on ω.

        For m = log σ_p with ``log x ~ N(m, s²)``: ``∇_m log p(x) = (log x − m) / s²``.
        """
        cfg = self.config
        grad = np.zeros(self.num_candidates + 1)
        grad[:-1] = score_function_gradient(self.logits, indices, returns, baseline, cfg.uniform_mix)
        grad[:-1] += cfg.entropy_coef * entropy_gradient(self.logits)
        if cfg.learn_perturbation and perturbations is not None and len(perturbations):
            score = (np.log(np.maximum(perturbations, 1e-300)) - self.log_perturbation) / cfg.perturbation_spread**2
            grad[-1] = float(np.mean(score * (np.asarray(returns) - baseline)))
        return grad

    def update(self) -> dict[str, float]:
        """One score-function step on the round's episodes (none: no step); returns the log scalars."""
        cfg = self.config
        indices = np.concatenate(self._pending["start_index"]) if self._pending["start_index"] else np.zeros(0, int)
        returns = np.concatenate(self._pending["return"]) if self._pending["return"] else np.zeros(0)
        perturbations = np.concatenate(self._pending["perturbation"]) if self._pending["perturbation"] else None
        self._pending = {"start_index": [], "return": [], "perturbation": []}
        n = len(indices)
        self._last = {"episodes": float(n), "mean_return": math.nan, "grad_norm": math.nan}
        if n:
            mean_return = float(returns.mean())
            baseline = mean_return if self.baseline is None else self.baseline
            grad = self.gradient(indices, returns, perturbations, baseline)
            delta = self._step(grad)
            self.logits += delta[:-1]
            self.logits -= self.logits.mean()  # softmax is shift-invariant; keep ω bounded for float64
            if cfg.learn_perturbation:
                bound, centre = math.log(cfg.max_perturbation), math.log(cfg.init_perturbation)
                self.log_perturbation = float(np.clip(self.log_perturbation + delta[-1], centre - bound,
                                                      centre + bound))
            self.baseline = cfg.baseline_decay * baseline + (1.0 - cfg.baseline_decay) * mean_return
            self.updates += 1
            self.episodes_seen += n
            self._last.update(mean_return=mean_return, grad_norm=float(np.linalg.norm(grad)))
        return self.log_dict()

    def log_dict(self) -> dict[str, float]:
        """``init_state/*`` scalars: entropy, max_prob, baseline, episodes, per-bin probs (K ≤ 32) or a summary."""
        q = self.probabilities()
        out = {
            "init_state/entropy": self.entropy(),
            "init_state/effective_candidates": math.exp(self.entropy()),
            "init_state/max_prob": float(q.max()),
            "init_state/min_prob": float(q.min()),
            "init_state/baseline": math.nan if self.baseline is None else float(self.baseline),
            "init_state/episodes": self._last["episodes"],
            "init_state/mean_return": self._last["mean_return"],
            "init_state/grad_norm": self._last["grad_norm"],
        }
        if self.config.learn_perturbation:
            out["init_state/perturbation"] = self.perturbation_scale
        if self.num_candidates <= 32:
            out.update({f"init_state/prob_{k}": float(p) for k, p in enumerate(q)})
        else:
            top = np.sort(q)[::-1]
            out["init_state/top10_share"] = float(top[:10].sum())
            out["init_state/argmax"] = float(np.argmax(q))
        return out

    def log_histograms(self, writer: Any, step: int, shape: tuple[int, ...] | None = None,
                       names: tuple[str, ...] | None = None) -> None:
        """TensorBoard histograms of q_ω (bin k at x = k) and, given the bank's grid ``shape``, its marginals."""
        groups = [("init_state/probabilities", self.probabilities())]
        if shape is not None:
            names = names or tuple(f"axis{i}" for i in range(len(shape)))
            groups += [(f"init_state/{name}", m) for name, m in zip(names, self.marginals(shape), strict=True)]
        for tag, probs in groups:
            x = np.arange(len(probs), dtype=np.float64)
            writer.add_histogram_raw(tag, min=0.0, max=float(len(probs) - 1), num=1.0, sum=float((probs * x).sum()),
                                     sum_squares=float((probs * x**2).sum()), bucket_limits=(x + 0.5).tolist(),
                                     bucket_counts=probs.tolist(), global_step=step)

    def state_dict(self) -> dict[str, Any]:
        """Logits, log σ_p, baseline, generator state, optimiser state, pending episodes and counters."""
        return {
            "logits": self.logits.copy(),
            "log_perturbation": self.log_perturbation,
            "baseline": self.baseline,
            "rng": self.rng.bit_generator.state,
            "optimizer": {"m": self._adam["m"].copy(), "v": self._adam["v"].copy(), "t": self._adam["t"]},
            "pending": {k: [a.copy() for a in v] for k, v in self._pending.items()},
            "updates": self.updates,
            "episodes_seen": self.episodes_seen,
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore :meth:`state_dict` (a missing key or a different K is a one-line ValueError)."""
        for key in _STATE_KEYS:
            if key not in state:
                raise ValueError(f"InitStatePart.load_state_dict: missing key '{key}'")
        logits = np.asarray(state["logits"], dtype=np.float64)
        if logits.shape != (self.num_candidates,):
            raise ValueError(f"InitStatePart.load_state_dict: logits shape {logits.shape} != ({self.num_candidates},)")
        self.logits = logits.copy()
        self.log_perturbation = float(state["log_perturbation"])
        self.baseline = None if state["baseline"] is None else float(state["baseline"])
        self.rng.bit_generator.state = state["rng"]
        opt = state["optimizer"]
        self._adam = {"m": np.array(opt["m"], dtype=np.float64), "v": np.array(opt["v"], dtype=np.float64),
                      "t": int(opt["t"])}
        self._pending = {k: [np.array(a) for a in state["pending"].get(k, [])]
                         for k in ("start_index", "return", "perturbation")}
        self.updates = int(state["updates"])
        self.episodes_seen = int(state["episodes_seen"])
