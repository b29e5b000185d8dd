"""Figures (matplotlib, Agg) and Markdown reports of ``biped analyze`` and ``biped demo``.

Figures in the style of the paper's (§5):

* ``zmp_top_view.png`` (Figs 6, 12, 15b): the ZMP against the left/right footholds, top view, one round;
* ``zmp_time.png``: the ZMP's x and y against time beside the sole centres of the feet in contact;
* ``com.png`` (Figs 7, 13): COM x, y, z over the whole rollout (3 × 600 steps);
* ``foot_heights.png`` (Figs 8, 9, 14): sole heights against the periodic gait function;
* ``zmp_margins.png``: the distribution of the ZMP's distance to the support polygon's edge;
* ``tracking.png``: commanded and measured vx, vy, ωz;
* ``sway.png`` (Figs 15, 16; scenarios with switches): pelvis roll/pitch with the ±1 s switch windows;
* ``training_samples.png`` / ``training_wall_time.png`` (Figs 5, 10): a run's ``metrics.csv``;
* ``compare_training.png`` / ``compare_analysis.png``: several runs or analyses overlaid.
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Polygon  # noqa: E402

from biped.plots import draw_grid, save_figure, sole_outline, square_top_view  # noqa: E402
from biped.robot import default_spec  # noqa: E402

if TYPE_CHECKING:
    from biped.analysis import TraceAnalysis

__all__ = [
    "analysis_figures",
    "plot_com",
    "plot_compare_analysis",
    "plot_compare_training",
    "plot_foot_heights_trace",
    "plot_margins",
    "plot_sway",
    "plot_tracking",
    "plot_training",
    "plot_zmp_time",
    "plot_zmp_top_view",
    "read_metrics_csv",
    "training_figures",
    "write_compare",
    "write_report",
]

_SIDE_COLOURS = ("tab:blue", "tab:red")  # left, right
_ZMP_STYLE = {
    "contact": {"color": "tab:orange", "lw": 1.2, "label": "ZMP, contact forces (CoP)"},
    "centroidal": {"color": "tab:purple", "lw": 0.9, "label": "ZMP, centroidal dynamics"},
    "planned": {"color": "black", "lw": 1.2, "label": "ZMP, placo plan (LIPM)"},
}


def _save(fig: plt.Figure, path: Path) -> Path:
    return save_figure(fig, path, dpi=110)


def _first_round(a: TraceAnalysis) -> slice:
    seg = a.trace.segment
    stop = int(np.argmax(seg != seg[0])) if np.any(seg != seg[0]) else len(seg)
    return slice(0, stop)


def _zmps(a: TraceAnalysis) -> dict[str, np.ndarray]:
    out = {}
    if a.trace.p_world_cop is not None:
        out["contact"] = a.trace.p_world_cop
    out["centroidal"] = a.zmp_centroidal
    if a.trace.zmp_planned is not None:
        out["planned"] = a.trace.zmp_planned
    return out


def plot_zmp_top_view(a: TraceAnalysis, path: str | Path, grid: object = None, title: str | None = None) -> Path:
    """Top view of one round: landed soles (at each touch-down), planned footsteps, ZMPs and the COM path.

    Args:
        a: The analysis (its first round is drawn).
        path: Output PNG.
        grid: Optional ``GridMap`` whose occupied cells are drawn in grey.
        title: Figure title.
    """
    size = default_spec().sole_size
    sel = _first_round(a)
    fig, ax = plt.subplots(figsize=(7, 6.5))
    if grid is not None:
        draw_grid(ax, grid)
    tr = a.trace
    if tr.footsteps is not None and tr.footstep_sides is not None:
        for (x, y, th), s in zip(tr.footsteps, tr.footstep_sides, strict=True):
            ax.add_patch(Polygon(sole_outline(x, y, th, size), closed=True, fill=False, ls="--", lw=0.8,
                                 edgecolor=_SIDE_COLOURS[int(s)], alpha=0.7, zorder=1))
        ax.plot([], [], color="0.3", ls="--", lw=0.8, label="planned footsteps")
    in_round = (a.td_index >= sel.start) & (a.td_index < sel.stop)
    for k, s in zip(a.td_index[in_round], a.td_side[in_round], strict=True):
        T = a.T_feet[k, s]
        yaw = math.atan2(T[1, 0], T[0, 0])
        ax.add_patch(Polygon(sole_outline(T[0, 3], T[1, 3], yaw, size), closed=True, facecolor=_SIDE_COLOURS[s],
                             alpha=0.2, edgecolor=_SIDE_COLOURS[s], zorder=1))
    # the feet at the start of the round (they stand there before the first touch-down)
    for s in range(2):
        T = a.T_feet[sel.start, s]
        ax.add_patch(Polygon(sole_outline(T[0, 3], T[1, 3], math.atan2(T[1, 0], T[0, 0]), size), closed=True,
                             facecolor="none", edgecolor=_SIDE_COLOURS[s], lw=1.2, zorder=1))
    pts = [a.com[sel, :2], a.p_world_feet[sel, :, :2].reshape(-1, 2)]
    for name, z in _zmps(a).items():
        style = _ZMP_STYLE[name]
        ax.plot(z[sel, 0], z[sel, 1], zorder=3, **style)
        if name != "centroidal":
            pts.append(z[sel][np.all(np.isfinite(z[sel]), axis=1)])
    ax.plot(a.com[sel, 0], a.com[sel, 1], color="tab:green", lw=1.5, label="COM", zorder=3)
    ax.plot([], [], color=_SIDE_COLOURS[0], lw=6, alpha=0.3, label="left sole at touch-down")
    ax.plot([], [], color=_SIDE_COLOURS[1], lw=6, alpha=0.3, label="right sole at touch-down")
    allp = np.concatenate([p for p in pts if len(p)])
    square_top_view(ax, allp, pad=0.2)
    ax.legend(loc="best", fontsize=7)
    ax.set_title(title or f"ZMP and footholds: {tr.name}, first round ({(sel.stop - sel.start) * tr.dt:.1f} s)",
                 fontsize=10)
    return _save(fig, Path(path))


def plot_zmp_time(a: TraceAnalysis, path: str | Path, seconds: float = 6.0) -> Path:
    """ZMP x and y against time beside the sole centres of the feet in contact (first ``seconds`` of round 1)."""
    sel = _first_round(a)
    n = min(sel.stop, int(round(seconds / a.trace.dt)) + 1)
    t = a.t[:n]
    fig, axes = plt.subplots(2, 1, figsize=(10, 5.5), sharex=True)
    for i, (ax, label) in enumerate(zip(axes, ("x [m]", "y [m]"), strict=True)):
        for s in range(2):
            pos = np.where(a.trace.contact[:n, s], a.p_world_feet[:n, s, i], np.nan)
            ax.plot(t, pos, color=_SIDE_COLOURS[s], lw=5, alpha=0.25,
                    label=f"{('left', 'right')[s]} sole in contact")
        bounds = [a.p_world_feet[:n, :, i].ravel()]
        for name, z in _zmps(a).items():
            ax.plot(t, z[:n, i], **_ZMP_STYLE[name])
            if name != "centroidal":  # finite differences spike at impacts: keep the axes on the feet
                bounds.append(z[:n, i][np.isfinite(z[:n, i])])
        b = np.concatenate(bounds)
        ax.set_ylim(b.min() - 0.1, b.max() + 0.1)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0].legend(loc="best", fontsize=7, ncol=2)
    axes[-1].set_xlabel("t [s]")
    axes[0].set_title(f"ZMP against the feet: {a.trace.name}", fontsize=10)
    return _save(fig, Path(path))


def plot_com(analyses: Sequence[TraceAnalysis], path: str | Path) -> Path:
    """COM x, y, z against time for every trace (the first one bold); resets show as jumps."""
    fig, axes = plt.subplots(3, 1, figsize=(10, 7), sharex=True)
    for j, a in enumerate(analyses):
        for i, ax in enumerate(axes):
            ax.plot(a.t, a.com[:, i], lw=1.4 if j == 0 else 0.6, alpha=1.0 if j == 0 else 0.5,
                    label=a.trace.name if i == 0 else None)
    for ax, name in zip(axes, ("x", "y", "z"), strict=True):
        ax.set_ylabel(f"COM {name} [m]")
        ax.grid(alpha=0.3)
    axes[0].legend(loc="best", fontsize=7)
    axes[-1].set_xlabel("t [s]")
    axes[0].set_title("COM position", fontsize=10)
    return _save(fig, Path(path))


def plot_foot_heights_trace(a: TraceAnalysis, path: str | Path, seconds: float = 4.0) -> Path:
    """Sole heights against the gait function's targets, ``seconds`` from the first steady sample."""
    start = int(np.argmax(a.steady)) if a.steady.any() else 0
    n = int(round(seconds / a.trace.dt))
    sel = slice(start, min(len(a.t), start + n))
    t = a.t[sel]
    h_max = max(float(np.nanmax(a.foot_height_target)), float(np.nanmax(a.foot_height[sel]))) * 1.15
    fig, axes = plt.subplots(2, 1, figsize=(10, 5), sharex=True)
    for s, (ax, name) in enumerate(zip(axes, ("left", "right"), strict=True)):
        ax.fill_between(t, 0, h_max, where=a.trace.contact[sel, s], color="0.9", step="mid", label="in contact")
        ax.plot(t, a.foot_height[sel, s], color=_SIDE_COLOURS[s], lw=1.5, label=f"{name} sole")
        ax.plot(t, a.foot_height_target[sel, s], color="black", lw=1.0, ls="--", label="gait function target")
        ax.set_ylabel("height [m]")
        ax.set_ylim(-0.01, h_max)
        ax.legend(loc="upper right", fontsize=7)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("t [s]")
    axes[0].set_title(f"Foot heights: {a.trace.name}", fontsize=10)
    return _save(fig, Path(path))


