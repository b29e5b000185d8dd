"""A sweep's methods compared across seeds: IQM tables with intervals, P(X > Y) matrices, curves with bands.

Reads a ``biped sweep`` folder (``sweep.json`` and one run folder per trial, each with ``metrics.csv``,
its evaluation's ``metrics.json`` and, when the sweep runs a stress test, that test's ``metrics.json``) and
writes ``compare.md``, ``compare.json`` and two figures, the training curves against samples and against
wall time. The statistics are :mod:`biped.eval.statistics`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np

from biped.core.io import read_json, save_json, write_atomic
from biped.eval.machine import machine_records
from biped.eval.statistics import curve_intervals, interval_estimates, probability_of_improvement
from biped.eval.stress import STRESS_FOLDER, read_stress
from biped.viz.plots import REPORT_DPI, save_figure
from biped.viz.training import (
    FINAL_ROWS,
    LINEAR_ERROR_KEYS,
    SPREAD_KEYS,
    final_value,
    read_metrics_csv,
    run_summary,
    spread_at_walk,
    time_to_walk,
)

#: final metrics: key → (label, higher is better, scale for the table); the evaluation's labels are
#: :func:`final_metrics`'s, which name its scenario and steps
FINAL_METRICS: dict[str, tuple[str, bool, float]] = {
    "falls_per_episode": ("falls per robot", False, 1.0),
    "vx_abs_err": ("\\|vx err\\| [m/s]", False, 1.0),
    "vy_abs_err": ("\\|vy err\\| [m/s]", False, 1.0),
    "wz_abs_err": ("\\|ωz err\\| [rad/s]", False, 1.0),
    "return": (f"training return (last {FINAL_ROWS} iterations)", True, 1.0),
    "samples_to_walk": ("samples to walk [M]", False, 1e-6),
    "time_to_walk_s": ("time to walk [min]", False, 1 / 60),
    "samples_per_s": ("samples/s", True, 1.0),
}
#: the initial-state agent's distribution at the end (last FINAL_ROWS iterations), reported where every run has one
START_METRICS: dict[str, tuple[str, bool, float]] = {
    "init_state/effective_candidates": ("start agent: effective starts, exp H(p)", True, 1.0),
    "init_state/max_prob": ("start agent: largest start probability", False, 1.0),
    "init_state/min_prob": ("start agent: smallest start probability", True, 1.0),
}
#: curve panels: label → columns summed
#: what the ``training`` scenario's table says of itself
TRAINING_NOTE = ("Each policy on its own protocol's training commands (`biped analyze --scenario training`): "
                 "uniform in its task's command box, switched as in its training; the stand as start.")
CURVES = (("episode return", ("episode/return",)), ("episode length [steps]", ("episode/length",)),
          ("training \\|vx\\| + \\|vy\\| error [m/s]", LINEAR_ERROR_KEYS))


#: the evaluation's own metrics among :data:`FINAL_METRICS` (the rest are read from the training)
EVALUATION_KEYS = ("falls_per_episode", "vx_abs_err", "vy_abs_err", "wz_abs_err")


def final_metrics(scenario: str, steps: int) -> dict[str, tuple[str, bool, float]]:
    """:data:`FINAL_METRICS` with the evaluation's labels: its scenario, and its steps on the falls."""
    labels = {"falls_per_episode": f"{scenario} falls per robot ({steps:,} steps)"}
    return {k: (labels.get(k, f"{scenario} {label}" if k in EVALUATION_KEYS else label), better, scale)
            for k, (label, better, scale) in FINAL_METRICS.items()}


def also_metrics(scenarios: Sequence[str], steps: int) -> dict[str, tuple[str, bool, float]]:
    """The evaluation's metrics on each extra scenario (``evaluate.also``): key ``also/SCENARIO/KEY``."""
    return {f"also/{a}/{k}": v for a in scenarios for k, v in final_metrics(a, steps).items() if k in EVALUATION_KEYS}


