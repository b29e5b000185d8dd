"""``biped play --viewer``: the keyboard command, the one-line error without a display, the stepping loop."""

import contextlib
import sys

import numpy as np
import pytest

from biped.apps import viewer
from biped.apps.cli import main
from biped.apps.viewer import (
    KEY_DOWN,
    KEY_E,
    KEY_LEFT,
    KEY_Q,
    KEY_RIGHT,
    KEY_SPACE,
    KEY_UP,
    KeyboardCommand,
    display_available,
    drive,
)
from biped.core.constants import DEFAULT_POLICY
from biped.eval.policy import OnnxPolicy, resolve_policy

LOW, HIGH = (-0.5, -0.5, -0.5), (0.5, 0.5, 0.5)


def test_each_key_moves_its_command_by_one_step():
    cases = {KEY_UP: (0.1, 0.0, 0.0), KEY_DOWN: (-0.1, 0.0, 0.0), KEY_LEFT: (0.0, 0.1, 0.0),
             KEY_RIGHT: (0.0, -0.1, 0.0), KEY_Q: (0.0, 0.0, 0.1), KEY_E: (0.0, 0.0, -0.1)}
    for key, expected in cases.items():
        keys = KeyboardCommand(LOW, HIGH)
        assert keys.handle_key(key)
        assert keys.command == pytest.approx(expected, abs=1e-12), key
    # the GLFW codes the viewer passes (glfw.KEY_UP, ...) and letters as their upper-case ASCII codes
    assert (KEY_UP, KEY_DOWN, KEY_LEFT, KEY_RIGHT, KEY_SPACE, KEY_Q, KEY_E) == (265, 264, 263, 262, 32, 81, 69)


def test_presses_add_up_exactly_and_clip_at_the_trained_range():
    keys = KeyboardCommand(LOW, HIGH)
    for _ in range(3):
        keys.handle_key(KEY_UP)
    assert keys.command == (0.3, 0.0, 0.0)  # rounded: no 0.30000000000000004
    for _ in range(10):
        keys.handle_key(KEY_UP)
        keys.handle_key(KEY_RIGHT)
        keys.handle_key(KEY_Q)
    assert keys.command == (0.5, -0.5, 0.5)
    keys.handle_key(KEY_DOWN)
    assert keys.command == (0.4, -0.5, 0.5)
    asymmetric = KeyboardCommand((-0.2, -0.1, -0.3), (0.6, 0.1, 0.3), initial=(0.55, 0.0, 0.0))
    asymmetric.handle_key(KEY_UP)
    assert asymmetric.command == (0.6, 0.0, 0.0)
    for _ in range(20):
        asymmetric.handle_key(KEY_DOWN)
    assert asymmetric.command == (-0.2, 0.0, 0.0)


def test_space_stops_and_other_keys_change_nothing():
    keys = KeyboardCommand(LOW, HIGH, initial=(0.3, -0.2, 0.4))
    for key in (ord("A"), ord("W"), 256, 0, -1, 10**6):  # a letter, Escape, nothing, nonsense
        assert not keys.handle_key(key)
    assert keys.command == (0.3, -0.2, 0.4)
    assert keys.handle_key(KEY_SPACE)
    assert keys.command == (0.0, 0.0, 0.0)
    # a range without zero: space gives the nearest command in it
    forward_only = KeyboardCommand((0.2, -0.1, -0.1), (0.5, 0.1, 0.1), initial=(0.4, 0.1, 0.0))
    forward_only.handle_key(KEY_SPACE)
    assert forward_only.command == (0.2, 0.0, 0.0)


