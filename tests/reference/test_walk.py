"""Walk pattern generation: landing accuracy, limits, full-body ZMP, timing/phase, error wrapping.

Short hand-made plans (2-4 steps) keep this file at a few seconds. The ZMP figure asserted here (full-body
ZMP inside the support polygon on >= 95 % of samples after the correction) is the requirement; the
measured shares are in docs/reference.md.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from biped.core.gait import GaitConfig, foot_height_targets, stance_mask
from biped.core.robots import BUILTIN_ROBOT, get_robot
from biped.core.support import polygon_signed_distance, signed_distances, support_polygon
from biped.model.mou_biped import MJCF_SCENE_PATH, design_spec
from reference.footsteps import Footstep
from reference.walk import WalkConfig, WalkGenerationError, WalkGenerator, finite_difference_states


def _frame(x, y, theta):
    T = np.eye(4)
    T[:2, :2] = [[math.cos(theta), -math.sin(theta)], [math.sin(theta), math.cos(theta)]]
    T[:2, 3] = (x, y)
    return T


def straight_plan(n=4, length=0.15, first="right"):
    """Initial feet (the first mover first), ``n`` forward steps, then a squaring-up step."""
    y = {"left": 0.08, "right": -0.08}
    other = {"left": "right", "right": "left"}
    steps = [Footstep(0.0, y[first], 0.0, first), Footstep(0.0, y[other[first]], 0.0, other[first])]
    x, side = 0.0, first
    for _ in range(n):
        x += length
        steps.append(Footstep(x, y[side], 0.0, side))
        side = other[side]
    steps.append(Footstep(x, y[side], 0.0, side))
    return steps


def turn_plan():
    """Turn left in place-ish by 0.3 rad per step pair, starting with the left foot."""
    steps = [Footstep(0.0, 0.08, 0.0, "left"), Footstep(0.0, -0.08, 0.0, "right")]
    theta = 0.0
    for k in range(4):
        theta += 0.15
        side = "left" if k % 2 == 0 else "right"
        sign = 1.0 if side == "left" else -1.0
        steps.append(
            Footstep(0.05 * k - sign * 0.08 * math.sin(theta), sign * 0.08 * math.cos(theta), theta, side)
        )
    last = steps[-1]
    steps.append(Footstep(last.x - 0.16 * math.sin(theta), last.y + 0.16 * math.cos(theta), theta, "left"))
    return steps


def lateral_plan():
    """Two side steps to the left (separation 0.22 m, then back to 0.16 m)."""
    return [
        Footstep(0.0, 0.08, 0.0, "left"),
        Footstep(0.0, -0.08, 0.0, "right"),
        Footstep(0.0, 0.14, 0.0, "left"),
        Footstep(0.0, -0.02, 0.0, "right"),
        Footstep(0.0, 0.20, 0.0, "left"),
        Footstep(0.0, 0.04, 0.0, "right"),
    ]


PLANS = {"straight": straight_plan(), "turn": turn_plan(), "lateral": lateral_plan()}


@pytest.fixture(scope="module")
def generator():
    return WalkGenerator(WalkConfig(robot=get_robot(BUILTIN_ROBOT)))


@pytest.fixture(scope="module")
def walks(generator):
    return {name: generator.generate(plan) for name, plan in PLANS.items()}


@pytest.fixture(scope="module")
def fine_walk():
    """The straight walk at the IK rate (100 Hz output), for finite differences in the tests."""
    return WalkGenerator(WalkConfig(output_rate=100.0, robot=get_robot(BUILTIN_ROBOT))).generate(PLANS["straight"])


def test_output_rate_and_shapes(walks):
    w = walks["straight"]
    T = len(w)
    assert w.dt == pytest.approx(0.02)
    assert np.allclose(np.diff(w.t), 0.02)
    assert w.q.shape == (T, 10) and w.qd.shape == (T, 10)
    assert w.qpos().shape == (T, 17) and w.qvel().shape == (T, 16)
    assert w.feet_pos.shape == (T, 2, 3) and w.com.shape == (T, 3)
    assert w.zmp.shape == w.zmp_planned.shape == (T, 2)
    assert w.footsteps.shape == (len(PLANS["straight"]), 3)
    np.testing.assert_allclose(np.linalg.norm(w.qpos()[:, 3:7], axis=1), 1.0, atol=1e-9)


@pytest.mark.parametrize("name", list(PLANS))
def test_landing_error_below_1cm(walks, name):
    """Feet on the floor sit on their planned footsteps within 1 cm (recomputed by MuJoCo FK)."""
    w = walks[name]
    assert w.validation.landing_error_max <= 0.01
    model = mujoco.MjModel.from_xml_path(str(MJCF_SCENE_PATH))
    data = mujoco.MjData(model)
    sites = {
        side: mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, f"{side}_foot") for side in ("left", "right")
    }
    qpos = w.qpos()
    checked = 0
    for i in range(len(w)):
        if w.support[i] == 0 and w.next_step[i] not in (2, len(w.footsteps)):
            continue  # inter-step double support: covered by the single supports around it
        data.qpos[:] = qpos[i]
        mujoco.mj_kinematics(model, data)
        for s, side in enumerate(("left", "right")):
            if not w.contact[i, s]:
                continue
            pos = data.site_xpos[sites[side]]
            # the footstep this foot stands on: the last one of its side landed before next_step
            k = max(j for j in range(min(w.next_step[i], len(w.footsteps))) if w.footstep_sides[j] == s)
            assert np.hypot(*(pos[:2] - w.footsteps[k, :2])) <= 0.01
            assert abs(pos[2]) <= 0.01
            checked += 1
    assert checked > 0


@pytest.mark.parametrize("name", list(PLANS))
def test_joint_position_and_velocity_limits(walks, name):
    spec = design_spec()
    w = walks[name]
    assert np.all(w.q >= spec.array("lower") - 1e-6)
    assert np.all(w.q <= spec.array("upper") + 1e-6)
    # the IK's velocity limits are 0.9x Table 1 (WalkConfig.velocity_limit_scale); the stored rates are
    # differences of the stored q at the output rate, which average the IK's
    assert np.all(np.abs(w.qd) <= 0.9 * spec.array("max_velocity") * (1 + 1e-3))
    assert w.validation.joint_limit_violation_max <= 1e-6


@pytest.mark.parametrize("name", list(PLANS))
def test_zmp_qp_keeps_the_margin(walks, name):
    """The sequential ZMP QP puts the full-body ZMP at least its margin (less the tolerance) inside."""
    cfg = WalkConfig(robot=get_robot(BUILTIN_ROBOT))
    v = walks[name].validation
    assert v.zmp_margin_min >= cfg.zmp_qp_margin - cfg.zmp_qp_tolerance - 1e-3
    assert v.contact_feasible >= 0.9 and 0.0 <= v.torque_within <= 1.0


def test_centroidal_optimizer_path():
    """``optimizer="centroidal"``: IPOPT solves the plan, the IK tracks its CoM, the ZMP QP corrects the rest."""
    lipm = WalkGenerator(WalkConfig(robot=get_robot(BUILTIN_ROBOT)))
    gen = WalkGenerator(WalkConfig(optimizer="centroidal", robot=get_robot(BUILTIN_ROBOT)))
    w = gen.generate(PLANS["straight"])
    plan = gen.last_centroidal
    assert plan is not None and plan.success
    assert w.validation.zmp_inside >= 0.95 and w.validation.landing_error_max <= 0.01
    # its CoM is not the LIPM's (the optimiser moved it), yet close to it (loose reference)
    w0 = lipm.generate(PLANS["straight"])
    gap = np.abs(w.com[:, :2] - w0.com[:, :2]).max()
    assert 1e-3 < gap < 0.05
    assert lipm.last_centroidal is None


def test_full_body_zmp_matches_robot_kinematics(fine_walk, generator):
    """The generator's batched full-body ZMP equals RobotKinematics.zmp with finite-difference v, a."""
    w = fine_walk
    kin = get_robot("mou_biped").kinematics()
    q = np.concatenate([w.base_pos, w.base_quat, w.q], axis=1)  # Pinocchio layout, toolkit joint order
    q_pin = np.array([kin.configuration(r[:3], r[3:7], r[7:]) for r in q])
    v, a = finite_difference_states(q_pin, w.dt)
    for i in range(5, len(w) - 5, 17):
        np.testing.assert_allclose(kin.zmp(q_pin[i], v[i], a[i]), w.zmp[i], atol=1e-6)


