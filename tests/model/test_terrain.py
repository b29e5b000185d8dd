"""Terrain: the ground height by hand, against what MuJoCo collides with, as its patches follow, and bad configs."""

import copy

import mujoco
import numpy as np
import pytest

from biped.core.robots import BUILTIN_ROBOT, get_robot
from biped.model.scene import ground_reach, load_scene
from biped.model.terrain import FLOOR_GEOM, TILE_PREFIX, Terrain, TerrainConfig, patch_radius, slope_quat_wxyz
from biped.task.config import default_config

TAN5 = np.tan(np.deg2rad(5.0))


def _terrain(n=1, seed=0, **cfg):
    cfg = TerrainConfig(**cfg)
    terrain = Terrain(cfg, n, np.random.default_rng(seed), ground_reach(get_robot(BUILTIN_ROBOT)))
    base = load_scene(terrain=cfg, robot=get_robot(BUILTIN_ROBOT))
    models = [copy.copy(base) for _ in range(n)]
    terrain.apply(models)
    return terrain, models


def _ray_heights(model, points):
    """Heights [m] of the first surface a ray straight down meets at ``(k, 2)`` points (MuJoCo's own geometry)."""
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    geom = np.zeros(1, np.int32)
    return np.array([5.0 - mujoco.mj_ray(model, data, np.array([x, y, 5.0]), np.array([0.0, 0.0, -1.0]), None, 1, -1,
                                         geom) for x, y in points])


def test_flat_terrain_adds_nothing_and_is_at_zero():
    model = load_scene(terrain=TerrainConfig(), robot=get_robot(BUILTIN_ROBOT))
    assert not any(model.geom(i).name.startswith(TILE_PREFIX) for i in range(model.ngeom))
    terrain = Terrain(TerrainConfig(), 3, np.random.default_rng(0), 1.0)
    np.testing.assert_array_equal(terrain.height(np.ones((3, 2))), np.zeros(3))
    assert not terrain.needs_own_models()


def test_slope_height_is_the_plane_rising_towards_its_direction():
    terrain, _ = _terrain(slope_deg=(5.0, 5.0), kind="slope", slope_direction=np.pi / 2)
    assert terrain.height(np.array([[2.0, 1.0]]))[0] == pytest.approx(TAN5 * 1.0)  # rises along +y only
    assert terrain.height(np.array([[2.0, -1.0]]))[0] == pytest.approx(-TAN5)


@pytest.mark.parametrize("phi", [0.0, 0.7, np.pi, -2.0])
def test_the_floor_orientation_has_the_slope_normal(phi):
    theta = np.deg2rad(7.0)
    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, slope_quat_wxyz(theta, phi))
    normal = np.array([-np.tan(theta) * np.cos(phi), -np.tan(theta) * np.sin(phi), 1.0])
    np.testing.assert_allclose(R.reshape(3, 3)[:, 2], normal / np.linalg.norm(normal), atol=1e-12)


def test_steps_are_a_checkerboard_with_the_origin_square_at_zero_and_vertical_edges():
    terrain, _ = _terrain(kind="steps", step_height=0.02, tile=1.0)
    heights = terrain.height(np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [-2.0, 1.0], [0.2, 0.3],
                                       [0.49, 0.0], [0.51, 0.0]]))
    np.testing.assert_allclose(heights, [0.0, 0.02, 0.0, 0.02, 0.0, 0.0, 0.02])


def test_a_step_height_range_draws_each_robots_height_and_the_tiles_take_it():
    terrain, models = _terrain(n=4, seed=2, kind="steps", step_height=0.04, step_height_min=0.0, tile=1.0)
    h = terrain.step_heights
    assert (h >= 0.0).all() and (h <= 0.04).all() and len(np.unique(h)) == 4
    raised = np.tile([[1.0, 0.0]], (4, 1))  # a raised square of the checkerboard, for each robot
    np.testing.assert_allclose(terrain.height(raised), h)
    for i, model in enumerate(models):  # what MuJoCo collides with: each robot's own height
        np.testing.assert_allclose(_ray_heights(model, [(1.0, 0.0), (2.0, 0.0)]), [h[i], 0.0], atol=1e-9)
    fixed, _ = _terrain(n=3, kind="steps", step_height=0.03)
    np.testing.assert_allclose(fixed.step_heights, 0.03)
    with pytest.raises(ValueError, match="step_height_min must be <= step_height"):
        TerrainConfig(kind="steps", step_height=0.02, step_height_min=0.03)


def test_rough_heights_lie_in_range_and_follow_the_seed():
    a, _ = _terrain(kind="rough", rough_height=0.03, seed=1)
    b, _ = _terrain(kind="rough", rough_height=0.03, seed=1)
    np.testing.assert_array_equal(a.rough, b.rough)
    assert a.rough.min() >= 0.0 and a.rough.max() <= 0.03 and a.rough.std() > 0.005


