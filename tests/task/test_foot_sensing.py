"""Foot sensing reads the load: the static share standing still, the whole weight in single support.

For the built-in robot, the kid robot (a URDF scene) and a URDF robot whose feet touch the ground through
spheres at the sole's corners. The load is the task's own readout (``biped.task.readout.sole_loads``); it is
checked against statics, against Newton's law over a step, and against ``mj_contactForce``.
"""

from __future__ import annotations

import copy

import mujoco
import numpy as np
import pytest

from biped.core.periods import CONTROL_DT
from biped.eval.contact_zmp import ContactZmp
from biped.eval.policy import OnnxPolicy, resolve_policy
from biped.eval.rollout import evaluation_config
from biped.model.from_urdf import scene_spec
from biped.sim.batched import BatchedSim
from biped.task.config import default_config
from biped.task.starts import InitialStates
from biped.task.walking import OmniWalkTask
from tests.core.test_robot_config import odd_toml, write_robot

GRAVITY = 9.81


def _sphere_feet(task: OmniWalkTask) -> OmniWalkTask:
    """``task`` (a URDF robot) with each sole box replaced by four spheres at its corners."""
    ms = scene_spec(task.robot)
    kept = {task.model.sensor(i).name for i in range(task.model.nsensor)}
    for sensor in [s for s in ms.sensors if s.name not in kept]:
        ms.delete(sensor)
    length, width = task.spec.sole_size
    for side in ("left", "right"):
        box = next(g for g in ms.geoms if g.name == f"{side}_sole_geom")
        body, contype, conaffinity, friction = box.parent, box.contype, box.conaffinity, list(box.friction)
        ms.delete(box)
        r = 0.01
        for sx in (-1, 1):
            for sy in (-1, 1):
                body.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[r, 0, 0], contype=contype,
                              conaffinity=conaffinity, friction=friction,
                              pos=[sx * (0.5 * length - r), sy * (0.5 * width - r), r])
    model = ms.compile()
    model.opt.timestep = task.model.opt.timestep
    model.actuator_gainprm[:] = task.model.actuator_gainprm
    model.actuator_biasprm[:] = task.model.actuator_biasprm
    substeps = task.sim.substeps
    task.sim.close()
    task.sim = BatchedSim([copy.copy(model) for _ in range(task.num_envs)], task.num_envs, substeps, 1)
    return task


def _robots(tmp_path_factory) -> dict[str, OmniWalkTask]:
    merge = {'name = "odd"': 'name = "odd"\nother_joints = "merge"'}  # the task's URDF robots merge other joints
    odd = write_robot(tmp_path_factory.mktemp("odd"), odd_toml(**merge))
    tasks = {}
    for name, robot in (("builtin", "mou_biped"), ("kid", "kid_biped"), ("odd_spheres", str(odd))):
        task = OmniWalkTask(default_config(robot=robot, num_envs=1, nthread=1, reference_dataset=None))
        tasks[name] = _sphere_feet(task) if name == "odd_spheres" else task
    return tasks


@pytest.fixture(scope="module")
def tasks(tmp_path_factory):
    out = _robots(tmp_path_factory)
    yield out
    for task in out.values():
        task.close()


def _stand_still(task: OmniWalkTask, steps: int = 75) -> dict:
    """Hold the stand's targets; the last step's loads and the state it ended in."""
    qpos = np.zeros((1, task.sim.nq))
    qpos[:, 2], qpos[:, 3] = task.robot.dims.stand_trunk_height, 1.0
    qpos[:, 7:7 + task.action_dim] = task.spec.nominal_q()
    task.reset(initial_states=InitialStates(qpos=qpos, qvel=np.zeros((1, task.sim.nv)), command=np.zeros((1, 3)),
                                            gait_time=np.zeros(1)))
    for _ in range(steps):
        _, _, _, _, info = task.step(np.zeros((1, task.action_dim)))
    return info


@pytest.mark.parametrize("name", ["builtin", "kid", "odd_spheres"])
def test_standing_still_each_foot_reads_its_static_share(tasks, name):
    task = tasks[name]
    info = _stand_still(task)
    model = task.sim.models[0]
    data = mujoco.MjData(model)
    data.qpos[:], data.qvel[:] = task.sim.qpos[0], task.sim.qvel[0]
    mujoco.mj_forward(model, data)
    weight = float(model.body_subtreemass[1]) * GRAVITY
    assert np.abs(data.qvel).max() < 0.1  # quasi-static: a slow sway at most
    # the static share: the CoM's place on the line between the soles splits the weight
    p_left, p_right = info["sole_pos"][0, 0, :2], info["sole_pos"][0, 1, :2]
    along = p_left - p_right
    share_left = float(np.dot(data.subtree_com[1, :2] - p_right, along) / np.dot(along, along))
    expected = weight * np.array([share_left, 1.0 - share_left])
    np.testing.assert_allclose(info["sole_force"][0], expected, rtol=0.05)
    assert info["contact"][0].all()


