r"""Support polygons and signed distances to them (the ZMP stability margin).

A sole is the rectangle ``sole_size`` around its sole-centre frame; the support polygon is the convex
hull of the soles in contact, counter-clockwise. For a point ``p`` and a CCW polygon with vertices
``a_k`` and edges ``e_k = a_{k+1} - a_k``, the left-of-edge distances are

.. math::

    d_k = \frac{e_k \times (p - a_k)}{\lVert e_k \rVert},

and the signed distance is :math:`\min_k d_k > 0` when all are positive (inside), else minus the
distance to the nearest point of the boundary (outside). An empty polygon (flight) gives ``-inf``.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import ConvexHull


def sole_corners(T_world_sole: np.ndarray, sole_size: tuple[float, float]) -> np.ndarray:
    """Return the 4 sole corners ``(4, 2)`` [m] (x, y in the world, CCW) of a sole frame ``T_world_sole`` (4×4)."""
    half_l, half_w = sole_size[0] / 2.0, sole_size[1] / 2.0
    local = np.array([[half_l, half_w, 0.0], [-half_l, half_w, 0.0], [-half_l, -half_w, 0.0], [half_l, -half_w, 0.0]])
    world = local @ T_world_sole[:3, :3].T + T_world_sole[:3, 3]
    return world[:, :2]


def support_polygon(
    T_world_left: np.ndarray,
    T_world_right: np.ndarray,
    left_contact: bool,
    right_contact: bool,
    sole_size: tuple[float, float],
) -> np.ndarray:
    """Support polygon ``(K, 2)``, counter-clockwise: the convex hull of the soles in contact.

    Returns an empty ``(0, 2)`` array when neither foot is in contact (flight).
    """
    corners = []
    if left_contact:
        corners.append(sole_corners(T_world_left, sole_size))
    if right_contact:
        corners.append(sole_corners(T_world_right, sole_size))
    if not corners:
        return np.zeros((0, 2))
    points = np.concatenate(corners)
    return points[ConvexHull(points).vertices]  # qhull returns 2-D vertices counter-clockwise


def polygon_edges(polygon: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Vertices ``a`` and edges ``e = roll(a, -1) - a`` of CCW polygons ``(..., K, 2)``."""
    polygon = np.asarray(polygon, dtype=np.float64)
    return polygon, np.roll(polygon, -1, axis=-2) - polygon


def edge_signed_distances(points: np.ndarray, vertices: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """Signed distances ``(...)`` [m] of ``points`` ``(..., 2)`` to polygons (vertices, edges: ``(..., K, 2)``).

    Leading axes broadcast, so many points can share one polygon or each have its own. Polygons with
    fewer edges may be padded by repeating one of their edges: a repeated edge changes neither the
    inside test nor the nearest boundary point.
    """
    p = np.asarray(points, dtype=np.float64)[..., None, :]  # (..., 1, 2)
    rel = p - vertices  # (..., K, 2)
    length = np.linalg.norm(edges, axis=-1)
    cross = (edges[..., 0] * rel[..., 1] - edges[..., 1] * rel[..., 0]) / length
    s = np.clip((rel[..., 0] * edges[..., 0] + rel[..., 1] * edges[..., 1]) / length**2, 0.0, 1.0)
    nearest = vertices + s[..., None] * edges
    outside = -np.linalg.norm(nearest - p, axis=-1).min(axis=-1)
    return np.where(np.all(cross >= 0.0, axis=-1), cross.min(axis=-1), outside)


def signed_distances(points: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """Signed distances ``(N,)`` [m] of ``points`` ``(N, 2)`` to one convex CCW polygon ``(K, 2)``: > 0 inside.

    An empty polygon (flight phase) gives ``-inf``.
    """
    points = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    if len(polygon) == 0:
        return np.full(len(points), -np.inf)
    return edge_signed_distances(points, *polygon_edges(polygon))


def polygon_signed_distance(p: np.ndarray, polygon: np.ndarray) -> float:
    """Signed distance [m] of one point ``p`` (2,) to a convex CCW polygon (see :func:`signed_distances`)."""
    return float(signed_distances(np.asarray(p)[None], polygon)[0])