def test_initial_command_is_clipped_and_bad_ranges_are_one_line_errors():
    assert KeyboardCommand(LOW, HIGH, initial=(2.0, -2.0, 0.25)).command == (0.5, -0.5, 0.25)
    for low, high in (((0.0, 0.0), (1.0, 1.0)), ((1.0, 0.0, 0.0), (0.0, 1.0, 1.0)),
                      ((float("nan"), 0.0, 0.0), (1.0, 1.0, 1.0)), ((0.0, 0.0, 0.0), (1.0, float("inf"), 1.0))):
        with pytest.raises(ValueError, match="viewer: command range .*low <= high") as err:
            KeyboardCommand(low, high)
        assert "\n" not in str(err.value)
    for initial in ((float("nan"), 0.0, 0.0), (0.0, 0.0)):
        with pytest.raises(ValueError, match="viewer: initial command") as err:
            KeyboardCommand(LOW, HIGH, initial=initial)
        assert "\n" not in str(err.value)
    for step in (0.0, float("inf"), float("nan")):
        with pytest.raises(ValueError, match="viewer: key steps") as err:
            KeyboardCommand(LOW, HIGH, linear_step_m_per_s=step)
        assert "\n" not in str(err.value)


def test_describe_and_format_are_one_line():
    keys = KeyboardCommand(LOW, HIGH, initial=(0.2, 0.0, -0.1))
    text = keys.describe()
    assert "\n" not in text
    for word in ("up/down", "left/right", "Q/E", "space", "vx in [-0.5, 0.5] m/s", "wz in [-0.5, 0.5] rad/s"):
        assert word in text
    assert keys.format() == "command vx +0.20 m/s, vy +0.00 m/s, wz -0.10 rad/s"


