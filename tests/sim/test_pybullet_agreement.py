"""The two engines agree where they must: the same robot, the stand, a scripted joint trajectory, a free fall.

Tolerances (docs/analysis.md, *Second engine*, gives the measured values):

* the robot: every link origin to 1e-7 m, its orientation and velocity to 1e-6 (PyBullet rounds its
  frames to about 1e-7); every body's mass to 1e-12 kg;
* the stand, held 2 s at the task's 4 ms step: joint angles within 0.02 rad of MuJoCo's, trunk height within
  2 mm, each sole's vertical force within 2 % of the weight of MuJoCo's, the two together within 0.5 % of m g;
* a scripted joint trajectory in the air (sinusoidal targets clear of the joint limits, 1 s), against MuJoCo
  at PyBullet's own step (4 ms / ``SPLIT``): each joint's servo torque within 1e-9 of its peak torque of
  MuJoCo's at every step (without contacts and limits the implicit step is MuJoCo's own,
  ``biped.sim.pybullet_pd``: the same numbers to rounding);
* a free fall of 0.3 s with the stand held: the trunk's height PyBullet's semi-implicit Euler (to 1e-6 m)
  and within ½ g t h of ½ g t².
"""

import copy

import mujoco
import numpy as np
import pytest

pytest.importorskip("pybullet", reason="PyBullet is the optional extra: pip install -e '.[sim2sim]'")

from biped.core.constants import GRAVITY  # noqa: E402
from biped.core.robots import get_robot  # noqa: E402
from biped.model.from_urdf import stand_state  # noqa: E402
from biped.model.scene import load_scene  # noqa: E402
from biped.sim.batched import BatchedSim  # noqa: E402
from biped.sim.pybullet_sim import PyBulletSim  # noqa: E402
from biped.sim.pybullet_world import SPLIT  # noqa: E402
from biped.task.readout import SensorReadout  # noqa: E402

ROBOTS = ("mou_biped", "kid_biped")
DT = 0.004  # the task's physics step [s]
SUBSTEPS = 5


def _scene(name):
    robot = get_robot(name)
    model = load_scene(robot.spec, drop_sensors=("imu_acc",), robot=robot)
    model.opt.timestep = DT
    return robot, model


def _both(robot, model):
    return BatchedSim(model, 1, SUBSTEPS, 1), PyBulletSim(model, 1, SUBSTEPS, robot.urdf)


@pytest.mark.parametrize("name", ROBOTS)
def test_the_same_robot_in_both_engines(name):
    robot, model = _scene(name)
    sim = PyBulletSim(model, 1, 1, robot.urdf)
    world, p = sim.worlds[0], sim.worlds[0].p
    for link, body in world.links.body_of_link.items():  # masses: per MuJoCo body, fused links summed
        if world.links.link_of_body[body] == link:
            total = sum(p.getDynamicsInfo(world.uid, k, physicsClientId=world.client)[0]
                        for k, b in world.links.body_of_link.items() if b == body)
            assert total == pytest.approx(model.body_mass[body], abs=1e-12)
    data = mujoco.MjData(model)
    rng = np.random.default_rng(0)
    for _ in range(5):
        qpos = model.qpos0.copy()
        qpos[:3] = rng.uniform(-0.5, 0.5, 3)
        qpos[3:7] = rng.normal(size=4)
        qpos[3:7] /= np.linalg.norm(qpos[3:7])
        qpos[7:] = rng.uniform(model.jnt_range[1:, 0], model.jnt_range[1:, 1])
        qvel = rng.normal(size=model.nv)
        world.set_state(qpos, qvel)
        data.qpos[:], data.qvel[:] = qpos, qvel
        mujoco.mj_forward(model, data)
        for body, link in world.links.link_of_body.items():
            if link < 0:
                continue
            s = p.getLinkState(world.uid, link, computeLinkVelocity=1, computeForwardKinematics=1,
                               physicsClientId=world.client)
            np.testing.assert_allclose(s[4], data.xpos[body], atol=1e-7)
            R = np.reshape(p.getMatrixFromQuaternion(s[5]), (3, 3))
            np.testing.assert_allclose(R, data.xmat[body].reshape(3, 3), atol=1e-6)
            jacp, jacr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
            mujoco.mj_jac(model, data, jacp, jacr, data.xpos[body], body)  # MuJoCo's velocity of the link's origin
            v_origin = np.asarray(s[6]) + np.cross(s[7], np.subtract(s[4], s[0]))  # PyBullet's is at the link's CoM
            np.testing.assert_allclose(s[7], jacr @ qvel, atol=1e-6)
            np.testing.assert_allclose(v_origin, jacp @ qvel, atol=1e-6)
    sim.close()


