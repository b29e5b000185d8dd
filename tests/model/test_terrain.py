"""Terrain: the ground height against hand values and against MuJoCo's own heightfield, and bad configs."""

import copy

import mujoco
import numpy as np
import pytest

from biped.model.scene import load_scene
from biped.model.terrain import Terrain, TerrainConfig


def _terrain(n=1, seed=0, **cfg):
    cfg = TerrainConfig(**cfg)
    terrain = Terrain(cfg, n, np.random.default_rng(seed))
    models = [copy.copy(load_scene(terrain=cfg)) for _ in range(n)]
    terrain.apply(models)
    return terrain, models


def _ray_height(model, xy):
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    geom = np.zeros(1, np.int32)
    start, down = np.array([xy[0], xy[1], 5.0]), np.array([0.0, 0.0, -1.0])
    return 5.0 - mujoco.mj_ray(model, data, start, down, None, 1, -1, geom)


def test_flat_terrain_adds_nothing_and_is_at_zero():
    model = load_scene(terrain=TerrainConfig())
    assert model.nhfield == 0
    terrain = Terrain(TerrainConfig(), 3, np.random.default_rng(0))
    np.testing.assert_array_equal(terrain.height(np.ones((3, 2))), np.zeros(3))
    assert not terrain.needs_own_models()


def test_slope_height_is_the_plane_rising_towards_its_direction():
    terrain, _ = _terrain(slope_deg=(5.0, 5.0), kind="slope", slope_direction=np.pi / 2)
    p = np.array([[2.0, 1.0]])
    assert terrain.height(p)[0] == pytest.approx(np.tan(np.deg2rad(5.0)) * 1.0)  # rises along +y only
    assert terrain.height(np.array([[2.0, -1.0]]))[0] == pytest.approx(-np.tan(np.deg2rad(5.0)))


def test_steps_are_a_checkerboard_with_the_origin_square_at_zero():
    terrain, _ = _terrain(kind="steps", step_height=0.02, tile=1.0)
    heights = terrain.height(np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [-2.0, 1.0], [0.2, 0.3]]))
    np.testing.assert_allclose(heights, [0.0, 0.02, 0.0, 0.02, 0.0])


def test_rough_heights_lie_in_range_and_follow_the_seed():
    a, _ = _terrain(kind="rough", rough_height=0.03, seed=1)
    b, _ = _terrain(kind="rough", rough_height=0.03, seed=1)
    np.testing.assert_array_equal(a.grids, b.grids)
    assert a.grids.min() >= 0.0 and a.grids.max() <= 0.03 and a.grids.std() > 0.005


@pytest.mark.parametrize("kind, tolerance", [("slope", 1e-6), ("steps", 0.021), ("rough", 0.021)])
def test_the_heightfield_mujoco_collides_with_is_the_height_the_task_reads(kind, tolerance):
    terrain, (model,) = _terrain(kind=kind, slope_direction=0.7)
    points = np.random.default_rng(3).uniform(-9.0, 9.0, size=(40, 2))
    ray = np.array([_ray_height(model, p) for p in points])
    error = np.abs(ray - terrain.height(points[None])[0])
    assert error.max() <= tolerance  # steps and rough squares differ only within a cell of an edge
    assert np.median(error) < 1e-6


def test_mixed_terrain_gives_robots_their_own_ground():
    terrain, models = _terrain(n=8, kind="mixed", slope_direction=None)
    assert len(set(terrain.kinds.tolist())) > 1 and terrain.needs_own_models()
    with pytest.raises(ValueError, match="share one model"):
        terrain.apply([models[0]] * 8)


def test_bad_terrain_configs_are_one_line_errors():
    with pytest.raises(ValueError, match="kind must be one of"):
        TerrainConfig(kind="lava")
    with pytest.raises(ValueError, match="low <= high"):
        TerrainConfig(slope_deg=(5.0, 1.0))
    with pytest.raises(ValueError, match="2000 cells"):
        TerrainConfig(kind="steps", extent=50.0, cell=0.01)
    with pytest.raises(ValueError, match="cell"):
        TerrainConfig(cell=float("nan"))