def test_display_available_reads_the_environment():
    assert not display_available({}, "linux")
    assert not display_available({"DISPLAY": ""}, "linux")
    assert display_available({"DISPLAY": ":0"}, "linux")
    assert display_available({"WAYLAND_DISPLAY": "wayland-0"}, "linux")
    assert display_available({}, "darwin") and display_available({}, "win32")


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="DISPLAY decides only on Linux")
def test_play_viewer_without_display_is_a_one_line_error(monkeypatch, capsys, tmp_path):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    # a missing policy: the display is checked first, before anything is loaded
    assert main(["play", "--viewer", "--policy", str(tmp_path / "missing.onnx")]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err
    assert err.startswith("biped play: error: the interactive viewer needs a display")
    assert "DISPLAY" in err and "without --viewer" in err and "MP4" in err


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="GLFW is probed on Linux here")
def test_play_viewer_when_glfw_cannot_open_the_display(monkeypatch, capsys):
    monkeypatch.setenv("DISPLAY", ":987")
    monkeypatch.setattr(viewer, "_glfw_init_failure", lambda: "X11: Failed to open display :987")
    assert main(["play", "--viewer"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err
    assert "needs a display, and GLFW could not open one (X11: Failed to open display :987)" in err
    assert "without --viewer" in err


class FakeViewer:
    """``mujoco.viewer.Handle`` without a window: presses keys at chosen syncs, closes after ``close_after``."""

    def __init__(self, data, key_callback, presses, close_after, after_sync=None):
        self.data, self.key_callback, self.presses, self.close_after = data, key_callback, presses, close_after
        self.after_sync = after_sync
        self.syncs, self.locked, self.times, self.qpos = 0, 0, [], []

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return None

    def is_running(self):
        return self.syncs < self.close_after

    @contextlib.contextmanager
    def lock(self):
        self.locked += 1
        yield

    def sync(self):
        self.syncs += 1
        self.times.append(self.data.time)
        self.qpos.append(self.data.qpos.copy())
        for key in self.presses.get(self.syncs, ()):
            self.key_callback(key)
        if self.after_sync:
            self.after_sync(self)


@pytest.fixture(scope="module")
def shipped():
    path, task_cfg, _ = resolve_policy(DEFAULT_POLICY)
    return OnnxPolicy(path), task_cfg


def _fake_launcher(opened, presses, close_after, after_sync=None):
    def launch(model, data, key_callback):
        opened.append(FakeViewer(data, key_callback, presses, close_after, after_sync))
        return opened[-1]
    return launch


def test_drive_steps_the_shipped_policy_and_follows_the_keys(shipped):
    policy, task_cfg = shipped
    opened, lines = [], []
    presses = {2: (KEY_UP, KEY_UP), 3: (KEY_Q, ord("X"))}
    session = drive(policy, task_cfg, command=(0.1, 0.0, 0.0), max_steps=None,
                    launch=_fake_launcher(opened, presses, close_after=6), sleep=None, out=lines.append)
    fake = opened[0]
    assert session.steps == 6 and fake.syncs == 6 and fake.locked == 6  # stopped when the window closed
    assert session.command == pytest.approx((0.3, 0.0, 0.1))
    assert session.falls == 0 and session.duration_s == pytest.approx(0.12)
    assert fake.times == pytest.approx([0.02 * k for k in range(1, 7)])
    assert np.isfinite(fake.data.qpos).all() and 0.3 < fake.data.qpos[2] < 1.5  # the trunk, copied and standing
    assert lines[0].startswith("keys: ")
    assert lines[1:] == ["command vx +0.10 m/s, vy +0.00 m/s, wz +0.00 rad/s",
                         "command vx +0.20 m/s, vy +0.00 m/s, wz +0.00 rad/s",
                         "command vx +0.30 m/s, vy +0.00 m/s, wz +0.00 rad/s",
                         "command vx +0.30 m/s, vy +0.00 m/s, wz +0.10 rad/s"]  # X is no command key


def test_drive_stops_after_max_steps_and_paces_to_the_policy_rate(shipped):
    policy, task_cfg = shipped
    opened, naps = [], []
    now = [0.0]  # simulated wall clock [s]: only sleeping advances it, and the third step is slow

    def sleep(seconds):
        naps.append(seconds)
        now[0] += seconds

    def after_sync(fake):
        if fake.syncs == 3:
            now[0] += 0.5  # behind real time by more than MAX_LAG_S: no catching up in a burst

    launch = _fake_launcher(opened, {}, close_after=100, after_sync=after_sync)
    session = drive(policy, task_cfg, max_steps=5, launch=launch, sleep=sleep, clock=lambda: now[0],
                    out=lambda line: None)
    assert session.steps == 5 and opened[0].syncs == 5
    assert session.command == (0.0, 0.0, 0.0)  # standing without --command
    assert naps == pytest.approx([0.02, 0.02, 0.02, 0.02])  # one period each, none after the slow step


def test_drive_starts_again_after_a_fall_and_says_so(shipped):
    _, task_cfg = shipped
    opened, lines = [], []

    def stumble(obs):  # every joint target driven to one end: the robot falls within a fraction of a second
        return np.ones((obs.shape[0], 10))

    session = drive(stumble, task_cfg, max_steps=30, launch=_fake_launcher(opened, {}, close_after=100), sleep=None,
                    out=lines.append)
    falls = [line for line in lines if line.startswith("fell at ")]
    assert session.steps == 30 and session.falls >= 1 and len(falls) == session.falls
    assert falls[0].endswith("s (fall 1); the robot starts again, standing")
    # the step that fell shows the fresh start: upright at the origin (physics moves the base off it at once)
    qpos = np.array(opened[0].qpos)
    fresh = np.flatnonzero((qpos[:, :2] == 0.0).all(axis=1) & (qpos[:, 3:7] == (1.0, 0.0, 0.0, 0.0)).all(axis=1))
    assert len(fresh) == session.falls
    assert falls[0].startswith(f"fell at {(fresh[0] + 1) * 0.02:.2f} s")


def test_drive_refuses_a_command_outside_the_trained_range(shipped):
    policy, task_cfg = shipped
    with pytest.raises(ValueError, match="outside what the policy was trained for"):
        drive(policy, task_cfg, command=(2.0, 0.0, 0.0), launch=_fake_launcher([], {}, 1), sleep=None)
