"""A tune file read and checked: one search space per method, the same number of trials for each.

A tune file is TOML (``configs/tune/*.toml``)::

    name = "tune"
    steps = 3_000_000             # samples per training run of a trial
    wall_time = 1500              # and/or a training-time budget per run [s] (optional): what ends first
    seeds = [10, 11]              # tuning seeds, one run each per trial; never the comparison's held-out seeds
    trials = 8                    # Optuna trials per method: every method gets this budget
    objective = "falls_per_episode"   # a final metric of `biped analyze --compare` (its direction is that table's)
    sampler_seed = 0              # the TPE sampler's seed
    cpus_per_trial = 2
    envs = 64                     # robots per run (optional; biped train's default)
    task = {command_resample_steps = 150}   # overrides every method trains with (optional)

    [evaluate]                    # `biped analyze` of every run, as in a sweep file
    scenario = "omni"
    episodes = 20
    steps = 1800

    [methods.ppo]                 # one table per method: its algorithm, fixed overrides and search space
    algo = "ppo"
    learner = {}                  # --learner, --task, --parts overrides held fixed (optional)
    [methods.ppo.space]           # "learner.KEY", "task.KEY" or "parts.PART.KEY" = a distribution
    "learner.learning_rate" = {low = 1e-4, high = 1e-3, log = true}
    "learner.epochs" = {low = 3, high = 10}          # integer bounds: an integer parameter
    "learner.critic" = {choices = ["mlp", "batchnorm"]}

A trial's value is the mean of the objective over its seeds' runs. Every value is checked here, before any
work (one-line errors naming the key); each space's bounds are checked as ``biped train`` settings.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from biped.apps.sweep_plan import Evaluation, Trial, read_evaluation, read_plan_file, sized_to
from biped.apps.train_settings import TrainSettings
from biped.apps.training import default_train_settings
from biped.apps.tuned import GROUPS, set_dotted
from biped.viz.sweep_report import FINAL_METRICS
from learning.registry import get_algorithm

_TOP_KEYS = {"name", "steps", "wall_time", "seeds", "trials", "objective", "sampler_seed", "cpus_per_trial", "envs",
             "task", "evaluate", "methods"}
_METHOD_KEYS = {"algo", "task", "learner", "parts", "space"}
#: weight of the summed mean tracking errors [per m/s or rad/s] in ``falls_then_tracking``: one fall in 32 robots
#: (0.031) outweighs 0.1 of summed error (0.01), so falls decide and tracking breaks their ties
TRACKING_WEIGHT = 0.1
#: objectives a trial can be scored by: every final metric but the speed one, and falls then tracking
OBJECTIVES = (*(k for k in FINAL_METRICS if k != "samples_per_s"), "falls_then_tracking")


def objective_value(objective: str, scores: dict[str, float]) -> float:
    r"""A trial's objective from its final metrics (``biped.viz.sweep_report.trial_scores``).

    ``falls_then_tracking`` is :math:`f + w\,(e_{vx} + e_{vy} + e_{ωz})`: falls per robot, then the mean
    tracking errors as a tie-break (methods that never fall would otherwise all score 0 and the search be
    blind among them); every other objective is the metric itself.
    """
    if objective == "falls_then_tracking":
        return scores["falls_per_episode"] + TRACKING_WEIGHT * (scores["vx_abs_err"] + scores["vy_abs_err"]
                                                                + scores["wz_abs_err"])
    return scores[objective]


@dataclass(frozen=True)
class Parameter:
    """One searched setting: where it goes (``("learner", "learning_rate")``) and its distribution."""

    path: tuple[str, ...]
    low: float | int | None = None
    high: float | int | None = None
    log: bool = False
    choices: tuple[Any, ...] | None = None

    @property
    def name(self) -> str:
        """The key as the file writes it, e.g. ``learner.learning_rate``."""
        return ".".join(self.path)

    def distribution(self) -> Any:  # noqa: ANN401 - an optuna distribution
        """The Optuna distribution of this parameter."""
        from optuna.distributions import CategoricalDistribution, FloatDistribution, IntDistribution

        if self.choices is not None:
            return CategoricalDistribution(list(self.choices))
        if isinstance(self.low, int) and isinstance(self.high, int):
            return IntDistribution(self.low, self.high, log=self.log)
        return FloatDistribution(float(self.low), float(self.high), log=self.log)


@dataclass(frozen=True)
class TuneMethod:
    """A method's algorithm, fixed overrides and search space."""

    name: str
    algo: str
    fixed: dict[str, dict[str, Any]]
    space: tuple[Parameter, ...]


@dataclass(frozen=True)
class TunePlan:
    """A checked tune file."""

    name: str
    path: Path
    steps: int
    wall_time: float | None
    seeds: tuple[int, ...]
    trials: int
    objective: str
    sampler_seed: int
    cpus_per_trial: int
    envs: int
    evaluate: Evaluation
    methods: tuple[TuneMethod, ...]

    @property
    def maximize(self) -> bool:
        """Whether a higher objective is better (as in ``biped analyze --compare``'s tables)."""
        return False if self.objective == "falls_then_tracking" else FINAL_METRICS[self.objective][1]

    def run_trial(self, method: TuneMethod, number: int, seed: int, params: dict[str, Any]) -> Trial:
        """The training run of trial ``number`` of ``method`` on ``seed`` with ``params`` (name → value)."""
        overrides = {group: dict(method.fixed.get(group, {})) for group in GROUPS}
        for parameter in method.space:
            set_dotted(overrides, parameter.path, params[parameter.name])
        task, learner = sized_to(self.cpus_per_trial, method.algo, overrides["task"], overrides["learner"])
        settings = default_train_settings(algo=method.algo, total_samples=self.steps, seed=seed, task=task,
                                          learner=learner, max_wall_time=self.wall_time, parts=overrides["parts"],
                                          num_envs=self.envs)
        return Trial(f"{method.name}-t{number}-s{seed}", method.name, settings)


