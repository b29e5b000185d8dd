"""The audit of stored walks: hand-computed static cases and an independent recomputation on a generated walk."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from biped.core.constants import GRAVITY
from biped.core.robots import BUILTIN_ROBOT, get_robot
from biped.model.mou_biped import design_spec
from reference.audit import audit_summary, audit_walk, footprint_poses
from reference.footsteps import Footstep
from reference.walk import WalkConfig, WalkGenerator


@pytest.fixture(scope="module")
def kin():
    return get_robot("mou_biped").kinematics()


def _static_walk(kin, n=6):
    spec = design_spec()
    q = kin.configuration(np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0]), spec.nominal_q())
    feet = kin.foot_poses(q)
    q[2] = -0.5 * (feet["left"][2, 3] + feet["right"][2, 3])
    feet = kin.foot_poses(q)
    return {
        "base_pos": np.tile(q[:3], (n, 1)), "base_quat": np.tile(q[3:7], (n, 1)),
        "q": np.tile(spec.nominal_q(), (n, 1)), "qd": np.zeros((n, 10)),
        "feet_pos": np.tile(np.stack([feet["left"][:3, 3], feet["right"][:3, 3]]), (n, 1, 1)),
        "feet_yaw": np.zeros((n, 2)), "contact": np.ones((n, 2), dtype=bool), "zmp": np.zeros((n, 2)),
    }, kin.com(q)


def test_footprint_poses_are_flat_yawed_frames():
    T = footprint_poses(np.array([[[1.0, 2.0, 0.0]]]), np.array([[np.pi / 2]]))
    np.testing.assert_allclose(T[0, 0, :3, :3], [[0, -1, 0], [1, 0, 0], [0, 0, 1]], atol=1e-12)
    np.testing.assert_allclose(T[0, 0, :3, 3], [1.0, 2.0, 0.0])


def test_static_stand_zmp_is_the_com_projection(kin):
    walk, com = _static_walk(kin)
    spec = design_spec()
    a = audit_walk(kin, walk, 0.02, spec.sole_size, spec.array("max_velocity"))
    np.testing.assert_allclose(a.zmp, np.tile(com[:2], (len(a.zmp), 1)), atol=1e-9)
    np.testing.assert_allclose(a.stored_error, np.linalg.norm(com[:2]), atol=1e-9)  # stored zmp was 0
    # the CoM is midway between soles 0.16 m apart, 0.11 m wide: 0.055 + 0.08 - |y| inside laterally
    assert np.all(a.distance > 0.05)
    assert np.all(a.velocity_ratio == 0.0)
    s = audit_summary([a])
    assert s["zmp_inside"] == 1.0 and s["zmp_outside_max"] == 0.0 and s["samples"] == len(a.zmp)


def test_stored_zmp_is_the_zmp_of_the_stored_motion(kin):
    """An independent recomputation (configuration-manifold differences with pin.difference) agrees."""
    steps = [Footstep(0.0, 0.08, 0.0, "left"), Footstep(0.0, -0.08, 0.0, "right")]
    steps += [Footstep(0.1 * k, 0.08 if k % 2 else -0.08, 0.0, "left" if k % 2 else "right") for k in range(1, 5)]
    steps += [Footstep(0.4, -0.08 if steps[-1].side == "left" else 0.08, 0.0,
                       "right" if steps[-1].side == "left" else "left")]
    walk = WalkGenerator(WalkConfig(robot=get_robot(BUILTIN_ROBOT))).generate(steps)
    names = ("base_pos", "base_quat", "q", "qd", "feet_pos", "feet_yaw", "contact", "zmp")
    arrays = {k: getattr(walk, k) for k in names}
    spec = design_spec()
    a = audit_walk(kin, arrays, walk.dt, spec.sole_size, spec.array("max_velocity"))
    assert a.stored_error.max() < 1e-6
    # independent: v_k = log(q_{k-1}^-1 q_{k+1}) / 2dt, a_k = (v_{k+1/2} - v_{k-1/2}) / dt on the manifold
    q = np.stack([kin.configuration(p, r / np.linalg.norm(r), j)
                  for p, r, j in zip(walk.base_pos, walk.base_quat, walk.q, strict=True)])
    dt = walk.dt
    half = np.stack([pin.difference(kin.model, q[k], q[k + 1]) / dt for k in range(len(q) - 1)])
    v = np.zeros((len(q), kin.model.nv))
    acc = np.zeros_like(v)
    v[1:-1] = 0.5 * (half[1:] + half[:-1])
    acc[1:-1] = (half[1:] - half[:-1]) / dt
    zmp = np.stack([kin.zmp(q[k], v[k], acc[k]) for k in range(1, len(q) - 1)])
    err = np.linalg.norm(zmp - walk.zmp[1:-1], axis=1)
    assert np.sqrt(np.mean(err**2)) < 0.01 and err.max() < 0.05  # the targets, on this walk
    assert a.distance.min() > -0.02 and np.mean(a.distance > 0) >= 0.99
    assert a.velocity_ratio.max() <= 0.9 + 1e-6  # the IK's limit: 0.9x Table 1
    # the stored forces carry the robot: vertical sum = m (g + c̈_z) on the feasible samples
    fz = walk.foot_force[..., 2].sum(axis=1)
    az = np.gradient(walk.com_vel[:, 2], dt)
    np.testing.assert_allclose(fz[walk.feasible], kin.mass * (GRAVITY + az[walk.feasible]), atol=3.0)
