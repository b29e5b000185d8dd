r"""Terrain: slopes, step fields and rough ground as exact geometry, and the ground height under a point.

Each robot has its own ground (its own ``MjModel`` copy holds it), drawn from :class:`TerrainConfig`:

=========  ===============================================================================================
``flat``   the floor plane
``slope``  the floor plane tilted through the origin, rising at ``slope_deg`` towards ``slope_direction``:
           :math:`h(x, y) = \tan\theta \, (x \cos\phi + y \sin\phi)`
``steps``  a checkerboard of ``tile`` [m] squares centred on multiples of ``tile``, every other one
           ``step_height`` [m] higher; the square under the origin is at 0
``rough``  squares of ``rough_tile`` [m] at uniform random heights in ``[0, rough_height]`` [m]
           (repeating every :data:`ROUGH_PERIOD` squares)
``mixed``  each robot draws one of the four kinds (training)
=========  ===============================================================================================

Why exact geometry: a MuJoCo heightfield meets a box sole with one contact per triangular prism, so
on cells as large as the sole a slope or even a flat field holds the foot at one or two points,
and a policy that walks on the plane falls there (docs/task.md, *Terrain*). Here a slope is a plane, and
a square is a box whose top is the square: the contacts are the ones a floor gives.

Steps and rough ground are a *patch* of box tiles that follows its robot: it covers every point within
the robot's reach (``reach`` [m], from its size) of the square under the trunk and is moved by whole
squares when the trunk enters another square (:meth:`Terrain.follow`), its tiles taking the heights of
the squares they move to. The ground under the feet never changes by a move, and it covers every place
the robot can walk to, however far. Only the soles collide with the tiles (:data:`_TERRAIN_BIT`; a fall
is seen by the trunk's height above the ground), and only with their own kind's (``mixed`` holds both patches); the
floor plane is moved out of reach under them.

:meth:`Terrain.height` is the one definition of the ground height that the task's rewards, its height
input, its fall detection, its resets and the analysis use.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from biped.core.validate import Bound, check_fields

if TYPE_CHECKING:
    import mujoco

#: Terrain kinds, in the order ``mixed`` draws from.
TERRAIN_KINDS = ("flat", "slope", "steps", "rough")
#: Name of the floor plane in every scene.
FLOOR_GEOM = "floor"
#: Prefix of the tile geoms of a kind (``terrain_steps_0``, ...).
TILE_PREFIX = "terrain_"
#: The tiled kinds and the config field that holds each one's square size.
TILED = {"steps": "tile", "rough": "rough_tile"}
#: ``rough`` heights repeat every so many squares in x and y.
ROUGH_PERIOD = 64
#: Collision bit shared by the tiles and the soles only (no scene uses it for anything else: a sole touches
#: the tiles and nothing more than it did).
_TERRAIN_BIT = 8
#: Depth the floor plane or an unused tile is moved to, out of reach of the robot [m].
_HIDDEN = 10.0
#: Half height of a tile box [m]: deeper than any sole sinks, so a tile is never passed through.
_TILE_HALF_HEIGHT = 0.1


@dataclass(frozen=True)
class TerrainConfig:
    """What ground the robots walk on.

    Attributes:
        kind: one of :data:`TERRAIN_KINDS` or ``"mixed"``.
        slope_deg: range of the slope angle [deg] (drawn per robot).
        slope_direction: direction of ascent in the world frame [rad]; None: uniform per robot.
        step_height: height of the raised squares of ``steps`` [m]; with ``step_height_min``, the largest.
        step_height_min: draw each ``steps`` robot's height uniform in [this, ``step_height``] [m] (None: fixed).
        tile: side of a ``steps`` square [m].
        rough_height: largest height of a ``rough`` square [m].
        rough_tile: side of a ``rough`` square [m].
    """

    kind: str = "flat"
    slope_deg: tuple[float, float] = (5.0, 5.0)
    slope_direction: float | None = 0.0
    step_height: float = 0.02
    step_height_min: float | None = None
    tile: float = 1.0
    rough_height: float = 0.02
    rough_tile: float = 0.25

    BOUNDS: ClassVar[dict[str, Bound]] = {
        "slope_deg": Bound(0.0, 30.0), "slope_direction": Bound(-10.0, 10.0), "step_height": Bound(0.0, 0.5),
        "step_height_min": Bound(0.0, 0.5),
        "tile": Bound(0.05, 10.0), "rough_height": Bound(0.0, 0.5), "rough_tile": Bound(0.05, 10.0),
    }
    #: Keys of configs written before the terrain was exact geometry (the heightfield's size and cells): read
    #: and ignored, so that old runs and policies load.
    LEGACY_KEYS: ClassVar[tuple[str, ...]] = ("extent", "cell")

    def __post_init__(self) -> None:
        check_fields(self)
        if self.kind not in (*TERRAIN_KINDS, "mixed"):
            raise ValueError(f"TerrainConfig.kind must be one of {(*TERRAIN_KINDS, 'mixed')}, got {self.kind!r}")
        if self.slope_deg[0] > self.slope_deg[1]:
            raise ValueError(f"TerrainConfig.slope_deg must satisfy low <= high, got {self.slope_deg}")
        if self.step_height_min is not None and self.step_height_min > self.step_height:
            raise ValueError(f"TerrainConfig.step_height_min must be <= step_height = {self.step_height}, "
                             f"got {self.step_height_min}")

    def tiled_kinds(self) -> tuple[str, ...]:
        """The tiled kinds (:data:`TILED`) a scene of this config needs tiles for."""
        if self.kind == "mixed":
            return tuple(TILED)
        return (self.kind,) if self.kind in TILED else ()


def patch_radius(tile: float, reach: float) -> int:
    r"""Squares of a patch on each side of its centre square: :math:`\lceil r / s \rceil + 1`.

    The trunk stays within half a square of the centre's middle (:meth:`Terrain.follow`), so the patch covers
    every point within ``reach`` [m] of the trunk.
    """
    return int(np.ceil(reach / tile)) + 1


def _patch(cfg: TerrainConfig, kind: str, reach: float) -> tuple[float, np.ndarray]:
    """A tiled kind's square size [m] and its patch's ``(n, 2)`` integer square offsets, row by row."""
    size = getattr(cfg, TILED[kind])
    radius = patch_radius(size, reach)
    side = np.arange(-radius, radius + 1)
    return size, np.stack(np.meshgrid(side, side, indexing="ij"), axis=-1).reshape(-1, 2)


def add_terrain(mj_spec: mujoco.MjSpec, cfg: TerrainConfig, foot_bodies: tuple[str, ...], reach: float) -> None:
    """Add the tile patches ``cfg`` needs (placed per robot by :meth:`Terrain.apply`); only the soles touch them.

    ``reach``: how far [m] a sole can be from the trunk's ground point (sizes the patches).
    """
    import mujoco

    if cfg.kind == "flat":
        return
    if cfg.tiled_kinds():
        # the world body's bounding-volume tree is built at compile time, where the tiles are not: test its
        # geoms one by one (the tiles' own bounds move with them)
        mj_spec.option.disableflags |= mujoco.mjtDisableBit.mjDSBL_MIDPHASE
    for kind in cfg.tiled_kinds():
        size, offsets = _patch(cfg, kind, reach)
        for k, (i, j) in enumerate(offsets):
            geom = mj_spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, name=f"{TILE_PREFIX}{kind}_{k}",
                                              size=[0.5 * size, 0.5 * size, _TILE_HALF_HEIGHT],
                                              pos=[size * i, size * j, -_HIDDEN], rgba=[0.6, 0.6, 0.65, 1])
            geom.contype, geom.conaffinity = 0, _TERRAIN_BIT
    for link in foot_bodies:
        for foot in mj_spec.body(link).geoms:
            foot.contype |= _TERRAIN_BIT


def slope_quat_wxyz(theta: float, phi: float) -> np.ndarray:
    r"""The floor's orientation (wxyz) for a slope of ``theta`` [rad] rising towards ``phi`` [rad].

    A rotation by θ about :math:`(\sin\phi, -\cos\phi, 0)` takes the floor's normal :math:`z` to
    :math:`(-\tan\theta\cos\phi, -\tan\theta\sin\phi, 1) / \lVert\cdot\rVert`, the normal of ``h``.
    """
    s = np.sin(0.5 * theta)
    return np.array([np.cos(0.5 * theta), np.sin(phi) * s, -np.cos(phi) * s, 0.0])


class Terrain:
    """The ground of ``num_envs`` robots: per-robot kinds and parameters, written into their models.

    ``reach`` [m]: how far a sole can be from the trunk's ground point (sizes the tile patches).
    """

    def __init__(self, cfg: TerrainConfig, num_envs: int, rng: np.random.Generator, reach: float) -> None:

        self.cfg = cfg
        self.num_envs = num_envs
        self.reach = reach
        kind = TERRAIN_KINDS.index(cfg.kind) if cfg.kind != "mixed" else -1
        self.kinds = rng.integers(0, len(TERRAIN_KINDS), num_envs) if kind < 0 else np.full(num_envs, kind)
        self.slope = np.zeros((num_envs, 2))  # (θ [rad], φ [rad]) of the slope robots
        self.step_heights = np.full(num_envs, cfg.step_height)  # [m], the steps robots' raised squares
        # [m], the rough robots' squares (none held unless the config has rough ground)
        self.rough = np.zeros((num_envs if "rough" in cfg.tiled_kinds() else 0, ROUGH_PERIOD, ROUGH_PERIOD))
        for i, k in enumerate(self.kinds):
            if TERRAIN_KINDS[k] == "slope":
                theta = np.deg2rad(rng.uniform(*cfg.slope_deg))
                phi = rng.uniform(-np.pi, np.pi) if cfg.slope_direction is None else cfg.slope_direction
                self.slope[i] = theta, phi
            elif TERRAIN_KINDS[k] == "steps" and cfg.step_height_min is not None:
                self.step_heights[i] = rng.uniform(cfg.step_height_min, cfg.step_height)
            elif TERRAIN_KINDS[k] == "rough":
                self.rough[i] = rng.uniform(0.0, cfg.rough_height, size=(ROUGH_PERIOD, ROUGH_PERIOD))
        self._offsets = {kind: _patch(cfg, kind, reach)[1] for kind in cfg.tiled_kinds()}
        #: each robot's patch centre square (integer x, y) per tiled kind
        self.centre = {kind: np.zeros((num_envs, 2), dtype=np.int64) for kind in self._offsets}
        self._models: list[mujoco.MjModel] = []
        self._tile_ids: dict[str, np.ndarray] = {}

    def needs_own_models(self) -> bool:
        """Whether each robot needs its own model (every ground but a flat one is placed per robot)."""
        return self.cfg.kind != "flat"

    # -- heights ----------------------------------------------------------------------------------------
    def _square_heights(self, kind: str, ij: np.ndarray, rows: np.ndarray) -> np.ndarray:
        """Heights [m] of the squares ``ij`` (``(..., 2)`` integers) of ``kind``, of robots ``rows`` (broadcast)."""
        if kind == "steps":
            return self.step_heights[rows] * ((ij[..., 0] + ij[..., 1]) % 2)
        return self.rough[rows, ij[..., 0] % ROUGH_PERIOD, ij[..., 1] % ROUGH_PERIOD]

    def height(self, p_world_xy: np.ndarray, rows: slice | np.ndarray = slice(None)) -> np.ndarray:
        """Ground height [m] under ``(n, 2)`` or ``(n, k, 2)`` points of the robots ``rows``."""
        p = np.asarray(p_world_xy, dtype=np.float64)
        out = np.zeros(p.shape[:-1])
        if self.cfg.kind == "flat":
            return out
        ids = np.arange(self.num_envs)[rows]
        r = ids.reshape((-1,) + (1,) * (p.ndim - 2))
        kinds = np.broadcast_to(self.kinds[r], out.shape)
        theta, phi = self.slope[r, 0], self.slope[r, 1]
        plane = np.tan(theta) * (p[..., 0] * np.cos(phi) + p[..., 1] * np.sin(phi))
        out = np.where(kinds == TERRAIN_KINDS.index("slope"), plane, out)
        for kind, size in ((k, getattr(self.cfg, f)) for k, f in TILED.items() if k in self._offsets):
            ij = np.round(p / size).astype(np.int64)
            out = np.where(kinds == TERRAIN_KINDS.index(kind),
                           self._square_heights(kind, ij, np.broadcast_to(r, out.shape)), out)
        return out

    # -- the models -------------------------------------------------------------------------------------
    def apply(self, models: list[mujoco.MjModel]) -> None:
        """Place each robot's floor and tiles in its model (one model per robot unless the ground is flat)."""
        import mujoco

        if self.cfg.kind == "flat":
            return
        if len(models) != self.num_envs or len({id(m) for m in models}) != self.num_envs:
            raise ValueError("Terrain.apply: every robot needs its own model")
        self._models = models
        m = models[0]
        floor = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, FLOOR_GEOM)
        if floor < 0:
            raise ValueError(f"Terrain.apply: the scene has no geom named {FLOOR_GEOM!r}")
        self._tile_ids = {kind: np.array([mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f"{TILE_PREFIX}{kind}_{k}")
                                          for k in range(len(offsets))]) for kind, offsets in self._offsets.items()}
        for kind, ids in self._tile_ids.items():
            if (ids < 0).any():
                raise ValueError(f"Terrain.apply: the scene has no {kind} tiles for this config")
        placed = np.concatenate([[floor], *self._tile_ids.values()]).astype(np.int64)
        for i, model in enumerate(models):
            model.geom_sameframe[placed] = 0  # posed per robot at run time: not folded into the world's frame
            kind = TERRAIN_KINDS[self.kinds[i]]
            model.geom_pos[floor] = (0.0, 0.0, -_HIDDEN if kind in TILED else 0.0)
            model.geom_quat[floor] = slope_quat_wxyz(*self.slope[i]) if kind == "slope" else (1.0, 0.0, 0.0, 0.0)
            for tiled, tiles in self._tile_ids.items():
                # another kind's tiles stay out of reach (:meth:`follow`): out of the collision search too, so the
                # physics tests no sole against them (the same contacts, less work)
                model.geom_conaffinity[tiles] = _TERRAIN_BIT if tiled == kind else 0
        self.follow(np.zeros((self.num_envs, 2)), force=True)

    def follow(self, p_world_trunk_xy: np.ndarray, rows: slice | np.ndarray = slice(None), force: bool = False) -> None:
        """Move the tile patches of robots ``rows`` whose trunk (``(n, 2)`` [m]) entered another square.

        The tiles take the heights of the squares they move to: the ground within the patch is the same
        before and after. ``force``: place every patch (a reset). A patch's place is a function of the trunk's
        position when it was last followed, so a restored state needs only ``follow(..., force=True)``.
        """
        if not self._tile_ids:
            return
        ids = np.arange(self.num_envs)[rows]
        for kind, tiles in self._tile_ids.items():
            size = getattr(self.cfg, TILED[kind])
            square = np.round(np.asarray(p_world_trunk_xy, dtype=np.float64) / size).astype(np.int64)
            moved = np.flatnonzero(force | (square != self.centre[kind][ids]).any(axis=1))
            for n in moved:
                i = ids[n]
                self.centre[kind][i] = square[n]
                ij = square[n] + self._offsets[kind]
                pos = self._models[i].geom_pos
                pos[tiles, :2] = ij * size
                if TERRAIN_KINDS[self.kinds[i]] == kind:
                    pos[tiles, 2] = self._square_heights(kind, ij, np.full(len(ij), i)) - _TILE_HALF_HEIGHT
                else:
                    pos[tiles, 2] = -_HIDDEN
