"""``biped play --viewer``: drive a policy on one robot yourself, in MuJoCo's interactive viewer.

The keys set the command (vx, vy, ωz) within the range the policy was trained on (:class:`KeyboardCommand`);
the policy steps in real time at its rate (50 Hz) and the viewer shows each step. MuJoCo's passive viewer
leaves the arrow keys and space to the caller; Q and E toggle its camera and equality-constraint drawing,
which the robot's model has none of. The viewer needs a display: without one, :func:`require_display`
says so in one line before anything is loaded.
"""

from __future__ import annotations

import dataclasses
import os
import queue
import re
import sys
import threading
import time
import warnings
from collections.abc import Callable, Iterable, Mapping
from contextlib import AbstractContextManager
from dataclasses import dataclass
from typing import Any, Protocol

import mujoco
import numpy as np

from biped.core.periods import CONTROL_DT
from biped.core.robots import Robot
from biped.core.validate import POSITIVE, float_array, value_problem
from biped.eval.policy import OnnxPolicy, check_policy, resolve_policy
from biped.eval.rollout import check_command, evaluation_config
from biped.eval.scenarios import checked_command_box
from biped.task.starts import InitialStates
from biped.task.walking import OmniWalkTask

#: GLFW key codes (``glfw.KEY_*``; a letter's code is its upper-case ASCII code).
KEY_SPACE, KEY_RIGHT, KEY_LEFT, KEY_DOWN, KEY_UP = 32, 262, 263, 264, 265
KEY_Q, KEY_E = ord("Q"), ord("E")

#: Change of vx or vy per key press [m/s].
LINEAR_STEP_M_PER_S = 0.1
#: Change of ωz per key press [rad/s].
YAW_STEP_RAD_PER_S = 0.1

#: Episode length of a session without ``--steps``: 10^9 policy steps (about 231 days at 50 Hz), never reached.
UNBOUNDED_EPISODE_STEPS = 10**9
#: Behind real time by more than this [s] (a slow machine, a dragged window), the pacing starts afresh
#: instead of running steps back to back to catch up.
MAX_LAG_S = 0.1
#: The viewer window must open within this time [s]; else GLFW or OpenGL could not create it.
OPEN_TIMEOUT_S = 30.0

NO_DISPLAY_HINT = ("run `biped play` without --viewer to render an MP4 instead, or run it on a desktop "
                   "(or under xvfb-run)")


class KeyboardCommand:
    """The command (vx [m/s], vy [m/s], ωz [rad/s]) set with keys, kept within ``[low, high]``.

    Up / down arrows change vx by ``linear_step_m_per_s``, left / right arrows vy (left is +vy), Q / E ωz
    by ``yaw_step_rad_per_s`` (Q is +ωz, a left turn); space stops (all zero, or the nearest command in
    range). Other keys are ignored. The command is replaced, never changed in place, so the viewer's thread
    may press keys while the stepping loop reads :attr:`command`.
    """

    #: key code → (command index, sign of the change)
    STEPS: Mapping[int, tuple[int, int]] = {KEY_UP: (0, 1), KEY_DOWN: (0, -1), KEY_LEFT: (1, 1), KEY_RIGHT: (1, -1),
                                            KEY_Q: (2, 1), KEY_E: (2, -1)}

    def __init__(self, low: Iterable[float], high: Iterable[float], initial: Iterable[float] = (0.0, 0.0, 0.0),
                 linear_step_m_per_s: float = LINEAR_STEP_M_PER_S,
                 yaw_step_rad_per_s: float = YAW_STEP_RAD_PER_S) -> None:
        self.low, self.high = checked_command_box(tuple(low), tuple(high), "viewer: command range")
        for name, step in (("linear_step_m_per_s", linear_step_m_per_s), ("yaw_step_rad_per_s", yaw_step_rad_per_s)):
            problem = value_problem(float, step, POSITIVE)
            if problem:
                raise ValueError(f"viewer: key steps: {name} {problem}")
        self.step_sizes = (linear_step_m_per_s, linear_step_m_per_s, yaw_step_rad_per_s)
        self._command = self._clip(float_array("viewer: initial command", tuple(initial), (3,)))

    @property
    def command(self) -> tuple[float, float, float]:
        """The current (vx [m/s], vy [m/s], ωz [rad/s])."""
        return self._command

    def _clip(self, command: np.ndarray) -> tuple[float, float, float]:
        # rounding keeps ten presses of 0.1 at exactly 1.0
        vx, vy, wz = (round(float(c), 9) for c in np.clip(command, self.low, self.high))
        return vx, vy, wz

    def handle_key(self, key: int) -> bool:
        """Apply a GLFW key code; True if it is one of the command keys (an unknown key changes nothing)."""
        if key == KEY_SPACE:
            self._command = self._clip(np.zeros(3))
            return True
        if key not in self.STEPS:
            return False
        index, sign = self.STEPS[key]
        command = np.array(self._command)
        command[index] += sign * self.step_sizes[index]
        self._command = self._clip(command)
        return True

    def describe(self) -> str:
        """The keys, on one line."""
        lin, yaw = self.step_sizes[0], self.step_sizes[2]
        ranges = ", ".join(f"{name} in [{lo:g}, {hi:g}] {unit}" for name, lo, hi, unit in
                           zip(("vx", "vy", "wz"), self.low, self.high, ("m/s", "m/s", "rad/s"), strict=True))
        return (f"keys: up/down arrows vx +/-{lin:g} m/s, left/right arrows vy +/-{lin:g} m/s (left is +vy), "
                f"Q/E wz +/-{yaw:g} rad/s (Q turns left), space stops; {ranges}")

    def format(self) -> str:
        """The current command, e.g. ``command vx +0.20 m/s, vy +0.00 m/s, wz -0.10 rad/s``."""
        vx, vy, wz = self._command
        return f"command vx {vx:+.2f} m/s, vy {vy:+.2f} m/s, wz {wz:+.2f} rad/s"