@pytest.mark.parametrize("name", list(PLANS))
def test_full_body_zmp_inside_after_correction(walks, name):
    """>= 95 % of samples have the full-body ZMP inside the planned support polygon (independent check)."""
    w = walks[name]
    sole = design_spec().sole_size
    frames = [_frame(*f) for f in w.footsteps]
    inside = []
    for i in range(len(w)):
        nxt = int(w.next_step[i])
        stand = {}
        for s in range(2):
            if w.contact[i, s]:
                k = max(j for j in range(min(nxt, len(frames))) if w.footstep_sides[j] == s)
                stand[s] = frames[k]
        poly = support_polygon(stand.get(0, np.eye(4)), stand.get(1, np.eye(4)), 0 in stand, 1 in stand, sole)
        inside.append(polygon_signed_distance(w.zmp[i], poly) > 0.0)
    share = float(np.mean(inside))
    assert share >= 0.95
    assert share == pytest.approx(w.validation.zmp_inside, abs=0.03)
    assert w.validation.zmp_inside >= w.validation.zmp_inside_before
    assert w.validation.zmp_error_rms <= w.validation.zmp_error_rms_before + 1e-9
    assert w.validation.zmp_planned_inside >= 0.99


def test_signed_distances_match_kinematics():
    poly = support_polygon(_frame(0, 0.08, 0.1), _frame(0.1, -0.08, -0.2), True, True, (0.22, 0.11))
    pts = np.random.default_rng(0).uniform(-0.3, 0.3, (200, 2))
    expected = np.array([polygon_signed_distance(p, poly) for p in pts])
    np.testing.assert_allclose(signed_distances(pts, poly), expected, atol=1e-12)