@pytest.mark.parametrize("name", ["builtin", "kid", "odd_spheres"])
def test_the_load_is_the_sum_of_the_contact_forces(tasks, name):
    """The sensor against MuJoCo's contact forces summed per foot by hand (``mj_contactForce``)."""
    task = tasks[name]
    _stand_still(task, steps=10)
    model = task.sim.models[0]
    data = mujoco.MjData(model)
    data.qpos[:], data.qvel[:] = task.sim.qpos[0], task.sim.qvel[0]
    data.ctrl[:task.action_dim] = task.q_target[0]  # both readings come from this one solve whatever the rest
    mujoco.mj_forward(model, data)
    by_hand, f6 = np.zeros(2), np.zeros(6)
    feet = [task.robot.foot_bodies[side] for side in ("left", "right")]
    for i in range(data.ncon):
        c = data.contact[i]
        mujoco.mj_contactForce(model, data, i, f6)
        f_world = c.frame.reshape(3, 3).T @ f6[:3]  # on geom2, from geom1
        for s, foot in enumerate(feet):
            root = model.body(foot).id
            for g, sign in ((c.geom1, -1.0), (c.geom2, 1.0)):
                b = model.geom_bodyid[g]
                while b not in (0, root):
                    b = model.body_parentid[b]
                if b == root:
                    by_hand[s] += sign * f_world[2]
    _, sensed = ContactZmp(model, task.cfg.contact_force_threshold).from_data(data)
    assert by_hand.min() > 1.0
    np.testing.assert_allclose(sensed, by_hand, rtol=1e-9, atol=1e-9)


def com_vz(model: mujoco.MjModel, data: mujoco.MjData, qpos: np.ndarray, qvel: np.ndarray) -> np.ndarray:
    """``(n,)`` the robots' CoM vertical velocities [m/s] at ``(n, nq)``, ``(n, nv)`` states."""
    out = []
    for q, v in zip(qpos, qvel, strict=True):
        data.qpos[:], data.qvel[:] = q, v
        mujoco.mj_forward(model, data)
        mujoco.mj_subtreeVel(model, data)
        out.append(data.subtree_linvel[1, 2])
    return np.array(out)


def single_support_errors(policy: str, robots: int, steps: int) -> np.ndarray:
    r"""``|f_stance − m (g + Δv̄_z / T)| / (m g)`` over the single-support steps of ``policy`` walking (Newton).

    A single-support step is one in which the other foot carries nothing; the first 20 steps settle.
    """
    onnx, train_cfg, _ = resolve_policy(policy)
    task = OmniWalkTask(evaluation_config(train_cfg, robots, 1, 0, 600, {}))
    act = OnnxPolicy(onnx)
    model = task.model
    data = mujoco.MjData(model)
    mass, period = float(model.body_subtreemass[1]), CONTROL_DT
    obs, errors = task.reset(), []
    try:
        for k in range(steps):
            before = com_vz(model, data, task.sim.qpos, task.sim.qvel)
            obs, _, terminated, truncated, info = task.step(act(obs))
            if k < 20:
                continue
            need = mass * (GRAVITY + (com_vz(model, data, task.sim.qpos, task.sim.qvel) - before) / period)
            load = info["sole_force"]
            single = (load.min(axis=1) == 0.0) & ~(terminated | truncated)
            errors += list(np.abs(load.max(axis=1) - need)[single] / (mass * GRAVITY))
    finally:
        task.close()
    return np.array(errors)


@pytest.mark.parametrize("policy", ["models/policies/omni-v2", "models/policies/kid-omni-v1",
                                    "models/policies/g1-omni-v1"])
def test_in_single_support_the_stance_foot_carries_the_weight(policy):
    r"""Over a step, the ground's mean vertical force is :math:`m (g + \Delta \bar v_z / T)` (Newton)."""
    errors = single_support_errors(policy, 4, 150)
    assert len(errors) > 100  # it walks: most steps are single support
    assert np.median(errors) < 0.01 and np.mean(errors < 0.05) > 0.99