def plot_margins(analyses: Sequence[TraceAnalysis], path: str | Path) -> Path:
    """Histogram of the signed ZMP-to-polygon-edge distances (> 0 inside) with p5 and median marked."""
    fig, ax = plt.subplots(figsize=(7, 4))
    sources = {"contact": [a.margin_contact for a in analyses if a.margin_contact is not None],
               "centroidal": [a.margin_centroidal for a in analyses],
               "planned": [a.margin_planned for a in analyses if a.margin_planned is not None]}
    for name, parts in sources.items():
        if not parts:
            continue
        m = np.concatenate([p[a.valid] for p, a in zip(parts, analyses, strict=False)])
        m = m[np.isfinite(m)] * 100.0
        if not len(m):
            continue
        style = _ZMP_STYLE[name]
        ax.hist(m, bins=60, histtype="step", color=style["color"], label=style["label"])
        for q, ls in ((5, ":"), (50, "--")):
            ax.axvline(np.percentile(m, q), color=style["color"], ls=ls, lw=1.0)
    ax.axvline(0.0, color="0.3", lw=1.0)
    ax.set_yscale("log")
    ax.set_xlabel("ZMP margin to the support polygon edge [cm] (> 0 inside; dotted p5, dashed median)")
    ax.set_ylabel("samples")
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    return _save(fig, Path(path))


