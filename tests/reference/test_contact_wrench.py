"""Contact-wrench QP: static stands (lever rule, CoP under the CoM), friction limits, torques, bad input.

Every expected value is computed by hand from the pose: the weight ``m g``, the CoM from Pinocchio, the
sole centres at ``y = ±0.08`` m and the sole ``0.22 × 0.11`` m. The QP's tolerances (1e-6 of the weight)
let forces match to ~1e-6 relative and the lever rule (perturbed by the ``ε`` regularisation) to 1e-3.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from biped.core.constants import GRAVITY
from biped.core.robots import BUILTIN_ROBOT, get_robot
from biped.model.mou_biped import design_spec
from reference.dynamics import ContactWrenchConfig, ContactWrenches, contact_wrenches, model_friction
from reference.dynamics.contact_wrench import mjcf_friction

SPEC = design_spec()
SOLE = SPEC.sole_size
LIMITS = SPEC.array("peak_torque")
BOTH, LEFT = [True, True], [True, False]


def _stand(kin):
    """The nominal stand with both soles on the floor (z = 0)."""
    q = kin.configuration(np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0]), SPEC.nominal_q())
    q[2] -= kin.foot_poses(q)["left"][2, 3]
    return q


def _static(kin, q, contact, config=None, a=None):
    nv = kin.model.nv
    a = np.zeros((1, nv)) if a is None else np.asarray(a, dtype=float)[None]
    return contact_wrenches(kin, q[None], np.zeros((1, nv)), a, np.array([contact]), LIMITS, SOLE, config)


def _with_payload(dy):
    """A robot whose trunk's CoM sits ``dy`` [m] further left (a load carried on one side); mass unchanged."""
    kin = get_robot("mou_biped").kinematics()
    inertia = kin.model.inertias[1]
    kin.model.inertias[1] = pin.Inertia(inertia.mass, inertia.lever + np.array([0.0, dy, 0.0]), inertia.inertia)
    kin.data = kin.model.createData()
    return kin


@pytest.fixture(scope="module")
def kin():
    return get_robot("mou_biped").kinematics()


@pytest.fixture(scope="module")
def stand(kin):
    return _stand(kin)


# -- static poses ------------------------------------------------------------------------------------------
def test_stand_double_support_carries_the_weight_split_by_the_lever_rule(kin, stand):
    weight = kin.mass * GRAVITY
    r = _static(kin, stand, BOTH)
    com = kin.com(stand)
    F = r.foot_wrench[0, :, :3]
    assert F[:, 2].sum() == pytest.approx(weight, rel=1e-6)
    assert np.abs(F[:, :2]).max() < 1e-5 * weight
    # The stand is symmetric: the CoM is midway between the sole centres, so the lever rule gives 50/50.
    y_left, y_right = r.p_ref[0, 1] + 0.08, r.p_ref[0, 1] - 0.08
    assert com[1] == pytest.approx(0.0, abs=1e-12)
    assert F[0, 2] / weight == pytest.approx((com[1] - y_right) / (y_left - y_right), rel=1e-3)
    # Both CoPs: at their sole centres in y, at the CoM's x (4.5 mm behind the sole centres).
    np.testing.assert_allclose(r.cop[0, :, 1], [0.08, -0.08], atol=1e-5)
    np.testing.assert_allclose(r.cop[0, :, 0], com[0], atol=1e-5)
    assert r.feasible[0] and r.loaded[0].all()
    assert r.friction_use[0] < 1e-5
    assert r.cop_margin[0] == pytest.approx(0.055, abs=1e-5)
    np.testing.assert_allclose(r.residual, 0.0, atol=1e-6 * weight)
    # Corner forces are vertical and sum to each foot's force; corners lie on the soles.
    assert r.forces.shape == (1, 2, 4, 3) and r.forces.dtype == np.float64
    np.testing.assert_allclose(r.forces.sum(axis=2), F[None], atol=1e-9)
    np.testing.assert_allclose(r.corners[0, 0, :, :2], [[0.13, 0.135], [-0.09, 0.135], [-0.09, 0.025], [0.13, 0.025]])