def _points_near(centre, radius, rng, size, edge_tile):
    """Points within ``radius`` of ``centre``, away from the tiles' edges (where a ray may meet either side)."""
    p = centre + rng.uniform(-radius, radius, size=(4 * size, 2))
    p = p[np.linalg.norm(p - centre, axis=1) <= radius]
    if edge_tile:
        frac = np.abs(p / edge_tile - np.round(p / edge_tile))
        p = p[(np.abs(frac - 0.5) > 0.01).all(axis=1)]
    return p[:size]


@pytest.mark.parametrize("kind, edge", [("slope", None), ("steps", 1.0), ("rough", 0.25)])
def test_what_mujoco_collides_with_is_the_height_the_task_reads_wherever_the_robot_goes(kind, edge):
    terrain, (model,) = _terrain(kind=kind, slope_direction=0.7)
    rng = np.random.default_rng(3)
    for trunk in ([0.0, 0.0], [7.3, -4.1], [-25.6, 13.2]):  # the patches follow the trunk (a reset, then a walk)
        terrain.follow(np.array([trunk]), force=np.allclose(trunk, 0.0))
        points = _points_near(np.array(trunk), terrain.reach, rng, 40, edge)
        np.testing.assert_allclose(_ray_heights(model, points), terrain.height(points[None])[0], atol=1e-9)


def test_a_patch_moves_by_whole_squares_only_when_the_trunk_enters_another():
    terrain, (model,) = _terrain(kind="steps", tile=1.0)
    first = model.geom(f"{TILE_PREFIX}steps_0").id
    before = model.geom_pos[first].copy()
    terrain.follow(np.array([[0.4, -0.4]]))  # still the origin's square
    np.testing.assert_array_equal(model.geom_pos[first], before)
    terrain.follow(np.array([[0.6, 0.0]]))
    np.testing.assert_allclose(model.geom_pos[first, :2], before[:2] + [1.0, 0.0])
    assert patch_radius(1.0, terrain.reach) >= int(np.ceil(terrain.reach))


def test_a_tiled_ground_moves_the_floor_out_of_reach_and_a_slope_tilts_it():
    steps, (m_steps,) = _terrain(kind="steps")
    slope, (m_slope,) = _terrain(kind="slope", slope_direction=0.0)
    assert m_steps.geom_pos[m_steps.geom(FLOOR_GEOM).id, 2] < -1.0
    np.testing.assert_allclose(m_slope.geom_quat[m_slope.geom(FLOOR_GEOM).id], slope_quat_wxyz(np.deg2rad(5.0), 0.0))


def test_mixed_terrain_gives_robots_their_own_ground():
    terrain, models = _terrain(n=8, kind="mixed", slope_direction=None)
    assert len(set(terrain.kinds.tolist())) > 1 and terrain.needs_own_models()
    with pytest.raises(ValueError, match="its own model"):
        terrain.apply([models[0]] * 8)


def test_a_robot_collides_only_with_its_own_kinds_tiles():
    terrain, models = _terrain(n=8, kind="mixed", slope_direction=None)
    sole = models[0].geom_contype[models[0].geom_bodyid != 0].max()
    assert set(terrain.kinds.tolist()) == {0, 1, 2, 3}  # flat, slope, steps, rough: every case below
    for kind, model in zip(terrain.kinds, models, strict=True):
        for tiled in ("steps", "rough"):
            tiles = [g for g in range(model.ngeom) if model.geom(g).name.startswith(f"{TILE_PREFIX}{tiled}_")]
            # the soles' terrain bit meets these tiles' conaffinity only on the robot's own tiled kind
            touched = {bool(sole & model.geom_conaffinity[g]) for g in tiles}
            assert touched == {("flat", "slope", "steps", "rough")[kind] == tiled}


def test_bad_terrain_configs_are_one_line_errors():
    with pytest.raises(ValueError, match="kind must be one of"):
        TerrainConfig(kind="lava")
    with pytest.raises(ValueError, match="low <= high"):
        TerrainConfig(slope_deg=(5.0, 1.0))
    with pytest.raises(ValueError, match="tile"):
        TerrainConfig(tile=float("nan"))
    with pytest.raises(ValueError, match="rough_tile"):
        TerrainConfig(rough_tile=0.0)


def test_configs_of_the_heightfield_terrain_still_load():
    cfg = default_config(BUILTIN_ROBOT, terrain={"kind": "steps", "extent": 10.0, "cell": 0.25})
    assert cfg.terrain == TerrainConfig(kind="steps")
    for bad in ("junk", float("nan"), -1.0):
        with pytest.raises(ValueError, match="task.terrain.cell .*must be a positive number"):
            default_config(BUILTIN_ROBOT, terrain={"kind": "steps", "cell": bad})