def plot_tracking(a: TraceAnalysis, path: str | Path) -> Path:
    """Commanded and measured vx, vy [m/s] (heading frame) and ωz [rad/s] against time."""
    from biped.analysis import heading_velocity

    actual = heading_velocity(a.trace.qpos, a.trace.qvel)
    fig, axes = plt.subplots(3, 1, figsize=(10, 6.5), sharex=True)
    for i, (ax, name) in enumerate(zip(axes, ("vx [m/s]", "vy [m/s]", "ωz [rad/s]"), strict=True)):
        ax.plot(a.t, np.where(a.valid, actual[:, i], np.nan), lw=0.8, color="tab:blue", label="measured")
        ax.plot(a.t, a.trace.command[:, i], lw=1.2, color="black", ls="--", label="command")
        ax.set_ylabel(name)
        ax.grid(alpha=0.3)
    axes[0].legend(loc="best", fontsize=7)
    axes[-1].set_xlabel("t [s]")
    axes[0].set_title(f"Velocity tracking: {a.trace.name}", fontsize=10)
    return _save(fig, Path(path))


def plot_sway(a: TraceAnalysis, path: str | Path) -> Path:
    """Pelvis roll and pitch against time, switch windows shaded, the commanded ωz below."""
    fig, axes = plt.subplots(3, 1, figsize=(10, 6.5), sharex=True)
    for ax, x, name in ((axes[0], a.roll, "roll"), (axes[1], a.pitch, "pitch")):
        ax.plot(a.t, np.where(a.valid, np.degrees(x), np.nan), lw=0.9)
        ax.fill_between(a.t, 0, 1, where=a.switch_window, transform=ax.get_xaxis_transform(), color="tab:orange",
                        alpha=0.15, step="mid", label="±1 s around a switch")
        ax.set_ylabel(f"{name} [deg]")
        ax.grid(alpha=0.3)
    axes[0].legend(loc="best", fontsize=7)
    axes[2].plot(a.t, a.trace.command[:, 2], color="black", lw=1.0, label="ωz command")
    axes[2].plot(a.t, a.trace.command[:, 0], color="0.5", lw=1.0, label="vx command")
    axes[2].set_ylabel("command")
    axes[2].legend(loc="best", fontsize=7)
    axes[2].grid(alpha=0.3)
    axes[-1].set_xlabel("t [s]")
    axes[0].set_title(f"Pelvis sway: {a.trace.name}", fontsize=10)
    return _save(fig, Path(path))