def evaluation_scores(metrics: dict[str, Any]) -> dict[str, float]:
    """The :data:`EVALUATION_KEYS` of one evaluation's ``metrics.json``: falls per robot, mean tracking errors."""
    return {"falls_per_episode": metrics["falls"] / metrics["episodes"],
            **{k: float(metrics[k]) for k in EVALUATION_KEYS[1:]}}


def also_scores(metrics: dict[str, Any], scenario: str) -> dict[str, float]:
    """One trial's :func:`also_metrics` on ``scenario`` from that evaluation's ``metrics.json``."""
    return {f"also/{scenario}/{k}": v for k, v in evaluation_scores(metrics).items()}


def trial_scores(cols: dict[str, np.ndarray], metrics: dict[str, Any]) -> dict[str, float]:
    """The final metrics of one finished trial: its ``metrics.csv`` columns and its evaluation's metrics.

    A run that never walked is censored at its budget (its samples and wall time), and says so.
    """
    summary = run_summary(cols)
    walked = math.isfinite(summary.get("samples_to_walk", math.nan))
    return {
        **evaluation_scores(metrics), "return": summary["episode/return"],
        "samples_to_walk": summary["samples_to_walk"] if walked else summary["samples"],
        "time_to_walk_s": summary["time_to_walk_s"] if walked else summary["wall_time"],
        "samples_per_s": summary["samples_per_s"], "walked": float(walked),
    }


def start_scores(cols: dict[str, np.ndarray]) -> dict[str, float]:
    """The initial-state agent's :data:`START_METRICS` at the end of a run; {} for a run without the agent."""
    return {k: final_value(cols[k]) for k in START_METRICS if k in cols and np.isfinite(cols[k]).any()}


def stress_metrics(conditions: Sequence[str]) -> dict[str, tuple[str, bool, float]]:
    """The final metrics of a stress test under ``conditions``: falls per robot in each (key → label, …)."""
    return {f"stress/{c}": (f"{c}: falls per robot", False, 1.0) for c in conditions}


def stress_scores(stress: dict[str, Any], conditions: Sequence[str], where: Path) -> dict[str, float]:
    """Falls per robot of one trial's stress test (``biped stress``'s ``metrics.json``) under ``conditions``.

    Raises:
        ValueError: A condition the stress test did not run, or no falls or episodes (one line, naming the file).
    """
    rows = {row.get("name"): row for row in stress["conditions"]}
    missing = [c for c in conditions if c not in rows]
    if missing:
        raise ValueError(f"{where}: the stress test has no condition {missing[0]!r}")
    try:
        return {f"stress/{c}": float(rows[c]["falls"]) / float(stress["episodes"]) for c in conditions}
    except (KeyError, TypeError, ValueError, ZeroDivisionError):
        raise ValueError(f"{where}: a condition without a number of falls, or no episode count") from None


def equal_time_metrics(t: float) -> dict[str, tuple[str, bool, float]]:
    """The per-second view's metrics: a run's training at wall time ``t`` [s] (key → label, …)."""
    at = f"at {t / 60:.1f} min"
    return {"samples_at_time": (f"samples {at} [M]", True, 1e-6),
            "return_at_time": (f"training return {at}", True, 1.0),
            "train_v_err_at_time": (f"training \\|vx\\| + \\|vy\\| error {at} [m/s]", False, 1.0),
            "train_wz_err_at_time": (f"training \\|ωz\\| error {at} [rad/s]", False, 1.0)}


