"""The checked argparse types of ``biped.apps.args``: a JSON object inline or from a file."""

import argparse
import json

import pytest

from biped.apps.args import json_object_arg


def test_a_long_inline_object_is_json_not_a_file_name(tmp_path):
    long = {"action_bound": [0.35] * 40, "critic": "batchnorm"}
    text = json.dumps(long)
    assert len(text) > 255  # longer than a file name may be
    assert json_object_arg(text) == long
    path = tmp_path / "learner.json"
    path.write_text(json.dumps({"utd_ratio": 1.0}))
    assert json_object_arg(str(path)) == {"utd_ratio": 1.0}


@pytest.mark.parametrize("text, words", [("[1, 2]", "expected a JSON object"), ("{bad", "not JSON"),
                                         ("x" * 300, "not JSON"), ("a\0b", "not JSON")])
def test_bad_objects_are_one_line_errors(text, words):
    with pytest.raises(argparse.ArgumentTypeError, match=words) as err:
        json_object_arg(text)
    assert "\n" not in str(err.value)