def analysis_figures(out_dir: str | Path, analyses: Sequence[TraceAnalysis], grid: object = None) -> list[Path]:
    """Write the analysis figures of ``analyses`` (the first trace for single-trace figures) into ``out_dir``."""
    out = Path(out_dir)
    a0 = analyses[0]
    paths = [
        plot_zmp_top_view(a0, out / "zmp_top_view.png", grid),
        plot_zmp_time(a0, out / "zmp_time.png"),
        plot_com(analyses, out / "com.png"),
        plot_foot_heights_trace(a0, out / "foot_heights.png"),
        plot_margins(analyses, out / "zmp_margins.png"),
        plot_tracking(a0, out / "tracking.png"),
    ]
    if a0.trace.has_switches:
        paths.append(plot_sway(a0, out / "sway.png"))
    return paths


# ------------------------------------------------------------------------------------ training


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
    return _save(fig, Path(path))


def training_figures(run_dir: str | Path, out_dir: str | Path) -> list[Path]:
    """``training_samples.png`` and ``training_wall_time.png`` of a run folder's ``metrics.csv``."""
    cols = read_metrics_csv(run_dir)
    out = Path(out_dir)
    name = Path(run_dir).name
    return [plot_training(cols, out / "training_samples.png", "samples", f"training: {name}"),
            plot_training(cols, out / "training_wall_time.png", "wall_time", f"training: {name}")]


# --------------------------------------------------------------------------------------- report

