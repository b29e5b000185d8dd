r"""The initial-state agent (agent 2 of §4.3): a learned distribution p_ω(s0) over the env's start bank.

The env owns a bank of K candidate initial states (reference-dataset entries binned by gait, phase and
command) and tells K; this part only ever sees indices. Each reset draws ``start_index ~ q_ω`` with

.. math::

    q_ω(k) = (1 − ε)\, p_k + ε / K, \qquad p = \mathrm{softmax}(ω),

and, with ``learn_perturbation``, a perturbation scale ``x ~ LogNormal(m, s²)``, ``m = log σ_p``, in the
env's units (``biped.task.vec_env.TaskEnv``: the std of the joint-position noise added to the start [rad]).
Agent 2 shares agent 1's reward (Eq. 10): its objective is the expected episode return
``J(ω) = Σ_k q_k μ_k``, with ``μ_k`` the mean return of episodes started from cell k.

**Credit** (``credit``). ``"cell"`` (default) keeps a running mean return ``μ̂_k`` per cell and climbs the
exact gradient of ``J`` under those estimates,

.. math::

    ∂J/∂ω_j = (1 − ε)\, p_j \left(μ̂_j − Σ_k p_k μ̂_k\right),

so a cell is credited with its own record, not with the round's luck. ``"shared"`` is Eq. 9 read literally:
the score-function estimate ``mean_i ∇_ω log q_ω(k_i) (G_i − b)`` with one running baseline ``b``.

**Entropy floor** (``min_entropy``). Eq. 10 rewards the starts that return most, so unconstrained the agent
narrows onto the easiest cell. After every step ``p`` is mixed with the uniform distribution just enough
that ``H(p) ≥ min_entropy · log K`` (the smallest such mixture, by bisection: ``H`` rises monotonically
along the mixture). It is a constraint, not a bonus, so it holds whatever the return's scale.
See docs/method.md for the readings behind each choice.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from learning.validation import check_finite

OPTIMIZERS = ("adam", "sgd")
CREDITS = ("cell", "shared")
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


def cell_value_gradient(logits: np.ndarray, values: np.ndarray, uniform_mix: float = 0.0) -> np.ndarray:
    """``∂/∂ω Σ_k q_k μ̂_k = (1 − ε) p ⊙ (μ̂ − p·μ̂)``: the expected return's gradient under per-cell values."""
    p = _softmax(logits)
    return (1.0 - uniform_mix) * p * (values - float(p @ values))


def entropy(p: np.ndarray) -> float:
    """``H(p) = −Σ p log p`` [nats]."""
    return float(-(p * np.log(np.maximum(p, 1e-300))).sum())


