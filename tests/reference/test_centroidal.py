"""Centroidal trajectory optimisation: static hand-computed optima, a short walk's dynamics and contacts, bad input.

Small problems (20-60 knots) keep this file at a few seconds; the timing of full walks is not asserted here.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from biped.core.constants import GRAVITY
from biped.core.support import signed_distances, sole_corners, support_polygon
from biped.core.zmp import zmp_from_centroidal
from reference.dynamics.centroidal import CentroidalConfig, optimize_centroidal
from reference.dynamics.centroidal_nlp import nlp_problem

MASS = 30.0
HEIGHT = 0.67
SOLE = (0.22, 0.11)
LEFT, RIGHT = (0.0, 0.1), (0.0, -0.1)


def _frame(xy):
    T = np.eye(4)
    T[:2, 3] = xy
    return T


def _sole(xy):
    """``(4, 3)`` world corners of a flat sole centred at ``xy`` on z = 0 (CCW)."""
    return np.column_stack([sole_corners(_frame(xy), SOLE), np.zeros(4)])


def _static(com_xy, K=16, dt=0.03):
    t = np.arange(K) * dt
    contact = np.ones((K, 2), dtype=bool)
    corners = np.broadcast_to(np.stack([_sole(LEFT), _sole(RIGHT)]), (K, 2, 4, 3)).copy()
    com = np.tile([com_xy[0], com_xy[1], HEIGHT], (K, 1))
    return t, contact, corners, com


def _lipm_com(zmp, dt, height=HEIGHT):
    """CoM xy of ``c'' = g/h (c - z)`` with ``c = z`` at both ends (central differences)."""
    K = len(zmp)
    w2 = GRAVITY / height
    M = np.zeros((K, K))
    rhs = np.zeros_like(zmp)
    M[0, 0] = M[-1, -1] = 1.0
    rhs[0], rhs[-1] = zmp[0], zmp[-1]
    for k in range(1, K - 1):
        M[k, k - 1] = M[k, k + 1] = 1.0 / dt**2
        M[k, k] = -2.0 / dt**2 - w2
        rhs[k] = -w2 * zmp[k]
    return np.linalg.solve(M, rhs)


def _walk_like(dt=0.02):
    """Double support (0.4 s), single support on the left (0.3 s), double support (0.5 s).

    The reference ZMP moves from the midpoint to the left sole centre over the second half of the first double
    support, stays there, and comes back over the first half of the last; the CoM is its LIPM solution.
    The swinging right foot's corners are NaN (they must not be read).
    """
    n1, n2, n3 = 20, 15, 25
    K = n1 + n2 + n3 + 1
    t = np.arange(K) * dt
    contact = np.ones((K, 2), dtype=bool)
    contact[n1 : n1 + n2, 1] = False
    corners = np.broadcast_to(np.stack([_sole(LEFT), _sole(RIGHT)]), (K, 2, 4, 3)).copy()
    corners[~contact] = np.nan
    mid, left = np.array([0.0, 0.0]), np.array(LEFT)
    s = np.zeros(K)
    s[n1 // 2 : n1] = np.linspace(0.0, 1.0, n1 - n1 // 2, endpoint=False)
    s[n1 : n1 + n2] = 1.0
    back = n3 // 2
    s[n1 + n2 : n1 + n2 + back] = np.linspace(1.0, 0.0, back, endpoint=False)
    s = 0.5 - 0.5 * np.cos(np.pi * s)  # smooth the ramps
    zmp = mid + s[:, None] * (left - mid)
    com = np.column_stack([_lipm_com(zmp, dt), np.full(K, HEIGHT)])
    return t, contact, corners, com


@pytest.fixture(scope="module")
def walk_plan():
    t, contact, corners, com = _walk_like()
    return (t, contact, corners, com), optimize_centroidal(t, contact, corners, MASS, com, HEIGHT)


# -- static cases (hand-computed) -------------------------------------------------------------------------
def test_static_double_support_splits_equally():
    t, contact, corners, com = _static((0.0, 0.0))
    plan = optimize_centroidal(t, contact, corners, MASS, com, HEIGHT)
    assert plan.success, plan.status
    assert plan.status == "Solve_Succeeded"
    mg = MASS * GRAVITY
    np.testing.assert_allclose(plan.com, com, atol=1e-6)
    np.testing.assert_allclose(plan.linear_momentum, 0.0, atol=1e-6)
    np.testing.assert_allclose(plan.angular_momentum, 0.0, atol=1e-6)
    np.testing.assert_allclose(plan.forces[..., 2].sum(axis=(1, 2)), mg, rtol=1e-7)
    # symmetric feet, CoM at their midpoint: each foot m g / 2, each corner m g / 8, nothing tangential
    np.testing.assert_allclose(plan.forces[..., 2].sum(axis=2), mg / 2, atol=1e-3 * mg)
    np.testing.assert_allclose(plan.forces[..., 2], mg / 8, atol=1e-3 * mg)
    np.testing.assert_allclose(plan.forces[..., :2], 0.0, atol=1e-4 * mg)
    np.testing.assert_allclose(plan.zmp, com[:, :2], atol=1e-6)
    np.testing.assert_allclose(plan.cop[:, 0], np.broadcast_to(LEFT, (len(t), 2)), atol=1e-4)
    np.testing.assert_allclose(plan.cop[:, 1], np.broadcast_to(RIGHT, (len(t), 2)), atol=1e-4)
    assert plan.t is not t and np.array_equal(plan.t, t)
    assert plan.iterations >= 0 and plan.build_time_s >= 0.0 and plan.solve_time_s > 0.0


def test_static_asymmetric_lever_rule():
    # CoM on the segment between the sole centres, 0.06 m from the left one: F_left / m g = 0.14 / 0.2
    t, contact, corners, com = _static((0.0, 0.04))
    plan = optimize_centroidal(t, contact, corners, MASS, com, HEIGHT)
    assert plan.success, plan.status
    mg = MASS * GRAVITY
    share_left = (0.04 - RIGHT[1]) / (LEFT[1] - RIGHT[1])
    assert share_left == pytest.approx(0.7)
    foot = plan.forces[..., 2].sum(axis=2)
    np.testing.assert_allclose(foot[:, 0], share_left * mg, atol=1e-3 * mg)
    np.testing.assert_allclose(foot[:, 1], (1 - share_left) * mg, atol=1e-3 * mg)
    np.testing.assert_allclose(plan.zmp, com[:, :2], atol=1e-6)
    np.testing.assert_allclose(plan.angular_momentum, 0.0, atol=1e-6)
    np.testing.assert_allclose(plan.com, com, atol=1e-6)


# -- a short walk-like schedule ---------------------------------------------------------------------------
def test_walk_like_solves(walk_plan):
    (t, contact, corners, com), plan = walk_plan
    assert plan.success, plan.status
    K = len(t)
    assert plan.forces.shape == (K, 2, 4, 3) and plan.cop.shape == (K, 2, 2) and plan.zmp.shape == (K, 2)
    # boundary conditions
    np.testing.assert_allclose(plan.com[0], com[0], atol=1e-9)
    np.testing.assert_allclose(plan.com[-1, :2], com[-1, :2], atol=1e-9)
    for arr in (plan.linear_momentum, plan.angular_momentum):
        np.testing.assert_allclose(arr[[0, -1]], 0.0, atol=1e-9)
    np.testing.assert_allclose(plan.linear_momentum_rate[-1], 0.0, atol=1e-6)
    np.testing.assert_allclose(plan.angular_momentum_rate[-1], 0.0, atol=1e-6)
    # the CoM moved toward the left foot and back, within the height band
    assert plan.com[:, 1].max() > 0.05
    band = CentroidalConfig().com_height_band
    assert np.all(np.abs(plan.com[:, 2] - HEIGHT) <= band + 1e-8)


def test_walk_like_dynamics_residuals(walk_plan):
    """Semi-implicit Euler, recomputed from the returned arrays."""
    (t, _, _, _), plan = walk_plan
    dt = t[1] - t[0]
    f = plan.forces
    l_dot = f.sum(axis=(1, 2)) - np.array([0.0, 0.0, MASS * GRAVITY])
    k_dot = np.cross(plan.corners - plan.com[:, None, None, :], f).sum(axis=(1, 2))
    np.testing.assert_allclose(plan.linear_momentum_rate, l_dot, atol=1e-9)
    np.testing.assert_allclose(plan.angular_momentum_rate, k_dot, atol=1e-9)
    lin, k, c = plan.linear_momentum, plan.angular_momentum, plan.com
    assert np.abs(lin[1:] - lin[:-1] - dt * l_dot[:-1]).max() <= 1e-6
    assert np.abs(k[1:] - k[:-1] - dt * k_dot[:-1]).max() <= 1e-6
    assert np.abs(c[1:] - c[:-1] - dt * lin[1:] / MASS).max() <= 1e-6
    np.testing.assert_allclose(plan.com_vel * MASS, lin, atol=1e-12)


def test_walk_like_contacts(walk_plan):
    (t, contact, corners, _), plan = walk_plan
    f = plan.forces
    mu = CentroidalConfig().friction / math.sqrt(2.0)
    loaded = f[contact]
    assert np.all(loaded[..., 2] >= -1e-6)
    assert np.all(np.abs(loaded[..., 0]) <= mu * loaded[..., 2] + 1e-6)
    assert np.all(np.abs(loaded[..., 1]) <= mu * loaded[..., 2] + 1e-6)
    assert np.all(f[~contact] == 0.0)  # no force on the swinging foot
    assert np.all(np.isnan(plan.cop[~contact]))
    assert not np.any(np.isnan(plan.cop[contact]))
    # the ZMP inside the support polygon, each foot's CoP on its sole
    frames = (_frame(LEFT), _frame(RIGHT))
    for k in range(len(t)):
        polygon = support_polygon(*frames, bool(contact[k, 0]), bool(contact[k, 1]), SOLE)
        assert signed_distances(plan.zmp[k], polygon)[0] >= -1e-6, k
        for side in np.flatnonzero(contact[k]):
            sole = sole_corners(frames[side], SOLE)
            assert signed_distances(plan.cop[k, side], sole)[0] >= -1e-6, (k, side)
    # the ZMP of the forces is the ZMP of the centroidal momentum rate
    zmp = zmp_from_centroidal(plan.com, plan.linear_momentum_rate, plan.angular_momentum_rate, MASS)
    np.testing.assert_allclose(plan.zmp, zmp, atol=1e-9)
    # in single support the whole load is on the left foot
    single = ~contact[:, 1]
    np.testing.assert_allclose(plan.zmp[single], plan.cop[single, 0], atol=1e-12)


def test_cop_margin_shrinks_the_soles():
    t, contact, corners, com = _static((0.0, 0.04))
    margin = 0.02
    plan = optimize_centroidal(t, contact, corners, MASS, com, HEIGHT, CentroidalConfig(cop_margin=margin))
    assert plan.success, plan.status
    half = np.array([SOLE[0] / 2 - margin, SOLE[1] / 2 - margin])
    np.testing.assert_allclose(np.abs(plan.corners[0, 0, :, :2] - LEFT), np.broadcast_to(half, (4, 2)), atol=1e-12)
    for side, centre in enumerate((LEFT, RIGHT)):
        assert np.all(np.abs(plan.cop[:, side] - centre) <= half + 1e-6)
    with pytest.raises(ValueError, match="cop_margin"):
        optimize_centroidal(t, contact, corners, MASS, com, HEIGHT, CentroidalConfig(cop_margin=0.06))


def test_infeasible_returns_failure():
    # the final CoM must rest over the support polygon: 1 m in front of the feet it cannot
    t, contact, corners, com = _static((0.0, 0.0), K=12)
    com[-1, 0] = 1.0
    plan = optimize_centroidal(t, contact, corners, MASS, com, HEIGHT, CentroidalConfig(max_iter=30))
    assert not plan.success
    assert plan.status != "Solve_Succeeded" and isinstance(plan.status, str)


# -- determinism ------------------------------------------------------------------------------------------
def test_deterministic(walk_plan):
    (t, contact, corners, com), first = walk_plan
    again = optimize_centroidal(t, contact, corners, MASS, com, HEIGHT)  # the cached solver
    nlp_problem.cache_clear()
    fresh = optimize_centroidal(t, contact, corners, MASS, com, HEIGHT)  # a newly built one
    for other in (again, fresh):
        for name in ("com", "linear_momentum", "angular_momentum", "forces", "zmp"):
            np.testing.assert_array_equal(getattr(other, name), getattr(first, name), err_msg=name)
        assert other.iterations == first.iterations and other.status == first.status


# -- bad input --------------------------------------------------------------------------------------------
def _inputs():
    t, contact, corners, com = _static((0.0, 0.0), K=8)
    return {"t": t, "contact": contact, "corners": corners, "mass": MASS, "com_init": com, "com_height": HEIGHT}


def _nan_com(a):
    a["com_init"][3, 1] = np.nan


def _nan_corner(a):
    a["corners"][2, 0, 1, 0] = np.nan


def _nan_t(a):
    a["t"][4] = np.nan


def _short_contact(a):
    a["contact"] = a["contact"][:-1]


def _short_corners(a):
    a["corners"] = a["corners"][:, :, :3]


def _short_com(a):
    a["com_init"] = a["com_init"][:-1]


def _flight(a):
    a["contact"][5] = False


def _uneven(a):
    a["t"][3] += 0.005


def _decreasing(a):
    a["t"] = a["t"][::-1].copy()


def _int_contact(a):
    a["contact"] = a["contact"].astype(int)


def _zero_mass(a):
    a["mass"] = 0.0


def _nan_height(a):
    a["com_height"] = float("nan")


def _off_band(a):
    a["com_init"][0, 2] = HEIGHT + 0.1


@pytest.mark.parametrize(
    ("mutate", "name"),
    [
        (_nan_com, "com_init"),
        (_nan_corner, "corners"),
        (_nan_t, "t"),
        (_short_contact, "contact"),
        (_short_corners, "corners"),
        (_short_com, "com_init"),
        (_flight, "contact"),
        (_uneven, "t"),
        (_decreasing, "t"),
        (_int_contact, "contact"),
        (_zero_mass, "mass"),
        (_nan_height, "com_height"),
        (_off_band, "com_init"),
    ],
)
def test_bad_input_names_the_argument(mutate, name):
    args = _inputs()
    mutate(args)
    with pytest.raises(ValueError, match=rf"^{name}\b") as info:
        optimize_centroidal(**args)
    assert "\n" not in str(info.value)


def test_swinging_foot_corners_are_not_read():
    args = _inputs()
    args["contact"][2:5, 1] = False
    args["corners"][2:5, 1] = np.nan  # the right foot swings: its corners may be anything
    plan = optimize_centroidal(**args)
    assert plan.success, plan.status
    assert np.all(plan.forces[2:5, 1] == 0.0)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"friction": 0.0},
        {"w_com": 0.0},
        {"w_angular_momentum": float("nan")},
        {"com_height_band": -0.01},
        {"max_com_acceleration": (1.0, 1.0)},
        {"max_angular_rate": (1.0, 0.0, 1.0)},
        {"max_iter": 0},
        {"tol": 0.0},
        {"print_level": 13},
    ],
)
def test_bad_config(kwargs):
    with pytest.raises(ValueError, match=rf"CentroidalConfig\.{next(iter(kwargs))}"):
        CentroidalConfig(**kwargs)


def test_config_argument_type():
    args = _inputs()
    with pytest.raises(ValueError, match="^config"):
        optimize_centroidal(**args, config={"friction": 1.0})
