"""Tests of reference.footsteps.GridMap and its ROS map_server YAML files."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from reference.footsteps import (
    Footstep,
    GridMap,
)
from tests.reference.footsteps.geometry import raw_free

# --------------------------------------------------------------------------------------------------
# Grid maps
# --------------------------------------------------------------------------------------------------


def test_yaml_round_trip(tmp_path):
    rng = np.random.default_rng(3)
    occ = rng.random((37, 52)) < 0.2
    grid = GridMap.from_array(occ, 0.05, (-1.0, 2.5, 0.0))
    grid.save_yaml(tmp_path / "room.yaml")
    assert (tmp_path / "room.pgm").is_file()
    back = GridMap.from_yaml(tmp_path / "room.yaml")
    assert np.array_equal(back.occupancy, occ)
    assert back.resolution == pytest.approx(0.05)
    assert back.origin == pytest.approx((-1.0, 2.5, 0.0))


def test_yaml_image_orientation_and_relative_path(tmp_path, monkeypatch):
    img = np.full((40, 60), 254, np.uint8)  # 40 rows (y) x 60 columns (x)
    img[0:4, 50:54] = 0  # obstacle in the TOP-right corner of the image
    (tmp_path / "maps").mkdir()
    Image.fromarray(img, mode="L").save(tmp_path / "maps" / "corner.pgm")
    (tmp_path / "maps" / "corner.yaml").write_text(
        "image: corner.pgm\nresolution: 0.05\norigin: [-1.0, -1.0, 0.0]\nnegate: 0\n"
        "occupied_thresh: 0.65\nfree_thresh: 0.196\n"
    )
    monkeypatch.chdir(tmp_path)  # the image path must resolve against the YAML's folder
    grid = GridMap.from_yaml("maps/corner.yaml")
    assert grid.shape == (40, 60)
    # Image rows 0..3 are the top of the map: y in [-1 + 36*0.05, -1 + 40*0.05) = [0.8, 1.0).
    assert grid.occupied(-1.0 + 51 * 0.05, 0.9)
    assert not grid.occupied(-1.0 + 51 * 0.05, -0.9)  # the bottom-right corner is free
    assert grid.occupancy[38, 51] and not grid.occupancy[1, 51]
    assert not grid.soles_free(1.65, 0.85, 0.0) and grid.soles_free(0.0, 0.0, 0.0)


def test_yaml_negate_and_unknown(tmp_path):
    img = np.full((10, 10), 205, np.uint8)  # map_server "unknown" grey
    img[:, :5] = 0
    Image.fromarray(img, mode="L").save(tmp_path / "m.png")
    (tmp_path / "m.yaml").write_text("image: m.png\nresolution: 0.1\norigin: [0, 0, 0]\nnegate: 1\n")
    negated = GridMap.from_yaml(tmp_path / "m.yaml")
    assert not negated.occupancy[:, :5].any()  # negate: black means free
    (tmp_path / "m.yaml").write_text("image: m.png\nresolution: 0.1\norigin: [0, 0, 0]\n")
    assert GridMap.from_yaml(tmp_path / "m.yaml").occupancy.all()  # black occupied, grey unknown
    lenient = GridMap.from_yaml(tmp_path / "m.yaml", unknown_is_occupied=False)
    assert lenient.occupancy[:, :5].all() and not lenient.occupancy[:, 5:].any()


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (None, "no such map file"),
        ("resolution: 0.05\norigin: [0, 0, 0]\n", "missing key 'image'"),
        ("image: nothere.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n", "not found"),
        ("image: a.pgm\nresolution: 0.05\norigin: [0, 0, 0.5]\n", "yaw must be 0"),
        ("image: [unclosed\n", "unreadable map YAML"),
    ],
)
def test_yaml_errors(tmp_path, text, message):
    Image.fromarray(np.full((4, 4), 254, np.uint8), mode="L").save(tmp_path / "a.pgm")
    path = tmp_path / "map.yaml"
    if text is not None:
        path.write_text(text)
    with pytest.raises(ValueError, match=message) as info:
        GridMap.from_yaml(path)
    assert str(path) in str(info.value) and "\n" not in str(info.value)


def test_gridmap_validation_and_queries():
    with pytest.raises(ValueError, match="yaw"):
        GridMap.from_array(np.zeros((3, 3), bool), 0.05, (0, 0, 0.1))
    with pytest.raises(ValueError, match="resolution"):
        GridMap.from_array(np.zeros((3, 3), bool), -1.0)
    with pytest.raises(ValueError, match="2D"):
        GridMap.from_array(np.zeros(3, bool), 0.05)
    grid = GridMap.empty(2.0, 1.0, 0.05, (1.0, 1.0, 0.0))
    assert grid.shape == (20, 40) and grid.is_empty
    assert grid.width_m == pytest.approx(2.0) and grid.height_m == pytest.approx(1.0)
    xs = np.array([[2.0, 0.5], [2.0, 2.95]])
    free = grid.soles_free(xs, np.full((2, 2), 1.5), np.zeros((2, 2)))
    assert free.shape == (2, 2)
    assert free.tolist() == [[True, False], [True, False]]  # off the map, and over the edge
    assert grid.occupied(0.0, 0.0) and not grid.occupied(2.0, 1.5)


def test_sole_check_is_conservative_near_obstacles():
    res = 0.05
    occ = np.zeros((40, 40), bool)
    occ[20, 20] = True  # one cell: x, y in [1.0, 1.05)
    grid = GridMap.from_array(occ, res)
    rng = np.random.default_rng(0)
    x = rng.uniform(0.7, 1.35, 3000)
    y = rng.uniform(0.7, 1.35, 3000)
    th = rng.uniform(-np.pi, np.pi, 3000)
    free = grid.soles_free(x, y, th)
    for i in np.flatnonzero(free):
        assert raw_free(grid, Footstep(x[i], y[i], th[i], "left"))
    assert free.any() and not free.all()
