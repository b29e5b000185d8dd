"""Training curves of a run's ``metrics.csv``, time to walk, and several runs or analyses overlaid.

* ``training_samples.png`` / ``training_wall_time.png`` (Figs 5, 10): one run's curves;
* ``compare_training.png`` / ``compare_analysis.png``: several runs or analyze outputs overlaid.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from biped.viz.plots import REPORT_DPI, save_figure  # noqa: E402

#: Columns of a run's ``metrics.csv`` that comparisons report.
RUN_KEYS = ("samples", "wall_time", "episode/length", "episode/return", "episode/vx_abs_err",
             "episode/vy_abs_err", "episode/wz_abs_err")




def read_metrics_csv(path: str | Path) -> dict[str, np.ndarray]:
    """Columns of a runner's ``metrics.csv`` (a run folder or the file) as float arrays (blank → NaN).

    Raises:
        FileNotFoundError: No such file (one line).
        ValueError: No rows (one line).
    """
    p = Path(path)
    if p.is_dir():
        p = p / "metrics.csv"
    if not p.is_file():
        raise FileNotFoundError(f"{p}: no metrics.csv")
    with p.open(newline="") as fh:
        rows = list(csv.DictReader(fh))
    if not rows:
        raise ValueError(f"{p}: metrics.csv has no rows")

    def num(v: str | None) -> float:
        try:
            return float(v) if v not in (None, "") else math.nan
        except ValueError:
            return math.nan

    return {k: np.array([num(r.get(k)) for r in rows]) for k in rows[0]}


_TRAINING_PANELS = (
    ("episode length [steps]", ("episode/length",)),
    ("episode return", ("episode/return",)),
    ("reward terms (unscaled, per step)", None),
    ("tracking error", ("episode/vx_abs_err", "episode/vy_abs_err", "episode/wz_abs_err")),
)


def plot_training(columns: dict[str, np.ndarray], path: str | Path, x: str = "samples", title: str = "") -> Path:
    """Episode length, return, reward terms and tracking errors against ``x`` (``samples`` or ``wall_time``)."""
    xs = columns[x] / (1e6 if x == "samples" else 60.0)
    fig, axes = plt.subplots(2, 2, figsize=(11, 7), sharex=True)
    for ax, (label, keys) in zip(axes.ravel(), _TRAINING_PANELS, strict=True):
        names = keys if keys is not None else tuple(k for k in columns if k.startswith("reward/"))
        for k in names:
            if k in columns:
                ax.plot(xs, columns[k], lw=1.1, label=k.split("/")[-1])
        ax.set_title(label, fontsize=9)
        ax.grid(alpha=0.3)
        if len(names) > 1:
            ax.legend(fontsize=6, ncol=2)
    for ax in axes[-1]:
        ax.set_xlabel("samples [millions]" if x == "samples" else "wall time [min]")
    if title:
        fig.suptitle(title, fontsize=10)
    return save_figure(fig, path, dpi=REPORT_DPI)


def training_figures(run_dir: str | Path, out_dir: str | Path) -> list[Path]:
    """``training_samples.png`` and ``training_wall_time.png`` of a run folder's ``metrics.csv``."""
    cols = read_metrics_csv(run_dir)
    out = Path(out_dir)
    name = Path(run_dir).name
    return [plot_training(cols, out / "training_samples.png", "samples", f"training: {name}"),
            plot_training(cols, out / "training_wall_time.png", "wall_time", f"training: {name}")]


#: "Walking" in a training curve: a 5-row mean episode length of at least this many steps (of 600) ...
WALK_MIN_EPISODE_LENGTH = 400.0
#: ... while the stepping pattern follows the gait function (contact-phase reward, 1 = perfect), which rules out
#: the standing-still trap: a robot that stands lives as long but scores about 0.5 on this term.
WALK_MIN_CONTACT_PHASE = 0.8


def walk_row(cols: dict[str, np.ndarray], window: int = 5) -> int | None:
    r"""The first row where the ``window``-row means reach both walking thresholds; None if the run never walks.

    .. math:: \bar L_t = \tfrac1w \textstyle\sum_{i=t-w+1}^{t} L_i \ge 400, \quad
              \bar c_t = \tfrac1w \textstyle\sum_{i=t-w+1}^{t} c_i \ge 0.8

    with :math:`L` the mean episode length and :math:`c` the contact-phase reward (None also where the
    run lacks the columns or has fewer than ``window`` rows).
    """
    keys = ("episode/length", "reward/contact_phase", "samples", "wall_time")
    if any(k not in cols for k in keys) or len(cols["samples"]) < window:
        return None
    kernel = np.ones(window) / window
    length = np.convolve(np.nan_to_num(cols["episode/length"]), kernel, mode="valid")
    phase = np.convolve(np.nan_to_num(cols["reward/contact_phase"]), kernel, mode="valid")
    hits = np.flatnonzero((length >= WALK_MIN_EPISODE_LENGTH) & (phase >= WALK_MIN_CONTACT_PHASE))
    return int(hits[0]) + window - 1 if len(hits) else None


def time_to_walk(cols: dict[str, np.ndarray], window: int = 5) -> dict[str, float]:
    """The samples and wall time [s] at :func:`walk_row`; NaN where the run never walks (or lacks the columns)."""
    row = walk_row(cols, window)
    if row is None:
        return {"samples_to_walk": math.nan, "time_to_walk_s": math.nan}
    return {"samples_to_walk": float(cols["samples"][row]), "time_to_walk_s": float(cols["wall_time"][row])}


