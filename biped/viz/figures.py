"""Figures of trace analyses (matplotlib, Agg), in the style of the paper's (§5).

Figures in the style of the paper's (§5):

* ``zmp_top_view.png`` (Figs 6, 12, 15b): the ZMP against the left/right footholds, top view, one round;
* ``zmp_time.png``: the ZMP's x and y against time beside the sole centres of the feet in contact;
* ``com.png`` (Figs 7, 13): COM x, y, z over the whole rollout (3 × 600 steps);
* ``foot_heights.png`` (Figs 8, 9, 14): sole heights against the periodic gait function;
* ``zmp_margins.png``: the distribution of the ZMP's distance to the support polygon's edge;
* ``tracking.png``: commanded and measured vx, vy, ωz;
* ``sway.png`` (Figs 15, 16; scenarios with switches): pelvis roll/pitch with the ±1 s switch windows;

Training curves and comparisons are ``biped.viz.training``; the Markdown reports ``biped.viz.report``.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Polygon  # noqa: E402

from biped.core.frames import yaw_from_matrix  # noqa: E402
from biped.viz.plots import REPORT_DPI, SIDE_COLOURS, draw_grid, save_figure, sole_outline, square_top_view  # noqa: E402

if TYPE_CHECKING:
    from biped.eval.analysis import TraceAnalysis

__all__ = [
    "analysis_figures",
    "plot_com",
    "plot_foot_heights_trace",
    "plot_margins",
    "plot_sway",
    "plot_tracking",
    "plot_zmp_time",
    "plot_zmp_top_view",
]

_ZMP_STYLE = {
    "contact": {"color": "tab:orange", "lw": 1.2, "label": "ZMP, contact forces (CoP)"},
    "centroidal": {"color": "tab:purple", "lw": 0.9, "label": "ZMP, centroidal dynamics"},
    "planned": {"color": "black", "lw": 1.2, "label": "ZMP, placo plan (LIPM)"},
}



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
    size = a.trace.robot.dims.sole_size
    sel = _first_round(a)
    fig, ax = plt.subplots(figsize=(7, 6.5))
    if grid is not None:
        draw_grid(ax, grid)
    tr = a.trace
    if tr.footsteps is not None and tr.footstep_sides is not None:
        for (x, y, th), s in zip(tr.footsteps, tr.footstep_sides, strict=True):
            ax.add_patch(Polygon(sole_outline(x, y, th, size), closed=True, fill=False, ls="--", lw=0.8,
                                 edgecolor=SIDE_COLOURS[int(s)], alpha=0.7, zorder=1))
        ax.plot([], [], color="0.3", ls="--", lw=0.8, label="planned footsteps")
    in_round = (a.td_index >= sel.start) & (a.td_index < sel.stop)
    for k, s in zip(a.td_index[in_round], a.td_side[in_round], strict=True):
        T = a.T_feet[k, s]
        yaw = float(yaw_from_matrix(T[:3, :3]))
        ax.add_patch(Polygon(sole_outline(T[0, 3], T[1, 3], yaw, size), closed=True, facecolor=SIDE_COLOURS[s],
                             alpha=0.2, edgecolor=SIDE_COLOURS[s], zorder=1))
    # the feet at the start of the round (they stand there before the first touch-down)
    for s in range(2):
        T = a.T_feet[sel.start, s]
        ax.add_patch(Polygon(sole_outline(T[0, 3], T[1, 3], float(yaw_from_matrix(T[:3, :3])), size), closed=True,
                             facecolor="none", edgecolor=SIDE_COLOURS[s], lw=1.2, zorder=1))
    pts = [a.com[sel, :2], a.p_world_feet[sel, :, :2].reshape(-1, 2)]
    for name, z in _zmps(a).items():
        style = _ZMP_STYLE[name]
        ax.plot(z[sel, 0], z[sel, 1], zorder=3, **style)
        if name != "centroidal":
            pts.append(z[sel][np.all(np.isfinite(z[sel]), axis=1)])
    ax.plot(a.com[sel, 0], a.com[sel, 1], color="tab:green", lw=1.5, label="COM", zorder=3)
    ax.plot([], [], color=SIDE_COLOURS[0], lw=6, alpha=0.3, label="left sole at touch-down")
    ax.plot([], [], color=SIDE_COLOURS[1], lw=6, alpha=0.3, label="right sole at touch-down")
    allp = np.concatenate([p for p in pts if len(p)])
    square_top_view(ax, allp, pad=0.2)
    ax.legend(loc="best", fontsize=7)
    ax.set_title(title or f"ZMP and footholds: {tr.name}, first round ({(sel.stop - sel.start) * tr.dt:.1f} s)",
                 fontsize=10)
    return save_figure(fig, path, dpi=REPORT_DPI)


def plot_zmp_time(a: TraceAnalysis, path: str | Path, seconds: float = 6.0) -> Path:
    """ZMP x and y against time beside the sole centres of the feet in contact (first ``seconds`` of round 1)."""
    sel = _first_round(a)
    n = min(sel.stop, int(round(seconds / a.trace.dt)) + 1)
    t = a.t[:n]
    fig, axes = plt.subplots(2, 1, figsize=(10, 5.5), sharex=True)
    for i, (ax, label) in enumerate(zip(axes, ("x [m]", "y [m]"), strict=True)):
        for s in range(2):
            pos = np.where(a.trace.contact[:n, s], a.p_world_feet[:n, s, i], np.nan)
            ax.plot(t, pos, color=SIDE_COLOURS[s], lw=5, alpha=0.25,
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
    return save_figure(fig, path, dpi=REPORT_DPI)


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
    return save_figure(fig, path, dpi=REPORT_DPI)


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
        ax.plot(t, a.foot_height[sel, s], color=SIDE_COLOURS[s], lw=1.5, label=f"{name} sole")
        ax.plot(t, a.foot_height_target[sel, s], color="black", lw=1.0, ls="--", label="gait function target")
        ax.set_ylabel("height [m]")
        ax.set_ylim(-0.01, h_max)
        ax.legend(loc="upper right", fontsize=7)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("t [s]")
    axes[0].set_title(f"Foot heights: {a.trace.name}", fontsize=10)
    return save_figure(fig, path, dpi=REPORT_DPI)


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
    return save_figure(fig, path, dpi=REPORT_DPI)


def plot_tracking(a: TraceAnalysis, path: str | Path) -> Path:
    """Commanded and measured vx, vy [m/s] (heading frame) and ωz [rad/s] against time."""
    from biped.eval.analysis import trace_velocities

    actual = trace_velocities(a.trace.qpos, a.trace.qvel)
    fig, axes = plt.subplots(3, 1, figsize=(10, 6.5), sharex=True)
    for i, (ax, name) in enumerate(zip(axes, ("vx [m/s]", "vy [m/s]", "ωz [rad/s]"), strict=True)):
        ax.plot(a.t, np.where(a.valid, actual[:, i], np.nan), lw=0.8, color="tab:blue", label="measured")
        ax.plot(a.t, a.trace.command[:, i], lw=1.2, color="black", ls="--", label="command")
        ax.set_ylabel(name)
        ax.grid(alpha=0.3)
    axes[0].legend(loc="best", fontsize=7)
    axes[-1].set_xlabel("t [s]")
    axes[0].set_title(f"Velocity tracking: {a.trace.name}", fontsize=10)
    return save_figure(fig, path, dpi=REPORT_DPI)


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
    return save_figure(fig, path, dpi=REPORT_DPI)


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


def plot_reference_overlay(
    policy: TraceAnalysis, reference: TraceAnalysis, path: str | Path, grid: object = None
) -> Path:
    """Top view and time series: the policy's COM and ZMP over the reference walk's (same route, same clock).

    Args:
        policy: The policy's analysis (its first round is drawn).
        reference: The route's reference walk, analysed kinematically (``reference_trace``).
        path: Output PNG.
        grid: Optional ``GridMap`` whose occupied cells are drawn in grey.
    """
    sel = _first_round(policy)
    n = min(sel.stop, len(reference.com))
    z_pol = policy.trace.p_world_cop if policy.trace.p_world_cop is not None else policy.zmp_centroidal
    z_ref = reference.trace.zmp_reference if reference.trace.zmp_reference is not None else reference.zmp_centroidal
    fig = plt.figure(figsize=(12, 6))
    ax = fig.add_subplot(1, 2, 1)
    if grid is not None:
        draw_grid(ax, grid)
    ax.plot(reference.com[:n, 0], reference.com[:n, 1], color="tab:green", lw=2.0, alpha=0.5, label="COM, reference")
    ax.plot(policy.com[:n, 0], policy.com[:n, 1], color="tab:green", lw=1.0, label="COM, policy")
    ax.plot(z_ref[:n, 0], z_ref[:n, 1], color="tab:orange", lw=2.0, alpha=0.5, label="ZMP, reference (full body)")
    ax.plot(z_pol[:n, 0], z_pol[:n, 1], color="tab:purple", lw=0.8, label="ZMP, policy (contact)")
    pts = np.concatenate([reference.com[:n, :2], policy.com[:n, :2], z_ref[:n][np.all(np.isfinite(z_ref[:n]), 1)]])
    square_top_view(ax, pts, pad=0.2)
    ax.legend(loc="best", fontsize=7)
    ax.set_title("policy over the reference: top view", fontsize=10)
    t = np.arange(n) * policy.trace.dt
    for row, axis in enumerate("xy"):
        a = fig.add_subplot(2, 2, 2 + 2 * row)
        a.plot(t, reference.com[:n, row], color="tab:green", lw=2.0, alpha=0.5, label="COM ref")
        a.plot(t, policy.com[:n, row], color="tab:green", lw=1.0, label="COM policy")
        a.plot(t, z_ref[:n, row], color="tab:orange", lw=2.0, alpha=0.5, label="ZMP ref")
        a.plot(t, z_pol[:n, row], color="tab:purple", lw=0.8, label="ZMP policy")
        a.set_ylabel(f"{axis} [m]")
        if row == 1:
            a.set_xlabel("t [s]")
        else:
            a.legend(loc="best", fontsize=7, ncol=4)
    return save_figure(fig, path, dpi=REPORT_DPI)
