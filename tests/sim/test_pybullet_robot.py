"""biped.sim.pybullet_robot: the URDF twin's frames are MuJoCo's, at every orientation."""

import warnings

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from biped.sim.pybullet_robot import _origin


def _urdf_rotation(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """URDF's ``rpy``: about the fixed x, y, z axes in turn, R = Rz(yaw) Ry(pitch) Rx(roll), written out."""
    cx, sx, cy, sy, cz, sz = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch), np.cos(yaw), np.sin(yaw)
    R_x = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    R_y = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    R_z = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    return R_z @ R_y @ R_x


@pytest.mark.parametrize("rpy", [(0.3, -0.2, 1.1), (0.3, np.pi / 2, 0.7), (0.0, -np.pi / 2, 0.0),
                                 (-2.0, np.pi / 2, 2.5)])
def test_an_origin_is_the_same_rotation_and_gimbal_lock_warns_nothing(rpy):
    R_parent_child = _urdf_rotation(*rpy)
    quat_wxyz = Rotation.from_matrix(R_parent_child).as_quat(scalar_first=True)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # scipy's gimbal-lock warning would fail here
        origin = _origin(np.array([0.1, -0.2, 0.3]), quat_wxyz)
    written = [float(v) for v in origin.get("rpy").split()]
    np.testing.assert_allclose(_urdf_rotation(*written), R_parent_child, atol=1e-12)
    assert [float(v) for v in origin.get("xyz").split()] == [0.1, -0.2, 0.3]
