r"""The robot's walking envelope: the constant commands its reference walks can realise, per direction.

A constant command ``c = (vx [m/s], vy [m/s], ωz [rad/s])`` in the heading frame becomes footsteps
(:func:`command_footsteps`), the footsteps a whole-body walk (``reference.walk``: placo's LIPM, the IK within
the joint position and velocity limits, the ZMP QP) and the walk is checked: the IK reached every footstep,
the full-body ZMP stayed inside the supports, and the contact-wrench QP found forces within friction and the
soles (``reference.dynamics.contact_wrench``). The largest speed along a direction ``d`` is

.. math::

    s^*(d) = \max \{\, s : \text{every } s' \in \{h, 2h, \dots\} \text{ with } s' \le s
    \text{ is feasible} \,\}

from 0 up (a grid of step ``h``, then bisection between the last feasible and the first infeasible speed),
so the envelope is the region a walk reaches without crossing an infeasible speed. The feed-forward torques
are recorded at every probe, not gated: this generator's bent-knee walks need more than Table 1 even
stepping in place (docs/task.md, "The robot's envelope").

The command box is the wanted box (the task's range) clipped to the axis maxima ``[-s^*(-e_i), s^*(e_i)]``,
then shrunk until all eight of its corners are feasible too, so that every command in it is (the feasible
set is taken to be star-shaped about the stand): while a corner fails, the axis nearest its own limit,

.. math::

    i = \arg\max_i \; \frac{\max(-l_i, h_i)}{\max(s^*(-e_i), s^*(e_i))},

gives up a share ``shrink`` of its extent (the combination a walk cannot make is the one that asks an axis
for what it can only just do alone).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from biped.core.frames import path_displacement
from biped.core.io import one_line
from biped.core.robots import Robot
from reference.footsteps.config import PlannerConfig, planner_config
from reference.footsteps.plans import Footstep, Side
from reference.walk import WalkConfig, WalkGenerationError, WalkGenerator, WalkTrajectory, walk_config

__all__ = ["AXES", "EnvelopeConfig", "Probe", "command_footsteps", "measure_envelope", "probe_command"]

#: The six directions of the axis maxima: name → unit command (vx, vy, ωz).
AXES: dict[str, tuple[float, float, float]] = {
    "forward": (1.0, 0.0, 0.0), "backward": (-1.0, 0.0, 0.0), "left": (0.0, 1.0, 0.0),
    "right": (0.0, -1.0, 0.0), "turn_left": (0.0, 0.0, 1.0), "turn_right": (0.0, 0.0, -1.0),
}


@dataclass(frozen=True)
class EnvelopeConfig:
    """How the envelope is probed (the built-in robot's speeds; vx, vy scale with the robot's speed scale).

    Attributes:
        cycles: Gait cycles walked at the constant command (two steps each), after the start [-].
        linear_step: Grid step of the linear speeds [m/s].
        linear_max: Largest linear speed probed [m/s].
        turn_step: Grid step of the turning rate [rad/s].
        turn_max: Largest turning rate probed [rad/s].
        bisections: Bisection steps between the last feasible and the first infeasible grid speed [-].
        shrink: Share of its extent an axis of the command box gives up per failed corner check [-].
        min_zmp_inside: Smallest share of samples with the full-body ZMP inside the supports [-].
        min_contact_feasible: Smallest share of samples whose motion contact forces realise [-].
    """

    cycles: int = 4
    linear_step: float = 0.05
    linear_max: float = 1.0
    turn_step: float = 0.1
    turn_max: float = 1.5
    bisections: int = 4
    shrink: float = 0.05
    min_zmp_inside: float = 0.99
    min_contact_feasible: float = 0.9

    def __post_init__(self) -> None:
        for name in ("linear_step", "linear_max", "turn_step", "turn_max"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0 < value < math.inf:
                raise ValueError(f"EnvelopeConfig.{name} must be a finite number > 0, got {value!r}")
        for name in ("cycles", "bisections"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < (1 if name == "cycles" else 0):
                raise ValueError(f"EnvelopeConfig.{name} must be an integer >= {int(name == 'cycles')}, got {value!r}")
        for name in ("min_zmp_inside", "min_contact_feasible", "shrink"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0.0 <= value <= 1.0:
                raise ValueError(f"EnvelopeConfig.{name} must lie in [0, 1], got {value!r}")
        if self.shrink in (0.0, 1.0):
            raise ValueError(f"EnvelopeConfig.shrink must lie strictly between 0 and 1, got {self.shrink!r}")


@dataclass(frozen=True)
class Probe:
    """One constant command walked and checked.

    Attributes:
        command: The command (vx [m/s], vy [m/s], ωz [rad/s]).
        feasible: The walk was generated and passed every check.
        failures: Why not (empty if feasible).
        walked: The walk's own equivalent command over its middle half (NaN without a walk).
        checks: The walk's :class:`~reference.walk.trajectory.WalkValidation` figures (empty without a walk).
    """

    command: tuple[float, float, float]
    feasible: bool
    failures: tuple[str, ...]
    walked: tuple[float, float, float]
    checks: dict[str, float]

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready."""
        return {**asdict(self), "failures": list(self.failures)}