def equal_time_scores(cols: dict[str, np.ndarray], t: float, last: int = FINAL_ROWS) -> dict[str, float]:
    r"""A run's samples at wall time ``t`` [s], and its return and tracking errors over the ``last`` iterations to it.

    .. math::

        \bar x(t) = \frac{1}{k} \sum_{i \in I_k(t)} x_i, \qquad I_k(t) = \text{the last } k \text{ rows with }
        \text{wall time} \le t,

    the per-second counterpart of the final metrics (a run with no row by ``t`` is read at its first row). The
    tracking error is two numbers, as in the curves: \|vx\| + \|vy\| [m/s] and \|ωz\| [rad/s].
    """
    rows = max(1, int(np.sum(cols["wall_time"] <= t)))

    def mean(key: str) -> float:
        return final_value(cols[key][:rows], last)

    return {"samples_at_time": float(cols["samples"][rows - 1]), "return_at_time": mean("episode/return"),
            "train_v_err_at_time": sum(mean(k) for k in LINEAR_ERROR_KEYS),
            "train_wz_err_at_time": mean("episode/wz_abs_err")}


def _curve(cols: dict[str, np.ndarray], keys: tuple[str, ...], x: str) -> tuple[np.ndarray, np.ndarray]:
    y = sum(cols[k] for k in keys)
    ok = np.isfinite(y)
    return cols[x][ok], y[ok]


def plot_curve_bands(runs: dict[str, list[dict[str, np.ndarray]]], path: Path, x: str, reps: int) -> Path:
    """Training curves per method: the IQM across its seeds and the 95 % band, against ``x``."""
    scale, xlabel = (1e6, "samples [millions]") if x == "samples" else (60.0, "wall time [min]")
    end = max(max(c[x][-1] for c in cols) for cols in runs.values())
    grid = np.linspace(0.0, end, 60)
    fig, axes = plt.subplots(1, len(CURVES), figsize=(4.2 * len(CURVES), 3.6))
    for ax, (label, keys) in zip(axes, CURVES, strict=True):
        bands = curve_intervals({m: [_curve(c, keys, x) for c in cols] for m, cols in runs.items()}, grid, reps=reps)
        for method, band in bands.items():
            line = ax.plot(grid / scale, band[0], lw=1.3, label=f"{method} (n={len(runs[method])})")
            ax.fill_between(grid / scale, band[1], band[2], color=line[0].get_color(), alpha=0.2, lw=0)
        ax.set_title(label.replace("\\", ""), fontsize=9)
        ax.set_xlabel(xlabel)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    return save_figure(fig, path, dpi=REPORT_DPI)


def machine_line(machines: dict[str, list[list[dict[str, Any]]]]) -> str:
    """What the trials' ``machine.json`` say of the per-second view: the machines' physics and matrix speeds.

    ``machines`` holds, per method and trial, the records of :func:`biped.eval.machine.machine_records`.
    Physics speeds are compared between starts of the same env count and threads only (more envs step
    faster), matrix speeds between starts of the same threads; either spread past 1.5× is called out.
    """
    every = [r for trials in machines.values() for starts in trials for r in starts]
    recorded = sum(bool(starts) for trials in machines.values() for starts in trials)
    total = sum(len(trials) for trials in machines.values())
    if not every:
        return ("No trial recorded its machine (`machine.json`): the per-second view cannot tell whether its "
                "trials ran on machines of the same speed.")
    spans = "; ".join(f"{m} {min(v) / 1000:.1f}k–{max(v) / 1000:.1f}k" for m, trials in machines.items()
                      if (v := [r["raw_samples_per_s"] for starts in trials for r in starts]))
    head = (f"Machine speed at each start of training, bare `mujoco.rollout` samples/s (`machine.json`, {recorded} "
            f"of {total} trials): {spans}.")
    timed = [r for r in every if "matmul_gflops" in r]
    if timed:
        low, high = min(r["matmul_gflops"] for r in timed), max(r["matmul_gflops"] for r in timed)
        head += f" Float32 matrix products ({len(timed)} of {len(every)} starts): {low:.0f}–{high:.0f} GFLOP/s."
    missing = total - recorded
    unknown = (f" {missing} trial{'s' * (missing != 1)} recorded no machine, and may have run on another one."
               if missing else "")
    ratios = {"physics": _spread(every, "raw_samples_per_s", ("num_envs", "threads")),
              "matrices": _spread(timed, "matmul_gflops", ("threads",))}
    known = {what: ratio for what, ratio in ratios.items() if ratio is not None}
    if not known:
        return f"{head} No two starts alike in envs and threads to compare.{unknown}"
    said = ", ".join(f"{what} {ratio:.1f}×" for what, ratio in known.items())
    verdict = ("the per-second view compares machines as well as methods" if max(known.values()) > 1.5
               else "the recorded machines were alike, within 1.5×")
    return f"{head} Of starts alike in envs and threads, the fastest over the slowest: {said}: {verdict}.{unknown}"