#: the policy's spread logged by every learner: its mean action σ and its entropy estimate [nats]
SPREAD_KEYS = ("policy/std", "policy/entropy")


def spread_at_walk(cols: dict[str, np.ndarray], window: int = 5) -> dict[str, float]:
    r"""The policy's :data:`SPREAD_KEYS` at :func:`walk_row`: how much it still explored when it first walked.

    NaN where the run never walks or did not log the key. What the numbers mean is the learner's: PPO's
    σ is its Gaussian's and its entropy the Gaussian's; the SAC-style learners' σ is the pre-tanh
    Gaussian's and their entropy :math:`-\log\pi(a\mid s)` of the squashed action, averaged over the batch.
    """
    row = walk_row(cols, window)
    return {f"{k}@walk": float(cols[k][row]) if row is not None and k in cols else math.nan for k in SPREAD_KEYS}


#: a run's end is the mean of its last FINAL_ROWS logged rows (one row per iteration)
FINAL_ROWS = 5
#: the logged linear-velocity tracking errors [m/s], summed wherever one |vx| + |vy| error is shown
LINEAR_ERROR_KEYS = ("episode/vx_abs_err", "episode/vy_abs_err")


def final_value(values: np.ndarray, last: int = FINAL_ROWS) -> float:
    """A logged quantity's value at the end of a run: the mean of its last ``last`` rows (NaN rows skipped).

    NaN where none of those rows has a value (a run too short to have finished an episode, say).
    """
    tail = np.asarray(values[-last:], dtype=float)
    tail = tail[~np.isnan(tail)]
    return float(tail.mean()) if len(tail) else math.nan


def run_summary(cols: dict[str, np.ndarray], last: int = FINAL_ROWS) -> dict[str, float]:
    """Final values of a run, with its samples/s and :func:`time_to_walk`.

    Samples and wall time are the last row's, the rest their :func:`final_value` over ``last`` rows.
    """
    out = {}
    for k in RUN_KEYS:
        if k in cols:
            v = cols[k]
            out[k] = float(v[-1]) if k in ("samples", "wall_time") else final_value(v, last)
    if "samples" in cols and "wall_time" in cols and cols["wall_time"][-1] > 0:
        out["samples_per_s"] = float(cols["samples"][-1] / cols["wall_time"][-1])
    return {**out, **time_to_walk(cols)}


def plot_compare_training(runs: dict[str, dict[str, np.ndarray]], path: str | Path, x: str = "samples") -> Path:
    """Overlaid training curves (episode length, return, velocity reward, tracking error).

    ``x`` is ``"samples"`` or ``"wall_time"``.
    """
    scale, xlabel = (1e6, "samples [millions]") if x == "samples" else (60.0, "wall time [min]")
    panels = (("episode/length", "episode length [steps]"), ("episode/return", "episode return"),
              ("reward/velocity_tracking", "velocity tracking reward"),
              (None, "tracking error vx+vy [m/s], ωz [rad/s]"))
    fig, axes = plt.subplots(2, 2, figsize=(11, 7), sharex=True)
    for name, cols in runs.items():
        xs = cols[x] / scale
        for ax, (key, _) in zip(axes.ravel(), panels, strict=True):
            if key is None:
                if "episode/vx_abs_err" in cols:
                    line = ax.plot(xs, sum(cols[k] for k in LINEAR_ERROR_KEYS), lw=1.1, label=name)
                    ax.plot(xs, cols["episode/wz_abs_err"], lw=0.8, ls="--", color=line[0].get_color())
            elif key in cols:
                ax.plot(xs, cols[key], lw=1.1, label=name)
    for ax, (_, label) in zip(axes.ravel(), panels, strict=True):
        ax.set_title(label, fontsize=9)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    for ax in axes[-1]:
        ax.set_xlabel(xlabel)
    return save_figure(fig, path, dpi=REPORT_DPI)


def plot_compare_analysis(curves: dict[str, dict[str, np.ndarray]], path: str | Path) -> Path:
    """Overlaid ZMP margin distributions (CDF) and tracking errors over time of analyze outputs."""
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.2))
    for name, c in curves.items():
        m = np.sort(c["margins"]) * 100.0
        if len(m):
            axes[0].plot(m, np.linspace(0, 1, len(m)), lw=1.2, label=name)
        err = c["tracking_err_mean"]
        if err.ndim == 2 and len(err):
            kernel = np.ones(25) / 25.0  # 0.5 s moving average: the per-step error jitters with the gait
            total = np.nan_to_num(err[:, 0] + err[:, 1])
            axes[1].plot(c["t"], np.convolve(total, kernel, mode="same"), lw=1.0, label=name)
    axes[0].axvline(0.0, color="0.3", lw=0.8)
    axes[0].set_xlabel("ZMP margin [cm] (> 0 inside)")
    axes[0].set_ylabel("share of samples")
    axes[1].set_xlabel("t [s]")
    axes[1].set_ylabel("|vx err| + |vy err| [m/s], 0.5 s mean")
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    return save_figure(fig, path, dpi=REPORT_DPI)