def display_available(environ: Mapping[str, str] | None = None, platform: str | None = None) -> bool:
    """Whether a window can be shown: on Linux (and other X11 / Wayland systems) DISPLAY or WAYLAND_DISPLAY is set.

    ``environ`` and ``platform`` default to ``os.environ`` and ``sys.platform``; Windows and macOS always have one.
    """
    environ = os.environ if environ is None else environ
    platform = sys.platform if platform is None else platform
    if platform.startswith(("win", "cygwin", "darwin")):
        return True
    return bool(environ.get("DISPLAY") or environ.get("WAYLAND_DISPLAY"))


def require_display() -> None:
    """Raise ``RuntimeError`` (one line) unless the interactive viewer can open a window here.

    Checks the environment (:func:`display_available`), that ``mujoco.viewer`` (GLFW) imports, and that
    GLFW initialises on the display: cheap, so it runs before the policy or the task is loaded.
    """
    if not display_available():
        raise RuntimeError("the interactive viewer needs a display, and there is none (DISPLAY and "
                           f"WAYLAND_DISPLAY are unset); {NO_DISPLAY_HINT}")
    try:
        import mujoco.viewer  # noqa: F401 - loads GLFW
    except (ImportError, RuntimeError) as err:
        raise RuntimeError(f"the interactive viewer needs GLFW, which did not load ({err}); "
                           f"{NO_DISPLAY_HINT}") from None
    if sys.platform != "darwin":  # on macOS GLFW belongs to mjpython's main thread
        reason = _glfw_init_failure()
        if reason is not None:
            raise RuntimeError(f"the interactive viewer needs a display, and GLFW could not open one ({reason}); "
                               f"{NO_DISPLAY_HINT}")


def _glfw_init_failure() -> str | None:
    """None if GLFW initialises, else GLFW's reason (e.g. ``X11: Failed to open display :1``)."""
    import glfw

    with warnings.catch_warnings(record=True) as caught:  # glfw.ERROR_REPORTING "warn" (the default)
        warnings.simplefilter("always")
        try:
            if glfw.init():
                return None
            texts = [str(w.message) for w in caught]
        except glfw.GLFWError as err:  # glfw.ERROR_REPORTING "raise"
            texts = [str(err)]
    # pyglfw's text of a GLFW error: "(65544) b'X11: Failed to open display :1'"
    reason = re.sub(r"^\(\d+\)\s*b?['\"]?|['\"]$", "", texts[0]) if texts else ""
    return reason or "glfw.init() failed"


class Viewer(Protocol):
    """What the stepping loop uses of ``mujoco.viewer.Handle`` (a fake one in the tests)."""

    def is_running(self) -> bool:
        """False once the window is closed."""

    def lock(self) -> AbstractContextManager[Any]:
        """Exclusive access to the viewer's ``MjData``."""

    def sync(self) -> None:
        """Show the viewer's ``MjData``."""

    def __enter__(self) -> Viewer: ...

    def __exit__(self, *exc: object) -> bool | None: ...


#: ``(model, data, key_callback=...) -> viewer``: :func:`launch_viewer`, or a fake one.
Launcher = Callable[..., Viewer]


def launch_viewer(model: mujoco.MjModel, data: mujoco.MjData, key_callback: Callable[[int], None]) -> Viewer:
    """``mujoco.viewer.launch_passive`` after :func:`require_display`, with a one-line error if no window opens.

    ``launch_passive`` opens the window on a thread of its own and waits for it without end; a window that
    fails there (no OpenGL) would hang the caller, so this waits :data:`OPEN_TIMEOUT_S` at most.
    """
    require_display()
    import mujoco.viewer

    if sys.platform == "darwin":  # mjpython dispatches to its UI thread itself
        return mujoco.viewer.launch_passive(model, data, key_callback=key_callback)
    opened: queue.Queue[Viewer] = queue.Queue(1)
    threading.Thread(target=lambda: opened.put(mujoco.viewer.launch_passive(model, data, key_callback=key_callback)),
                     daemon=True).start()
    try:
        return opened.get(timeout=OPEN_TIMEOUT_S)
    except queue.Empty:
        raise RuntimeError(f"the viewer window did not open within {OPEN_TIMEOUT_S:g} s (GLFW or OpenGL could not "
                           f"create it); {NO_DISPLAY_HINT}") from None