def test_lever_rule_with_a_lateral_payload():
    kin = _with_payload(0.03)
    q = _stand(kin)
    weight = kin.mass * GRAVITY
    com = kin.com(q)
    assert 0.005 < com[1] < 0.03  # hand check: m_trunk · 0.03 / m
    assert com[1] == pytest.approx(kin.model.inertias[1].mass * 0.03 / kin.mass, rel=1e-9)
    r = _static(kin, q, BOTH)
    F = r.foot_wrench[0, :, 2]
    assert F.sum() == pytest.approx(weight, rel=1e-6)
    assert F[0] / weight == pytest.approx((com[1] + 0.08) / 0.16, rel=1e-3)
    assert F[1] / weight == pytest.approx((0.08 - com[1]) / 0.16, rel=1e-3)
    np.testing.assert_allclose(r.cop[0, :, 1], [0.08, -0.08], atol=1e-4)
    assert r.feasible[0]


def test_single_support_under_the_com_puts_the_cop_at_the_com():
    kin = get_robot("mou_biped").kinematics()
    kin = _with_payload(0.07 * kin.mass / kin.model.inertias[1].mass)  # CoM ~0.07 m left: inside the left sole
    q = _stand(kin)
    weight = kin.mass * GRAVITY
    com = kin.com(q)
    assert 0.03 < com[1] < 0.13
    r = _static(kin, q, LEFT)
    assert r.feasible[0]
    np.testing.assert_allclose(r.foot_wrench[0, 0, :3], [0.0, 0.0, weight], atol=1e-5 * weight)
    np.testing.assert_allclose(r.foot_wrench[0, 1], 0.0)
    np.testing.assert_allclose(r.forces[0, 1], 0.0)
    np.testing.assert_allclose(r.cop[0, 0], com[:2], atol=1e-5)
    assert np.isnan(r.cop[0, 1]).all() and r.loaded[0].tolist() == [True, False]
    expected_margin = min(0.055 - abs(com[1] - 0.08), 0.11 - abs(com[0] - 0.02))
    assert r.cop_margin[0] == pytest.approx(expected_margin, abs=1e-5)


@pytest.mark.parametrize("margin", [0.0, 0.02])
def test_single_support_of_the_stand_is_infeasible_by_the_cop_excursion(kin, stand, margin):
    # The stand's CoM is midway between the feet, 0.025 m inside the left sole's inner edge (0.08 - 0.055):
    # the best the left foot can do is its CoP on that edge (moved in by the margin); the moment of the
    # weight over the rest of the distance is left as residual (shared with the force rows by least squares).
    r = _static(kin, stand, LEFT, ContactWrenchConfig(cop_margin=margin))
    assert not r.feasible[0]
    excursion = 0.08 - 0.055 + margin
    assert r.cop[0, 0, 1] == pytest.approx(excursion, abs=1e-5)
    assert r.cop_margin[0] == pytest.approx(margin, abs=1e-5)
    assert r.residual[0, 3] < -0.5 * kin.mass * GRAVITY * 0.025  # the unbalanced roll moment [N·m]


def test_flight_is_infeasible_by_the_whole_weight(kin, stand):
    weight = kin.mass * GRAVITY
    r = _static(kin, stand, [False, False])
    assert not r.feasible[0] and not r.loaded.any()
    np.testing.assert_allclose(r.residual[0], [0.0, 0.0, weight, 0.0, 0.0, 0.0], atol=1e-9 * weight)
    assert np.isnan(r.cop).all() and np.isnan(r.cop_margin).all() and np.isnan(r.friction_use).all()
    assert math.isnan(r.summary()["friction_use_max"]) and r.summary()["feasible_share"] == 0.0


# -- friction ------------------------------------------------------------------------------------------------
def _pushed(kin, stand, ax, mu):
    """The stand accelerated uniformly by ``ax`` [m/s²] along x (trunk axes = world axes here)."""
    a = np.zeros(kin.model.nv)
    a[0] = ax
    return _static(kin, stand, BOTH, ContactWrenchConfig(friction=mu), a=a)