#: (key, unit, scale, meaning) rows of the report's metric table.
_REPORT_ROWS = (
    ("episodes", "", 1.0, "robots (policy) or walks (reference)"),
    ("falls", "", 1.0, "terminations (reference: open-loop PD replays that fell)"),
    ("rounds", "", 1.0, "rounds started (600-step episodes, resets after falls)"),
    ("vx_abs_err", "m/s", 1.0, "mean |vx − vx_cmd|, heading frame"),
    ("vy_abs_err", "m/s", 1.0, "mean |vy − vy_cmd|"),
    ("wz_abs_err", "rad/s", 1.0, "mean |ωz − ωz_cmd|"),
    ("zmp_inside_frac", "%", 100.0, "samples with the ZMP inside the support polygon"),
    ("zmp_margin_p5", "cm", 100.0, "5th percentile of the ZMP's distance to the polygon edge (> 0 inside)"),
    ("zmp_margin_median", "cm", 100.0, "median of that distance"),
    ("foot_height_rms", "cm", 100.0, "RMS of sole height − gait function target, both feet"),
    ("swing_apex_left", "cm", 100.0, "mean highest left sole height per swing"),
    ("swing_apex_right", "cm", 100.0, "mean highest right sole height per swing"),
    ("foot_height_asymmetry", "%", 100.0, "|apex left − apex right| / mean apex"),
    ("footstep_err_median", "cm", 100.0, "median landing distance to the foot's target"),
    ("footstep_err_p95", "cm", 100.0, "95th percentile of that distance"),
    ("touchdowns", "", 1.0, "touch-downs counted"),
    ("sway_rms", "deg", 180.0 / math.pi, "RMS pelvis roll/pitch deviation, steady samples"),
    ("sway_switch", "deg", 180.0 / math.pi, "the same within ±1 s of command switches"),
    ("sway_straight", "deg", 180.0 / math.pi, "the same on straight-walking samples away from switches"),
    ("sway_switch_over_straight", "", 1.0, "switch sway / straight sway"),
    ("com_z_mean", "m", 1.0, "mean COM height"),
    ("com_z_std", "cm", 100.0, "COM height standard deviation"),
)


def _cell(value: Any, scale: float = 1.0) -> str:
    if value is None or isinstance(value, str):
        return "n/a" if value is None else value
    if isinstance(value, float) and not math.isfinite(value):
        return "n/a"
    if isinstance(value, (int, np.integer)) and scale == 1.0:
        return str(int(value))
    v = float(value) * scale
    return f"{v:.3g}" if abs(v) < 100 else f"{v:.0f}"


