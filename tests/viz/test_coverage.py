"""The start-coverage figure says why a cell or a row holds no number."""

import matplotlib

matplotlib.use("Agg")

from biped.viz import coverage  # noqa: E402


def test_empty_rows_and_the_stand_row_are_labelled(tmp_path, monkeypatch):
    motions = ("stand", "forward", "backward")
    cells = [{"motion": m, "feasible_samples": n, "probability": 1 / 6}
             for m, counts in zip(motions, ((0, 0), (5, 7), (0, 0)), strict=True) for n in counts]
    seen = {}

    def keep(fig, path):
        seen["fig"] = fig
        return path

    monkeypatch.setattr(coverage, "save_figure", keep)
    coverage.plot_start_coverage({"cells": cells, "grid": (3, 2)}, tmp_path / "c.png")
    ax = seen["fig"].axes[0]
    assert [t.get_text() for t in ax.get_yticklabels()] == ["stand", "forward", "backward\n(no reference walk)"]
    texts = [t.get_text() for t in ax.texts]
    assert texts[:2] == ["keyframe", "keyframe"] and texts[2:4] == ["5", "7"] and texts[4:] == ["0", "0"]
    assert all(t.get_color() == "k" for t in ax.texts)  # readable on the blank (NaN) cells