def test_horizontal_acceleration_within_friction(kin, stand):
    mu, ax = 0.1, 0.05 * GRAVITY
    weight = kin.mass * GRAVITY
    r = _pushed(kin, stand, ax, mu)
    assert r.feasible[0]
    F = r.foot_wrench[0, :, :3].sum(axis=0)
    np.testing.assert_allclose(F, [kin.mass * ax, 0.0, weight], atol=1e-5 * weight)
    assert r.friction_use[0] == pytest.approx(ax / (mu * GRAVITY), rel=1e-3)  # 0.5
    # The ZMP moves back by h a / g (h: CoM height): each foot's CoP with it.
    com = kin.com(stand)
    np.testing.assert_allclose(r.cop[0, :, 0], com[0] - com[2] * ax / GRAVITY, atol=1e-5)
    f = r.forces[0].reshape(-1, 3)
    assert np.all(np.linalg.norm(f[:, :2], axis=1) <= mu * f[:, 2] + 1e-6 * weight)  # the octagon is in the cone


@pytest.mark.parametrize("ratio", [0.105, 0.12])
def test_horizontal_acceleration_beyond_the_inner_octagon_is_infeasible(kin, stand, ratio):
    # Along x the inner octagon reaches μ cos(π/8) = 0.924 μ: the feet supply at most μ cos(π/8) m g along x,
    # and the rest (beyond the 1 %-of-weight tolerance here) is left as residual force.
    mu = 0.1
    weight = kin.mass * GRAVITY
    r = _pushed(kin, stand, ratio * GRAVITY, mu)
    assert not r.feasible[0]
    F = r.foot_wrench[0, :, :3].sum(axis=0)
    assert F[0] == pytest.approx(mu * math.cos(math.pi / 8) * F[2], rel=1e-3)
    assert r.friction_use[0] == pytest.approx(math.cos(math.pi / 8), rel=1e-3)  # the octagon's facet along x
    assert r.residual[0, 0] > 0.5 * weight * (ratio - mu * math.cos(math.pi / 8))


def test_model_friction_reads_the_foot_geoms(tmp_path):
    assert model_friction(get_robot(BUILTIN_ROBOT)) == 1.0 and model_friction(get_robot("kid_biped")) == 1.0
    bodies = "".join(
        f'<body name="{side}_foot_link" pos="0 {y} 0.1"><freejoint/>'
        f'<geom type="box" size="0.1 0.05 0.01" friction="{mu} 0.005 0.0001"/></body>'
        for side, y, mu in (("left", 0.1, 0.7), ("right", -0.1, 0.9))
    )
    path = tmp_path / "feet.xml"
    path.write_text(f"<mujoco><worldbody>{bodies}</worldbody></mujoco>")
    assert mjcf_friction(path) == pytest.approx(0.7)
    path.write_text('<mujoco><worldbody><body name="x"><freejoint/><geom size="0.1"/></body></worldbody></mujoco>')
    with pytest.raises(ValueError, match="left_foot_link"):
        mjcf_friction(path)


# -- torques and consistency ---------------------------------------------------------------------------------
def _corner_generalised_force(kin, q, forces, corners):
    """``Σ_c J_c^T f_c`` [N, N·m] from the corner Jacobians, computed here point by point."""
    model, data = kin.model, kin.data
    out = np.zeros(model.nv)
    for s, side in enumerate(("left", "right")):
        fid = kin.foot_frame_ids[side]
        J = pin.computeFrameJacobian(model, data, q, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        p_sole = data.oMf[fid].translation
        for c in range(4):
            r = corners[s, c] - p_sole
            skew = np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])
            out += (J[:3] - skew @ J[3:]).T @ forces[s, c]
    return out


def test_stand_torques_are_gravity_minus_the_contact_forces(kin, stand):
    r = _static(kin, stand, BOTH)
    gravity = pin.computeGeneralizedGravity(kin.model, kin.data, stand)
    expected = gravity - _corner_generalised_force(kin, stand, r.forces[0], r.corners[0])
    np.testing.assert_allclose(r.torques[0], kin.joint_velocities(expected), atol=1e-6)
    np.testing.assert_allclose(expected[:6], 0.0, atol=1e-4)  # the base is balanced
    left, right = r.torques[0, :5], r.torques[0, 5:]
    # Mirror symmetry: pitch joints (hip, knee, ankle) equal, yaw and roll opposite.
    np.testing.assert_allclose(left[2:], right[2:], atol=1e-6)
    np.testing.assert_allclose(left[:2], -right[:2], atol=1e-6)
    assert r.torque_ratio[0] == pytest.approx(np.max(np.abs(r.torques[0]) / LIMITS))
    assert r.torque_ratio[0] < 1.0 and r.summary()["torque_within_share"] == 1.0