def test_timing_matches_gait_config(walks):
    """Single support 12 steps (0.24 s), double support 3 steps (0.06 s), swing apex 0.07 m."""
    w = walks["straight"]
    gait = GaitConfig()
    single = w.support != 0
    edges = np.flatnonzero(np.diff(single.astype(int)))
    runs = np.diff(edges)  # alternating single / double run lengths between the first and last transition
    singles, doubles = runs[::2], runs[1::2]
    assert set(singles.tolist()) == {gait.swing_steps - 1}  # 0.24 s; lift-off sample counts as double
    assert set(doubles.tolist()) == {gait.stance_steps + 1}
    swing_z = np.where(w.contact, 0.0, w.feet_pos[..., 2]).max()
    assert swing_z == pytest.approx(gait.swing_height, abs=2e-3)


@pytest.mark.parametrize("name", list(PLANS))
def test_phase_follows_gait_function(walks, name):
    """Contact agrees with biped.core.gait.stance_mask(phase) except at lift-off instants; heights track."""
    w = walks[name]
    mask = stance_mask(w.phase)
    lift_off = np.zeros(len(w), bool)
    lift_off[:-1] = (w.support[:-1] == 0) & (w.support[1:] != 0)
    agree = np.all(mask == w.contact, axis=1)
    assert np.all(agree | lift_off)
    targets = foot_height_targets(w.phase)
    assert np.abs(w.feet_pos[..., 2] - targets).max() < 0.03  # placo's cubic vs the gait parabola
    assert np.all((w.phase >= 0) & (w.phase < GaitConfig().period_steps))
    # the right foot swings in the first half period
    right_swing = ~w.contact[:, 1]
    assert np.all(w.phase[right_swing] < GaitConfig().half_steps)


def test_first_mover_sets_phase(generator):
    w = generator.generate(straight_plan(n=2, first="left"))
    assert w.phase[0] == pytest.approx(15.0)
    assert not w.contact[:, 0].all()


def test_equivalent_command_straight(walks):
    """0.15 m steps every 0.3 s: 0.5 m/s forward in steady state, no sideways or turning command."""
    w = walks["straight"]
    steady = (w.next_step >= 4) & (w.next_step < len(w.footsteps) - 1)
    assert steady.any()
    np.testing.assert_allclose(w.command[steady, 0], 0.15 / 0.3, atol=2e-3)
    np.testing.assert_allclose(w.command[steady, 1:], 0.0, atol=2e-3)
    assert np.all(w.command[w.next_step == len(w.footsteps)] == 0.0)