def _spread(records: list[dict[str, Any]], key: str, alike: tuple[str, ...]) -> float | None:
    """The largest fastest-over-slowest ratio of ``key`` among records equal in ``alike`` (None: no pair)."""
    groups: dict[tuple[Any, ...], list[float]] = {}
    for r in records:
        groups.setdefault(tuple(r.get(k) for k in alike), []).append(r[key])
    pairs = [max(v) / min(v) for v in groups.values() if len(v) > 1]
    return max(pairs) if pairs else None


#: fewer runs per method than this, and the report warns that its intervals and P(X > Y) say little
MIN_SEEDS = 3


def few_seeds_caveat(runs: dict[str, int]) -> list[str]:
    """The lines warning a reader of a comparison with fewer than :data:`MIN_SEEDS` runs of some method ([] if none)."""
    few = {m: n for m, n in runs.items() if n < MIN_SEEDS}
    if not few:
        return []
    which = ", ".join(f"{m} (n = {n})" for m, n in few.items())
    return [f"**Few seeds**: {which}. With fewer than {MIN_SEEDS} runs a method's interval is its run's value "
            "and P(X > Y) is 0, 0.5 or 1 with an interval of no width: they describe these runs, not the method. "
            "Run more seeds before reading a ranking from them.", ""]


def walk_table(walks: dict[str, dict[str, dict[str, float]]]) -> list[str]:
    """Each trial's samples and time to walk and the policy's :data:`SPREAD_KEYS` then (``–``: never walked)."""
    lines = ["## When each run first walked", "",
             "The policy's spread at that row of its training log, as each learner logs it "
             "(PPO: its Gaussian; the SAC-style learners: the pre-tanh σ, −log π of the squashed action).", "",
             "| method | trial | samples [M] | time [min] | mean action σ | entropy [nats] |",
             "|---|---|---|---|---|---|"]
    for method, trials in walks.items():
        for name, w in trials.items():
            cells = [w["samples_to_walk"] * 1e-6, w["time_to_walk_s"] / 60, *(w[f"{k}@walk"] for k in SPREAD_KEYS)]
            lines.append(f"| {method} | {name} | " + " | ".join("–" if not math.isfinite(c) else f"{c:.3g}"
                                                                 for c in cells) + " |")
    return [*lines, ""]


def _cell(estimate: tuple[float, float, float], scale: float) -> str:
    point, low, high = (v * scale for v in estimate)
    digits = 0 if abs(point) >= 100 else 3
    return f"{point:.{digits}f} [{low:.{digits}f}, {high:.{digits}f}]"


def _sweep_status(sweep_dir: Path) -> dict[str, Any]:
    if not (sweep_dir / "sweep.json").is_file():
        raise FileNotFoundError(f"{sweep_dir}: not a sweep folder (no sweep.json)")
    status = read_json(sweep_dir / "sweep.json")
    e = status.get("evaluate") if isinstance(status, dict) else None
    if (not isinstance(e, dict) or not isinstance(e.get("scenario"), str) or isinstance(e.get("steps"), bool)
            or not isinstance(e.get("steps"), int) or not isinstance(e.get("also", []), list)
            or not all(isinstance(a, str) and "/" not in a for a in e.get("also", []))):
        raise ValueError(f"{sweep_dir / 'sweep.json'}: 'evaluate' must hold a scenario, its steps and (optional) a "
                         f"list of more scenarios, got {e!r}")
    return status


