"""Small I/O helpers: JSON-ready values, atomic writes, one-line messages."""

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from biped.core.io import cache_dir, json_text, jsonable, one_line, save_json, write_atomic


@dataclass
class _Point:
    x: float
    tags: tuple[str, ...]


def test_jsonable_converts_numpy_nan_paths_and_dataclasses():
    value = {"a": np.float32(1.5), "b": np.int64(3), "c": math.nan, "d": np.array([1.0, np.inf]), "e": Path("/x"),
             "f": np.bool_(True), "g": _Point(2.0, ("t",)), 4: (1, 2)}
    assert jsonable(value) == {"a": 1.5, "b": 3, "c": None, "d": [1.0, None], "e": "/x", "f": True,
                               "g": {"x": 2.0, "tags": ["t"]}, "4": [1, 2]}


def test_json_text_is_strict_json_that_a_strict_parser_reads():
    text = json_text({"ratio": float("nan"), "rates": [float("inf"), 2.0], "n": np.int64(3)})
    assert text == '{"ratio": null, "rates": [null, 2.0], "n": 3}'
    assert json.loads(text, parse_constant=lambda c: pytest.fail(f"non-standard constant {c}"))["n"] == 3


def test_cache_dir_follows_the_environment(monkeypatch, tmp_path):
    monkeypatch.setenv("BIPED_CACHE_DIR", str(tmp_path / "mine"))
    assert cache_dir() == tmp_path / "mine"
    monkeypatch.delenv("BIPED_CACHE_DIR")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert cache_dir() == tmp_path / "xdg" / "biped-omni"
    monkeypatch.delenv("XDG_CACHE_HOME")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert cache_dir() == tmp_path / "home" / ".cache" / "biped-omni"


def test_save_json_is_strict_and_leaves_no_temporary(tmp_path):
    path = save_json(tmp_path / "sub" / "m.json", {"x": math.inf})
    assert json.loads(path.read_text()) == {"x": None}
    assert [p.name for p in path.parent.iterdir()] == ["m.json"]


def test_write_atomic_keeps_the_old_file_when_writing_fails(tmp_path):
    path = write_atomic(tmp_path / "f.txt", "old")

    with pytest.raises(TypeError):
        write_atomic(path, 12345)  # type: ignore[arg-type]
    assert path.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["f.txt"]


def test_one_line():
    assert one_line(ValueError("first\n  second\tthird ")) == "first second third"
    assert one_line(KeyError()) == "KeyError"
