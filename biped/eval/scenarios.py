"""Named, seeded evaluation scenarios (§5): command schedules per policy step, plus a footstep route.

A scenario is played in rounds of ``round_steps`` policy steps (600 = 12 s, the paper's episode); the
paper's tests are 3 rounds = 1800 steps, with a reset between rounds. Each round starts the schedule
again from its first step (a robot that falls mid-round restarts the schedule after its reset).
Commands are ``(vx [m/s], vy [m/s], ωz [rad/s])`` in the heading frame, as the task takes them.

=============  =================================================================================
``straight``   v = [0.5, 0, 0] throughout (Figs 4, 6-8).
``steer``      v = [0.5, 0.1, 0.1] throughout (Figs 11-14).
``switch``     straight [0.5, 0, 0] for 4 s → turn [0.5, 0, 0.4] for 4 s → straight for 4 s (Figs 15-16).
``omni``       a new command uniform in the robot's command range every 3 s, seeded per (seed, env, round):
               its measured envelope's box (vx ±0.5, vy ±0.252, ωz ±0.5 for the built-in robot).
``footsteps``  follow a planned footstep route around a box (``default_route``): the placo walk's
               equivalent command plus a feedback on the walk's pelvis path (see :class:`RouteFollower`);
               landing errors are measured against the planned footsteps.
``training``   the policy's own training commands (:func:`training_scenario`): uniform in its task's command
               box, a new one every ``command_resample_steps`` (once per round if 0). For the §5.2 PPO
               protocol (box [0.5, 0, 0]) it is ``straight``; it needs the policy's task config.
=============  =================================================================================

    scenario = get_scenario("switch", seed=0, robot=get_robot("mou_biped"))
    cmd = scenario.commands(env_ids, round_index, round_step, state)   # (n, 3)
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from biped.core.frames import rotate2d, wrap_angle, yaw_from_matrix
from biped.core.periods import CONTROL_DT
from biped.core.robots import Robot
from biped.task.config import COMMAND_HIGH, COMMAND_LOW, COMMAND_STEPS, EPISODE_STEPS, command_range

if TYPE_CHECKING:  # only for annotations: planning and walk generation are imported lazily
    from reference.footsteps import FootstepPlan, GridMap
    from reference.walk import WalkTrajectory

__all__ = [
    "DEFAULT_ROUTE_GOAL",
    "ROUND_STEPS",
    "SCENARIOS",
    "Route",
    "RouteFollower",
    "Scenario",
    "default_route",
    "get_scenario",
    "training_scenario",
]

#: Policy steps per round: the task's episode (600 steps, 12 s at 50 Hz).
ROUND_STEPS = EPISODE_STEPS
#: Policy steps between the ``omni`` scenario's commands (3 s): the task's default window.
OMNI_COMMAND_STEPS = COMMAND_STEPS
#: Names of the scenarios :func:`get_scenario` knows, in the order of the docs.
SCENARIOS = ("straight", "steer", "switch", "omni", "footsteps", "training")
#: Goal midpoint pose of the default route (x [m], y [m], θ [rad]): 2 m ahead, turned left, past a box.
DEFAULT_ROUTE_GOAL = (2.0, 0.5, 0.8)
#: The box of the default route, (x_min, x_max, y_min, y_max) [m]: in the way of the straight line.
DEFAULT_BOX = (0.9, 1.2, -0.25, 0.2)



def command_scale(robot: Robot) -> np.ndarray:
    """``(3,)`` factors of (vx, vy, ωz) for ``robot``: its speed scale on vx, vy; ωz keeps its value."""
    v = robot.dims.speed_scale
    return np.array([v, v, 1.0])


# ------------------------------------------------------------------------------------------ route


@dataclass
class Route:
    """A planned footstep route and its placo walk (all in the frame of the robot's reset pose).

    Attributes:
        grid: Occupancy grid the plan avoids (the obstacles are for planning only; the MuJoCo scene is flat).
        plan: The footstep plan.
        walk: The generated whole-body walk (its pelvis path and equivalent commands).
        footsteps: ``(K, 3)`` planned sole poses (x [m], y [m], θ [rad]), the two initial feet first.
        footstep_sides: ``(K,)`` 0 left, 1 right.
    """

    grid: GridMap
    plan: FootstepPlan
    walk: WalkTrajectory
    footsteps: np.ndarray = field(init=False)
    footstep_sides: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        self.footsteps = np.asarray(self.walk.footsteps, dtype=np.float64)
        self.footstep_sides = np.asarray(self.walk.footstep_sides, dtype=np.int64)


def box_grid(
    box: tuple[float, float, float, float] = DEFAULT_BOX,
    origin: tuple[float, float] = (-1.0, -1.5),
    size: tuple[float, float] = (4.0, 3.0),
    resolution: float = 0.05,
) -> GridMap:
    """A ``size`` [m] grid map from ``origin`` [m] with one occupied box ``(x0, x1, y0, y1)`` [m]."""
    from reference.footsteps import GridMap

    nx, ny = round(size[0] / resolution), round(size[1] / resolution)
    occ = np.zeros((ny, nx), dtype=bool)
    x0, x1, y0, y1 = box
    ix0, ix1 = int(np.floor((x0 - origin[0]) / resolution)), int(np.ceil((x1 - origin[0]) / resolution))
    iy0, iy1 = int(np.floor((y0 - origin[1]) / resolution)), int(np.ceil((y1 - origin[1]) / resolution))
    occ[max(iy0, 0) : max(iy1, 0), max(ix0, 0) : max(ix1, 0)] = True
    return GridMap.from_array(occ, resolution, (origin[0], origin[1], 0.0))


_ROUTES: dict[tuple[object, ...], Route] = {}


def default_route(
    goal: tuple[float, float, float] = DEFAULT_ROUTE_GOAL, box: tuple[float, float, float, float] = DEFAULT_BOX,
    *,
    robot: Robot,
) -> Route:
    """Plan footsteps from (0, 0, 0) to ``goal`` around ``box`` and generate the walk (cached per process).

    For another robot the goal's position, the box and the map are sized by its length scale, and the plan
    and the walk use its planner and walk configs.

    Raises:
        reference.footsteps.PlanningError: No plan (one line).
        reference.walk.WalkGenerationError: placo could not generate the walk (one line).
    """
    key = (*goal, *box, robot)
    if key not in _ROUTES:
        from reference.footsteps import plan, planner_config
        from reference.walk import generate_walk, walk_config

        s = robot.dims.length_scale
        grid = box_grid(tuple(b * s for b in box), (-1.0 * s, -1.5 * s), (4.0 * s, 3.0 * s), 0.05 * s)
        target = (goal[0] * s, goal[1] * s, goal[2])
        footstep_plan = plan((0.0, 0.0, 0.0), target, grid, planner_config(robot))
        _ROUTES[key] = Route(grid=grid, plan=footstep_plan, walk=generate_walk(footstep_plan, walk_config(robot)))
    return _ROUTES[key]


class RouteFollower:
    """Commands that make the task's reference follow a walk's pelvis path.

    At round step ``k`` the command is the walk's equivalent command at ``k`` (feed-forward) plus a
    proportional pull toward the walk's pelvis pose at ``k``, in the heading frame::

        v = v_walk[k] + k_p · R(-ψ) (p_walk[k] - p_trunk),    ωz = ωz_walk[k] + k_ψ · wrap(ψ_walk[k] - ψ)

    clipped to the task's command range. After the walk ends its last pose is held (v_walk = 0).

    Args:
        walk: The route's walk (``base_pos``, ``base_quat`` xyzw, ``command``).
        gain: ``k_p`` [1/s].
        yaw_gain: ``k_ψ`` [1/s].
    """

    def __init__(self, walk: WalkTrajectory, gain: float = 1.0, yaw_gain: float = 1.0,
                 command_range: tuple[np.ndarray, np.ndarray] | None = None) -> None:
        from scipy.spatial.transform import Rotation

        self.p_walk = np.asarray(walk.base_pos, dtype=np.float64)[:, :2]
        R = Rotation.from_quat(np.asarray(walk.base_quat, dtype=np.float64)).as_matrix()
        self.yaw_walk = yaw_from_matrix(R)
        self.command_walk = np.asarray(walk.command, dtype=np.float64).copy()
        self.command_walk[-1] = 0.0
        self.gain, self.yaw_gain = gain, yaw_gain
        self.command_low, self.command_high = command_range or (np.array(COMMAND_LOW), np.array(COMMAND_HIGH))

    def __call__(self, round_step: np.ndarray, p_world_trunk: np.ndarray, yaw: np.ndarray) -> np.ndarray:
        """``(n, 3)`` commands for ``round_step`` ``(n,)``, trunk positions ``(n, 2+)`` [m], yaws ``(n,)`` [rad]."""
        k = np.minimum(np.asarray(round_step, dtype=np.int64), len(self.p_walk) - 1)
        ended = np.asarray(round_step) >= len(self.p_walk) - 1
        ff = np.where(ended[:, None], 0.0, self.command_walk[k])
        err = self.p_walk[k] - p_world_trunk[:, :2]
        err_heading = rotate2d(-yaw, err)
        cmd = ff.copy()
        cmd[:, :2] += self.gain * err_heading
        cmd[:, 2] += self.yaw_gain * wrap_angle(self.yaw_walk[k] - yaw)
        return np.clip(cmd, self.command_low, self.command_high)


# --------------------------------------------------------------------------------------- scenario


@dataclass
class Scenario:
    """A named, seeded command schedule.

    Attributes:
        name: One of :data:`SCENARIOS` (or a custom name).
        description: One line for reports.
        seed: Seeds the random schedules (``omni``).
        round_steps: Steps per round; the schedule restarts at every reset.
        segments: Piecewise-constant schedule: ``(start step in the round, (vx, vy, ωz))``, sorted.
        random_every: ``omni``: steps between random commands (0: not random).
        has_switches: The schedule switches commands on purpose (the sway-at-switch metric applies).
        route: ``footsteps``: the planned route; commands come from a :class:`RouteFollower`.
        command_scale: ``(vx, vy, ωz)`` factors of the command range (:func:`command_scale`, the robot's).
        command_box: ``(low, high)`` of the random commands where they are not the scaled default range
            (``training``: the policy's own task box).
    """

    name: str
    description: str
    seed: int = 0
    round_steps: int = ROUND_STEPS
    segments: tuple[tuple[int, tuple[float, float, float]], ...] = ()
    random_every: int = 0
    has_switches: bool = False
    route: Route | None = None
    command_scale: tuple[float, float, float] = (1.0, 1.0, 1.0)
    command_box: tuple[tuple[float, float, float], tuple[float, float, float]] | None = None
    _follower: RouteFollower | None = field(default=None, init=False, repr=False)
    _random_cache: dict[tuple[int, int], np.ndarray] = field(default_factory=dict, init=False, repr=False)

    def __post_init__(self) -> None:
        if self.route is not None:
            self._follower = RouteFollower(self.route.walk, command_range=self.command_range)

    @property
    def command_range(self) -> tuple[np.ndarray, np.ndarray]:
        """``(low, high)`` of the commands: :attr:`command_box`, else the default range times :attr:`command_scale`."""
        if self.command_box is not None:
            return np.array(self.command_box[0], dtype=np.float64), np.array(self.command_box[1], dtype=np.float64)
        scale = np.asarray(self.command_scale, dtype=np.float64)
        return np.array(COMMAND_LOW) * scale, np.array(COMMAND_HIGH) * scale

    @property
    def footsteps(self) -> np.ndarray | None:
        """``(K, 3)`` planned footsteps of the route, or None."""
        return None if self.route is None else self.route.footsteps

    @property
    def footstep_sides(self) -> np.ndarray | None:
        """``(K,)`` sides (0 left, 1 right) of the planned footsteps, or None."""
        return None if self.route is None else self.route.footstep_sides

    def _random_commands(self, env: int, round_index: int) -> np.ndarray:
        key = (int(env), int(round_index))
        if key not in self._random_cache:
            rng = np.random.default_rng([self.seed, int(env), int(round_index)])
            count = -(-self.round_steps // self.random_every)
            self._random_cache[key] = rng.uniform(*self.command_range, size=(count, 3))
        return self._random_cache[key]

    def commands(
        self,
        env_ids: np.ndarray,
        round_index: np.ndarray,
        round_step: np.ndarray,
        p_world_trunk: np.ndarray | None = None,
        yaw: np.ndarray | None = None,
    ) -> np.ndarray:
        """Commands ``(n, 3)`` for the next step of each env.

        Args:
            env_ids: ``(n,)`` env indices (seed the random schedules).
            round_index: ``(n,)`` rounds started so far by each env, minus one (0 in the first round).
            round_step: ``(n,)`` steps already taken in the current round (0 right after a reset).
            p_world_trunk: ``(n, 3)`` trunk positions [m] (``footsteps`` only; None → at the route's start).
            yaw: ``(n,)`` trunk yaws [rad] (``footsteps`` only).
        """
        env_ids = np.asarray(env_ids, dtype=np.int64)
        step = np.mod(np.asarray(round_step, dtype=np.int64), self.round_steps)
        n = len(env_ids)
        if self._follower is not None:
            p = np.zeros((n, 3)) if p_world_trunk is None else np.asarray(p_world_trunk, dtype=np.float64)
            psi = np.zeros(n) if yaw is None else np.asarray(yaw, dtype=np.float64)
            return self._follower(step, p, psi)
        if self.random_every:
            rounds = np.asarray(round_index, dtype=np.int64)
            return np.array(
                [self._random_commands(e, r)[s // self.random_every] for e, r, s in zip(env_ids, rounds, step,
                                                                                         strict=True)]
            ).reshape(n, 3)
        starts = np.array([s for s, _ in self.segments])
        values = np.array([c for _, c in self.segments], dtype=np.float64)
        return values[np.searchsorted(starts, step, side="right") - 1]

    def schedule(self, env: int = 0, round_index: int = 0) -> np.ndarray:
        """``(round_steps, 3)`` open-loop commands of one round (the follower at the route's path, for plots)."""
        steps = np.arange(self.round_steps)
        if self._follower is not None:
            walk = self._follower
            k = np.minimum(steps, len(walk.p_walk) - 1)
            p = np.concatenate([walk.p_walk[k], np.zeros((len(k), 1))], axis=1)
            return self._follower(steps, p, walk.yaw_walk[k])
        return self.commands(np.full(len(steps), env), np.full(len(steps), round_index), steps)

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready description."""
        out: dict[str, Any] = {
            "name": self.name,
            "description": self.description,
            "seed": self.seed,
            "round_steps": self.round_steps,
            "has_switches": self.has_switches,
        }
        if self.segments:
            out["segments"] = [{"start_step": s, "command": list(c)} for s, c in self.segments]
        if self.random_every:
            out["random_every_steps"] = self.random_every
            out["command_range"] = [r.tolist() for r in self.command_range]
        if self.route is not None:
            out["route"] = {
                "start": list(self.route.plan.start),
                "goal": list(self.route.plan.goal),
                "footsteps": int(len(self.route.footsteps)),
                "walk_duration_s": float(self.route.walk.duration),
            }
        return out


def get_scenario(name: str, seed: int = 0, round_steps: int = ROUND_STEPS, *, robot: Robot) -> Scenario:
    """The scenario called ``name`` (see the module docstring), sized for ``robot``.

    The speeds vx, vy of the fixed commands are the built-in robot's times the robot's speed scale, turning
    rates keep their values, and the route is sized by its length scale (:func:`default_route`). ``omni``
    draws from the robot's command range (``biped.task.config.command_range``: its measured envelope's box,
    else the paper's [-0.5, 0.5]³ at its size), and the route's commands are clipped to it.

    Raises:
        ValueError: Unknown name (one line listing the known ones).
    """
    k = tuple(float(c) for c in command_scale(robot))

    def cmd(vx: float, vy: float, wz: float) -> tuple[float, float, float]:
        return (vx * k[0], vy * k[1], wz * k[2])

    def text(c: tuple[float, float, float]) -> str:
        return "[" + ", ".join(f"{v:.3g}" for v in c) + "]"

    sized = {"command_scale": k}
    if name == "straight":
        c = cmd(0.5, 0.0, 0.0)
        return Scenario(name, f"straight walking, v = {text(c)}", seed, round_steps, ((0, c),), **sized)
    if name == "steer":
        c = cmd(0.5, 0.1, 0.1)
        return Scenario(name, f"steering, v = {text(c)}", seed, round_steps, ((0, c),), **sized)
    if name == "switch":
        third = round_steps // 3
        go, turn = cmd(0.5, 0.0, 0.0), cmd(0.5, 0.0, 0.4)
        segments = ((0, go), (third, turn), (2 * third, go))
        return Scenario(name, f"straight → turn {text(turn)} → straight, {third * CONTROL_DT:g} s each", seed,
                        round_steps, segments, has_switches=True, **sized)
    box = command_range(robot)  # the robot's: its measured envelope's box where it has one
    if name == "omni":
        every = OMNI_COMMAND_STEPS
        return Scenario(name, f"random commands in {text(box[0])} .. {text(box[1])}, a new one every 3 s", seed,
                        round_steps, random_every=every, has_switches=True, command_box=box, **sized)
    if name == "footsteps":
        route = default_route(robot=robot)
        goal = ", ".join(f"{v:.3g}" for v in route.plan.goal)
        return Scenario(name, f"follow {route.plan.num_steps} planned footsteps around a box to ({goal})", seed,
                        round_steps, route=route, command_box=box, **sized)
    if name == "training":
        raise ValueError("scenario 'training' is the policy's own training commands: it needs the policy's task "
                         "config (biped.eval.evaluate.evaluate_policy builds it, or call training_scenario)")
    raise ValueError(f"unknown scenario '{name}' (known: {', '.join(SCENARIOS)})")


def checked_command_box(command_low: Sequence[float], command_high: Sequence[float],
                        what: str) -> tuple[np.ndarray, np.ndarray]:
    """``(low, high)`` as float arrays, or a one-line ``ValueError`` naming ``what``: three finite low <= high pairs."""
    low, high = np.asarray(command_low, dtype=np.float64), np.asarray(command_high, dtype=np.float64)
    if low.shape != (3,) or high.shape != (3,) or not np.isfinite([*low, *high]).all() or (low > high).any():
        raise ValueError(f"{what} must be three finite low <= high pairs, got {low.tolist()} .. {high.tolist()}")
    return low, high


def training_scenario(
    command_low: Sequence[float], command_high: Sequence[float], resample_steps: int, seed: int = 0,
    round_steps: int = ROUND_STEPS,
) -> Scenario:
    r"""The commands a policy trained on: uniform in its task's box, a new one every ``resample_steps``.

    .. math::

        c_{e,r,j} \sim \mathcal U[\,c_{low}, c_{high}\,], \qquad j = \lfloor k / K \rfloor,
        \quad K = \begin{cases} \text{resample\_steps} & > 0 \\ \text{round\_steps} & = 0 \end{cases}

    for env ``e``, round ``r`` and round step ``k``, seeded per ``(seed, e, r)`` as ``omni``. A degenerate box
    (the §5.2 PPO protocol's [0.5, 0, 0]) is one fixed command. A curriculum's final box is the task's box,
    so a curriculum run is read at the level it was to reach; starts are the stand, as in every scenario.

    Raises:
        ValueError: A box that is not three finite ``low <= high`` pairs, or a negative ``resample_steps`` (one line).
    """
    low, high = checked_command_box(command_low, command_high, "training scenario: command box")
    if isinstance(resample_steps, bool) or not isinstance(resample_steps, int) or resample_steps < 0:
        raise ValueError(f"training scenario: resample_steps must be an integer >= 0, got {resample_steps!r}")
    every = resample_steps or round_steps
    switches = bool(resample_steps) and bool((high > low).any())
    text = f"[{', '.join(f'{v:.3g}' for v in low)}] .. [{', '.join(f'{v:.3g}' for v in high)}]"
    when = f"a new one every {every * CONTROL_DT:g} s" if resample_steps else "one per round"
    box = (tuple(low.tolist()), tuple(high.tolist()))
    return Scenario("training", f"the training commands: uniform in {text}, {when}", seed, round_steps,
                    random_every=every, has_switches=switches, command_box=box)
