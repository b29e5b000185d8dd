"""A sweep file read and checked: algorithms × overrides × seeds, each trial a train run and its evaluation.

A sweep file is TOML (``configs/sweeps/*.toml``)::

    name = "compare"            # a label for the reports
    steps = 10_000_000          # samples per trial
    wall_time = 1800            # and/or a training-time budget per trial [s] (optional): what ends first
    seeds = [0, 1, 2]
    cpus_per_trial = 2          # cores one trial uses (its physics threads and PPO's update threads)

    [evaluate]                  # `biped analyze` of every trained policy
    scenario = "omni"
    episodes = 100
    steps = 1800
    stress = ["push_150"]       # and `biped stress` under these conditions, same robots and steps (optional)
    also = ["training"]         # and `biped analyze` on these scenarios too, same robots and steps (optional)

    [[grid]]                    # one block per group of trials
    algos = ["ppo", "clppo", "mppo", "ours"]
    label = ""                  # prefix of the trial names (optional)
    task_file = "configs/omni-v3-task.json"   # a JSON task config the block's `task` overrides, key by key (optional)
    task = {}                   # --task, --learner, --parts overrides (optional)
    learner = {}
    parts = {}
    ablations = {}              # e.g. {no_replay = true} or {fixed_entropy = 0.2}
    seeds = [2]                 # this block's seeds, where they differ from the sweep's (optional)
    tuned = "runs/tune/tune.json"   # each algorithm's best settings of a finished `biped tune` (optional)

A trial is named ``[label-]<algorithm>[-ablations]-s<seed>``; its *method* is the name without the seed, the
unit the statistics group by. Trials are ordered seed by seed, so a sweep stopped halfway has every method
at the same number of seeds. A block's own ``seeds`` completes a method whose other seeds another sweep ran
(``biped analyze --compare`` pools both). Every value is checked here, before any work (one-line errors
naming the key). ``task_file`` (a path from the current folder, as ``biped train --task FILE`` takes) is read
here, so a trial's settings hold its values, and the file's robot, if it names one, is the trial's robot.
``tuned`` (a path from the current folder) gives each algorithm of the block the best
parameters of the tuning's method of the same name (``biped.apps.tuned``); a key the block also sets is refused.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

from biped.apps.train_settings import TrainSettings
from biped.apps.training import default_train_settings
from biped.apps.tuned import GROUPS, tuned_overrides
from biped.core.io import parse_toml, read_json
from biped.core.validate import plain_name
from biped.eval.scenarios import SCENARIOS
from biped.eval.stress import STRESS_FOLDER, stress_conditions
from learning.registry import ABLATIONS, ablate, get_algorithm

T = TypeVar("T")
_TOP_KEYS = {"name", "steps", "wall_time", "seeds", "cpus_per_trial", "envs", "evaluate", "grid"}
_GRID_KEYS = {"algos", "label", "task_file", "task", "learner", "parts", "ablations", "envs", "seeds", "tuned"}
_EVAL_KEYS = {"scenario", "episodes", "steps", "seed", "stress", "also"}
#: settings that size a trial to its machine, not part of what it learns: ignored when a run folder is matched
THREAD_KEYS = {"task": ("nthread",), "learner": ("update_threads",)}


@dataclass(frozen=True)
class Evaluation:
    """How every trained policy is evaluated: ``biped analyze --policy``, and ``biped stress`` if ``stress``.

    ``stress`` names stress conditions (``biped.eval.stress``) played with the same robots, steps and seed;
    ``nominal`` is always among them, so it is not named. ``also`` names more scenarios played alike, each
    into its own folder (``training``: each policy on its own protocol's training commands).
    """

    scenario: str = "omni"
    episodes: int = 100
    steps: int = 1800
    seed: int = 0
    stress: tuple[str, ...] = ()
    also: tuple[str, ...] = ()

    @property
    def folder(self) -> str:
        """The evaluation's folder inside a trial's run folder."""
        return scenario_folder(self.scenario)

    @property
    def stress_folder(self) -> str:
        """The stress test's folder inside a trial's run folder (in the evaluation's)."""
        return f"{self.folder}/{STRESS_FOLDER}"


def scenario_folder(scenario: str) -> str:
    """The folder of a scenario's evaluation inside a trial's run folder."""
    return f"eval-{scenario}"


def read_evaluation(table: Any, extras: bool = True) -> Evaluation:  # noqa: ANN401 - a TOML value
    """A sweep or tune file's ``[evaluate]`` table checked (one-line errors naming the key).

    ``extras`` allows ``stress`` and ``also`` (a tuning scores its main scenario only).
    """
    table = _table("evaluate", table)
    _unknown("evaluate", table, _EVAL_KEYS if extras else _EVAL_KEYS - {"stress", "also"})
    stress = table.get("stress", [])
    conditions = set(stress_conditions()) - {"nominal"}
    if not isinstance(stress, list) or not all(isinstance(c, str) and c in conditions for c in stress):
        raise ValueError(f"evaluate.stress must list stress conditions other than nominal "
                         f"({', '.join(sorted(conditions))}), got {stress!r}")
    if len(set(stress)) != len(stress):
        raise ValueError(f"evaluate.stress names a condition twice: {stress}")
    also = table.get("also", [])
    if (not isinstance(also, list) or not all(isinstance(a, str) and a in SCENARIOS for a in also)
            or len(set(also)) != len(also) or table.get("scenario", Evaluation.scenario) in also):
        raise ValueError(f"evaluate.also must list distinct scenarios other than evaluate.scenario "
                         f"({', '.join(SCENARIOS)}), got {also!r}")
    evaluate = Evaluation(**{**table, "stress": tuple(stress), "also": tuple(also)})
    if not isinstance(evaluate.scenario, str) or evaluate.scenario not in SCENARIOS:
        raise ValueError(f"evaluate.scenario must be one of {', '.join(SCENARIOS)}, got {evaluate.scenario!r}")
    _positive_int("evaluate.episodes", evaluate.episodes)
    _positive_int("evaluate.steps", evaluate.steps)
    _positive_int("evaluate.seed", evaluate.seed, 0)
    return evaluate


@dataclass(frozen=True)
class Trial:
    """One training run of the sweep and its evaluation."""

    name: str
    method: str
    settings: TrainSettings


@dataclass(frozen=True)
class SweepPlan:
    """A checked sweep file: its trials in the order they are run."""

    name: str
    path: Path
    cpus_per_trial: int
    evaluate: Evaluation
    trials: tuple[Trial, ...] = field(default_factory=tuple)

    @property
    def methods(self) -> tuple[str, ...]:
        """The methods, in the order they first appear."""
        return tuple(dict.fromkeys(t.method for t in self.trials))


def _positive_int(where: str, value: Any, minimum: int = 1) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise ValueError(f"{where} must be an integer >= {minimum}, got {value!r}")
    return value


def _seeds(key: str, value: Any) -> list[int]:
    """``value`` checked as a non-empty list of distinct integers ≥ 0 (one-line error naming ``key``)."""
    if not isinstance(value, list) or not value:
        raise ValueError(f"{key} must be a non-empty list of integers, got {value!r}")
    seeds = [_positive_int(f"{key}[]", s, 0) for s in value]
    if len(set(seeds)) != len(seeds):
        raise ValueError(f"{key} must differ, got {seeds}")
    return seeds


def _table(where: str, value: Any) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise ValueError(f"{where} must be a table, got {value!r}")
    return value


def _unknown(where: str, table: dict[str, Any], known: set[str]) -> None:
    bad = sorted(set(table) - known)
    if bad:
        raise ValueError(f"{where}: unknown key '{bad[0]}' (known: {', '.join(sorted(known))})")


def sized_to(cpus: int, algo: str, task: dict[str, Any], learner: dict[str, Any]) -> tuple[dict, dict]:
    """``task`` and ``learner`` with the trial's threads set to ``cpus`` where the file leaves them open.

    Physics threads (``task.nthread``) always; PPO's update threads too (its default is all cores, which
    would oversubscribe a machine that runs several trials). The entropy-regularised learner's default (1) stays.
    """
    task = {"nthread": cpus, **task}
    if get_algorithm(algo).learner == "ppo":
        learner = {"update_threads": cpus, **learner}
    return task, learner


def read_sweep(path: str | Path) -> SweepPlan:
    """Read and check a sweep file; every trial's settings are checked as ``biped train`` would check them.

    Raises:
        FileNotFoundError: No such file.
        ValueError: Bad TOML, an unknown key, a bad value, or two trials with one name (one line, naming it).
    """
    return read_plan_file(path, "sweep", _plan)


def read_plan_file(path: str | Path, what: str, plan: Callable[[dict[str, Any], Path], T]) -> T:
    """``plan(data, path)`` of the TOML file ``path`` (a ``what`` file); every error names the file, in one line.

    Raises:
        FileNotFoundError: No such file.
        ValueError: Bad TOML, or what ``plan`` raises, prefixed with the path.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such {what} file")
    try:
        data = parse_toml(path.read_text())
    except (ValueError, UnicodeDecodeError) as err:
        raise ValueError(f"{path}: not a TOML {what} file ({err})") from None
    try:
        return plan(data, path)
    except ValueError as err:
        raise ValueError(f"{path}: {err}") from None


def _task_file(where: str, block: dict[str, Any]) -> dict[str, Any]:
    """The block's ``task_file`` read (a JSON object), the base its ``task`` table overrides; ``{}`` without one."""
    if "task_file" not in block:
        return {}
    name = block["task_file"]
    try:
        found = isinstance(name, str) and bool(name) and Path(name).is_file()
    except (OSError, ValueError):  # a name too long for the file system, or with a NUL byte
        found = False
    if not found:
        raise ValueError(f"{where}.task_file must be the path of a JSON task config, got {name!r}")
    values = read_json(name, what="not a JSON task config")
    if not isinstance(values, dict):
        raise ValueError(f"{where}.task_file {name}: expected a JSON object")
    return values


def _block_overrides(where: str, block: dict[str, Any], algo: str) -> dict[str, dict[str, Any]]:
    """A block's task, learner and parts overrides for ``algo``: its tuned settings, then its own (not both)."""
    own = {group: _table(f"{where}.{group}", block.get(group, {})) for group in GROUPS}
    if "tuned" not in block:
        return own
    tune_file = block["tuned"]
    if not isinstance(tune_file, str) or not tune_file:
        raise ValueError(f"{where}.tuned must be the path of a tune.json, got {tune_file!r}")
    try:
        tuned = tuned_overrides(tune_file, algo)
    except ValueError as err:
        raise ValueError(f"{where}.tuned ({algo}): {err}") from None
    for group in GROUPS:
        both = sorted(set(tuned[group]) & set(own[group]))
        if both:
            raise ValueError(f"{where}: {group}.{both[0]} is set by the block and by its tuning {tune_file} "
                             "(drop one)")
    return {group: {**tuned[group], **own[group]} for group in GROUPS}


def _plan(data: dict[str, Any], path: Path) -> SweepPlan:
    _unknown("sweep", data, _TOP_KEYS)
    name = plain_name("name", data.get("name", path.stem))  # the default folder runs/sweeps/NAME
    steps = _positive_int("steps", data.get("steps"))
    wall_time = data.get("wall_time")
    if wall_time is not None and (isinstance(wall_time, bool) or not isinstance(wall_time, (int, float))
                                  or not 0 < wall_time < float("inf")):
        raise ValueError(f"wall_time must be a number of seconds > 0, got {wall_time!r}")
    seeds = _seeds("seeds", data.get("seeds", [0]))
    cpus = _positive_int("cpus_per_trial", data.get("cpus_per_trial", 2))
    envs = _positive_int("envs", data.get("envs", TrainSettings().num_envs))
    evaluate = read_evaluation(data.get("evaluate", {}))
    grid = data.get("grid")
    if not isinstance(grid, list) or not grid:
        raise ValueError("grid must list at least one [[grid]] block")
    blocks = []
    for i, block in enumerate(grid):
        where = f"grid[{i}]"
        _unknown(where, _table(where, block), _GRID_KEYS)
        algos = block.get("algos")
        if not isinstance(algos, list) or not algos or not all(isinstance(a, str) for a in algos):
            raise ValueError(f"{where}.algos must be a non-empty list of algorithm names, got {algos!r}")
        ablations = _table(f"{where}.ablations", block.get("ablations", {}))
        _unknown(f"{where}.ablations", ablations, set(ABLATIONS))
        label = block.get("label", "")
        if label != "":  # it prefixes the trials' folder names: it must not leave the sweep's folder
            plain_name(f"{where}.label", label)
        block_seeds = _seeds(f"{where}.seeds", block["seeds"]) if "seeds" in block else seeds
        # its task_file read once, here: the base its own task table overrides key by key, for every trial
        block = {**block, "task": {**_task_file(where, block), **_table(f"{where}.task", block.get("task", {}))}}
        blocks.append((where, block, algos, ablations, label, block_seeds))
    trials: list[Trial] = []
    for seed in dict.fromkeys([*seeds, *(s for *_, block_seeds in blocks for s in block_seeds)]):
        for where, block, algos, ablations, label, block_seeds in blocks:
            if seed not in block_seeds:
                continue
            for algo in algos:
                spec, _ = ablate(get_algorithm(algo), ablations)
                method = f"{label}-{spec.name}" if label else spec.name
                given = _block_overrides(where, block, algo)
                task, learner = sized_to(cpus, algo, given["task"], given["learner"])
                try:
                    settings = default_train_settings(
                        algo=algo, total_samples=steps, seed=seed, task=task, learner=learner,
                        max_wall_time=None if wall_time is None else float(wall_time),
                        num_envs=_positive_int(f"{where}.envs", block.get("envs", envs)),
                        parts=given["parts"], ablations=dict(ablations))
                except (TypeError, ValueError) as err:
                    raise ValueError(f"{where} ({algo}): {err}") from None
                trials.append(Trial(f"{method}-s{seed}", method, settings))
    names = [t.name for t in trials]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise ValueError(f"two trials are named '{twice[0]}' (give the blocks different labels)")
    return SweepPlan(name, path, cpus, evaluate, tuple(trials))
