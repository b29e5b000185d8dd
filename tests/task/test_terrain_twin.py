"""The task's terrain against an exact-geometry twin built another way: same sole forces, same falls.

The toolkit places its ground per robot at run time (a tilted floor plane, box tiles that follow the robot,
the floor moved out of reach under them). The twin is compiled with its geometry in place: a floor plane
compiled tilted, or the raised squares of a checkerboard as fixed boxes on the floor plane, which is the
low squares itself. A robot stands on each (across a step's edge too) and the shipped policy walks on each.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from biped.eval.policy import OnnxPolicy, resolve_policy
from biped.eval.rollout import evaluation_config
from biped.model.scene import scene_spec
from biped.model.terrain import FLOOR_GEOM, slope_quat_wxyz
from biped.sim.batched import BatchedSim
from biped.task.starts import InitialStates
from biped.task.walking import OmniWalkTask

#: Collision bit the twin's boxes share with the soles alone (as the toolkit's tiles do).
_TWIN_BIT = 16


def _twin_models(task: OmniWalkTask, kind: str) -> list[mujoco.MjModel]:
    """The exact-geometry twin of ``task``'s ground, one model shared by its robots (they all have that ground)."""
    cfg = task.cfg.terrain
    ms = scene_spec(task.robot)
    kept = {task.model.sensor(i).name for i in range(task.model.nsensor)}
    for sensor in [s for s in ms.sensors if s.name not in kept]:  # the task drops the accelerometer
        ms.delete(sensor)
    floor = next(g for g in ms.worldbody.geoms if g.name == FLOOR_GEOM)
    if kind == "slope":
        floor.quat = slope_quat_wxyz(np.deg2rad(cfg.slope_deg[0]), cfg.slope_direction)
    else:
        half = 0.5 * cfg.tile
        for i in range(-12, 13):
            for j in range(-12, 13):
                if (i + j) % 2:
                    h = 0.5 * cfg.step_height
                    box = ms.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[half, half, h],
                                                pos=[i * cfg.tile, j * cfg.tile, h])
                    box.contype, box.conaffinity = 0, _TWIN_BIT
        for link in task.robot.foot_bodies.values():
            for geom in ms.body(link).geoms:
                geom.contype |= _TWIN_BIT
    model = ms.compile()
    model.opt.timestep = task.model.opt.timestep
    model.actuator_gainprm[:] = task.model.actuator_gainprm
    model.actuator_biasprm[:] = task.model.actuator_biasprm
    return [model] * task.num_envs


def _task(kind: str, n: int) -> tuple[OmniWalkTask, OnnxPolicy]:
    onnx, train_cfg, _ = resolve_policy("models/policies/omni-v2")
    terrain = {"kind": "slope", "slope_deg": [5.0, 5.0], "slope_direction": 0.0} if kind == "slope" else \
        {"kind": "steps", "step_height": 0.02, "tile": 1.0}
    cfg = evaluation_config(train_cfg, n, 1, 0, 600, {"terrain": terrain})
    return OmniWalkTask(cfg), OnnxPolicy(onnx)


def _on_twin(task: OmniWalkTask, kind: str) -> OmniWalkTask:
    """``task`` with its physics on the twin: the same state layout and sensors, the ground built another way."""
    twin = _twin_models(task, kind)
    assert twin[0].nsensordata == task.model.nsensordata and twin[0].nq == task.model.nq
    substeps = task.sim.substeps
    task.sim.close()
    task.sim = BatchedSim(twin, task.num_envs, substeps, 1)
    return task


def _stand(task: OmniWalkTask, xy: tuple[float, float], steps: int = 50) -> tuple[np.ndarray, float]:
    """Stand ``steps`` with the targets held at the stand; the last step's sole forces [N] and trunk height [m]."""
    init = task.stand_initial_states(task.num_envs, np.random.default_rng(0))
    init.qpos[:, 7:] = task.spec.nominal_q()
    init.qvel[:] = 0.0
    init.qpos[:, :2] = xy
    task.reset(initial_states=InitialStates(qpos=init.qpos, qvel=init.qvel, command=np.zeros((task.num_envs, 3)),
                                            gait_time=np.zeros(task.num_envs)))
    for _ in range(steps):
        _, _, _, _, info = task.step(np.zeros((task.num_envs, task.action_dim)))
    return info["sole_force"][0], float(task.state.trunk_height[0])


def _walk(task: OmniWalkTask, policy: OnnxPolicy, steps: int) -> tuple[int, float]:
    """The shipped policy on random commands: falls, and the mean summed sole force over body weight."""
    obs = task.reset()
    falls, load = 0, []
    weight = float(task.model.body_subtreemass[1]) * 9.81
    for _ in range(steps):
        obs, _, terminated, _, info = task.step(policy(obs))
        falls += int(terminated.sum())
        load.append(info["sole_force"].sum(axis=1)[~terminated] / weight)
    return falls, float(np.mean(np.concatenate(load)))


