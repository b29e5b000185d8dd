"""Domain randomization and fixed perturbations: the model changes, the neutral config, pushes on the simulator."""

import mujoco
import numpy as np
import pytest

from biped.core.robots import BUILTIN_ROBOT, get_robot
from biped.model.scene import load_scene
from biped.sim.batched import BatchedSim
from biped.sim.randomization import DomainRandomizationConfig, perturbed_model, push_forces, randomized_models


@pytest.fixture(scope="module")
def base():
    return load_scene(robot=get_robot(BUILTIN_ROBOT))


def test_perturbed_model_scales_what_it_names_and_leaves_the_base_alone(base):
    trunk = base.body("trunk").id
    m = perturbed_model(base, friction_scale=0.3, trunk_mass_scale=1.2, kp_scale=0.8, motor_strength=0.5,
                        trunk_com_offset=np.array([0.01, 0.0, 0.0]))
    assert m.body_mass[trunk] == pytest.approx(1.2 * base.body_mass[trunk])
    np.testing.assert_allclose(np.delete(m.body_mass, trunk), np.delete(base.body_mass, trunk))
    np.testing.assert_allclose(m.geom_friction[:, 0], 0.3 * base.geom_friction[:, 0])
    np.testing.assert_allclose(m.actuator_gainprm[:, 0], 0.8 * base.actuator_gainprm[:, 0])
    np.testing.assert_allclose(m.actuator_biasprm[:, 2], 0.8 * base.actuator_biasprm[:, 2])
    np.testing.assert_allclose(m.actuator_forcerange, 0.5 * base.actuator_forcerange)
    assert m.body_ipos[trunk, 0] == pytest.approx(base.body_ipos[trunk, 0] + 0.01)
    assert base.geom_friction[0, 0] == 1.0  # unchanged


def test_the_neutral_config_changes_nothing(base):
    cfg = DomainRandomizationConfig.neutral()
    assert cfg.enabled and not cfg.changes_models() and not cfg.pushes() and cfg.noise() == {}
    assert randomized_models(base, 3, np.random.default_rng(0), cfg) == [base] * 3
    one = DomainRandomizationConfig.neutral(friction_scale=(0.3, 0.3))
    models = randomized_models(base, 2, np.random.default_rng(0), one)
    assert models[0] is not base and np.all(models[1].geom_friction[:, 0] == pytest.approx(0.3))


def test_push_forces_are_horizontal_with_the_drawn_or_fixed_direction():
    rng = np.random.default_rng(0)
    fixed = push_forces(4, rng, DomainRandomizationConfig(push_force=(100.0, 100.0), push_direction=np.pi / 2))
    np.testing.assert_allclose(fixed, np.tile([0.0, 100.0, 0.0], (4, 1)), atol=1e-9)
    drawn = push_forces(500, rng, DomainRandomizationConfig(push_force=(0.0, 150.0)))
    assert np.all(drawn[:, 2] == 0.0) and np.linalg.norm(drawn, axis=1).max() <= 150.0
    assert np.ptp(np.arctan2(drawn[:, 1], drawn[:, 0])) > 6.0


def test_a_push_changes_the_robots_momentum_by_its_impulse(base):
    """No gravity, no contact: the robot's linear momentum changes by exactly F · t."""
    m = perturbed_model(base)
    m.opt.gravity[:] = 0.0
    sim = BatchedSim(m, 1, 5, 1, push_body=m.body("trunk").id)
    qpos = np.zeros((1, m.nq))
    qpos[0, 2], qpos[0, 3] = 3.0, 1.0
    sim.set_qpos_qvel(np.arange(1), qpos, np.zeros((1, m.nv)))
    force = np.zeros((1, 5, 3))
    force[0, :3] = [40.0, -20.0, 0.0]  # three of the five substeps
    sim.step(np.zeros((1, m.nu)), force=force)
    data = mujoco.MjData(m)
    data.qpos[:], data.qvel[:] = sim.qpos[0], sim.qvel[0]
    mujoco.mj_forward(m, data)
    mujoco.mj_subtreeVel(m, data)
    momentum = data.subtree_linvel[1] * m.body_subtreemass[1]
    np.testing.assert_allclose(momentum, [40.0 * 3 * m.opt.timestep, -20.0 * 3 * m.opt.timestep, 0.0], atol=1e-5)
    sim.close()
    with pytest.raises(ValueError, match="without push_body"):
        BatchedSim(m, 1, 5, 1).step(np.zeros((1, m.nu)), force=force)


def test_bad_ranges_are_one_line_errors():
    with pytest.raises(ValueError, match="low <= high"):
        DomainRandomizationConfig(kp_scale=(1.2, 0.8))
    with pytest.raises(ValueError, match="push_force"):
        DomainRandomizationConfig(push_force=(0.0, float("inf")))
    with pytest.raises(ValueError, match="action_delay_steps"):
        DomainRandomizationConfig(action_delay_steps=(0, 1.5))


def test_ranges_from_json_lists_are_checked_too():
    from biped.task.config import config_from_dict

    with pytest.raises(ValueError, match="kp_scale must satisfy low <= high"):
        config_from_dict({"domain_randomization": {"kp_scale": [1.2, 0.8]}})


def test_contact_stiffness_is_drawn_per_robot_last_and_only_with_a_range(base):
    plain = DomainRandomizationConfig(enabled=True)
    drawn = DomainRandomizationConfig(enabled=True, contact_timeconst=(0.008, 0.02))
    old = randomized_models(base, 3, np.random.default_rng(4), plain)
    new = randomized_models(base, 3, np.random.default_rng(4), drawn)
    # robot 0 draws what it drew without the range, then its time constant (the next robot's draws move on)
    np.testing.assert_array_equal(new[0].geom_friction, old[0].geom_friction)
    np.testing.assert_array_equal(new[0].actuator_forcerange, old[0].actuator_forcerange)
    np.testing.assert_array_equal(old[0].geom_solref, base.geom_solref)
    values = [float(np.unique(m.geom_solref[:, 0])[0]) for m in new]  # one value on every geom of a robot
    assert all(0.008 <= v <= 0.02 for v in values) and len(set(values)) == 3
    np.testing.assert_array_equal(new[0].geom_solref[:, 1], base.geom_solref[:, 1])  # the damping ratio stays
    assert perturbed_model(base, contact_timeconst=0.01).geom_solref[0, 0] == 0.01
    assert DomainRandomizationConfig.neutral(contact_timeconst=(0.01, 0.01)).changes_models()


def test_the_task_refuses_a_contact_range_below_two_physics_steps_or_in_pybullet():
    from biped.task.config import default_config

    dr = {"enabled": True, "contact_timeconst": [0.006, 0.02]}
    with pytest.raises(ValueError, match=r"domain_randomization.contact_timeconst must be at least two physics"):
        default_config(BUILTIN_ROBOT, domain_randomization=dr)  # the default 4 ms step
    assert default_config(BUILTIN_ROBOT, domain_randomization=dr, physics_dt=0.002)
    with pytest.raises(ValueError, match="MuJoCo's options"):
        default_config(BUILTIN_ROBOT, engine="pybullet", domain_randomization={**dr, "contact_timeconst": [0.01, 0.02],
                                                                              "trunk_com_offset": 0.0})
