"""PNG figures of reference walks (matplotlib, Agg backend).

* :func:`plot_top_view`: footsteps as sole rectangles, planned and full-body ZMP, CoM path, and the
  obstacles of a ``reference.footsteps.GridMap`` if one is given.
* :func:`plot_foot_heights`: sole heights over time against the periodic gait function's targets.

Both take a ``reference.walk.WalkTrajectory`` or a trajectory dict from
``reference.dataset.ReferenceDataset.trajectory`` (the same field names, read by
``biped.eval.trace.reference_fields``).
"""

from __future__ import annotations

import io
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Polygon  # noqa: E402

from biped.core.gait import GaitConfig, foot_height_targets  # noqa: E402
from biped.core.io import write_atomic  # noqa: E402
from biped.core.support import sole_corners  # noqa: E402
from biped.eval.trace import reference_fields  # noqa: E402

__all__ = ["plot_foot_heights", "plot_top_view"]

#: Colours of the left and right foot in every figure.
SIDE_COLOURS = ("tab:blue", "tab:red")


def square_top_view(ax: plt.Axes, points: np.ndarray, pad: float) -> None:
    """Equal-aspect x/y [m] axes around ``points`` ``(K, 2)`` with ``pad`` [m] of room, gridded."""
    lo, hi = points.min(axis=0) - pad, points.max(axis=0) + pad
    centre, half = (lo + hi) / 2.0, float(np.max(hi - lo)) / 2.0
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(alpha=0.3)


#: Resolution of the analysis and training figures (the reference walk figures use save_figure's default).
REPORT_DPI = 110


def save_figure(fig: plt.Figure, path: Path | str, dpi: int = 120) -> Path:
    """Lay out, write (creating the folder) and close ``fig``; return the path.

    The image is rendered in memory and written atomically (:func:`biped.core.io.write_atomic`): never half a
    file, and never through a symlink at ``path`` (the link itself is replaced).
    """
    out = Path(path)
    fig.tight_layout()
    buffer = io.BytesIO()
    fig.savefig(buffer, dpi=dpi, format=out.suffix.lstrip(".") or "png")
    plt.close(fig)
    return write_atomic(out, buffer.getvalue())


def sole_outline(x: float, y: float, theta: float, size: tuple[float, float]) -> np.ndarray:
    """``(4, 2)`` corners [m] of a sole at (x, y) [m] with yaw ``theta`` [rad] on the floor."""
    c, s = np.cos(theta), np.sin(theta)
    T_world_sole = np.array([[c, -s, 0.0, x], [s, c, 0.0, y], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]])
    return sole_corners(T_world_sole, size)


def draw_grid(ax: plt.Axes, grid: object) -> None:
    """Draw a ``GridMap``'s occupied cells (grey) under the rest of a top view."""
    occ = np.asarray(grid.occupancy)  # type: ignore[attr-defined]
    res = float(grid.resolution)  # type: ignore[attr-defined]
    ox, oy, _ = grid.origin  # type: ignore[attr-defined]
    extent = (ox, ox + occ.shape[1] * res, oy, oy + occ.shape[0] * res)
    ax.imshow(occ, origin="lower", extent=extent, cmap="Greys", vmin=0, vmax=1.6, alpha=0.8, zorder=0)


def plot_top_view(
    walk: object,
    path: str | Path,
    grid: object = None,
    title: str | None = None,
    *,
    sole_size: tuple[float, float],
) -> Path:
    """Top view of a walk: footsteps, ZMP (planned and full-body), CoM, obstacles.

    Args:
        walk: ``WalkTrajectory`` or dataset trajectory dict.
        path: Output PNG.
        grid: Optional ``GridMap`` (its occupied cells are drawn in grey).
        title: Figure title.
        sole_size: Sole (length, width) [m] of the walk's robot (``Robot.dims.sole_size``).

    Returns:
        ``path``.
    """
    size = sole_size
    fields, _ = reference_fields(walk)
    steps = fields("footsteps")
    sides = fields("footstep_sides")
    zmp, zmp_planned, com = fields("zmp"), fields("zmp_planned"), fields("com")
    fig, ax = plt.subplots(figsize=(7, 7))
    if grid is not None:
        draw_grid(ax, grid)
    for k, (x, y, theta) in enumerate(steps):
        colour = SIDE_COLOURS[int(sides[k])]
        initial = k < 2
        ax.add_patch(
            Polygon(
                sole_outline(x, y, theta, size),
                closed=True,
                facecolor="none" if initial else colour,
                alpha=0.9 if initial else 0.18,
                edgecolor=colour,
                linestyle="--" if initial else "-",
                zorder=1,
            )
        )
        ax.annotate(str(k), (x, y), ha="center", va="center", fontsize=7, color=colour, zorder=4)
    ax.plot(zmp_planned[:, 0], zmp_planned[:, 1], color="black", lw=1.2, label="ZMP planned (LIPM)", zorder=3)
    ax.plot(zmp[:, 0], zmp[:, 1], color="tab:orange", lw=0.9, label="ZMP full body", zorder=2)
    ax.plot(com[:, 0], com[:, 1], color="tab:green", lw=1.5, label="CoM", zorder=3)
    ax.plot([], [], color=SIDE_COLOURS[0], lw=6, alpha=0.3, label="left sole")
    ax.plot([], [], color=SIDE_COLOURS[1], lw=6, alpha=0.3, label="right sole")
    pts = np.concatenate([steps[:, :2], com[:, :2], zmp_planned])
    square_top_view(ax, pts, pad=0.25)
    ax.legend(loc="best", fontsize=8)
    if title:
        ax.set_title(title)
    return save_figure(fig, path)


def plot_foot_heights(
    walk: object, path: str | Path, gait: GaitConfig | None = None, title: str | None = None
) -> Path:
    """Sole heights over time against ``biped.core.gait.foot_height_targets`` of the recorded phase.

    Args:
        walk: ``WalkTrajectory`` or dataset trajectory dict.
        path: Output PNG.
        gait: Gait function parameters (defaults if None).
        title: Figure title.

    Returns:
        ``path``.
    """
    gait = gait or GaitConfig()
    fields, _ = reference_fields(walk)
    t = fields("t")
    z = fields("feet_pos")[..., 2]
    target = foot_height_targets(fields("phase"), gait)
    contact = fields("contact").astype(bool)
    fig, axes = plt.subplots(2, 1, figsize=(10, 5), sharex=True)
    for s, (ax, name) in enumerate(zip(axes, ("left", "right"), strict=True)):
        ax.fill_between(
            t,
            0,
            gait.swing_height * 1.15,
            where=contact[:, s],
            color="0.9",
            step="mid",
            label="planned contact",
        )
        ax.plot(t, z[:, s], color=SIDE_COLOURS[s], lw=1.5, label=f"{name} sole (reference)")
        ax.plot(t, target[:, s], color="black", lw=1.0, ls="--", label="gait function target")
        ax.set_ylabel("height [m]")
        ax.set_ylim(-0.005, gait.swing_height * 1.15)
        ax.legend(loc="upper right", fontsize=8)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("t [s]")
    if title:
        axes[0].set_title(title)
    return save_figure(fig, path)