@dataclass
class SweepTrials:
    """The finished trials of one or more sweeps, per method in the order met: what :func:`compare_sweep` reads."""

    scores: dict[str, list[dict[str, float]]] = field(default_factory=dict)  # per trial: its final metrics
    runs: dict[str, list[dict[str, np.ndarray]]] = field(default_factory=dict)  # per trial: its metrics.csv
    machines: dict[str, list[list[dict[str, Any]]]] = field(default_factory=dict)  # per trial: machine.json
    walks: dict[str, dict[str, dict[str, float]]] = field(default_factory=dict)  # trial → when it walked, spread

    def only(self, methods: Sequence[str], where: str) -> SweepTrials:
        """These methods only, in this order; ``where`` names the sweeps in the one-line error.

        Raises:
            ValueError: A method named twice or without a finished trial, or none named.
        """
        missing = [m for m in methods if m not in self.scores]
        if missing or len(set(methods)) != len(methods) or not methods:
            raise ValueError(f"methods {list(methods)}: each must be named once and have a finished trial; "
                             f"{where} have {', '.join(self.scores)}")
        return SweepTrials(*({m: part[m] for m in methods}
                             for part in (self.scores, self.runs, self.machines, self.walks)))


def gather_trials(dirs: Sequence[Path], statuses: Sequence[dict[str, Any]]) -> SweepTrials:
    """Every trial of these sweeps that finished its training and its evaluations, scored.

    Raises:
        FileNotFoundError: No trial finished (one line).
        ValueError: One trial in two sweeps (one line).
    """
    e = statuses[0]["evaluate"]
    evaluation, stress, also = f"eval-{e['scenario']}", list(e.get("stress", [])), list(e.get("also", []))
    found = SweepTrials()
    source: dict[str, Path] = {}
    for sweep_dir, sweep in zip(dirs, statuses, strict=True):
        for name, trial in sweep["trials"].items():
            run_dir = sweep_dir / name
            eval_path = run_dir / evaluation / "metrics.json"
            evaluated = eval_path.is_file() and all((run_dir / f"eval-{a}" / "metrics.json").is_file() for a in also)
            if trial.get("state") != "done" or not (run_dir / "metrics.csv").is_file() or not evaluated:
                continue
            if name in source:
                raise ValueError(f"trial {name} is in {source[name]} and in {sweep_dir}: give each seed once")
            source[name] = sweep_dir
            cols = read_metrics_csv(run_dir)
            row = trial_scores(cols, read_json(eval_path))
            if stress:
                stress_dir = run_dir / evaluation / STRESS_FOLDER
                row |= stress_scores(read_stress(stress_dir), stress, stress_dir / "metrics.json")
            for scenario in also:
                row |= also_scores(read_json(run_dir / f"eval-{scenario}" / "metrics.json"), scenario)
            method = trial["method"]
            found.scores.setdefault(method, []).append(row | start_scores(cols))
            found.runs.setdefault(method, []).append(cols)
            found.machines.setdefault(method, []).append(machine_records(run_dir))
            found.walks.setdefault(method, {})[name] = {**time_to_walk(cols), **spread_at_walk(cols)}
    if not found.scores:
        raise FileNotFoundError(f"{', '.join(map(str, dirs))}: no trial has finished its training and evaluation yet")
    return found