def write_report(path: str | Path, metrics: dict[str, Any], figures: Sequence[Path], title: str | None = None,
                 notes: Sequence[str] = ()) -> Path:
    """Write ``report.md``: source, scenario, the metric table, the ZMP comparison and the figures."""
    out = Path(path)
    src = metrics.get("source") or {}
    sc = metrics.get("scenario") or {}
    lines = [f"# {title or 'Analysis report'}", ""]
    if src:
        lines.append(f"- source: {src.get('kind')} `{src.get('path')}`")
    if sc:
        lines.append(f"- scenario: `{sc.get('name')}`: {sc.get('description')} (seed {sc.get('seed')}, "
                     f"rounds of {sc.get('round_steps')} steps)")
    lines.append(f"- headline ZMP: {metrics.get('zmp_source')}; landing errors against "
                 f"{metrics.get('footstep_err_reference')}; sway baseline {metrics.get('sway_baseline')}")
    if "wall_time_s" in metrics:
        lines.append(f"- wall time: {metrics['wall_time_s']:.1f} s")
    lines += ["", "Definitions: docs/analysis.md. n/a: not applicable (null in metrics.json).", "",
              "| metric | value | unit | meaning |", "|---|---|---|---|"]
    for key, unit, scale, meaning in _REPORT_ROWS:
        if key in metrics:
            lines.append(f"| `{key}` | {_cell(metrics[key], scale)} | {unit} | {meaning} |")
    zmp = metrics.get("zmp") or {}
    lines += ["", "## ZMP, three ways", "", "| ZMP | inside [%] | margin p5 [cm] | median [cm] | min [cm] | "
              "flight [%] | samples |", "|---|---|---|---|---|---|---|"]
    for name in ("contact", "centroidal", "planned"):
        s = zmp.get(name)
        if s:
            lines.append(f"| {name} | {_cell(s['inside_frac'], 100)} | {_cell(s['margin_p5'], 100)} | "
                         f"{_cell(s['margin_median'], 100)} | {_cell(s['margin_min'], 100)} | "
                         f"{_cell(s['flight_frac'], 100)} | {s['samples']} |")
    lines += ["", "| agreement | RMS [cm] | p95 [cm] |", "|---|---|---|",
              f"| centroidal vs contact (CoP) | {_cell(zmp.get('centroidal_vs_contact_rms'), 100)} | "
              f"{_cell(zmp.get('centroidal_vs_contact_p95'), 100)} |",
              f"| centroidal vs placo plan | {_cell(zmp.get('centroidal_vs_planned_rms'), 100)} | "
              f"{_cell(zmp.get('centroidal_vs_planned_p95'), 100)} |"]
    pd_replay = metrics.get("pd_replay")
    if pd_replay:
        lines += ["", "## Open-loop PD replay", "",
                  f"{pd_replay['fell']} of {pd_replay['walks']} walks fell; survived "
                  f"{pd_replay['survived_s_mean']:.2f} s "
                  f"on average of {pd_replay['duration_s_mean']:.2f} s (walk + 1 s hold)."]
    if notes:
        lines += ["", "## Notes", ""] + [f"- {n}" for n in notes]
    if figures:
        lines += ["", "## Figures", ""]
        for fig in figures:
            rel = Path(fig).relative_to(out.parent) if Path(fig).is_relative_to(out.parent) else Path(fig)
            lines += [f"### {Path(fig).stem.replace('_', ' ')}", "", f"![{Path(fig).stem}]({rel.as_posix()})", ""]
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join(lines).rstrip() + "\n")
    return out


# -------------------------------------------------------------------------------------- compare

_COMPARE_KEYS = ("episodes", "falls", "vx_abs_err", "vy_abs_err", "wz_abs_err", "zmp_inside_frac", "zmp_margin_p5",
                 "foot_height_rms", "footstep_err_median", "sway_switch_over_straight")
_RUN_KEYS = ("samples", "wall_time", "episode/length", "episode/return", "episode/vx_abs_err",
             "episode/vy_abs_err", "episode/wz_abs_err")


#: "Walking" in a training curve: a 5-row mean episode length of at least this many steps (of 600) ...
WALK_MIN_EPISODE_LENGTH = 400.0
#: ... while the stepping pattern follows the gait function (contact-phase reward, 1 = perfect), which rules out
#: the standing-still trap: a robot that stands lives as long but scores about 0.5 on this term.
WALK_MIN_CONTACT_PHASE = 0.8


def time_to_walk(cols: dict[str, np.ndarray], window: int = 5) -> dict[str, float]:
    """First row where the ``window``-row means reach both walking thresholds: its samples and wall time [s].

    NaN where the run never walks (or lacks the columns).
    """
    keys = ("episode/length", "reward/contact_phase", "samples", "wall_time")
    if any(k not in cols for k in keys) or len(cols["samples"]) < window:
        return {"samples_to_walk": math.nan, "time_to_walk_s": math.nan}
    kernel = np.ones(window) / window
    length = np.convolve(np.nan_to_num(cols["episode/length"]), kernel, mode="valid")
    phase = np.convolve(np.nan_to_num(cols["reward/contact_phase"]), kernel, mode="valid")
    hits = np.flatnonzero((length >= WALK_MIN_EPISODE_LENGTH) & (phase >= WALK_MIN_CONTACT_PHASE))
    if len(hits) == 0:
        return {"samples_to_walk": math.nan, "time_to_walk_s": math.nan}
    row = hits[0] + window - 1
    return {"samples_to_walk": float(cols["samples"][row]), "time_to_walk_s": float(cols["wall_time"][row])}


