r"""Terrain: slopes, step fields and rough ground as one MuJoCo heightfield, and the ground height under a point.

Flat terrain is the scene's floor plane alone. Any other kind adds one heightfield geom named
``terrain`` over ``[-extent, extent]²`` (cells of ``cell`` [m]) and lowers the floor plane out of reach:
beyond the field there is no ground, and a robot that walks off it falls. Each robot has its own ground
(its own ``MjModel`` copy holds its heightfield), drawn from :class:`TerrainConfig`:

=========  ===============================================================================================
``flat``   the floor plane (in a scene with terrain: a heightfield of zeros)
``slope``  a plane through the origin rising at ``slope_deg`` towards ``slope_direction``:
           :math:`h(x, y) = \tan\theta \, (x \cos\phi + y \sin\phi)`
``steps``  a checkerboard of ``tile`` [m] squares, every other one ``step_height`` [m] higher; the
           square under the origin is at 0
``rough``  squares of ``rough_tile`` [m] at uniform random heights in ``[0, rough_height]`` [m]
``mixed``  each robot draws one of the four kinds (training)
=========  ===============================================================================================

:meth:`Terrain.height` is the one definition of the ground height that the task's height input, its fall
detection and its resets use; it reads the same grid the heightfield was built from (bilinear within a cell,
as MuJoCo's triangles are exact for slopes and differ from it only within the cells at a step's edge).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import mujoco
import numpy as np

from biped.core.validate import POSITIVE, Bound, check_fields

#: Terrain kinds, in the order ``mixed`` draws from.
TERRAIN_KINDS = ("flat", "slope", "steps", "rough")
#: Name of the heightfield geom and asset in a scene with terrain.
TERRAIN_GEOM = "terrain"
#: Collision bit shared by the heightfield and the soles only: the other links pass through it (a fall is
#: seen by the trunk's height above the ground), which keeps the terrain's cost to the two feet.
_TERRAIN_BIT = 4
#: Depth the floor plane of a scene with terrain is lowered to, out of reach of the robot [m].
_HIDDEN = 10.0


@dataclass(frozen=True)
class TerrainConfig:
    """What ground the robots walk on.

    Attributes:
        kind: one of :data:`TERRAIN_KINDS` or ``"mixed"``.
        slope_deg: range of the slope angle [deg] (drawn per robot).
        slope_direction: direction of ascent in the world frame [rad]; None: uniform per robot.
        step_height: height of the raised squares of ``steps`` [m].
        tile: side of a ``steps`` square [m].
        rough_height: largest height of a ``rough`` square [m].
        rough_tile: side of a ``rough`` square [m].
        extent: the heightfield covers ``[-extent, extent]`` in x and y [m].
        cell: heightfield resolution [m].
    """

    kind: str = "flat"
    slope_deg: tuple[float, float] = (5.0, 5.0)
    slope_direction: float | None = 0.0
    step_height: float = 0.02
    tile: float = 1.0
    rough_height: float = 0.02
    rough_tile: float = 0.25
    extent: float = 10.0
    cell: float = 0.1

    BOUNDS: ClassVar[dict[str, Bound]] = {
        "slope_deg": Bound(0.0, 30.0), "slope_direction": Bound(-10.0, 10.0), "step_height": Bound(0.0, 0.5),
        "tile": POSITIVE, "rough_height": Bound(0.0, 0.5), "rough_tile": POSITIVE,
        "extent": Bound(0.5, 100.0), "cell": Bound(0.005, 1.0),
    }

    def __post_init__(self) -> None:
        check_fields(self)
        if self.kind not in (*TERRAIN_KINDS, "mixed"):
            raise ValueError(f"TerrainConfig.kind must be one of {(*TERRAIN_KINDS, 'mixed')}, got {self.kind!r}")
        if self.slope_deg[0] > self.slope_deg[1]:
            raise ValueError(f"TerrainConfig.slope_deg must satisfy low <= high, got {self.slope_deg}")
        if 2.0 * self.extent / self.cell > 2000:
            raise ValueError(f"TerrainConfig: extent {self.extent:g} m at cell {self.cell:g} m exceeds 2000 cells "
                             "a side")

    @property
    def elevation_range(self) -> tuple[float, float]:
        """The lowest and highest ground any robot can be drawn [m]: the heightfield's fixed span."""
        sloped = self.kind in ("slope", "mixed")
        reach = np.tan(np.deg2rad(self.slope_deg[1])) * self.extent * np.sqrt(2.0) if sloped else 0.0
        bumps = {"steps": self.step_height, "rough": self.rough_height}
        top = max([bumps.get(self.kind, 0.0)] if self.kind != "mixed" else list(bumps.values()))
        return -reach, reach + max(top, 1e-3)

    @property
    def cells(self) -> int:
        """Heightfield samples per side (odd, so that one sample sits on the origin)."""
        return 2 * round(self.extent / self.cell) + 1