def _statistics(trials: SweepTrials, metrics: dict[str, tuple[str, bool, float]], reps: int) -> dict[str, Any]:
    """Per metric defined for every run: the IQM intervals and P(X > Y); which metrics are undefined."""
    by_metric = {k: {m: np.array([s[k] for s in rows]) for m, rows in trials.scores.items()} for k in metrics}
    # a training value a run had not logged by the time it is read at (no episode ended yet): no statistic
    undefined = [k for k, v in by_metric.items() if not all(np.isfinite(a).all() for a in v.values())]
    by_metric = {k: v for k, v in by_metric.items() if k not in undefined}
    return {"undefined": undefined,
            "estimates": {k: interval_estimates(v, reps=reps) for k, v in by_metric.items()},
            "improvement": {k: probability_of_improvement(v, metrics[k][1], reps=reps) for k, v in by_metric.items()
                            if len(v) > 1}}


def _markdown(name: str, e: dict[str, Any], trials: SweepTrials, metrics: dict[str, tuple[str, bool, float]],
              stats: dict[str, Any], equal_time: float, starts: list[str]) -> list[str]:
    """``compare.md``'s lines but its figures: each table, the machines, the walks, the P(X > Y) matrices."""
    methods, scores, estimates, undefined = list(trials.scores), trials.scores, stats["estimates"], stats["undefined"]
    stress, also, steps = list(e.get("stress", [])), list(e.get("also", [])), int(e["steps"])

    def table(keys: Sequence[str], walked: bool = False) -> list[str]:
        keys = [k for k in keys if k not in undefined]
        head = "| method | n | " + ("walked | " if walked else "") + " | ".join(metrics[k][0] for k in keys) + " |"
        out = [head, "|---|---|" + ("---|" if walked else "") + "---|" * len(keys)]
        for m in methods:
            count = f"{int(sum(s['walked'] for s in scores[m]))} | " if walked else ""
            out.append(f"| {m} | {len(scores[m])} | {count}"
                       + " | ".join(_cell(estimates[k][m], metrics[k][2]) for k in keys) + " |")
        return [*out, ""]

    lines = [f"# Sweep `{name}`: {len(methods)} method{'s' if len(methods) != 1 else ''}, evaluated on "
             f"`{e['scenario']}`", "", "IQM across seeds [95 % stratified-bootstrap interval], rliable; n = finished "
             "trials.", "", *few_seeds_caveat({m: len(rows) for m, rows in scores.items()}),
             "## At the end of each run (the per-sample view)", "",
             *table(list(final_metrics(e["scenario"], steps)), walked=True),
             "A run that never walked counts at its budget in the time and samples to walk.", "",
             f"## At equal training time, {equal_time / 60:.1f} min (the per-second view)", "",
             "Every run read at the wall time of the shortest one: its samples by then, and its training over the "
             f"{FINAL_ROWS} iterations up to it.", "", *table(list(equal_time_metrics(equal_time))),
             machine_line(trials.machines), ""]
    if undefined:
        lines += [f"Not defined for every run, so left out: {', '.join(metrics[k][0] for k in undefined)}.", ""]
    if stress:
        lines += [f"## Under perturbation: `biped stress`, {e.get('episodes')} robots × {steps} steps", "",
                  *table(list(stress_metrics(stress)))]
    for scenario in also:
        lines += [f"## On `{scenario}`, {e.get('episodes')} robots × {steps} steps", "",
                  *([TRAINING_NOTE, ""] if scenario == "training" else []),
                  *table([k for k in also_metrics([scenario], steps)])]
    if starts:
        lines += ["## The initial-state agent at the end of training", "",
                  f"Its distribution over the start cells, over the last {FINAL_ROWS} iterations: exp H(p) is K for a "
                  "uniform distribution over K cells, 1 for a single cell.", "", *table(starts)]
    lines += walk_table(trials.walks)
    for key, pairs in stats["improvement"].items():
        lines += [f"## P(row better than column): {metrics[key][0]}", "",
                  "| | " + " | ".join(methods) + " |", "|---|" + "---|" * len(methods)]
        for x in methods:
            lines.append(f"| {x} | " + " | ".join(
                "–" if x == y else f"{pairs[(x, y)][0]:.2f} [{pairs[(x, y)][1]:.2f}, {pairs[(x, y)][2]:.2f}]"
                for y in methods) + " |")
        lines.append("")
    return lines


