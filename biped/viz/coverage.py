"""The start-coverage figure: feasible reference starts and the initial-state agent's picks, motion × phase."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from biped.viz.plots import plt, save_figure

__all__ = ["plot_start_coverage"]


def plot_start_coverage(coverage: dict[str, Any], path: str | Path) -> Path:
    """Heat maps over the start bank's (motion × phase bin) grid (``biped.eval.start_coverage``).

    Left: the feasible reference samples per cell; right, when the coverage holds them, the initial-state
    agent's probabilities. Cells that hold no number say why: the stand row is the keyframe (no reference
    samples), and a motion no reference walk makes (outside the dataset's goals or the task's command box)
    is labelled so on its row.
    """
    cells = coverage["cells"]
    rows, cols = coverage["grid"]
    motions = [cells[r * cols]["motion"] for r in range(rows)]
    counts = np.array([c["feasible_samples"] for c in cells], dtype=np.float64).reshape(rows, cols)
    counts[0] = np.nan  # the stand row is the keyframe, not reference samples
    agent = cells[0].get("probability") is not None
    fig, axes = plt.subplots(1, 2 if agent else 1, figsize=(10 if agent else 5.5, 4.2), squeeze=False)
    panels = [("feasible reference starts per cell", counts, "samples")]
    if agent:
        prob = np.array([c["probability"] for c in cells]).reshape(rows, cols)
        panels.append(("initial-state agent's probability", 100 * prob, "%"))
    empty = [r > 0 and not np.nansum(counts[r]) for r in range(rows)]  # a motion no walk makes
    labels = [f"{m}\n(no reference walk)" if e else m for m, e in zip(motions, empty, strict=True)]
    for ax, (title, grid, unit) in zip(axes[0], panels, strict=True):
        im = ax.imshow(grid, cmap="viridis", aspect="auto")
        for (r, c), v in np.ndenumerate(grid):
            if np.isnan(v):
                text = "keyframe" if r == 0 else "n/a"
            else:
                text = f"{v:.0f}" if unit == "samples" else f"{v:.1f}"
            ax.text(c, r, text, ha="center", va="center", fontsize=7, color="k")  # black: NaN cells are white
        ax.set_xticks(range(cols), [f"phase {b}" for b in range(cols)], fontsize=8)
        ax.set_yticks(range(rows), labels, fontsize=8)
        ax.set_title(title, fontsize=10)
        fig.colorbar(im, ax=ax, label=unit)
    fig.tight_layout()
    return save_figure(fig, Path(path))