def _integer(where: str, value: Any, minimum: int) -> int:  # noqa: ANN401
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise ValueError(f"{where} must be an integer >= {minimum}, got {value!r}")
    return value


def _table(where: str, value: Any, known: set[str] | None = None) -> dict[str, Any]:  # noqa: ANN401
    if not isinstance(value, dict):
        raise ValueError(f"{where} must be a table, got {value!r}")
    bad = sorted(set(value) - known) if known is not None else []
    if bad:
        raise ValueError(f"{where}: unknown key '{bad[0]}' (known: {', '.join(sorted(known))})")
    return value


def _parameter(where: str, key: str, spec: Any) -> Parameter:  # noqa: ANN401
    path = tuple(key.split("."))
    group = path[0]
    if group not in GROUPS or len(path) != (3 if group == "parts" else 2) or not all(path):
        raise ValueError(f"{where}: '{key}' must be learner.KEY, task.KEY or parts.PART.KEY")
    spec = _table(f"{where}.{key}", spec, {"low", "high", "log", "choices"})
    if "choices" in spec:
        choices = spec["choices"]
        if set(spec) != {"choices"} or not isinstance(choices, list) or not choices:
            raise ValueError(f"{where}.{key}: choices must be a non-empty list, alone")
        return Parameter(path, choices=tuple(choices))
    low, high, log = spec.get("low"), spec.get("high"), spec.get("log", False)
    numbers = all(not isinstance(v, bool) and isinstance(v, (int, float)) and math.isfinite(v) for v in (low, high))
    if not numbers or not low < high or not isinstance(log, bool) or (log and low <= 0):
        raise ValueError(f"{where}.{key}: needs finite low < high (low > 0 with log), got {spec!r}")
    return Parameter(path, low, high, log)


def _method(name: str, table: Any, plan_task: dict[str, Any], base: dict[str, Any]) -> TuneMethod:  # noqa: ANN401
    where = f"methods.{name}"
    table = _table(where, table, _METHOD_KEYS)
    algo = table.get("algo")
    if not isinstance(algo, str):
        raise ValueError(f"{where}.algo must name an algorithm, got {algo!r}")
    get_algorithm(algo)
    fixed = {group: dict(_table(f"{where}.{group}", table.get(group, {}))) for group in GROUPS}
    fixed["task"] = {**plan_task, **fixed["task"]}
    searched = _table(f"{where}.space", table.get("space", {}))
    space = tuple(_parameter(f"{where}.space", k, v) for k, v in searched.items())
    method = TuneMethod(name, algo, fixed, space)
    for end in ("low", "high"):  # every bound is a valid setting: a bad space fails now, not after hours
        params = {p.name: (p.choices[0] if p.choices is not None and end == "low" else p.choices[-1]
                           if p.choices is not None else getattr(p, end)) for p in space}
        try:
            TunePlan(**{**base, "methods": ()}).run_trial(method, 0, 0, params)
        except (TypeError, ValueError) as err:
            raise ValueError(f"{where} at its {end} bounds: {err}") from None
    return method


def read_tune(path: str | Path) -> TunePlan:
    """Read and check a tune file.

    Raises:
        FileNotFoundError: No such file.
        ValueError: Bad TOML, an unknown key or a bad value (one line, naming it).
    """
    return read_plan_file(path, "tune", _plan)


def _plan(data: dict[str, Any], path: Path) -> TunePlan:
    _table("tune", data, _TOP_KEYS)
    name = data.get("name", path.stem)
    if not isinstance(name, str) or not name or "/" in name or name.startswith("."):
        raise ValueError(f"name must be a plain non-empty string, got {name!r}")
    wall_time = data.get("wall_time")
    if wall_time is not None and (isinstance(wall_time, bool) or not isinstance(wall_time, (int, float))
                                  or not 0 < wall_time < math.inf):
        raise ValueError(f"wall_time must be a number of seconds > 0, got {wall_time!r}")
    seeds = data.get("seeds", [0])
    if not isinstance(seeds, list) or not seeds or len(set(map(str, seeds))) != len(seeds):
        raise ValueError(f"seeds must be a non-empty list of distinct integers, got {seeds!r}")
    objective = data.get("objective", "falls_per_episode")
    if objective not in OBJECTIVES:
        raise ValueError(f"objective must be one of {', '.join(OBJECTIVES)}, got {objective!r}")
    evaluation = read_evaluation(data.get("evaluate", {}), extras=False)
    base = dict(name=name, path=path, steps=_integer("steps", data.get("steps"), 1),
                wall_time=None if wall_time is None else float(wall_time),
                seeds=tuple(_integer("seeds[]", s, 0) for s in seeds),
                trials=_integer("trials", data.get("trials"), 1), objective=objective,
                sampler_seed=_integer("sampler_seed", data.get("sampler_seed", 0), 0),
                cpus_per_trial=_integer("cpus_per_trial", data.get("cpus_per_trial", 2), 1),
                envs=_integer("envs", data.get("envs", TrainSettings().num_envs), 1), evaluate=evaluation)
    task = dict(_table("task", data.get("task", {})))
    methods = _table("methods", data.get("methods", {}))
    if not methods:
        raise ValueError("methods must hold at least one [methods.NAME] table")
    for method in methods:
        if not method.replace("-", "").replace("_", "").isalnum():
            raise ValueError(f"methods.{method}: a method's name is letters, digits, '-' and '_' only")
    return TunePlan(**base, methods=tuple(_method(n, t, task, base) for n, t in methods.items()))
