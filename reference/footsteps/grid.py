"""Occupancy grid: sole collision checks, the grid distance field and the foot-reachability labels.

Maps follow the ROS ``map_server`` convention; reading and writing its YAML and image files lives in
:mod:`reference.footsteps.grid_io`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from scipy import ndimage
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from biped.core.io import one_line
from reference.footsteps.config import DEFAULT_CONFIG
from reference.footsteps.grid_io import read_map_yaml, write_map_yaml
from reference.footsteps.plans import Pose


class GridMap:
    """2D occupancy grid in the ROS ``map_server`` convention (True = occupied).

    ``occupancy[iy, ix]`` covers the world square ``[ox + ix*res, ox + (ix+1)*res) x [oy + iy*res, ...)``:
    row 0 is the bottom of the map (smallest y), as in a ``nav_msgs/OccupancyGrid``. (A map_server
    *image* is stored the other way up; :meth:`from_yaml` and :meth:`save_yaml` flip it.) Everything outside
    the array counts as occupied.

    Sole collision checks are conservative: the grid is dilated by one cell (8-neighbourhood) and each sole
    is sampled at a spacing of at most one cell, so an overlap with an occupied cell is never missed, while
    poses up to about one cell from an obstacle may be rejected.
    """

    def __init__(
        self, occupancy: np.ndarray, resolution: float, origin: Sequence[float] = (0.0, 0.0, 0.0)
    ) -> None:
        """Build a map from a boolean array (see :meth:`from_array`)."""
        occ = np.asarray(occupancy)
        if occ.ndim != 2 or occ.shape[0] == 0 or occ.shape[1] == 0:
            raise ValueError(f"GridMap occupancy must be a non-empty 2D array, got shape {occ.shape}")
        if occ.dtype != np.bool_:
            if not np.issubdtype(occ.dtype, np.number) or not np.isin(occ, (0, 1)).all():
                raise ValueError("GridMap occupancy must be boolean (or 0/1), True = occupied")
            occ = occ.astype(bool)
        if isinstance(resolution, bool) or not math.isfinite(float(resolution)) or float(resolution) <= 0:
            raise ValueError(f"GridMap resolution must be a finite number > 0 [m/cell], got {resolution!r}")
        org = np.asarray(origin, dtype=np.float64).reshape(-1)
        if org.shape != (3,) or not np.isfinite(org).all():
            raise ValueError(f"GridMap origin must be (x, y, yaw) [m, m, rad], got {origin!r}")
        if abs(org[2]) > 1e-9:
            raise ValueError(f"GridMap origin yaw must be 0 (rotated maps are not supported), got {org[2]!r}")
        self._occ = np.array(occ, dtype=bool, copy=True)
        self._occ.setflags(write=False)
        self._res = float(resolution)
        self._origin = (float(org[0]), float(org[1]), 0.0)
        self._cache: dict[object, object] = {}

    # --- constructors -----------------------------------------------------------------------------
    @classmethod
    def from_array(
        cls, occ: np.ndarray, resolution: float, origin: Sequence[float] = (0.0, 0.0, 0.0)
    ) -> GridMap:
        """Build a map from ``occ[iy, ix]`` (row 0 at the origin's y, i.e. the bottom of the map).

        Args:
            occ: Boolean (or 0/1) array, True = occupied.
            resolution: Cell size [m/cell].
            origin: World pose (x [m], y [m], yaw [rad]) of the lower-left corner of cell (0, 0); yaw
                must be 0.

        """
        return cls(occ, resolution, origin)

    @classmethod
    def empty(
        cls,
        width_m: float,
        height_m: float,
        resolution: float = 0.05,
        origin: Sequence[float] = (0.0, 0.0, 0.0),
    ) -> GridMap:
        """Build an obstacle-free map covering ``width_m`` x ``height_m`` [m] from ``origin``."""
        if not (width_m > 0 and height_m > 0):
            raise ValueError(f"GridMap.empty size must be > 0, got {width_m!r} x {height_m!r} m")
        if not resolution > 0:
            raise ValueError(f"GridMap resolution must be > 0 [m/cell], got {resolution!r}")
        nx = max(1, int(math.ceil(width_m / resolution - 1e-9)))
        ny = max(1, int(math.ceil(height_m / resolution - 1e-9)))
        return cls(np.zeros((ny, nx), dtype=bool), resolution, origin)

    @classmethod
    def from_yaml(cls, path: str | Path, unknown_is_occupied: bool = True) -> GridMap:
        """Read a ROS ``map_server`` map (YAML plus PGM/PNG image; see :mod:`reference.footsteps.grid_io`).

        Args:
            path: The YAML file.
            unknown_is_occupied: Treat cells that are neither free nor occupied as occupied.

        Raises:
            ValueError: One line naming the file and the problem.

        """
        occ, res, origin = read_map_yaml(path, unknown_is_occupied)
        try:
            return cls(occ, res, origin)
        except ValueError as exc:
            raise ValueError(f"{Path(path)}: {one_line(exc)}") from None

    def save_yaml(self, path: str | Path) -> None:
        """Write the map as map_server YAML plus a trinary PGM beside it (``<stem>.pgm``).

        Args:
            path: Destination ``.yaml`` file.

        """
        write_map_yaml(path, self._occ, self._res, self._origin)

    # --- properties -------------------------------------------------------------------------------
    @property
    def occupancy(self) -> np.ndarray:
        """Read-only ``(rows, cols)`` boolean array, row 0 at the bottom of the map."""
        return self._occ

    @property
    def resolution(self) -> float:
        """Cell size [m/cell]."""
        return self._res

    @property
    def origin(self) -> Pose:
        """World pose (x [m], y [m], yaw [rad]) of the lower-left corner of cell (0, 0)."""
        return self._origin

    @property
    def shape(self) -> tuple[int, int]:
        """Array shape (rows, cols)."""
        return (int(self._occ.shape[0]), int(self._occ.shape[1]))

    @property
    def width_m(self) -> float:
        """Extent along world x [m]."""
        return self._occ.shape[1] * self._res

    @property
    def height_m(self) -> float:
        """Extent along world y [m]."""
        return self._occ.shape[0] * self._res

    @property
    def is_empty(self) -> bool:
        """True when no cell is occupied (the map border still bounds the feet)."""
        if "empty" not in self._cache:
            self._cache["empty"] = not bool(self._occ.any())
        return bool(self._cache["empty"])

    # --- queries ----------------------------------------------------------------------------------
    def world_to_cell(self, x: np.ndarray | float, y: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
        """Return integer cell indices (ix, iy) of world points (may lie outside the array)."""
        ix = np.floor((np.asarray(x, dtype=np.float64) - self._origin[0]) / self._res).astype(np.intp)
        iy = np.floor((np.asarray(y, dtype=np.float64) - self._origin[1]) / self._res).astype(np.intp)
        return ix, iy

    def occupied(self, x: np.ndarray | float, y: np.ndarray | float) -> np.ndarray:
        """Return True where world points (x [m], y [m]) fall on an occupied cell or off the map."""
        ix, iy = self.world_to_cell(x, y)
        return self._lookup(self._occ, ix, iy)

    @staticmethod
    def _lookup(grid: np.ndarray, ix: np.ndarray, iy: np.ndarray) -> np.ndarray:
        inside = (ix >= 0) & (iy >= 0) & (ix < grid.shape[1]) & (iy < grid.shape[0])
        out = np.ones(np.shape(ix), dtype=bool)
        out[inside] = grid[iy[inside], ix[inside]]
        return out

    def _dilated(self) -> np.ndarray:
        d = self._cache.get("dilated")
        if d is None:
            # Border value 1: cells next to the map edge are as unsafe as cells next to an obstacle.
            d = ndimage.binary_dilation(self._occ, structure=np.ones((3, 3), bool), border_value=1)
            self._cache["dilated"] = d
        return d  # type: ignore[return-value]

    def _clearance(self) -> np.ndarray:
        """Distance [m] from each cell centre to the nearest centre of a dilated-occupied cell."""
        c = self._cache.get("clearance")
        if c is None:
            dil = self._dilated()
            c = ndimage.distance_transform_edt(~dil) * self._res if dil.any() else np.full(dil.shape, np.inf)
            self._cache["clearance"] = c
        return c  # type: ignore[return-value]

    def _sole_samples(self, length: float, width: float) -> np.ndarray:
        key = ("samples", length, width)
        pts = self._cache.get(key)
        if pts is None:
            # Odd counts put one sample on the sole centre (used by the reachability check); spacing is at
            # most one cell, so any covered cell is within one cell of a sample (hence the dilation).
            nl = 2 * int(math.ceil(0.5 * length / self._res)) + 1
            nw = 2 * int(math.ceil(0.5 * width / self._res)) + 1
            u, v = np.meshgrid(
                np.linspace(-0.5 * length, 0.5 * length, nl), np.linspace(-0.5 * width, 0.5 * width, nw)
            )
            pts = np.stack([u.ravel(), v.ravel()])
            self._cache[key] = pts
        return pts  # type: ignore[return-value]

    def soles_free(
        self,
        x: np.ndarray | float,
        y: np.ndarray | float,
        theta: np.ndarray | float,
        length: float = DEFAULT_CONFIG.sole_length,
        width: float = DEFAULT_CONFIG.sole_width,
    ) -> np.ndarray:
        """Return True where a sole rectangle is collision-free (batched over broadcast x, y, theta).

        Args:
            x: Sole centre x [m].
            y: Sole centre y [m].
            theta: Sole heading [rad].
            length: Sole length [m].
            width: Sole width [m].

        Returns:
            Boolean array of the broadcast shape; False where the sole touches an occupied cell (with the
            one-cell safety dilation) or leaves the map.

        """
        bx, by, bt = np.broadcast_arrays(
            np.asarray(x, dtype=np.float64),
            np.asarray(y, dtype=np.float64),
            np.asarray(theta, dtype=np.float64),
        )
        shape = bx.shape
        bx, by, bt = bx.ravel(), by.ravel(), bt.ravel()
        return self._free_cs(bx, by, np.cos(bt), np.sin(bt), length, width).reshape(shape)

    def _free_cs(
        self, x: np.ndarray, y: np.ndarray, c: np.ndarray, s: np.ndarray, length: float, width: float
    ) -> np.ndarray:
        res = self._res
        ix = np.floor((x - self._origin[0]) / res).astype(np.intp)
        iy = np.floor((y - self._origin[1]) / res).astype(np.intp)
        rows, cols = self._occ.shape
        inside = (ix >= 0) & (iy >= 0) & (ix < cols) & (iy < rows)
        out = np.zeros(x.shape, dtype=bool)
        if not inside.any():
            return out
        clear = self._clearance()
        # Quick accept: nothing dilated-occupied within reach of the sole's farthest sample.
        reach = 0.5 * math.hypot(length, width) + 2.0 * res
        cl = np.zeros(x.shape)
        cl[inside] = clear[iy[inside], ix[inside]]
        quick = cl > reach
        out[quick] = True
        rest = np.flatnonzero(inside & ~quick)
        if rest.size:
            pts = self._sole_samples(length, width)
            cr, sr = c[rest, None], s[rest, None]
            px = x[rest, None] + cr * pts[0] - sr * pts[1]
            py = y[rest, None] + sr * pts[0] + cr * pts[1]
            jx = np.floor((px - self._origin[0]) / res).astype(np.intp)
            jy = np.floor((py - self._origin[1]) / res).astype(np.intp)
            ok = (jx >= 0) & (jy >= 0) & (jx < cols) & (jy < rows)
            dil = self._dilated()
            hit = np.ones(px.shape, dtype=bool)
            hit[ok] = dil[jy[ok], jx[ok]]
            out[rest] = ~hit.any(axis=1)
        return out

    def _distance_field(self, goal_xy: tuple[float, float], passage: float) -> tuple[np.ndarray, float]:
        """Return an 8-connected Dijkstra distance field [m] to the goal and its cell size [m].

        The field runs through cells farther than ``passage`` [m] from every occupied cell (and the map
        edge), since the midpoint between two soles cannot pass closer to a wall than about half a sole
        length; cells within ``passage`` of the goal are let in so the goal always connects. Cells outside
        the field take the value of the nearest field cell minus the distance to it, so there is no cheap
        "hole" for a weighted search to dive into. Large maps are coarsened first (a coarse cell belongs
        to the field when any of its cells does, keeping the distances optimistic) to stay near 250k cells.
        Cells cut off from the goal are inf.
        """
        key = ("field", goal_xy, round(passage, 9))
        hit = self._cache.get(key)
        if hit is not None:
            return hit  # type: ignore[return-value]
        res = self._res
        raw_free = ~self._occ
        clear = ndimage.distance_transform_edt(np.pad(raw_free, 1, constant_values=False))[1:-1, 1:-1] * res
        rows0, cols0 = raw_free.shape
        yy, xx = np.ogrid[0:rows0, 0:cols0]
        near_goal = (
            np.hypot(
                self._origin[0] + (xx + 0.5) * res - goal_xy[0],
                self._origin[1] + (yy + 0.5) * res - goal_xy[1],
            )
            <= passage + res
        )
        free = (clear > passage) | (raw_free & near_goal)
        k = max(1, math.ceil(math.sqrt(self._occ.size / 250_000)))
        if k > 1:
            pad = np.zeros((-(-rows0 // k) * k, -(-cols0 // k) * k), dtype=bool)
            pad[:rows0, :cols0] = free
            free = pad.reshape(pad.shape[0] // k, k, pad.shape[1] // k, k).any(axis=(1, 3))
        cell = res * k
        rows, cols = free.shape
        gx = int(np.clip(math.floor((goal_xy[0] - self._origin[0]) / cell), 0, cols - 1))
        gy = int(np.clip(math.floor((goal_xy[1] - self._origin[1]) / cell), 0, rows - 1))
        nodes = free.copy()
        nodes[gy, gx] = True
        n = int(nodes.sum())
        index = np.full((rows, cols), -1, dtype=np.int64)
        index[nodes] = np.arange(n)
        src: list[np.ndarray] = []
        dst: list[np.ndarray] = []
        wts: list[np.ndarray] = []
        for dr, dc, w in ((0, 1, 1.0), (1, 0, 1.0), (1, 1, math.sqrt(2.0)), (1, -1, math.sqrt(2.0))):
            a = index[0 : rows - dr, max(0, -dc) : cols - max(0, dc)]
            b = index[dr:rows, max(0, dc) : cols + min(0, dc)]
            m = (a >= 0) & (b >= 0)
            src.append(a[m])
            dst.append(b[m])
            wts.append(np.full(int(m.sum()), w * cell))
        graph = coo_matrix(
            (np.concatenate(wts), (np.concatenate(src), np.concatenate(dst))), shape=(n, n)
        ).tocsr()
        dist = dijkstra(graph, directed=False, indices=int(index[gy, gx]))
        fld = np.full((rows, cols), np.inf)
        fld[nodes] = dist
        if not nodes.all():
            gap, (iy, ix) = ndimage.distance_transform_edt(~nodes, return_indices=True)
            fld = np.where(nodes, fld, np.maximum(fld[iy, ix] - gap * cell, 0.0))
        fld.setflags(write=False)
        fields_cached = [c for c in self._cache if isinstance(c, tuple) and c[0] == "field"]
        if len(fields_cached) >= 16:  # keep per-goal fields from piling up in long-lived maps
            for c in fields_cached:
                del self._cache[c]
        self._cache[key] = (fld, cell)
        return fld, cell

    def _foot_components(self, radius: float, half_width: float) -> np.ndarray:
        """Label cells that sole centres can reach by chains of jumps no longer than ``2 * radius``.

        A sole contains the disc of radius ``half_width`` around its centre, so no free sole centre lies
        in a cell closer than ``half_width - res*sqrt(2)`` to a raw-occupied cell (or the map edge). Growing
        the remaining cells by ``radius`` and labelling the result connects every pair of centres within
        ``2 * radius``: different labels prove that no footstep chain joins two cells.
        """
        key = ("components", round(radius, 9), round(half_width, 9))
        lab = self._cache.get(key)
        if lab is None:
            res = self._res
            padded = np.pad(~self._occ, 1, constant_values=False)  # outside the map is occupied
            clear = ndimage.distance_transform_edt(padded)[1:-1, 1:-1] * res
            centres = clear > half_width - res * math.sqrt(2.0)
            if not centres.any():
                lab = np.zeros(centres.shape, dtype=np.int32)
            else:
                grown = ndimage.distance_transform_edt(~centres) * res <= radius
                lab, _ = ndimage.label(grown, structure=np.ones((3, 3), bool))
            self._cache[key] = lab
        return lab  # type: ignore[return-value]

    def __repr__(self) -> str:
        return (
            f"GridMap(shape={self.shape}, resolution={self._res}, origin={self._origin}, "
            f"occupied={int(self._occ.sum())})"
        )