def test_knee_torque_balances_the_subtree_below_it(kin, stand):
    # Static equilibrium of shank + foot about the knee axis: the knee's torque equals minus the moment of
    # the floor's corner forces and of the two bodies' weights (hand formula, no Jacobians).
    r = _static(kin, stand, BOTH)
    model, data = kin.model, kin.data
    pin.forwardKinematics(model, data, stand)
    knee, ankle = model.getJointId("left_knee_pitch"), model.getJointId("left_ankle_pitch")
    p_knee = data.oMi[knee].translation
    axis = data.oMi[knee].rotation @ np.array([0.0, -1.0, 0.0])  # the knee axis in the URDF is -y
    moment = sum(np.cross(p - p_knee, f) for p, f in zip(r.corners[0, 0], r.forces[0, 0], strict=True))
    for j in (knee, ankle):
        com_j = data.oMi[j].act(model.inertias[j].lever)
        moment = moment + np.cross(com_j - p_knee, [0.0, 0.0, -model.inertias[j].mass * GRAVITY])
    index = kin.joint_names.index("left_knee_pitch")
    assert r.torques[0, index] == pytest.approx(-axis @ moment, rel=1e-6)
    assert abs(r.torques[0, index]) > 5.0  # the knee carries half the weight on a bent leg


def _sway(kin, T=30, dt=0.02):
    """The stand leaning fore and aft (hip and ankle pitch ∓ 0.03 rad at 0.67 Hz), soles fixed on the floor."""
    t = np.arange(T) * dt
    q = np.empty((T, kin.model.nq))
    for k in range(T):
        joints = SPEC.nominal_q()
        lean = 0.03 * math.sin(2.0 * math.pi * t[k] / 1.5)
        joints[[2, 7]] += lean
        joints[[4, 9]] -= lean
        q[k] = kin.configuration(np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0]), joints)
        q[k, :3] -= kin.foot_poses(q[k])["left"][:3, 3] - np.array([0.02, 0.08, 0.0])
    # The trunk keeps its orientation: v = [ṗ, 0, q̇], a = [p̈, 0, q̈].
    v, a = np.zeros((T, kin.model.nv)), np.zeros((T, kin.model.nv))
    v[:, :3] = np.gradient(q[:, :3], dt, axis=0)
    a[:, :3] = np.gradient(v[:, :3], dt, axis=0)
    v[:, 6:] = np.gradient(q[:, 7:], dt, axis=0)
    a[:, 6:] = np.gradient(v[:, 6:], dt, axis=0)
    return q, v, a


def test_residual_and_torques_match_rnea_on_a_moving_stand(kin):
    q, v, a = _sway(kin)
    T = len(q)
    contact = np.ones((T, 2), dtype=bool)
    contact[12:18, 1] = False  # a few samples on the left foot only: infeasible (CoM between the feet)
    r = contact_wrenches(kin, q, v, a, contact, LIMITS, SOLE)
    assert r.feasible[contact[:, 1]].all()
    assert not r.feasible[12:18].any()
    for k in range(T):
        tau = pin.rnea(kin.model, kin.data, q[k], v[k], a[k])
        rest = tau - _corner_generalised_force(kin, q[k], r.forces[k], r.corners[k])
        np.testing.assert_allclose(r.torques[k], kin.joint_velocities(rest), atol=1e-6)
        # The residual is the base rows of rest, rotated to the world and moved to p_ref.
        pin.forwardKinematics(kin.model, kin.data, q[k])
        base = kin.data.oMi[1]
        force = base.rotation @ rest[:3]
        moment = base.rotation @ rest[3:6] + np.cross(base.translation - r.p_ref[k], force)
        np.testing.assert_allclose(r.residual[k], np.concatenate([force, moment]), atol=1e-6)
    np.testing.assert_allclose(r.p_ref[:, :2], [kin.com(qk)[:2] for qk in q], atol=1e-12)
    np.testing.assert_allclose(r.forces[~contact], 0.0)
    for field in ("forces", "foot_wrench", "cop", "cop_margin", "friction_use", "residual", "torques"):
        assert getattr(r, field).dtype == np.float64, field
    assert r.feasible.dtype == np.bool_ and r.loaded.dtype == np.bool_
    assert r.torques.shape == (T, 10) and r.cop.shape == (T, 2, 2) and r.residual.shape == (T, 6)