def add_terrain(mj_spec: mujoco.MjSpec, cfg: TerrainConfig, foot_bodies: tuple[str, ...]) -> None:
    """Add the heightfield geom (flat, filled per robot by :meth:`Terrain.apply`) and lower the floor plane.

    Only the geoms of ``foot_bodies`` collide with the heightfield (:data:`_TERRAIN_BIT`); nothing changes for
    flat terrain.
    """
    if cfg.kind == "flat":
        return
    floor = next(g for g in mj_spec.worldbody.geoms if g.type == mujoco.mjtGeom.mjGEOM_PLANE)
    floor.pos = [0.0, 0.0, -_HIDDEN]
    n = cfg.cells
    low, high = cfg.elevation_range
    hfield = mj_spec.add_hfield(name=TERRAIN_GEOM, size=[cfg.extent, cfg.extent, high - low, 0.1], nrow=n, ncol=n)
    hfield.userdata = [-low / (high - low)] * (n * n)
    geom = mj_spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_HFIELD, hfieldname=TERRAIN_GEOM, name=TERRAIN_GEOM)
    geom.pos = [0.0, 0.0, low]  # the world body's geoms are placed once, at compile time
    geom.contype, geom.conaffinity = 0, _TERRAIN_BIT
    geom.friction = floor.friction
    for link in foot_bodies:
        for foot in mj_spec.body(link).geoms:
            foot.contype |= _TERRAIN_BIT


class Terrain:
    """The ground of ``num_envs`` robots: per-robot height grids, written into their models' heightfields."""

    def __init__(self, cfg: TerrainConfig, num_envs: int, rng: np.random.Generator) -> None:
        self.cfg = cfg
        self.num_envs = num_envs
        if cfg.kind == "flat":
            self.kinds = np.zeros(num_envs, dtype=np.int64)
            self.grids = np.zeros((0, 1, 1))
            return
        n = cfg.cells
        axis = (np.arange(n) - n // 2) * cfg.cell
        x, y = np.meshgrid(axis, axis)  # grid[row = y, col = x], MuJoCo's heightfield layout
        kind = TERRAIN_KINDS.index(cfg.kind) if cfg.kind != "mixed" else -1
        self.kinds = rng.integers(0, len(TERRAIN_KINDS), num_envs) if kind < 0 else np.full(num_envs, kind)
        self.grids = np.zeros((num_envs, n, n))
        for i, k in enumerate(self.kinds):
            if TERRAIN_KINDS[k] == "slope":
                theta = np.deg2rad(rng.uniform(*cfg.slope_deg))
                phi = rng.uniform(-np.pi, np.pi) if cfg.slope_direction is None else cfg.slope_direction
                self.grids[i] = np.tan(theta) * (x * np.cos(phi) + y * np.sin(phi))
            elif TERRAIN_KINDS[k] == "steps":
                parity = (np.round(x / cfg.tile) + np.round(y / cfg.tile)) % 2
                self.grids[i] = cfg.step_height * parity
            elif TERRAIN_KINDS[k] == "rough":
                m = int(np.ceil(2 * cfg.extent / cfg.rough_tile)) + 2
                heights = rng.uniform(0.0, cfg.rough_height, size=(m, m))
                ix = np.floor((x + cfg.extent) / cfg.rough_tile).astype(np.int64)
                iy = np.floor((y + cfg.extent) / cfg.rough_tile).astype(np.int64)
                self.grids[i] = heights[iy, ix]

    def apply(self, models: list[mujoco.MjModel]) -> None:
        """Write each robot's grid into its model's heightfield (models must be per robot unless all grids match)."""
        if self.cfg.kind == "flat":
            return
        low, high = self.cfg.elevation_range
        for i, m in enumerate(models):
            if i and models[i] is models[0] and not np.array_equal(self.grids[i], self.grids[0]):
                raise ValueError("Terrain.apply: robots with different ground share one model")
            m.hfield_data[:] = ((self.grids[i] - low) / (high - low)).ravel()

    def needs_own_models(self) -> bool:
        """Whether the robots' grounds differ (so each needs its own model)."""
        return self.cfg.kind != "flat" and not all(np.array_equal(g, self.grids[0]) for g in self.grids[1:])

    def height(self, p_world_xy: np.ndarray, rows: slice | np.ndarray = slice(None)) -> np.ndarray:
        """Ground height [m] under ``(n, 2)`` or ``(n, k, 2)`` points of the robots ``rows`` (off the field: edge's)."""
        p = np.asarray(p_world_xy, dtype=np.float64)
        if self.cfg.kind == "flat":
            return np.zeros(p.shape[:-1])
        grids = self.grids[rows]
        n = self.cfg.cells
        u = (p[..., 0] + self.cfg.extent) / self.cfg.cell
        v = (p[..., 1] + self.cfg.extent) / self.cfg.cell
        i0 = np.clip(np.floor(u).astype(np.int64), 0, n - 2)
        j0 = np.clip(np.floor(v).astype(np.int64), 0, n - 2)
        fu, fv = np.clip(u - i0, 0.0, 1.0), np.clip(v - j0, 0.0, 1.0)
        r = np.arange(len(grids)).reshape((-1,) + (1,) * (p.ndim - 2))
        return ((1 - fu) * (1 - fv) * grids[r, j0, i0] + fu * (1 - fv) * grids[r, j0, i0 + 1]
                + (1 - fu) * fv * grids[r, j0 + 1, i0] + fu * fv * grids[r, j0 + 1, i0 + 1])
