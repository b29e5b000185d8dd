r"""Sums whose value depends only on the numbers, never on where they sit in memory.

numpy's reductions (``np.sum``) use SIMD loops whose order of additions depends on the alignment of the
array in memory, so the same numbers can sum to results one ulp apart in two runs. That breaks
bit-identical resume of anything logged (a reward term after a resume differed by 4e-17). The task's
per-robot sums run over a handful of joints or feet, where a left fold in index order costs nothing:

.. math::

    s = (\dots((x_0 + x_1) + x_2) + \dots) + x_{n-1}.
"""

from __future__ import annotations

import numpy as np


def ordered_sum(x: np.ndarray, axis: int | tuple[int, ...] = -1) -> np.ndarray:
    """Sum of ``x`` over ``axis`` (an axis or trailing axes) added in index order: alignment-independent."""
    x = np.asarray(x)
    axes = (axis,) if isinstance(axis, int) else tuple(axis)
    axes = tuple(sorted(a % x.ndim for a in axes))
    if axes != tuple(range(x.ndim - len(axes), x.ndim)):
        x = np.moveaxis(x, axes, tuple(range(x.ndim - len(axes), x.ndim)))
    flat = x.reshape(*x.shape[: x.ndim - len(axes)], -1)
    total = flat[..., 0].copy()
    for j in range(1, flat.shape[-1]):
        total += flat[..., j]
    return total
