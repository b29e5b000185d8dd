"""Progress bars for long jobs: one tqdm bar with a rate and an ETA, drawn only where stderr is a terminal.

Every command that can run longer than a few seconds (reference walks, policy rollouts, videos, stress
conditions, ship's stages) shows one; in a log, a sweep's ``sweep.log`` or a test (stderr not a terminal)
nothing is drawn (``disable=None``), and the bar goes when it ends (``leave=False``), so what a command
prints stays its result.
"""

from __future__ import annotations

from collections.abc import Iterator, Sized
from typing import Any

__all__ = ["progress_bar", "progress_iter"]


def progress_bar(total: int, desc: str, unit: str = "step", enabled: bool = True) -> Any:  # noqa: ANN401 - tqdm
    """A ``tqdm`` bar of ``total`` ``unit``s labelled ``desc`` (off with ``enabled=False`` or without a terminal)."""
    from tqdm import tqdm  # local: most imports of this module never draw a bar

    return tqdm(total=total, desc=desc, unit=unit, leave=False, disable=None if enabled else True,
                dynamic_ncols=True)


def progress_iter(items: Sized, desc: str, unit: str = "step") -> Iterator[Any]:
    """Iterate over ``items`` with a :func:`progress_bar` of ``len(items)``."""
    bar = progress_bar(len(items), desc, unit)
    try:
        for item in items:  # type: ignore[attr-defined]
            yield item
            bar.update()
    finally:
        bar.close()