@dataclass(frozen=True)
class Session:
    """What a viewer session did.

    Attributes:
        steps: Policy steps run.
        falls: Falls (each followed by a fresh start, standing).
        command: The robot's command at the end (vx [m/s], vy [m/s], ωz [rad/s]).
        duration_s: Simulated time [s].
    """

    steps: int
    falls: int
    command: tuple[float, float, float]
    duration_s: float


def drive(policy: Callable[[np.ndarray], np.ndarray], task_overrides: dict[str, Any] | None,
          command: Iterable[float] | None = None, seed: int = 0, max_steps: int | None = None,
          launch: Launcher = launch_viewer, sleep: Callable[[float], None] | None = time.sleep,
          clock: Callable[[], float] = time.perf_counter, out: Callable[[str], None] = print) -> Session:
    """Step ``policy`` on one robot in a viewer, the command from the keys, until the window closes.

    Args:
        policy: ``(1, obs_dim) → (1, 10)`` actions, e.g. ``biped.eval.policy.OnnxPolicy``.
        task_overrides: The policy's training task config (``resolve_policy``), as an evaluation uses it.
        command: Initial (vx, vy, ωz), within the trained range (default: standing, 0 0 0).
        seed: Task seed (reset noise).
        max_steps: Stop after this many policy steps (default: only when the window is closed).
        launch: Opens the viewer on ``(model, data, key_callback=...)``: :func:`launch_viewer`, or a fake one.
        sleep: Paces the steps to real time (None: as fast as they run).
        clock: Wall clock [s] for the pacing.
        out: Where the key help, key presses and falls are printed.

    Raises:
        ValueError: The command is outside the trained range, or policy and task do not fit (one line).
    """
    cfg = evaluation_config(task_overrides, 1, 1, seed, max_steps + 1 if max_steps else UNBOUNDED_EPISODE_STEPS)
    if command is not None:
        check_command(command, cfg)
    keys = KeyboardCommand(cfg.command_low, cfg.command_high, (0.0, 0.0, 0.0) if command is None else command)
    task = OmniWalkTask(cfg)
    try:
        def stand(ids: np.ndarray) -> InitialStates:
            """Every start (the first, and after a fall) stands with the keys' command."""
            init = task.default_initial_states(len(ids))
            return dataclasses.replace(init, command=np.tile(keys.command, (len(ids), 1)))

        task.initial_state_fn = stand
        obs = task.reset()
        check_policy(policy, obs, task.action_dim)
        model, period_s = task.model, CONTROL_DT
        data = mujoco.MjData(model)
        data.qpos[:] = task.sim.qpos[0]
        mujoco.mj_forward(model, data)

        def on_key(key: int) -> None:
            if keys.handle_key(key):
                out(keys.format())

        out(keys.describe())
        out(keys.format())
        steps = falls = 0
        with launch(model, data, key_callback=on_key) as viewer:
            next_s = clock() + period_s
            while viewer.is_running() and (max_steps is None or steps < max_steps):
                task.set_commands(np.array([0]), np.asarray(keys.command)[None])
                obs, _, terminated, _, _ = task.step(policy(obs))
                steps += 1
                if terminated[0]:
                    falls += 1
                    out(f"fell at {steps * period_s:.2f} s (fall {falls}); the robot starts again, standing")
                with viewer.lock():
                    data.qpos[:] = task.sim.qpos[0]
                    data.qvel[:] = task.sim.qvel[0]
                    data.time = steps * period_s
                    mujoco.mj_forward(model, data)
                viewer.sync()
                if sleep is not None:
                    now = clock()
                    if now < next_s:
                        sleep(next_s - now)
                    elif now - next_s > MAX_LAG_S:
                        next_s = now
                    next_s += period_s
        vx, vy, wz = (float(c) for c in task.command[0])
        return Session(steps=steps, falls=falls, command=(vx, vy, wz), duration_s=steps * period_s)
    finally:
        task.close()


def play_in_viewer(policy_path: str, command: Iterable[float] | None, seed: int, max_steps: int | None,
                   robot: Robot | None = None) -> int:
    """``biped play --viewer``: the display check first, then the policy, then :func:`drive`; prints a summary."""
    require_display()
    path, task_cfg, _ = resolve_policy(policy_path, robot)
    session = drive(OnnxPolicy(path), task_cfg, command, seed, max_steps)
    print(f"viewer session over: {session.steps} steps ({session.duration_s:.1f} s), falls {session.falls}")
    return 0
