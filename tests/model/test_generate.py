"""The robot model: files match the generator, Table 1, MJCF == URDF, the stand keyframe."""

import math

import mujoco
import numpy as np
import pytest

from biped.core.constants import FOOT_FRAMES
from biped.core.robots import get_robot
from biped.model.checks import damping_table, robot_facts, stand_test
from biped.model.generate import generated_files
from biped.model.mou_biped import (
    JOINT_NAMES,
    LOCKED_JOINT_NAMES,
    MJCF_SCENE_PATH,
    PAPER_KD,
    PAPER_KP,
    SCENE_SENSOR_NAMES,
    SENSOR_NAMES,
    TABLE1,
    URDF_PATH,
    design_spec,
)


@pytest.fixture(scope="module")
def mj_model():
    return mujoco.MjModel.from_xml_path(str(MJCF_SCENE_PATH))


def test_committed_files_equal_generated():
    for path, text in generated_files().items():
        assert path.read_text() == text, f"{path} is stale: run python -m biped.model.generate"


def test_joint_names_identical_in_both_files(mj_model):
    mj_joints = [mj_model.joint(i).name for i in range(1, mj_model.njnt)]
    assert tuple(mj_joints) == JOINT_NAMES
    assert tuple(mj_model.actuator(i).name for i in range(mj_model.nu)) == JOINT_NAMES
    kin = get_robot("mou_biped").kinematics()
    pin_joints = [n for n in kin.model.names[2:]]
    assert sorted(pin_joints) == sorted(JOINT_NAMES)
    urdf = URDF_PATH.read_text()
    for name in LOCKED_JOINT_NAMES:  # the 10 upper-body joints exist and are locked
        assert f'<joint name="{name}" type="fixed">' in urdf
    assert len(JOINT_NAMES) + len(LOCKED_JOINT_NAMES) == 20


def test_ranges_in_radians_match_table1(mj_model):
    for i, name in enumerate(JOINT_NAMES, start=1):
        kind = name.split("_", 1)[1]
        lo, hi = mj_model.jnt_range[i]
        assert lo == pytest.approx(math.radians(TABLE1[kind].lower_deg), abs=1e-9)
        assert hi == pytest.approx(math.radians(TABLE1[kind].upper_deg), abs=1e-9)
        assert mj_model.jnt_limited[i]
    # knee flexes over [-140°, 0°]
    knee = mj_model.joint("left_knee_pitch").id
    assert mj_model.jnt_range[knee, 0] == pytest.approx(-2.443460953, abs=1e-8)


def test_torque_limits_are_table1_peaks(mj_model):
    for i, name in enumerate(JOINT_NAMES):
        kind = name.split("_", 1)[1]
        expected = 50.0 if kind == "hip_roll" else TABLE1[kind].peak_torque
        assert mj_model.actuator_forcerange[i].tolist() == pytest.approx([-expected, expected])
        assert mj_model.actuator_forcelimited[i]


def _foot_x_after(mj_model, joint, angle):
    data = mujoco.MjData(mj_model)
    data.qpos[3] = 1.0
    data.qpos[7 + JOINT_NAMES.index(joint)] = angle
    mujoco.mj_kinematics(mj_model, data)
    return data.site("left_foot").xpos.copy()


def test_axis_signs_are_human_like(mj_model):
    zero = _foot_x_after(mj_model, "left_hip_pitch", 0.0)
    assert _foot_x_after(mj_model, "left_hip_pitch", 0.5)[0] > zero[0] + 0.1  # thigh flexes forward
    assert _foot_x_after(mj_model, "left_knee_pitch", -0.5)[0] < zero[0] - 0.1  # foot moves back
    assert _foot_x_after(mj_model, "left_hip_roll", 0.15)[1] > zero[1] + 0.05  # left leg abducts outward
    data = mujoco.MjData(mj_model)
    data.qpos[3] = 1.0
    data.qpos[7 + JOINT_NAMES.index("right_hip_roll")] = 0.15
    mujoco.mj_kinematics(mj_model, data)
    assert data.site("right_foot").xpos[1] < -0.08 - 0.05  # mirrored: right leg abducts outward too


