"""Batched support margins: hand-computed values, and the same numbers as the hull built sample by sample."""

from __future__ import annotations

import numpy as np
import pytest

from biped.core.support import polygon_signed_distance, sole_corners, support_margins, support_polygon

SOLE = (0.2, 0.1)


def _frames(xy_yaw: np.ndarray) -> np.ndarray:
    """``(T, 4, 4)`` sole frames at (x, y, yaw) on the floor."""
    T = np.tile(np.eye(4), (len(xy_yaw), 1, 1))
    c, s = np.cos(xy_yaw[:, 2]), np.sin(xy_yaw[:, 2])
    T[:, 0, 0], T[:, 0, 1], T[:, 1, 0], T[:, 1, 1] = c, -s, s, c
    T[:, :2, 3] = xy_yaw[:, :2]
    return T


def test_margins_by_hand():
    # feet side by side at y = ±0.1: double support is the rectangle x in [-0.1, 0.1], y in [-0.15, 0.15]
    n = 6
    left, right = _frames(np.tile([0.0, 0.1, 0.0], (n, 1))), _frames(np.tile([0.0, -0.1, 0.0], (n, 1)))
    points = np.array([[0.0, 0.0], [0.3, 0.0], [0.0, 0.1], [0.0, 0.0], [np.nan, 0.0], [0.2, 0.25]])
    contact = np.array([[True, True], [True, True], [True, False], [False, False], [True, True], [True, True]])
    margins = support_margins(points, np.stack([left, right], axis=1), contact, SOLE)
    assert margins[0] == pytest.approx(0.1)  # the nearest edges are the front and back, 0.1 away
    assert margins[1] == pytest.approx(-0.2)  # 0.2 in front of the front edge
    assert margins[2] == pytest.approx(0.05)  # the left sole's centre, single support: half its width
    assert margins[3] == -np.inf and np.isnan(margins[4])  # flight; no point
    assert margins[5] == pytest.approx(-np.hypot(0.1, 0.1))  # beyond the front-left corner (0.1, 0.15)
    # a sole frame that is not finite gives no margin where that sole is in contact, and counts nowhere else
    left[1, 0, 3] = np.nan
    feet = np.stack([left, right], axis=1)
    margins = support_margins(points[:2], feet[:2], [[True, True], [False, True]], SOLE)
    assert margins[0] == pytest.approx(0.1) and np.isnan(support_margins(points[1:2], feet[1:2], [[True, True]],
                                                                         SOLE)[0])
    assert margins[1] == pytest.approx(-np.hypot(0.2, 0.05))  # right sole only: x <= 0.1, y <= -0.05


def test_batched_corners_are_the_single_frames_corners():
    frames = _frames(np.random.default_rng(0).uniform(-1.0, 1.0, size=(5, 3)))
    np.testing.assert_allclose(sole_corners(frames, SOLE), [sole_corners(T, SOLE) for T in frames])


def test_margins_equal_the_hull_built_sample_by_sample():
    rng = np.random.default_rng(3)
    n = 3000
    left = rng.uniform([-0.3, 0.0, -0.6], [0.3, 0.25, 0.6], size=(n, 3))
    right = rng.uniform([-0.3, -0.25, -0.6], [0.3, 0.0, 0.6], size=(n, 3))
    aligned = rng.uniform(size=n) < 0.2  # feet side by side, same heading: collinear front and back corners
    right[aligned] = left[aligned] * [1.0, -1.0, 1.0]
    right[aligned, 2] = left[aligned, 2] = 0.0
    contact = rng.uniform(size=(n, 2)) < 0.7
    points = rng.uniform(-0.4, 0.4, size=(n, 2))
    T_left, T_right = _frames(left), _frames(right)
    batched = support_margins(points, np.stack([T_left, T_right], axis=1), contact, SOLE, chunk=700)
    looped = [polygon_signed_distance(p, support_polygon(a, b, bool(c[0]), bool(c[1]), SOLE))
              for p, a, b, c in zip(points, T_left, T_right, contact, strict=True)]
    np.testing.assert_allclose(batched, looped, atol=1e-12)
    assert np.isinf(batched).sum() == int((~contact.any(axis=1)).sum())