def command_footsteps(
    command: Sequence[float], cycles: int, planner: PlannerConfig, step_period: float,
) -> list[Footstep]:
    r"""Footsteps that walk a constant command for ``cycles`` gait cycles from the stand at the origin, then stop.

    The feet midpoint follows the command's exact arc :math:`p(t), \theta(t) = \omega_z t`
    (:func:`biped.core.frames.path_displacement`, the task's reference path), and step ``k`` lands its foot
    at :math:`p(kT) \pm R(\theta(kT)) (0, w/2)` with ``T`` the step period. The lateral stance ``w`` is the
    planner's foot separation, widened so that the inner step of a sideways walk (``w - |v_y| T``) keeps
    the soles apart by the planner's clearance; the walk starts from the stand (the planner's separation),
    so its first steps widen it. The foot toward the motion moves first (left for ``vy > 0``, or for
    ``vy = 0`` and ``ωz ≥ 0``).
    """
    vx, vy, wz = (float(c) for c in command)
    width = max(planner.foot_separation, planner.sole_width + planner.sole_clearance + abs(vy) * step_period)
    first: Side = "right" if vy < 0 or (vy == 0 and wz < 0) else "left"
    second: Side = "left" if first == "right" else "right"

    def foot(t: float, side: Side, stance: float = width) -> Footstep:
        dp, dyaw = path_displacement(np.array([[vx, vy, wz]]), np.array([t]))
        (x, y), theta = dp[0], float(dyaw[0])
        half = (stance / 2.0) * (1.0 if side == "left" else -1.0)
        return Footstep(x - math.sin(theta) * half, y + math.cos(theta) * half, theta, side)

    n = 2 * cycles
    steps = [foot(0.0, first, planner.foot_separation), foot(0.0, second, planner.foot_separation)]  # the stand
    steps += [foot(k * step_period, first if k % 2 else second) for k in range(1, n + 1)]
    return [*steps, foot(n * step_period, first)]  # the first foot squares up beside the last step


def probe_command(
    command: Sequence[float], generator: WalkGenerator, planner: PlannerConfig, config: EnvelopeConfig,
    length_scale: float,
) -> Probe:
    """Walk ``command`` (:func:`command_footsteps`) and check the walk: one :class:`Probe`."""
    walk_cfg: WalkConfig = generator.config
    period = (walk_cfg.gait.stance_steps + walk_cfg.gait.swing_steps) * walk_cfg.gait.dt
    cmd = tuple(float(c) for c in command)
    try:
        walk = generator.generate(command_footsteps(cmd, config.cycles, planner, period))
    except WalkGenerationError as err:
        return Probe(cmd, False, (f"no walk: {one_line(err).rsplit('): ', 1)[-1]}",), (math.nan,) * 3, {})
    return Probe(cmd, *_verdict(walk, config, length_scale), _walked(walk), walk.validation.as_dict())


def _verdict(walk: WalkTrajectory, config: EnvelopeConfig, length_scale: float) -> tuple[bool, tuple[str, ...]]:
    fails = walk.validation.failures(min_contact_feasible=config.min_contact_feasible, length_scale=length_scale,
                                     min_zmp_inside=config.min_zmp_inside)
    return not fails, tuple(fails)


