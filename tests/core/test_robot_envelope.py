"""A robot's measured command range: read from envelope.json, checked, refused when stale or malformed."""

import json

import pytest

from biped.core.robot_envelope import ENVELOPE_FILE, read_command_range
from biped.core.robots import get_robot
from biped.task.config import command_box, command_range, default_config


def _write(folder, box, robot_hash="abc"):
    (folder / ENVELOPE_FILE).write_text(json.dumps({"box": box, "robot_hash": robot_hash}))


def test_a_box_is_read_and_a_folder_without_one_has_none(tmp_path):
    assert read_command_range(tmp_path, "abc") is None
    _write(tmp_path, {"low": [-0.4, -0.2, -0.5], "high": [0.5, 0.2, 0.5]})
    assert read_command_range(tmp_path, "abc") == ((-0.4, -0.2, -0.5), (0.5, 0.2, 0.5))


@pytest.mark.parametrize("content, words", [
    ("{not json", "not a JSON envelope"),
    (json.dumps({"box": {"low": [0.1, -0.2, -0.5], "high": [0.5, 0.2, 0.5]}, "robot_hash": "abc"}), "low <= 0 <= high"),
    (json.dumps({"box": {"low": [-0.1, -0.2], "high": [0.5, 0.2]}, "robot_hash": "abc"}), "three finite numbers"),
    (json.dumps({"box": {"low": [-0.1, "x", -0.5], "high": [0.5, 0.2, 0.5]}, "robot_hash": "abc"}), "three finite"),
    (json.dumps({"box": {"low": [-0.1, -0.2, -0.5], "high": [0.5, 0.2, 1e999]}, "robot_hash": "abc"}), "finite"),
    (json.dumps([1, 2]), "'box' must hold"),
    (json.dumps({"box": {"low": [-0.1, -0.2, -0.5], "high": [0.5, 0.2, 0.5]}, "robot_hash": "old"}),
     "measured for other model files"),
])
def test_a_bad_or_stale_envelope_is_one_line_naming_the_file(tmp_path, content, words):
    (tmp_path / ENVELOPE_FILE).write_text(content)
    with pytest.raises(ValueError, match=words) as err:
        read_command_range(tmp_path, "abc")
    assert str(tmp_path / ENVELOPE_FILE) in str(err.value) and "\n" not in str(err.value)


def test_the_shipped_robots_ask_for_their_measured_box_and_scenarios_draw_from_it():
    from biped.eval.scenarios import get_scenario

    for robot in (get_robot("mou_biped"), get_robot("kid_biped")):
        measured = json.loads((robot.config.path.parent / ENVELOPE_FILE).read_text())["box"]
        box = command_range(robot)
        assert box == (tuple(measured["low"]), tuple(measured["high"]))
        paper = command_box(robot)
        assert all(p_lo <= lo <= 0.0 <= hi <= p_hi for lo, hi, p_lo, p_hi in zip(*box, *paper, strict=True))
        cfg = default_config(robot=robot)
        assert (cfg.command_low, cfg.command_high) == box
        omni = get_scenario("omni", robot=robot).schedule()
        assert (omni >= box[0]).all() and (omni <= box[1]).all()
    assert command_range(get_robot("mou_biped"))[1][1] < 0.5  # the paper's 0.5 m/s sideways is not a walk of this leg
