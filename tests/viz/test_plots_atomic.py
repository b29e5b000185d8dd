"""Figures are written atomically and never through a symlink at their path."""

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402

from biped.viz.plots import save_figure  # noqa: E402


def test_a_figure_replaces_a_symlink_instead_of_writing_through_it(tmp_path):
    target = tmp_path / "precious.txt"
    target.write_text("keep me")
    link = tmp_path / "out" / "report.png"
    link.parent.mkdir()
    link.symlink_to(target)
    fig, ax = plt.subplots()
    ax.plot([0, 1], [0, 1])
    assert save_figure(fig, link) == link
    assert target.read_text() == "keep me" and not link.is_symlink()
    assert link.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert [p.name for p in link.parent.iterdir()] == ["report.png"]  # no temporary left
