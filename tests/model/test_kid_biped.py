"""The kid-size biped (a URDF alone): files match the generator, the model checks pass, the scene stands."""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from biped.core.robot_config import LEG_ROLES, load_robot
from biped.core.robot_model import check_robot_model
from biped.core.robots import get_robot
from biped.model.from_urdf import build_scene, check_scene, stand_state, stand_test
from biped.model.kid_biped import generate_kid_config, generate_kid_urdf, generated_kid_files
from biped.model.scene import non_foot_bodies


@pytest.fixture(scope="module")
def kid():
    return get_robot("kid_biped")


def _scene(kid, dt: float | None = None) -> mujoco.MjModel:
    model = build_scene(kid)
    if dt is not None:
        model.opt.timestep = dt
    return model


def test_committed_files_equal_generated():
    files = generated_kid_files()
    assert [p.name for p in files] == ["robot.urdf", "robot.toml"]
    assert list(files.values()) == [generate_kid_urdf(), generate_kid_config()]
    for path, text in files.items():
        assert path.read_text() == text, f"{path} is stale: run python -m biped.model.kid_biped"


def test_config_and_model_checks(kid):
    cfg = load_robot("kid_biped")
    facts = check_robot_model(cfg)
    assert cfg.name == "kid_biped" and cfg.mjcf is None and cfg.trunk == "base_link" and cfg.imu == "imu_link"
    assert cfg.roles == LEG_ROLES and "ankle_roll" in cfg.roles
    assert len(facts.joints) == 12 and kid.spec.num_joints == 12
    assert cfg.joint_names[:6] == ("l_hip_yaw", "l_hip_roll", "l_hip_pitch", "l_knee", "l_ankle_pitch", "l_ankle_roll")
    assert cfg.joint_names[6:] == tuple("r" + n[1:] for n in cfg.joint_names[:6])
    assert set(facts.other_joints) == {"waist_yaw", "l_shoulder_pitch", "r_shoulder_pitch"}
    assert cfg.other_joints == "merge"
    assert 5.0 <= facts.total_mass <= 10.0
    for j in facts.joints:  # kid-size servos, read from the URDF
        assert 4.0 <= j.effort <= 12.0 and 6.0 <= j.velocity <= 10.0 and j.damping > 0, j.name
    knee = next(j for j in facts.joints if j.role == "knee_pitch")
    assert knee.lower == pytest.approx(-2.4) and knee.upper == 0.0


def test_axes_mirror_and_frames_are_world_aligned(kid):
    model = _scene(kid)
    axes = {"hip_yaw": (0, 0, 1), "hip_roll": (1, 0, 0), "hip_pitch": (0, -1, 0), "knee_pitch": (0, -1, 0),
            "ankle_pitch": (0, -1, 0), "ankle_roll": (1, 0, 0)}
    mirrored = {"hip_yaw", "hip_roll", "ankle_roll"}
    for role, axis in axes.items():
        for side, s in (("left", 1), ("right", -1)):
            want = np.array(axis) * (s if role in mirrored else 1)
            np.testing.assert_allclose(model.joint(f"{side}_{role}").axis, want, err_msg=f"{side}_{role}")
    for b in range(1, model.nbody):  # every joint frame a pure translation
        np.testing.assert_allclose(model.body_quat[b], [1, 0, 0, 0], err_msg=model.body(b).name)


def test_stand_puts_the_soles_flat_under_the_hips_and_the_head_at_kid_height(kid):
    cfg = kid.config
    pm = pin.buildModelFromUrdf(str(cfg.urdf), pin.JointModelFreeFlyer())
    pd = pm.createData()
    q = pin.neutral(pm)
    q[2] = kid.dims.stand_trunk_height
    for name, value in cfg.stand.items():
        q[pm.joints[pm.getJointId(name)].idx_q] = value
    pin.framesForwardKinematics(pm, pd, q)
    for p in ("l", "r"):
        sole = pd.oMf[pm.getFrameId(f"{p}_sole")]
        np.testing.assert_allclose(sole.rotation, np.eye(3), atol=1e-12)
        assert sole.translation[2] == pytest.approx(0.0, abs=1e-12)
        hip = pd.oMf[pm.getFrameId(f"{p}_thigh")].translation
        ankle = pd.oMf[pm.getFrameId(f"{p}_foot")].translation
        assert ankle[0] == pytest.approx(hip[0], abs=1e-9)  # ankle under the hip pitch axis
    assert 0.35 <= kid.dims.stand_trunk_height <= 0.42 and kid.dims.leg_length == pytest.approx(0.3)
    assert kid.dims.sole_size == (0.12, 0.065)
    model = _scene(kid)
    data = mujoco.MjData(model)
    data.qpos[:] = stand_state(kid, model)[0]
    mujoco.mj_forward(model, data)
    head = model.body("head").geomadr[0]
    assert model.geom_type[head] == mujoco.mjtGeom.mjGEOM_SPHERE
    top = data.geom_xpos[head][2] + model.geom_size[head][0]
    assert 0.6 <= top <= 0.8


def test_scene_matches_pinocchio(kid):
    model = _scene(kid)
    assert model.nu == 12 and model.nq == 7 + 12  # 12 leg actuators in toolkit order; waist, shoulders merged
    assert [model.actuator(i).name for i in range(12)] == list(kid.spec.joint_names)
    assert model.actuator_forcerange[3].tolist() == [-12.0, 12.0]  # the knee's effort, from the URDF
    assert {"torso", "head", "l_forearm", "l_shank"} <= set(non_foot_bodies(model))
    check = check_scene(kid, model)
    assert check.mass_error < 1e-9 and check.com_error < 1e-9 and check.sole_error < 1e-9


@pytest.mark.parametrize("dt", [None, 0.004])  # the toolkit's 500 Hz, and the task's 250 Hz
def test_stands_under_its_pd_gains(kid, dt):
    model = _scene(kid, dt)
    assert model.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    result = stand_test(kid, model, seconds=3.0)
    assert result["drop_m"] < 0.01 and result["tilt_rad"] < 0.06 and result["drift_m"] < 0.02
    data = mujoco.MjData(model)  # standing, only the soles touch the floor
    data.qpos[:], data.ctrl[:] = stand_state(kid, model)
    for _ in range(int(round(1.0 / model.opt.timestep))):
        mujoco.mj_step(model, data)
    for body in non_foot_bodies(model):
        assert data.sensor(f"{body}_floor_contact").data[0] == 0, body