def entropy_floor_mix(p: np.ndarray, min_entropy: float) -> float:
    """The smallest λ ∈ [0, 1] with ``H((1 − λ) p + λ/K) ≥ min_entropy · log K`` (0 when p already has it).

    ``H`` is concave along the segment to the uniform distribution and peaks at its end, so it rises
    monotonically with λ and bisection finds the boundary (to 1e-9).
    """
    k = p.shape[0]
    target = min_entropy * math.log(k)
    if k == 1 or entropy(p) >= target:
        return 0.0
    lo, hi = 0.0, 1.0
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        if entropy((1.0 - mid) * p + mid / k) >= target:
            hi = mid
        else:
            lo = mid
    return hi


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
        credit: ``"cell"`` (per-cell running mean returns, the exact gradient under them) or ``"shared"``
            (Eq. 9's score-function estimate with one running baseline).
        baseline_decay: the running means' decay per round: b ← decay · b + (1 − decay) · mean(G of the
            round) (``shared``), and the same per cell over the cell's episodes of the round (``cell``).
        initial_baseline: b before any data; None uses the first round's mean return (``shared``).
        entropy_coef: β, weight of the entropy bonus β ∇H(softmax(ω)) added to the gradient.
        min_entropy: the entropy floor as a fraction of log K: H(softmax ω) ≥ min_entropy · log K after
            every step (0: no floor; 1: uniform). Chosen by measurement (docs/method.md).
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
    credit: str = "cell"
    baseline_decay: float = 0.9
    initial_baseline: float | None = None
    entropy_coef: float = 0.01
    min_entropy: float = 0.95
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
        if self.credit not in CREDITS:
            raise bad("credit", f"one of {CREDITS}")
        if not 0.0 <= self.min_entropy <= 1.0:
            raise bad("min_entropy", "in [0, 1]")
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
    """p_ω(s0) as a runner :class:`learning.protocols.EpisodePart` named ``init_state``.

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
        self.cell_values = np.full(self.num_candidates, np.nan)  # μ̂_k, NaN until cell k has ended an episode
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
        return entropy(self.probabilities())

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
        """The round's ascent direction on (ω, m), plus β ∇H on ω.

        On ω: the per-cell values' exact gradient (``credit="cell"``; :attr:`cell_values` must already hold
        the round) or Eq. 9's score-function estimate with baseline ``b`` (``"shared"``). For m = log σ_p
        with ``log x ~ N(m, s²)``: ``∇_m log p(x) = (log x − m) / s²``, with the shared baseline.
        """
        cfg = self.config
        grad = np.zeros(self.num_candidates + 1)
        if cfg.credit == "cell":
            known = np.isfinite(self.cell_values)
            p = _softmax(self.logits)
            # a cell without episodes yet is credited with the mean of the known ones: no push either way
            fill = float((p[known] * self.cell_values[known]).sum() / p[known].sum()) if known.any() else 0.0
            grad[:-1] = cell_value_gradient(self.logits, np.where(known, self.cell_values, fill), cfg.uniform_mix)
        else:
            grad[:-1] = score_function_gradient(self.logits, indices, returns, baseline, cfg.uniform_mix)
        grad[:-1] += cfg.entropy_coef * entropy_gradient(self.logits)
        if cfg.learn_perturbation and perturbations is not None and len(perturbations):
            score = (np.log(np.maximum(perturbations, 1e-300)) - self.log_perturbation) / cfg.perturbation_spread**2
            grad[-1] = float(np.mean(score * (np.asarray(returns) - baseline)))
        return grad

    def _update_cell_values(self, indices: np.ndarray, returns: np.ndarray) -> None:
        """μ̂_k ← decay · μ̂_k + (1 − decay) · mean(G of cell k's episodes this round); a first visit sets it."""
        counts = np.bincount(indices, minlength=self.num_candidates)
        seen = counts > 0
        means = np.bincount(indices, weights=returns, minlength=self.num_candidates)[seen] / counts[seen]
        old = self.cell_values[seen]
        d = self.config.baseline_decay
        self.cell_values[seen] = np.where(np.isfinite(old), d * old + (1.0 - d) * means, means)

    def _apply_entropy_floor(self) -> None:
        """Mix softmax(ω) with the uniform distribution just enough to meet ``min_entropy`` (a no-op above it)."""
        p = _softmax(self.logits)
        lam = entropy_floor_mix(p, self.config.min_entropy)
        if lam > 0.0:
            self.logits = np.log((1.0 - lam) * p + lam / self.num_candidates)
            self.logits -= self.logits.mean()

    def update(self) -> dict[str, float]:
        """One step on the round's episodes (none: no step), then the entropy floor; returns the log scalars."""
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
            if cfg.credit == "cell":
                self._update_cell_values(indices, returns)
            grad = self.gradient(indices, returns, perturbations, baseline)
            delta = self._step(grad)
            self.logits += delta[:-1]
            self.logits -= self.logits.mean()  # softmax is shift-invariant; keep ω bounded for float64
            self._apply_entropy_floor()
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
            "cell_values": self.cell_values.copy(),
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
        # checkpoints written before per-cell credit lack the values: they start unknown
        values = np.asarray(state.get("cell_values", np.full(self.num_candidates, np.nan)), dtype=np.float64)
        if values.shape != (self.num_candidates,):
            raise ValueError(f"InitStatePart.load_state_dict: cell_values shape {values.shape} != "
                             f"({self.num_candidates},)")
        self.cell_values = values.copy()
        self.rng.bit_generator.state = state["rng"]
        opt = state["optimizer"]
        self._adam = {"m": np.array(opt["m"], dtype=np.float64), "v": np.array(opt["v"], dtype=np.float64),
                      "t": int(opt["t"])}
        self._pending = {k: [np.array(a) for a in state["pending"].get(k, [])]
                         for k in ("start_index", "return", "perturbation")}
        self.updates = int(state["updates"])
        self.episodes_seen = int(state["episodes_seen"])
