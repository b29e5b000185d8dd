"""The video overlay: obstacles and footsteps as decoration boxes, a caption on the pixels."""

import mujoco
import numpy as np

from biped.viz.overlay import FOOTSTEP_THICKNESS, OBSTACLE_HEIGHT, VideoOverlay, add_overlay_geoms, draw_caption


def test_obstacles_and_footsteps_become_boxes_where_they_are():
    model = mujoco.MjModel.from_xml_string("<mujoco><worldbody><geom size='1 1 .1' type='plane'/></worldbody></mujoco>")
    scene = mujoco.MjvScene(model, maxgeom=10)
    steps = np.array([[0.1, 0.1, 0.0], [0.3, -0.1, np.pi / 2]])
    overlay = VideoOverlay(((0.9, 1.2, -0.25, 0.2),), steps, np.array([0, 1]), (0.2, 0.1))
    assert add_overlay_geoms(scene, overlay) == 3 and scene.ngeom == 3
    box, _, turned = scene.geoms[0], scene.geoms[1], scene.geoms[2]
    np.testing.assert_allclose(box.pos, [1.05, -0.025, OBSTACLE_HEIGHT / 2])  # by hand: the rectangle's centre
    np.testing.assert_allclose(box.size, [0.15, 0.225, OBSTACLE_HEIGHT / 2])
    np.testing.assert_allclose(turned.size, [0.1, 0.05, FOOTSTEP_THICKNESS / 2])
    np.testing.assert_allclose(turned.mat.reshape(3, 3)[:, 0], [0.0, 1.0, 0.0], atol=1e-12)  # its x along y
    full = mujoco.MjvScene(model, maxgeom=2)
    assert add_overlay_geoms(full, overlay) == 2  # a full scene takes what fits, no error


def test_a_caption_is_drawn_top_left_and_leaves_the_rest():
    frame = np.full((60, 200, 3), 128, dtype=np.uint8)
    out = draw_caption(frame, "t 1.0 s  command vx +0.30 m/s")
    assert out.shape == frame.shape and out.dtype == np.uint8
    assert (out[:20, :150] != 128).any() and (out[40:] == 128).all()