def _stand(sim, qpos, ctrl, steps):
    sim.set_qpos_qvel(np.array([0]), qpos[None], np.zeros((1, sim.nv)))
    out = []
    for _ in range(steps):
        out.append(sim.step(ctrl[None]).sensordata.copy())
    return np.concatenate(out, axis=1)


@pytest.mark.parametrize("name", ROBOTS)
def test_the_stand_agrees(name):
    robot, model = _scene(name)
    qpos, ctrl = stand_state(robot, model)
    readout = SensorReadout(model, robot.spec)
    weight = robot.spec.total_mass * GRAVITY
    results = {}
    for key, sim in zip(("mujoco", "pybullet"), _both(robot, model), strict=True):
        sensors = _stand(sim, qpos, ctrl, 100)  # 2 s
        results[key] = (sim.qpos[0].copy(), readout.read(sensors[:, -SUBSTEPS * 10:], 5.0).sole_force[0])
        sim.close()
    (q_mj, f_mj), (q_pb, f_pb) = results["mujoco"], results["pybullet"]
    assert np.abs(q_pb[7:] - q_mj[7:]).max() < 0.02
    assert abs(q_pb[2] - q_mj[2]) < 0.002
    assert np.abs(f_pb - f_mj).max() < 0.02 * weight
    assert f_pb.sum() == pytest.approx(weight, rel=0.005)
    assert f_mj.sum() == pytest.approx(weight, rel=0.005)


def _airborne(model, height):
    qpos = model.qpos0.copy()
    qpos[2] = height
    qpos[3] = 1.0
    return qpos


@pytest.mark.parametrize("name", ROBOTS)
def test_a_scripted_joint_trajectory_gives_the_same_torques(name):
    robot, model = _scene(name)
    readout = SensorReadout(model, robot.spec)
    nominal, peak = robot.spec.nominal_q(), robot.spec.array("peak_torque")
    lower, upper = robot.spec.array("lower"), robot.spec.array("upper")
    phase = np.linspace(0.0, np.pi, len(nominal))
    # 0.3 rad, or less where a limit is nearer: the joint limits (MuJoCo's soft, PyBullet's hard) stay out of it
    amplitude = np.minimum(0.3, 0.5 * np.minimum(nominal - lower, upper - nominal))
    torques = {}
    fine = copy.copy(model)  # MuJoCo at PyBullet's own step: the engines, not their timesteps, compared
    fine.opt.timestep = DT / SPLIT
    sims = (BatchedSim(fine, 1, SUBSTEPS * SPLIT, 1), PyBulletSim(model, 1, SUBSTEPS, robot.urdf))
    for key, sim in zip(("mujoco", "pybullet"), sims, strict=True):
        qpos = _airborne(model, 10.0)  # far above the floor: no contact, the robot falls as it moves
        qpos[7:] = nominal
        sim.set_qpos_qvel(np.array([0]), qpos[None], np.zeros((1, sim.nv)))
        rows = []
        for k in range(50):  # 1 s of 2 Hz sinusoids around the stand
            target = nominal + amplitude * np.sin(2 * np.pi * 2.0 * k * 0.02 + phase)
            rows.append(readout.read(sim.step(target[None]).sensordata, 5.0).torque[0])
        torques[key] = np.array(rows)
        sim.close()
    error = np.abs(torques["pybullet"] - torques["mujoco"]) / peak
    assert error.max() < 1e-9


@pytest.mark.parametrize("name", ROBOTS)
def test_a_free_fall_is_half_g_t_squared(name):
    robot, model = _scene(name)
    sim = PyBulletSim(model, 1, SUBSTEPS, robot.urdf)
    z0 = 10.0
    qpos = _airborne(model, z0)
    qpos[7:] = robot.spec.nominal_q()
    sim.set_qpos_qvel(np.array([0]), qpos[None], np.zeros((1, sim.nv)))
    steps = 15  # 0.3 s
    for _ in range(steps):
        sim.step(qpos[None, 7:])
    n, h = steps * SUBSTEPS * SPLIT, DT / SPLIT
    t = n * h
    # semi-implicit Euler: v_k = -g k h, z_n = z0 - g h^2 n (n + 1) / 2
    assert sim.qpos[0, 2] == pytest.approx(z0 - GRAVITY * h**2 * n * (n + 1) / 2, abs=1e-6)
    assert abs(sim.qpos[0, 2] - (z0 - 0.5 * GRAVITY * t**2)) <= 0.5 * GRAVITY * t * h + 1e-9
    assert sim.qvel[0, 2] == pytest.approx(-GRAVITY * t, abs=1e-9)
    sim.close()