def compare_sweep(sweep_dirs: str | Path | Sequence[str | Path], out_dir: str | Path, reps: int = 2000,
                  methods: Sequence[str] | None = None) -> dict[str, Any]:
    """Write the comparison of the methods of one or more sweeps into ``out_dir``; returns ``compare.json``'s content.

    Several sweeps pool their finished trials by method, so an ablation sweep can be read against the
    comparison's full method, or a measured setting against the default that another sweep ran. They must
    evaluate alike (scenario, episodes, steps, seed), and one method's seed may come from one sweep only.
    ``methods`` keeps only these, in this order (an ablation against the full method, without the rest of
    the comparison); None keeps every method.

    Raises:
        FileNotFoundError: Not a sweep folder (no ``sweep.json``), or no trial finished (one line).
        ValueError: Sweeps evaluated differently, one trial of a method in two sweeps, or a method in
            ``methods`` without a finished trial (one line).
    """
    dirs = [Path(sweep_dirs)] if isinstance(sweep_dirs, (str, Path)) else [Path(d) for d in sweep_dirs]
    out_dir = Path(out_dir)
    statuses = [_sweep_status(d) for d in dirs]
    for d, s in zip(dirs[1:], statuses[1:], strict=True):
        if s["evaluate"] != statuses[0]["evaluate"]:
            raise ValueError(f"{d}: evaluated with {s['evaluate']}, {dirs[0]} with {statuses[0]['evaluate']}; "
                             "compare sweeps evaluated alike")
    name, e = " + ".join(s["name"] for s in statuses), statuses[0]["evaluate"]
    trials = gather_trials(dirs, statuses)
    if methods is not None:
        trials = trials.only(methods, ", ".join(map(str, dirs)))
    equal_time = min(float(c["wall_time"][-1]) for cols in trials.runs.values() for c in cols)
    for rows, runs in zip(trials.scores.values(), trials.runs.values(), strict=True):
        for row, cols in zip(rows, runs, strict=True):
            row |= equal_time_scores(cols, equal_time)
    starts = [k for k in START_METRICS if all(k in row for rows in trials.scores.values() for row in rows)]
    metrics = {**final_metrics(e["scenario"], int(e["steps"])), **stress_metrics(list(e.get("stress", []))),
               **also_metrics(list(e.get("also", [])), int(e["steps"])), **equal_time_metrics(equal_time),
               **{k: START_METRICS[k] for k in starts}}
    stats = _statistics(trials, metrics, reps)
    out_dir.mkdir(parents=True, exist_ok=True)
    figures = [plot_curve_bands(trials.runs, out_dir / "sweep_curves_samples.png", "samples", reps // 4),
               plot_curve_bands(trials.runs, out_dir / "sweep_curves_wall_time.png", "wall_time", reps // 4)]
    lines = [*_markdown(name, e, trials, metrics, stats, equal_time, starts),
             *(f"![{p.stem}]({p.name})" for p in figures)]
    write_atomic(out_dir / "compare.md", "\n".join(lines).rstrip() + "\n")
    result = {"sweep": name, "methods": {m: len(rows) for m, rows in trials.scores.items()},
              "equal_time_s": equal_time, "undefined": stats["undefined"], "machines": trials.machines,
              "scores": trials.scores, "walks": trials.walks,
              "iqm": {k: {m: list(v) for m, v in est.items()} for k, est in stats["estimates"].items()},
              "probability_of_improvement": {k: {f"{x} > {y}": list(v) for (x, y), v in pairs.items()}
                                             for k, pairs in stats["improvement"].items()},
              "figures": [str(p) for p in figures]}
    save_json(out_dir / "compare.json", result)
    return result
