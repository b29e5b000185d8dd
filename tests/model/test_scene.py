"""The scene's solver options (``set_physics``): what they set, and that a stiffer contact sinks less."""

import mujoco
import numpy as np
import pytest

from biped.core.robots import get_robot
from biped.model.scene import load_scene, set_physics
from biped.task.config import default_config


def _stand_depth(model: mujoco.MjModel, seconds: float = 1.0) -> float:
    """The deepest floor contact [m] after holding the stand keyframe for ``seconds``."""
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    data.ctrl[:] = data.qpos[7 : 7 + model.nu]
    for _ in range(round(seconds / model.opt.timestep)):
        mujoco.mj_step(model, data)
    return -min(float(data.contact[i].dist) for i in range(data.ncon))


def test_each_option_reaches_the_model_and_none_leaves_it():
    model = load_scene(robot=get_robot("mou_biped"))
    before = (model.opt.iterations, model.opt.timestep, model.geom_solref.copy(), model.opt.cone)
    set_physics(model)
    assert (model.opt.iterations, model.opt.timestep, model.opt.cone) == (before[0], before[1], before[3])
    np.testing.assert_array_equal(model.geom_solref, before[2])
    set_physics(model, 7, 0.001, 0.005, "elliptic")
    assert (model.opt.iterations, model.opt.timestep) == (7, 0.001)
    assert np.all(model.geom_solref[:, 0] == 0.005) and np.all(model.geom_solref[:, 1] == before[2][:, 1])
    assert model.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC
    with pytest.raises(ValueError, match="friction_cone must be one of"):
        set_physics(model, friction_cone="conic")


def test_a_stiffer_contact_sinks_the_stand_less():
    # MuJoCo's contact is a spring of stiffness ∝ 1 / timeconst² (damping ratio 1): a static load sinks a
    # contact by ∝ timeconst², 25x less at 0.004 s than at the scene's 0.02 s (the impedance's width aside)
    soft, stiff = (load_scene(robot=get_robot("mou_biped")) for _ in range(2))
    set_physics(stiff, contact_timeconst=0.004)
    depth_soft, depth_stiff = _stand_depth(soft), _stand_depth(stiff)
    assert 0.0 < depth_stiff < depth_soft / 10.0


@pytest.mark.parametrize(("overrides", "message"), [
    ({"friction_cone": "conic"}, "friction_cone must be one of ('pyramidal', 'elliptic')"),
    ({"contact_timeconst": 0.006}, "contact_timeconst must be at least two physics steps (0.008 s)"),
    ({"contact_timeconst": 0.0}, "contact_timeconst must be"),
    ({"contact_timeconst": 0.01, "engine": "pybullet"}, "contact_timeconst and friction_cone are MuJoCo's"),
])
def test_contact_options_the_task_refuses(overrides, message):
    with pytest.raises(ValueError) as err:
        default_config("mou_biped", **overrides)
    assert message in str(err.value) and "\n" not in str(err.value)


def test_the_cop_sensor_is_the_load_weighted_point_of_the_foots_contacts():
    model = load_scene(robot=get_robot("mou_biped"))
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    data.ctrl[:] = data.qpos[7 : 7 + model.nu]
    trunk = model.body("trunk").id
    for _ in range(300):  # leaning forward under a steady 20 N push: the CoPs move toward the toes
        data.xfrc_applied[trunk, 0] = 20.0
        mujoco.mj_step(model, data)
    for side in ("left", "right"):
        sensor = model.sensor(f"{side}_foot_cop")
        cop = data.sensordata[sensor.adr[0] : sensor.adr[0] + 3]
        foot = model.body(f"{side}_foot_link").id
        load, moment = 0.0, np.zeros(3)
        for i in range(data.ncon):
            c = data.contact[i]
            if foot in (model.geom_bodyid[c.geom1], model.geom_bodyid[c.geom2]):
                f = np.zeros(6)
                mujoco.mj_contactForce(model, data, i, f)
                fz = abs((c.frame.reshape(3, 3).T @ f[:3])[2])
                load, moment = load + fz, moment + fz * c.pos
        assert load > 0.0
        np.testing.assert_allclose(cop, moment / load, atol=1e-9)
        assert cop[0] > data.sensordata[model.sensor(f"{side}_foot_pos").adr[0]]  # ahead of the sole centre