def test_equivalent_command_turn(walks):
    w = walks["turn"]
    walking = w.next_step < len(w.footsteps)
    assert np.all(w.command[walking, 2] > 0.0)  # turning left


def test_placo_failure_is_wrapped(generator):
    """A 3 m jump makes placo's LIPM QP fail; the error is one line naming the plan and the parameters."""
    steps = [
        Footstep(0.0, 0.08, 0.0, "left"),
        Footstep(0.0, -0.08, 0.0, "right"),
        Footstep(3.0, 0.08, 0.0, "left"),
        Footstep(3.0, -0.08, 0.0, "right"),
    ]
    with pytest.raises(WalkGenerationError) as info:
        generator.generate(steps)
    msg = str(info.value)
    assert "\n" not in msg
    assert "start=(0.000, 0.000, 0.000)" in msg and "goal=(3.000, 0.000, 0.000)" in msg and "steps=2" in msg
    assert "WalkConfig(" in msg and "com_height=0.67" in msg


def test_absurd_parameter_is_wrapped():
    """A 10 cm ZMP margin on an 11 cm wide sole leaves no room for the ZMP: placo's LIPM QP fails."""
    with pytest.raises(WalkGenerationError, match=r"zmp_margin=0\.1.*Failed to plan CoM") as info:
        WalkGenerator(WalkConfig(zmp_margin=0.1, robot=get_robot(BUILTIN_ROBOT))).generate(PLANS["straight"])
    assert "\n" not in str(info.value)


def test_unreachable_com_fails_validation():
    """A 1.5 m CoM height on 0.7 m legs cannot be tracked: the walk comes back but fails its checks."""
    walk = WalkGenerator(WalkConfig(com_height=1.5, robot=get_robot(BUILTIN_ROBOT))).generate(PLANS["straight"])
    assert any("CoM residual" in f for f in walk.validation.failures())


def test_malformed_plan_is_rejected(generator):
    steps = straight_plan()
    bad = steps[:2] + [steps[3]] + steps[3:]
    with pytest.raises(WalkGenerationError, match="must alternate"):
        generator.generate(bad)
    with pytest.raises(WalkGenerationError, match="at least 1 step"):
        generator.generate(steps[:2])


def test_config_validation():
    with pytest.raises(ValueError, match="optimizer"):
        WalkConfig(optimizer="spline", robot=get_robot(BUILTIN_ROBOT))
    with pytest.raises(ValueError, match="velocity_limit_scale"):
        WalkConfig(velocity_limit_scale=1.5, robot=get_robot(BUILTIN_ROBOT))
    with pytest.raises(ValueError, match="zmp_qp_trust_region"):
        WalkConfig(zmp_qp_trust_region=0.0, robot=get_robot(BUILTIN_ROBOT))
    with pytest.raises(ValueError, match="integer multiple"):
        WalkConfig(ik_rate=75.0, robot=get_robot(BUILTIN_ROBOT))
    with pytest.raises(ValueError, match="lipm_dt"):
        WalkConfig(lipm_dt=0.05, robot=get_robot(BUILTIN_ROBOT))
    with pytest.raises(ValueError, match="finite"):
        WalkConfig(com_height=float("nan"), robot=get_robot(BUILTIN_ROBOT))


def test_deterministic(generator):
    a = generator.generate(PLANS["lateral"])
    b = generator.generate(PLANS["lateral"])
    np.testing.assert_array_equal(a.q, b.q)


def test_plots_write_pngs(walks, tmp_path):
    from biped.viz.plots import plot_foot_heights, plot_top_view
    from reference.footsteps import GridMap

    occupancy = np.zeros((40, 40), bool)
    occupancy[30:35, 10:20] = True
    grid = GridMap(occupancy, 0.025, (-0.2, -0.5, 0.0))
    for path in (
        plot_top_view(walks["turn"], tmp_path / "top.png", grid=grid, title="turn", sole_size=(0.22, 0.11)),
        plot_foot_heights(walks["turn"], tmp_path / "heights.png"),
    ):
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