def _walked(walk: WalkTrajectory) -> tuple[float, float, float]:
    """The walk's equivalent command, median over its middle half (past the start, before squaring up)."""
    n = len(walk.command)
    middle = np.asarray(walk.command, dtype=np.float64)[n // 4 : max(n // 4 + 1, 3 * n // 4)]
    return tuple(float(v) for v in np.median(middle, axis=0))  # type: ignore[return-value]


def _largest(feasible: Callable[[float], Probe], step: float, top: float, bisections: int) -> tuple[float, list[Probe]]:
    """The largest speed reached from 0 without an infeasible grid speed, refined by bisection; and every probe."""
    probes: list[Probe] = []
    good, bad = 0.0, None
    for k in range(1, int(math.floor(top / step + 1e-9)) + 1):
        probes.append(feasible(k * step))
        if not probes[-1].feasible:
            bad = k * step
            break
        good = k * step
    if bad is None:
        return good, probes
    for _ in range(bisections):
        mid = 0.5 * (good + bad)
        probes.append(feasible(mid))
        good, bad = (mid, bad) if probes[-1].feasible else (good, mid)
    return good, probes


def measure_envelope(
    robot: Robot, wanted: tuple[Sequence[float], Sequence[float]], config: EnvelopeConfig | None = None,
) -> dict[str, Any]:
    """The envelope of ``robot``: each axis's largest speed, the command box inside it, every probe.

    Args:
        robot: The robot.
        wanted: ``(low, high)`` of (vx, vy, ωz): the range the task would ask for, clipped to the envelope.
        config: How to probe (default :class:`EnvelopeConfig`).

    Returns:
        JSON-ready: ``axes`` (direction → largest speed, speeds in m/s or rad/s), ``box`` (``low``, ``high``
        of (vx, vy, ωz), the wanted box clipped to the axes before the corner factor ``alpha``, and the
        wanted box), ``in_place`` (the stepping-in-place probe), ``probes`` (direction → every probe) and
        the ``config``.

    Raises:
        ValueError: A wanted box that does not hold the stand, or a robot that cannot even step in place
            (one line).
    """
    config = config or EnvelopeConfig()
    want_low, want_high = (np.asarray(w, dtype=np.float64) for w in wanted)
    if (want_low.shape != (3,) or want_high.shape != (3,) or not np.isfinite([*want_low, *want_high]).all()
            or (want_low > 0).any() or (want_high < 0).any()):
        raise ValueError(f"envelope: the wanted box must be three finite low <= 0 <= high pairs, got "
                         f"{want_low.tolist()} .. {want_high.tolist()}")
    dims = robot.dims
    generator, planner = WalkGenerator(walk_config(robot)), planner_config(robot)

    def probe(command: Sequence[float]) -> Probe:
        return probe_command(command, generator, planner, config, dims.length_scale)

    in_place = probe((0.0, 0.0, 0.0))
    if not in_place.feasible:
        raise ValueError(f"robot {robot.ref}: even stepping in place fails its checks ({'; '.join(in_place.failures)})")
    v = dims.speed_scale
    axes, probes = {}, {}
    for name, unit in AXES.items():
        step, top = (config.turn_step, config.turn_max) if unit[2] else (config.linear_step * v, config.linear_max * v)
        axes[name], probes[name] = _largest(lambda s, u=unit: probe(tuple(s * c for c in u)), step, top,
                                            config.bisections)
    high = np.minimum(want_high, [axes["forward"], axes["left"], axes["turn_left"]])
    low = np.maximum(want_low, [-axes["backward"], -axes["right"], -axes["turn_right"]])
    limits = np.array([max(axes[a], axes[b]) for a, b in (("forward", "backward"), ("left", "right"),
                                                          ("turn_left", "turn_right"))])
    factors, probes["corners"] = _corner_factors(probe, low, high, limits, config.shrink)
    return {"robot": robot.ref, "robot_hash": robot.content_hash, "config": asdict(config), "axes": axes,
            "box": {"low": (factors * low).tolist(), "high": (factors * high).tolist(), "factors": factors.tolist(),
                    "clipped_low": low.tolist(), "clipped_high": high.tolist(),
                    "wanted_low": want_low.tolist(), "wanted_high": want_high.tolist()},
            "in_place": in_place.as_dict(),
            "probes": {name: [p.as_dict() for p in ps] for name, ps in probes.items()}}


def _corner_factors(
    probe: Callable[[Sequence[float]], Probe], low: np.ndarray, high: np.ndarray, limits: np.ndarray, shrink: float,
) -> tuple[np.ndarray, list[Probe]]:
    """Per-axis factors of the box ``[low, high]`` at which all its corners are feasible, and every corner probe."""
    factors, probes = np.ones(3), []
    while True:
        failed = None
        for signs in itertools.product((1, -1), repeat=3):
            probes.append(probe(factors * np.where(np.array(signs) > 0, high, low)))
            if not probes[-1].feasible:
                failed = probes[-1]
                break
        if failed is None:
            return factors, probes
        extent = factors * np.maximum(-low, high)
        nearness = np.divide(extent, limits, out=np.full(3, -1.0), where=(extent > 0) & (limits > 0))
        axis = int(np.argmax(nearness))
        factors[axis] *= 1.0 - shrink
        if (factors < 1e-3).any():
            raise ValueError(f"envelope: no command box with feasible corners (last: {'; '.join(failed.failures)})")
