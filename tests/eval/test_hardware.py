"""Sim-to-real hints against hand-computed values on a synthetic trace."""

import numpy as np
import pytest

from biped.core.constants import GRAVITY
from biped.core.robots import BUILTIN_ROBOT, get_robot
from biped.eval.analysis import analyze_trace
from biped.eval.hardware import hardware_hints
from biped.eval.trace import Trace
from biped.model.mou_biped import design_spec, stand_trunk_height

SPEC = design_spec()
N, DT = 40, 0.02


def _trace(with_drives: bool = True, drop: float = 0.005) -> Trace:
    qpos = np.zeros((N, 17))
    qpos[:, 2], qpos[:, 3], qpos[:, 7:] = stand_trunk_height(SPEC), 1.0, SPEC.nominal_q()
    qpos[19, 2] += drop  # higher the step before the left foot lands at sample 20
    qvel = np.zeros((N, 16))
    qvel[:, 6 + 1] = 1.0  # left hip roll turns at 1 rad/s (48 % of its limit) ...
    torque = np.zeros((N, 10))
    torque[:, 1] = 20.0  # ... against 20 N·m: 20 W
    knee = SPEC.joint_names.index("left_knee_pitch")
    torque[:, knee] = 0.95 * SPEC.array("peak_torque")[knee]
    q_target = np.tile(SPEC.nominal_q(), (N, 1))
    q_target[:, 0] += 5.0 * DT * np.arange(N)  # left hip yaw's target ramps at 5 rad/s
    contact = np.ones((N, 2), dtype=bool)
    contact[10:20, 0] = False  # the left foot swings, lands at sample 20
    force = np.full((N, 2), 0.5 * SPEC.total_mass * GRAVITY)
    force[25, 1] = 2.0 * SPEC.total_mass * GRAVITY
    return Trace(name="synthetic", kind="policy", dt=DT, qpos=qpos, qvel=qvel, command=np.zeros((N, 3)),
                 gait_time=np.zeros(N), contact=contact, segment=np.zeros(N, dtype=np.int64), foot_force=force,
                 torque=torque if with_drives else None, q_target=q_target if with_drives else None,
                 robot=get_robot(BUILTIN_ROBOT))


def test_hints_by_hand():
    hints = hardware_hints([analyze_trace(_trace())], zmp_margin_p5=0.02, zmp_margin_median=0.03, spec=SPEC)
    joints, robot = hints["joints"], hints["robot"]
    assert joints["left_hip_roll"]["power_p99"] == pytest.approx(20.0)
    assert joints["left_hip_roll"]["velocity_p99"] == pytest.approx(1.0)
    assert joints["left_knee_pitch"]["torque_share"] == pytest.approx(0.95)
    assert joints["left_knee_pitch"]["saturated_frac"] == 0.0  # 95 % is under the limit, not at it
    assert joints["left_hip_yaw"]["target_rate_p99"] == pytest.approx(5.0)
    assert robot["power_mean_W"] == pytest.approx(20.0)  # only the hip roll does positive work
    assert robot["touchdowns"] == 1 and robot["impact_velocity_median"] == pytest.approx(0.005 / DT)
    assert robot["peak_contact_force_over_weight"] == pytest.approx(2.0)
    assert robot["samples"] == N - 1  # the reset sample ends no step
    flags = "\n".join(hints["flags"])
    assert "left_knee_pitch: p99 torque" in flags and "saturates" in flags
    assert "left_hip_yaw: the target moves at 5.0 rad/s" in flags  # its limit is 4.2 rad/s
    assert "left_hip_roll" not in flags
    assert "sole's edge" not in flags and "hard landings" not in flags and "body weights" not in flags


def test_edge_walking_hard_landings_and_missing_drives_are_named():
    edge = hardware_hints([analyze_trace(_trace())], zmp_margin_p5=-0.001, zmp_margin_median=0.0, spec=SPEC)
    assert any("relies on the sole's edge" in f for f in edge["flags"])
    hard = hardware_hints([analyze_trace(_trace(drop=0.02))], 0.02, 0.03, spec=SPEC)  # 2 cm in 20 ms: 1 m/s
    assert hard["robot"]["impact_velocity_p95"] == pytest.approx(1.0)
    assert any("touch-downs at 1.00 m/s (p95), over 0.50 m/s: hard landings" in f for f in hard["flags"])
    with pytest.raises(ValueError, match="need policy traces with torque"):
        hardware_hints([analyze_trace(_trace(with_drives=False))], 0.02, 0.03, spec=SPEC)
