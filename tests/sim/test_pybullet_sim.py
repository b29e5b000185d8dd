"""The PyBullet engine behind the task's simulator interface: sensors, ground, pushes, determinism."""

import numpy as np
import pytest

pytest.importorskip("pybullet", reason="PyBullet is the optional extra: pip install -e '.[sim2sim]'")

from biped.core.constants import GRAVITY  # noqa: E402
from biped.core.robots import BUILTIN_ROBOT  # noqa: E402
from biped.task.config import default_config  # noqa: E402
from biped.task.walking import OmniWalkTask  # noqa: E402


def _task(engine="pybullet", **extra):
    cfg = default_config(BUILTIN_ROBOT, num_envs=2, nthread=1, reference_dataset=None, seed=5, engine=engine, **extra)
    return OmniWalkTask(cfg)


def _roll(task, steps, seed=1):
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(steps):
        obs, reward, *_ = task.step(rng.uniform(-0.3, 0.3, size=(task.num_envs, task.action_dim)))
        out.append((obs.copy(), reward.copy(), task.sim.qpos.copy()))
    return out


def test_the_same_seed_gives_the_same_numbers():
    # pushes, and every model perturbed per robot (masses, friction, gains, strength)
    pushes = {"enabled": True, "push_interval_steps": 5, "push_force": [80.0, 80.0], "trunk_com_offset": 0.0}
    runs = [_roll(_task(domain_randomization=pushes), 20) for _ in range(2)]
    for (o1, r1, q1), (o2, r2, q2) in zip(*runs, strict=True):
        np.testing.assert_array_equal(o1, o2)
        np.testing.assert_array_equal(r1, r2)
        np.testing.assert_array_equal(q1, q2)


def test_the_observation_has_the_mujoco_tasks_layout():
    mj, pb = _task("mujoco"), _task()
    assert mj.obs_layout == pb.obs_layout and mj.obs_dim == pb.obs_dim
    np.testing.assert_allclose(pb.observation(), mj.observation(), atol=1e-9)  # the same reset, no step yet


def test_on_a_slope_the_soles_forces_agree_with_mujocos():
    """0.4 s on a 5 deg slope with the start pose held: the soles' net force, friction's sign and size included."""
    slope = {"kind": "slope", "slope_deg": [5.0, 5.0], "slope_direction": 0.0}
    net = {}
    for engine in ("mujoco", "pybullet"):
        task = _task(engine, terrain=slope)
        weight = task.spec.total_mass * GRAVITY
        for _ in range(20):
            result = task.sim.step(task.q_target, force=None)  # the targets held: the start pose
        net[engine] = result.sensordata[:, -1][:, task.readout.force_cols].sum(axis=1) / weight
        height = task.sim.qpos[:, 2] - task.terrain.height(task.sim.qpos[:, :2])
        assert np.all(height > 0.9 * task.robot.dims.stand_trunk_height)  # still up
    assert np.all(net["mujoco"][:, 0] > 0.01)  # the ground holds the robot up the slope (+x): friction
    np.testing.assert_allclose(net["pybullet"], net["mujoco"], atol=0.05)


def test_steps_are_boxes_the_soles_stand_on():
    task = _task(terrain={"kind": "steps", "step_height": 0.05, "tile": 1.0})
    zero = np.zeros((task.num_envs, task.action_dim))
    for _ in range(25):
        task.step(zero)
    sole = task.readout.sole_positions(task.sim.last_sensordata())
    ground = task.terrain.height(sole[..., :2])
    assert np.all(np.abs(sole[..., 2] - ground) < 0.01)  # on the ground under them, not through it


def test_a_contact_sensor_is_minus_the_grounds_force():
    task = _task()
    layout = task.sim.worlds[0].sensors
    row = np.zeros(task.sim.nsensordata)
    link_of_body = task.sim.worlds[0].links.link_of_body
    left, right = (link_of_body[task.model.body(b).id] for b in task.robot.foot_bodies.values())
    links = np.array([left, left, right])
    forces = np.array([[1.0, 2.0, 30.0], [0.0, -1.0, 20.0], [0.5, 0.0, 40.0]])
    points = np.array([[0.1, 0.0, 0.0], [0.2, 0.05, 0.0], [0.3, -0.2, 0.01]])
    layout.fill_contacts(row, links, forces, points)
    cols = task.readout.force_cols
    np.testing.assert_allclose(row[cols[0]], [-1.0, -1.0, -50.0])
    np.testing.assert_allclose(row[cols[1]], [-0.5, 0.0, -40.0])
    cop = task.readout.cop_cols  # the load-weighted point: (30 p0 + 20 p1) / 50 on the left, p2 on the right
    np.testing.assert_allclose(row[cop[0]], [0.14, 0.02, 0.0])
    np.testing.assert_allclose(row[cop[1]], [0.3, -0.2, 0.01])


def test_a_foot_off_the_ground_has_no_centre_of_pressure():
    task = _task()
    layout = task.sim.worlds[0].sensors
    row = np.full(task.sim.nsensordata, 7.0)
    layout.fill_contacts(row, np.zeros(0, dtype=int), np.zeros((0, 3)), np.zeros((0, 3)))
    for cols in task.readout.cop_cols:
        np.testing.assert_array_equal(row[cols], 0.0)
