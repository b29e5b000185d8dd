"""The ZMP QP: its stencil, a QP with a known solution, the linearisation against a perturbed motion."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
import scipy.sparse as sp

from biped.core.constants import GRAVITY
from biped.core.kinematics import RobotKinematics
from biped.core.robots import get_robot
from biped.model.mou_biped import design_spec
from reference.walk.signals import finite_difference_states, second_difference_matrix
from reference.walk.zmp_qp import ZmpLinearisation, linearise_zmp, solve_zmp_qp

KW = dict(margin=0.01, offset_weight=1.0, acceleration_weight=0.0, step_weight=0.0, slack_weight=1e3, trust_region=1.0)


def _box(n: int, half: float) -> tuple[np.ndarray, np.ndarray]:
    """Inward normals and offsets of the square |x|, |y| <= half at every sample."""
    normals = np.tile(np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]]), (n, 1, 1))
    return normals, np.full((n, 4), -half)


def test_second_difference_of_a_parabola_is_twice_its_curvature() -> None:
    dt, n = 0.02, 9
    t = np.arange(n) * dt
    D = second_difference_matrix(n, dt)
    np.testing.assert_allclose(D @ (3.0 * t**2 - t + 1.0), 6.0, atol=1e-9)
    with pytest.raises(ValueError, match="n >= 3"):
        second_difference_matrix(2, dt)


def test_qp_with_a_known_solution() -> None:
    """ZMP 3 cm outside a 10 cm box in x, identity sensitivity: δx = e w_l / (w_o + w_l), the rest zero."""
    n = 5
    zmp = np.zeros((n, 2))
    zmp[2, 0] = 0.13  # 3 cm past the x = 0.10 edge; the margin asks for 1 cm more
    normals, offsets = _box(n, 0.10)
    lin = ZmpLinearisation(L=sp.identity(2 * n, format="csr"))
    delta = solve_zmp_qp(lin, zmp, np.zeros((n, 2)), normals, offsets, 0.02, **KW)
    need = -(0.13 - 0.10 + 0.01)
    expected = np.zeros((n, 2))
    expected[2, 0] = need * 1e3 / (1.0 + 1e3)
    np.testing.assert_allclose(delta, expected, atol=2e-4)


def test_qp_trust_region_bounds_the_step() -> None:
    n = 4
    zmp = np.zeros((n, 2))
    zmp[1, 1] = 0.3
    normals, offsets = _box(n, 0.10)
    lin = ZmpLinearisation(L=sp.identity(2 * n, format="csr"))
    delta = solve_zmp_qp(lin, zmp, np.zeros((n, 2)), normals, offsets, 0.02, **{**KW, "trust_region": 0.05})
    assert delta[1, 1] == pytest.approx(-0.05, abs=2e-4)
    assert np.abs(np.delete(delta.ravel(), 3)).max() < 2e-4


def _sway(kin: RobotKinematics, n: int, dt: float) -> np.ndarray:
    """A stand whose trunk sways sideways by 2 cm (Pinocchio configurations)."""
    spec = design_spec()
    q0 = kin.configuration(np.array([0.0, 0.0, 0.75]), np.array([0.0, 0.0, 0.0, 1.0]), spec.nominal_q())
    t = np.arange(n) * dt
    qs = []
    for ti in t:
        dq = np.zeros(kin.model.nv)
        dq[1] = 0.02 * np.sin(2 * np.pi * ti / (n * dt))
        qs.append(pin.integrate(kin.model, q0, dq))
    return np.array(qs)


def test_linearisation_predicts_the_zmp_of_the_least_norm_motion() -> None:
    """Move the body by P_k δ_k (the motion the linearisation assumes) and compare the ZMPs to first order."""
    kin = get_robot("mou_biped").kinematics()
    dt, n = 0.02, 40
    q = _sway(kin, n, dt)
    v, a = finite_difference_states(q, dt)
    c = kin.centroidal_trajectory(q, v, a)
    f = c.dh_linear + np.array([0.0, 0.0, kin.mass * GRAVITY])
    lin = linearise_zmp(kin, q, c.p_world_com, f, dt)
    z0 = kin.zmp_trajectory(q, v, a)
    t = np.arange(n) * dt
    delta = np.stack([0.004 * np.sin(2 * np.pi * t / 0.4), 0.003 * np.cos(2 * np.pi * t / 0.5)], axis=1)
    # the least-norm joint motion for each δ_k (the same Jacobians as linearise_zmp, built here by hand)
    q1 = np.empty_like(q)
    for k in range(n):
        pin.computeJointJacobians(kin.model, kin.data, q[k])
        pin.updateFramePlacements(kin.model, kin.data)
        J = np.zeros((12, kin.model.nv))
        J[0:3] = pin.getFrameJacobian(kin.model, kin.data, kin.foot_frame_ids["left"], pin.LOCAL_WORLD_ALIGNED)[:3]
        J[3:6, 3:6] = np.eye(3)
        J[6:9] = pin.getFrameJacobian(kin.model, kin.data, kin.foot_frame_ids["right"], pin.LOCAL_WORLD_ALIGNED)[:3]
        J[9:12] = pin.jacobianCenterOfMass(kin.model, kin.data, q[k], False)
        rhs = np.zeros(12)
        rhs[9:11] = delta[k]
        q1[k] = pin.integrate(kin.model, q[k], np.linalg.pinv(J) @ rhs)
    v1, a1 = finite_difference_states(q1, dt)
    z1 = kin.zmp_trajectory(q1, v1, a1)
    predicted = z0 + (lin.L @ delta.ravel()).reshape(n, 2)
    inner = slice(2, n - 2)  # the edge rows of the stencil copy their neighbours
    change = np.abs(z1 - z0)[inner].max()
    assert change > 0.01  # the shift moves the ZMP by centimetres (the test is not trivially small)
    error = np.abs(z1 - predicted)[inner].max()
    assert error < 0.01 * change, (error, change)


def test_qp_refuses_non_finite_input_in_one_line() -> None:
    n = 3
    lin = ZmpLinearisation(L=sp.identity(2 * n, format="csr"))
    normals, offsets = _box(n, 0.10)
    with pytest.raises(ValueError, match="zmp has non-finite values"):
        solve_zmp_qp(lin, np.full((n, 2), np.nan), np.zeros((n, 2)), normals, offsets, 0.02, **KW)
    offsets[1, 2] = np.inf
    with pytest.raises(ValueError, match="offsets has non-finite values"):
        solve_zmp_qp(lin, np.zeros((n, 2)), np.zeros((n, 2)), normals, offsets, 0.02, **KW)