def _run_summary(cols: dict[str, np.ndarray], last: int = 5) -> dict[str, float]:
    """Final values of a run, with its samples/s and :func:`time_to_walk`.

    Samples and wall time are the last row's, the rest the mean of the last ``last`` rows.
    """
    out = {}
    for k in _RUN_KEYS:
        if k in cols:
            v = cols[k]
            out[k] = float(v[-1]) if k in ("samples", "wall_time") else float(np.nanmean(v[-last:]))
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
                    line = ax.plot(xs, cols["episode/vx_abs_err"] + cols["episode/vy_abs_err"], lw=1.1, label=name)
                    ax.plot(xs, cols["episode/wz_abs_err"], lw=0.8, ls="--", color=line[0].get_color())
            elif key in cols:
                ax.plot(xs, cols[key], lw=1.1, label=name)
    for ax, (_, label) in zip(axes.ravel(), panels, strict=True):
        ax.set_title(label, fontsize=9)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    for ax in axes[-1]:
        ax.set_xlabel(xlabel)
    return _save(fig, Path(path))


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
    return _save(fig, Path(path))


def write_compare(dirs: Sequence[Path], out_dir: Path) -> dict[str, Any]:
    """Table and overlaid curves of run folders and analyze outputs; returns what ``compare.json`` holds."""
    out_dir.mkdir(parents=True, exist_ok=True)
    names: list[str] = []
    for d in dirs:  # unique labels: the folder name, with its parent when two collide
        name = d.name or str(d)
        names.append(f"{d.parent.name}/{name}" if name in names else name)
    analyses, runs, curves = {}, {}, {}
    for d, name in zip(dirs, names, strict=True):
        if (d / "metrics.json").is_file():
            analyses[name] = json.loads((d / "metrics.json").read_text())
            if (d / "curves.npz").is_file():
                with np.load(d / "curves.npz") as npz:
                    curves[name] = {k: npz[k] for k in npz.files}
        if (d / "metrics.csv").is_file():
            runs[name] = read_metrics_csv(d)
    lines = ["# Comparison", ""]
    if analyses:
        lines += ["## Analyses", "", "| folder | scenario | " + " | ".join(_COMPARE_KEYS) + " |",
                  "|---|---|" + "---|" * len(_COMPARE_KEYS)]
        for name, m in analyses.items():
            scen = (m.get("scenario") or {}).get("name", (m.get("source") or {}).get("kind", ""))
            lines.append(f"| {name} | {scen} | " + " | ".join(_cell(m.get(k)) for k in _COMPARE_KEYS) + " |")
        lines.append("")
    summaries = {name: _run_summary(cols) for name, cols in runs.items()}
    if runs:
        columns = (*_RUN_KEYS, "samples_per_s", "samples_to_walk", "time_to_walk_s")
        lines += ["## Training runs (last row; means of the last 5 rows)", "",
                  "| run | " + " | ".join(columns) + " |", "|---|" + "---|" * len(columns)]
        for name, s in summaries.items():
            lines.append(f"| {name} | " + " | ".join(_cell(s.get(k)) for k in columns) + " |")
        lines.append("")
    figures = []
    if runs:
        figures.append(plot_compare_training(runs, out_dir / "compare_training.png"))
        figures.append(plot_compare_training(runs, out_dir / "compare_training_wall_time.png", x="wall_time"))
    if curves:
        figures.append(plot_compare_analysis(curves, out_dir / "compare_analysis.png"))
    lines += [f"![{p.stem}]({p.name})" for p in figures]
    (out_dir / "compare.md").write_text("\n".join(lines).rstrip() + "\n")
    result = {"analyses": {n: {k: m.get(k) for k in _COMPARE_KEYS} for n, m in analyses.items()},
              "runs": summaries, "figures": [str(p) for p in figures]}
    from biped.analysis import save_metrics

    save_metrics(out_dir / "compare.json", result)
    return result