def test_summary_and_determinism(kin):
    q, v, a = _sway(kin, T=12)
    contact = np.ones((12, 2), dtype=bool)
    contact[5, 1] = False
    first = contact_wrenches(kin, q, v, a, contact, LIMITS, SOLE)
    second = contact_wrenches(kin, q, v, a, contact, LIMITS, SOLE)
    for field in ContactWrenches.__dataclass_fields__:
        x, y = getattr(first, field), getattr(second, field)
        if isinstance(x, np.ndarray):
            assert np.array_equal(x, y, equal_nan=True), field
    s = first.summary()
    assert set(s) == {"friction_use_max", "cop_margin_min", "feasible_share", "torque_within_share", "torque_ratio_max"}
    assert s["feasible_share"] == pytest.approx(11 / 12)
    assert s["friction_use_max"] == pytest.approx(np.nanmax(first.friction_use))
    assert s["cop_margin_min"] == pytest.approx(np.nanmin(first.cop_margin))
    assert s["torque_ratio_max"] == pytest.approx(first.torque_ratio.max())
    assert 0.0 <= s["friction_use_max"] < 1.0


# -- bad input ------------------------------------------------------------------------------------------------
def _bad_cases(kin, stand):
    T, nv = 3, kin.model.nv
    q = np.repeat(stand[None], T, axis=0)
    good = dict(
        q=q,
        v=np.zeros((T, nv)),
        a=np.zeros((T, nv)),
        contact=np.ones((T, 2), dtype=bool),
        torque_limits=LIMITS,
        sole_size=SOLE,
    )
    nan_q = q.copy()
    nan_q[1, 9] = np.nan
    long_quat = q.copy()
    long_quat[:, 6] = 2.0
    return good, [
        ("q", dict(q=nan_q)),
        ("q", dict(q=q[:, :-1])),
        ("q", dict(q=q[:0], v=np.zeros((0, nv)), a=np.zeros((0, nv)), contact=np.ones((0, 2), dtype=bool))),
        ("q", dict(q=q[0])),
        ("q", dict(q=long_quat)),
        ("v", dict(v=np.zeros((T + 1, nv)))),
        ("a", dict(a=np.full((T, nv), np.inf))),
        ("contact", dict(contact=np.ones((T, 2), dtype=int))),
        ("contact", dict(contact=np.ones((T, 3), dtype=bool))),
        ("torque_limits", dict(torque_limits=LIMITS[:-1])),
        ("torque_limits", dict(torque_limits=-LIMITS)),
        ("sole_size", dict(sole_size=(0.22, -0.11))),
        ("sole_size", dict(sole_size=(0.22,))),
    ]


def test_bad_input_raises_one_line_naming_the_argument(kin, stand):
    good, cases = _bad_cases(kin, stand)
    for name, change in cases:
        args = {**good, **change}
        with pytest.raises(ValueError, match=rf"^{name}\b") as err:
            contact_wrenches(
                kin, args["q"], args["v"], args["a"], args["contact"], args["torque_limits"], args["sole_size"]
            )
        assert "\n" not in str(err.value), name


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("friction", 0.0),
        ("friction", -1.0),
        ("friction", math.nan),
        ("friction", math.inf),
        ("cop_margin", -0.01),
        ("residual_weight", 0.0),
        ("max_iter", 0),
        ("force_tol", 0.0),
    ],
)
def test_bad_config_values(field, value):
    with pytest.raises(ValueError, match=rf"ContactWrenchConfig\.{field}"):
        ContactWrenchConfig(**{field: value})


def test_cop_margin_must_leave_a_sole(kin, stand):
    with pytest.raises(ValueError, match="cop_margin"):
        _static(kin, stand, BOTH, ContactWrenchConfig(cop_margin=0.06))
    with pytest.raises(ValueError, match="^config"):
        _static(kin, stand, BOTH, {"friction": 1.0})


def test_solver_failure_is_one_clear_error(kin, stand):
    with pytest.raises(RuntimeError, match="osqp found no solution") as err:
        _static(kin, stand, LEFT, ContactWrenchConfig(solver="osqp", max_iter=1))
    assert "\n" not in str(err.value)
