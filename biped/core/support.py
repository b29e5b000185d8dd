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
    """The 4 sole corners ``(..., 4, 2)`` [m] (x, y in the world, CCW) of sole frames ``T_world_sole`` (..., 4, 4)."""
    half_l, half_w = sole_size[0] / 2.0, sole_size[1] / 2.0
    local = np.array([[half_l, half_w, 0.0], [-half_l, half_w, 0.0], [-half_l, -half_w, 0.0], [half_l, -half_w, 0.0]])
    T_world_sole = np.asarray(T_world_sole, dtype=np.float64)
    world = local @ np.swapaxes(T_world_sole[..., :3, :3], -1, -2) + T_world_sole[..., None, :3, 3]
    return world[..., :2]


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


#: Corners closer to an edge's line than this [m²] (the cross product) count as on it: collinear soles.
_ON_EDGE = 1e-12


def support_margins(p_world: np.ndarray, T_world_feet: np.ndarray, contact: np.ndarray,
                    sole_size: tuple[float, float], chunk: int = 2048) -> np.ndarray:
    r"""Signed distances ``(T,)`` [m] of points ``(T, 2)`` to their own support polygons, without a loop.

    What :func:`support_polygon` and :func:`polygon_signed_distance` give sample by sample (> 0 inside,
    ``-inf`` in flight), batched; NaN where the point or a sole in contact is not finite. The sole frames
    ``T_world_feet`` are ``(T, 2, 4, 4)`` and ``contact`` is ``(T, 2)`` bool, both left then right. The hull
    is never built: the directed edge between corners ``a_i`` and ``a_j`` of the soles in contact lies on the
    counter-clockwise hull when no corner is right of it,

    .. math::

        (a_j - a_i) \times (a_k - a_i) \ge 0 \quad \forall k,

    and :func:`edge_signed_distances` is taken over those edges, the other slots repeating one of them
    (collinear corners add sub-edges of a hull edge, which change neither the inside test nor the nearest
    boundary point).
    """
    p = np.asarray(p_world, dtype=np.float64).reshape(-1, 2)
    contact = np.asarray(contact, dtype=bool).reshape(-1, 2)
    T_world_feet = np.asarray(T_world_feet, dtype=np.float64)
    out = np.full(len(p), np.nan)
    for start in range(0, len(p), chunk):
        rows = slice(start, start + chunk)
        corners = sole_corners(T_world_feet[rows], sole_size).reshape(-1, 8, 2)  # both soles' corners
        n = len(corners)
        used = np.repeat(contact[rows], 4, axis=1)  # (n, 8)
        a = np.broadcast_to(corners[:, :, None, :], (n, 8, 8, 2))  # a_i
        e = corners[:, None, :, :] - a  # a_j - a_i
        rel = corners[:, None, None, :, :] - a[:, :, :, None, :]  # a_k - a_i: (n, 8, 8, 8, 2)
        right_of = e[..., None, 0] * rel[..., 1] - e[..., None, 1] * rel[..., 0] < -_ON_EDGE
        hull = (~(right_of & used[:, None, None, :]).any(axis=-1) & used[:, :, None] & used[:, None, :]
                & (np.linalg.norm(e, axis=-1) > 0.0)).reshape(n, 64)
        vertices, edges = a.reshape(n, 64, 2), e.reshape(n, 64, 2)
        has_hull = hull.any(axis=1)
        first = hull.argmax(axis=1)  # the slot every non-hull slot repeats (a unit edge where there is none)
        pad_vertex = np.where(has_hull[:, None], vertices[np.arange(n), first], 0.0)
        pad_edge = np.where(has_hull[:, None], edges[np.arange(n), first], [1.0, 0.0])
        margin = edge_signed_distances(p[rows], np.where(hull[..., None], vertices, pad_vertex[:, None]),
                                       np.where(hull[..., None], edges, pad_edge[:, None]))
        in_contact = contact[rows].any(axis=1)
        margin = np.where(in_contact, margin, -np.inf)
        # no point, a sole frame that is not finite, or no polygon (a degenerate sole): no margin
        defined = np.isfinite(p[rows]).all(axis=1) & (np.isfinite(corners).all(axis=2) | ~used).all(axis=1)
        out[rows] = np.where(defined & (has_hull | ~in_contact), margin, np.nan)
    return out