def test_facts_mass_height():
    facts = robot_facts()
    assert facts.total_mass == pytest.approx(30.0, abs=1e-9)
    assert facts.standing_height == pytest.approx(1.33, abs=1e-6)
    assert facts.actuated_dof == 10


def test_sites_and_sensors(mj_model):
    for name in ("imu", *FOOT_FRAMES.values()):
        assert mj_model.site(name) is not None
    assert tuple(mj_model.sensor(i).name for i in range(mj_model.nsensor)) == SENSOR_NAMES + SCENE_SENSOR_NAMES
    data = mujoco.MjData(mj_model)
    mujoco.mj_resetDataKeyframe(mj_model, data, mj_model.key("stand").id)
    mujoco.mj_kinematics(mj_model, data)
    imu_z = data.site("imu").xpos[2]
    hip_yaw_z = data.xanchor[mj_model.joint("left_hip_yaw").id][2]
    assert imu_z - hip_yaw_z == pytest.approx(0.05, abs=1e-9)
    for side in ("left", "right"):  # soles on the floor in the stand keyframe
        assert abs(data.site(f"{side}_foot").xpos[2]) < 1e-6


def test_mjcf_and_urdf_agree_on_random_configurations(mj_model):
    kin = get_robot("mou_biped").kinematics()
    data = mujoco.MjData(mj_model)
    rng = np.random.default_rng(0)
    assert kin.mass == pytest.approx(float(mj_model.body_subtreemass[1]), abs=1e-9)
    lo, hi = mj_model.jnt_range[1:, 0], mj_model.jnt_range[1:, 1]
    worst = np.zeros(4)
    for _ in range(200):
        quat = rng.normal(size=4)
        data.qpos[:] = np.concatenate([rng.normal(size=3), quat / np.linalg.norm(quat), rng.uniform(lo, hi)])
        data.qvel[:] = rng.normal(size=mj_model.nv)
        mujoco.mj_forward(mj_model, data)
        mujoco.mj_subtreeVel(mj_model, data)
        q, v = kin.from_mujoco(data.qpos, data.qvel)
        feet = kin.foot_poses(q)
        c = kin.centroidal(q, v)
        worst = np.maximum(worst, [
            np.abs(c.p_world_com - data.subtree_com[1]).max(),
            max(np.abs(feet[s][:3, 3] - data.site(FOOT_FRAMES[s]).xpos).max() for s in feet),
            max(np.abs(feet[s][:3, :3] - data.site(FOOT_FRAMES[s]).xmat.reshape(3, 3)).max() for s in feet),
            np.abs(c.v_world_com - data.subtree_linvel[1]).max(),
        ])
    assert worst[0] < 1e-6 and worst[1] < 1e-6 and worst[2] < 1e-6 and worst[3] < 1e-6, worst


def test_realistic_inertias(mj_model):
    # no point masses: every moving body has a non-trivial rotational inertia
    for b in range(1, mj_model.nbody):
        assert mj_model.body_inertia[b].min() > 1e-5, mj_model.body(b).name


def test_robot_stands_10_s_at_default_gains():
    result = stand_test(design_spec(), seconds=10.0)
    assert result.stood
    assert result.drift_xy < 0.03 and abs(result.drift_z) < 0.01 and result.tilt < math.radians(5)
    assert result.late_drift < 0.002  # settled, not creeping


def test_paper_gains_cannot_hold_open_loop_stand():
    # the measurement behind the gain choice (docs/robot.md): kp 80 / kd 5 buckles at the knee
    kinds = ("hip_yaw", "hip_roll", "hip_pitch", "knee_pitch", "ankle_pitch")
    result = stand_test(design_spec({k: PAPER_KP for k in kinds}, {k: PAPER_KD for k in kinds}), seconds=5.0)
    assert not result.stood


def test_table1_damping_read_in_milli_units():
    for row in damping_table():
        assert row["speed_raw_damping"] < 0.3 * row["table1_velocity"]  # raw values freeze the joint
        assert row["speed_read_damping"] > row["table1_velocity"]  # our reading lets it reach Table 1 speed
