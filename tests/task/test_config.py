"""The task config's one factory: defaults sized for the robot, whichever way the config is made or copied."""

import pytest

from biped.core.robots import get_robot
from biped.task.config import config_from_dict, default_config


def test_one_factory_sizes_every_config_for_its_robot():
    import dataclasses

    from biped.task.config import TaskConfig, config_to_dict

    with pytest.raises(TypeError, match="robot"):
        TaskConfig()  # no robot is assumed
    with pytest.raises(ValueError, match="TaskConfig.robot must be a loaded robot"):
        TaskConfig(robot="mou_biped")  # a value, not a name: resolved by the factory
    with pytest.raises(ValueError, match="defaults were set for robot None, not 'mou_biped'"):
        TaskConfig(robot=get_robot("mou_biped"))  # only the factory knows the robot's sizes
    kid = default_config(robot="kid_biped")
    assert kid.min_trunk_height == pytest.approx(get_robot("kid_biped").dims.fall_height)
    with pytest.raises(ValueError, match="set for robot 'kid_biped', not 'mou_biped'"):
        dataclasses.replace(kid, robot=get_robot("mou_biped"))  # a copy with another robot keeps the kid's sizes
    assert config_from_dict(config_to_dict(kid)) == kid  # the round trip records what it was sized for
    edited = {**config_to_dict(kid), "robot": "mou_biped"}
    with pytest.raises(ValueError, match="task.sized_for is 'kid_biped', its robot 'mou_biped'"):
        config_from_dict(edited)