@pytest.mark.parametrize("kind, xy", [("slope", (2.0, 0.0)), ("steps", (0.5, 0.0)), ("steps", (1.0, 0.0))])
def test_standing_loads_the_soles_as_on_the_exact_twin(kind, xy):
    """On a slope 2 m up, across a step's edge (one foot up, one down) and on a raised square."""
    ours, _ = _task(kind, 1)
    twin, _ = _task(kind, 1)
    twin = _on_twin(twin, kind)
    f_ours, h_ours = _stand(ours, xy)
    f_twin, h_twin = _stand(twin, xy)
    weight = float(ours.model.body_subtreemass[1]) * 9.81
    np.testing.assert_allclose(f_ours, f_twin, atol=0.02 * weight)
    assert h_ours == pytest.approx(h_twin, abs=1e-3)
    if kind == "steps":  # it stands there (the stand's targets topple it slowly on a slope, on both alike)
        assert f_ours.sum() == pytest.approx(weight, rel=0.05)


@pytest.mark.parametrize("kind", ["slope", "steps"])
def test_the_shipped_policy_walks_the_same_on_the_exact_twin(kind):
    ours, policy = _task(kind, 16)
    twin, _ = _task(kind, 16)
    twin = _on_twin(twin, kind)
    falls_ours, load_ours = _walk(ours, policy, 400)
    falls_twin, load_twin = _walk(twin, policy, 400)
    assert abs(falls_ours - falls_twin) <= max(2, 0.5 * max(falls_ours, falls_twin))
    assert load_ours == pytest.approx(load_twin, rel=0.02)


@pytest.mark.parametrize("terrain", [{"kind": "slope", "slope_deg": [10.0, 10.0], "slope_direction": 0.4},
                                     {"kind": "steps", "step_height": 0.04}, {"kind": "rough"}])
def test_starts_leave_no_sole_inside_the_ground(terrain):
    """Joint noise and flat soles on a slope or across a step's edge: the deepest contact is within 1 mm."""
    cfg = evaluation_config({}, 16, 1, 3, 600, {"terrain": terrain, "reset_joint_noise": 0.05})
    task = OmniWalkTask(cfg)
    try:
        init = task.stand_initial_states(16, np.random.default_rng(1))
        init.qpos[:, :2] = np.random.default_rng(2).uniform(-3.0, 3.0, size=(16, 2))
        task.reset(initial_states=init)
        depths = []
        for i, model in enumerate(task.sim.models):
            data = mujoco.MjData(model)
            data.qpos[:] = task.sim.qpos[i]
            mujoco.mj_forward(model, data)
            depths.append(min([data.contact[k].dist for k in range(data.ncon)], default=np.inf))
        assert min(depths) >= -1e-3
        # and it is on the ground, not dropped onto it: the lowest point of its soles (on a 1 mm grid) touches
        face = task.readout.sole_face_points(task.sim.sensors_at(task.sim.qpos, task.sim.qvel), 1e-3)
        face = face.reshape(16, -1, 3)
        clearance = (face[..., 2] - task.terrain.height(face[..., :2])).min(axis=1)
        np.testing.assert_allclose(clearance, 0.0, atol=1e-3)
    finally:
        task.close()


def test_task_heights_above_the_ground_by_hand():
    """On a 5° slope 2 m up and on both sides of a step's edge: the sole heights the rewards read."""
    slope = OmniWalkTask(evaluation_config({}, 1, 1, 0, 600, {"terrain": {"kind": "slope", "slope_deg": [5.0, 5.0],
                                                                          "slope_direction": 0.0}}))
    steps = OmniWalkTask(evaluation_config({}, 1, 1, 0, 600, {"terrain": {"kind": "steps", "step_height": 0.02}}))
    try:
        soles = np.array([[[2.0, 0.1, 0.2], [2.1, -0.1, 0.2]]])
        np.testing.assert_allclose(slope.sole_heights(soles), [[0.2 - 2.0 * np.tan(np.deg2rad(5.0)),
                                                                0.2 - 2.1 * np.tan(np.deg2rad(5.0))]], atol=1e-12)
        edge = np.array([[[0.49, 0.1, 0.05], [0.51, -0.1, 0.05]]])  # the square at x = 1 is 2 cm up
        np.testing.assert_allclose(steps.sole_heights(edge), [[0.05, 0.03]], atol=1e-12)
    finally:
        slope.close()
        steps.close()
