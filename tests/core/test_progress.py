"""Progress bars: every item passes through, and nothing is drawn where stderr is not a terminal."""

import io
import sys

from biped.core.progress import progress_bar, progress_iter


def test_items_pass_through_and_no_bar_without_a_terminal(monkeypatch):
    err = io.StringIO()  # not a terminal: isatty() is False
    monkeypatch.setattr(sys, "stderr", err)
    assert list(progress_iter(range(5), "walks", "walk")) == [0, 1, 2, 3, 4]
    bar = progress_bar(3, "ship", "stage")
    bar.update(3)
    bar.close()
    assert err.getvalue() == ""


def test_a_bar_draws_on_a_terminal(monkeypatch):
    class Terminal(io.StringIO):
        def isatty(self):
            return True

    err = Terminal()
    monkeypatch.setattr(sys, "stderr", err)
    assert list(progress_iter(range(3), "walks", "walk")) == [0, 1, 2]
    assert "walks:" in err.getvalue() and "/3 [" in err.getvalue()  # drawn (and cleared at the end: leave=False)
