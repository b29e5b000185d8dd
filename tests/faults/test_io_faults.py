"""I/O faults, by command: read-only and full output folders (small tmpfs mounts), files where folders belong.

The mounts need root with mount rights (CAP_SYS_ADMIN); elsewhere those tests are skipped, saying why.
"""

from __future__ import annotations

import shutil
import subprocess
from collections.abc import Iterator
from pathlib import Path

import pytest

from learning.checkpoint import checkpoint_files
from tests.faults.helpers import TINY_TRAIN, assert_one_line_error, run_cli


def _mount(path: Path, options: str) -> bool:
    path.mkdir(parents=True, exist_ok=True)
    if shutil.which("mount") is None:
        return False
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(path)], capture_output=True)
    return done.returncode == 0


@pytest.fixture
def tmpfs(tmp_path) -> Iterator[Path]:
    """A 4 MiB tmpfs: room for a config, not for a checkpoint plus the free-space margin."""
    mount = tmp_path / "tmpfs"
    if not _mount(mount, "size=4m"):
        pytest.skip("cannot mount a tmpfs here (needs root with mount rights): full-disk cases not run")
    yield mount
    subprocess.run(["umount", "-l", str(mount)], check=False)


def _remount(path: Path, options: str) -> None:
    subprocess.run(["mount", "-o", f"remount,{options}", str(path)], check=True)


def _run_files(path: Path) -> list[str]:
    return sorted(str(p.relative_to(path)) for p in path.rglob("*") if p.is_file())


@pytest.mark.parametrize("again", ["rerun", "resume"])
def test_train_on_a_full_disk_keeps_the_run_rerunnable(again, tmpfs, capsys):
    run = tmpfs / "run"
    args = ["train", "--out", str(run), "--steps", "96", "--rollout", "8", *TINY_TRAIN]
    line = assert_one_line_error(capsys, *args, naming=("not enough free space",))
    assert "Traceback" not in line
    assert not [f for f in _run_files(run) if f.endswith(".tmp")], "a temporary file was left behind"
    assert (run / "config.json").is_file() and not checkpoint_files(run)
    _remount(tmpfs, "size=64m")  # space freed: the same command, or a resume, starts the run over
    code, _ = run_cli(capsys, *args) if again == "rerun" else run_cli(capsys, "train", "--resume", str(run),
                                                                       "--no-progress")
    assert code == 0 and len(checkpoint_files(run)) == 3 and (run / "policy.onnx").is_file()


def test_resume_on_a_full_disk_loses_nothing(tmpfs, capsys):
    _remount(tmpfs, "size=64m")
    run = tmpfs / "run"
    assert run_cli(capsys, "train", "--out", str(run), "--steps", "32", "--rollout", "8", *TINY_TRAIN)[0] == 0
    before = {p.name: p.read_bytes() for p in checkpoint_files(run)}
    filler = tmpfs / "filler"
    free = shutil.disk_usage(tmpfs).free
    filler.write_bytes(b"\0" * (free - 2 * 2**20))  # 2 MiB left
    assert_one_line_error(capsys, "train", "--resume", str(run), "--steps", "64", "--no-progress",
                          naming=("free space",))
    assert {p.name: p.read_bytes() for p in checkpoint_files(run)} == before
    filler.unlink()
    assert run_cli(capsys, "train", "--resume", str(run), "--steps", "64", "--no-progress")[0] == 0


def test_ship_to_a_full_disk_leaves_the_old_folder(tmpfs, tmp_path, capsys):
    run = tmp_path / "run"
    assert run_cli(capsys, "train", "--out", str(run), "--steps", "16", "--rollout", "8", *TINY_TRAIN)[0] == 0
    shipped = tmpfs / "policy"
    shipped.mkdir()
    (shipped / "policy.onnx").write_text("old")
    free = shutil.disk_usage(tmpfs).free
    (tmpfs / "filler").write_bytes(b"\0" * (free - 64 * 1024))
    assert_one_line_error(capsys, "ship", str(run), "--out", str(shipped))
    assert _run_files(shipped) == ["policy.onnx"] and (shipped / "policy.onnx").read_text() == "old"
    assert sorted(p.name for p in tmpfs.iterdir()) == ["filler", "policy"]  # no staging folder left


@pytest.mark.parametrize("command", ["train", "ship", "analyze", "play", "reference", "demo"])
def test_read_only_output_folder(command, tmpfs, tmp_path, capsys):
    run = tmp_path / "run"
    if command == "ship":
        assert run_cli(capsys, "train", "--out", str(run), "--steps", "16", "--rollout", "8", *TINY_TRAIN)[0] == 0
    _remount(tmpfs, "ro")
    out = tmpfs / "out"
    args = {
        "train": ["train", "--out", str(out), "--steps", "16", "--rollout", "8", *TINY_TRAIN],
        "ship": ["ship", str(run), "--out", str(out)],
        "analyze": ["analyze", "--reference", str(tmp_path / "none"), "--out", str(out)],
        "play": ["play", "--steps", "2", "--video", str(out / "v.mp4")],
        "reference": ["reference", "--goals", "1", "--out", str(out), "--no-progress"],
        "demo": ["demo", "--out", str(out), "--no-policy", "--no-video"],
    }[command]
    assert_one_line_error(capsys, *args)


@pytest.mark.parametrize("command", ["train", "ship", "analyze"])
def test_a_file_where_a_folder_belongs(command, tmp_path, capsys):
    blocker = tmp_path / "blocker"
    blocker.write_text("a file, not a folder")
    args = {
        "train": ["train", "--out", str(blocker), "--steps", "16", "--rollout", "8", *TINY_TRAIN],
        "ship": ["ship", str(tmp_path), "--out", str(blocker)],
        "analyze": ["analyze", "--policy", str(tmp_path / "nope"), "--out", str(blocker)],
    }[command]
    assert_one_line_error(capsys, *args)
    assert blocker.read_text() == "a file, not a folder"


def test_play_video_on_a_full_disk_is_an_error_and_leaves_no_video(tmpfs, capsys):
    video = tmpfs / "v.mp4"
    free = shutil.disk_usage(tmpfs).free
    (tmpfs / "filler").write_bytes(b"\0" * (free - 16 * 1024))  # room for the first frames only
    assert_one_line_error(capsys, "play", "--steps", "100", "--video", str(video))
    assert sorted(p.name for p in tmpfs.iterdir()) == ["filler"]  # neither a truncated video nor its temporary
