"""Tests of reference.footsteps.sample_goals."""

from __future__ import annotations

import math

import numpy as np
import pytest

from reference.footsteps import (
    sample_goals,
)

# --------------------------------------------------------------------------------------------------
# Goal sampling
# --------------------------------------------------------------------------------------------------


def test_sample_goals():
    g = sample_goals()
    assert g.shape == (800, 3)
    assert (g[:, 0] >= 0.0).all() and (g[:, 0] <= 1.0).all()
    assert (np.abs(g[:, 1]) <= 1.0).all() and (np.abs(g[:, 2]) <= math.pi / 2).all()
    assert np.array_equal(g, sample_goals(seed=0))
    assert not np.array_equal(g, sample_goals(seed=1))
    # The whole box is used, not a corner of it.
    assert g[:, 0].min() < 0.05 and g[:, 0].max() > 0.95 and g[:, 1].min() < -0.9 and g[:, 2].max() > 1.4
    literal = sample_goals(10, low=(0.0, -1.0, -math.pi / 2), high=(0.0, 1.0, math.pi / 2))
    assert (literal[:, 0] == 0.0).all()
    with pytest.raises(ValueError, match="low"):
        sample_goals(3, low=(1, 0, 0), high=(0, 0, 0))
    with pytest.raises(ValueError, match="n"):
        sample_goals(-1)
