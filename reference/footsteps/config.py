r"""Planner parameters, the discrete action set, and the stance-frame geometry of one step.

A step is the swing foot's displacement ``(dx, dy, dtheta)`` in the stance-foot frame, mirrored for a right
swing foot (``sign = +1`` for a left swing foot, ``-1`` for a right one), so ``dy > 0`` is always outward.
Its cost is the step constant plus the weighted travel of the *virtual midpoint* (the placed foot shifted
inward by the hip offset ``h``) and the weighted turn:

.. math::

    c(d) = c_{step} + w_d \lVert (dx + h \sin dθ,\; dy - h \cos dθ - h) \rVert + w_θ |dθ|.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field, fields, replace
from typing import Any, ClassVar

import numpy as np

from biped.core.frames import wrap_angle
from biped.core.robot_dimensions import scaled
from biped.core.robots import Robot, get_robot
from reference.footsteps.plans import Pose, Side


@dataclass(frozen=True)
class PlannerConfig:
    """Planner parameters; defaults are for the 133 cm, 30 kg biped of Mou et al. (2023).

    Displacement bounds are in the stance-foot frame, mirrored for a right swing foot (``dy`` is the
    outward lateral separation between the sole centres, ``dtheta > 0`` turns the swing toe outward).

    Attributes:
        sole_length: Sole length along the foot x axis [m].
        sole_width: Sole width [m].
        sole_clearance: Minimum gap kept between the two soles [m].
        foot_separation: Nominal lateral distance between sole centres, twice the hip offset [m].
        dx_min: Most backward swing-foot displacement [m].
        dx_max: Most forward swing-foot displacement [m].
        dy_min: Smallest lateral separation [m].
        dy_max: Largest lateral separation [m].
        dtheta_min: Most inward swing-foot rotation (negative) [rad].
        dtheta_max: Most outward swing-foot rotation [rad].
        actions: Explicit discrete action set of (dx [m], dy [m], dtheta [rad]) displacements; empty
            means derive about 48 actions from the bounds (see :meth:`action_set`).
        step_cost: Constant cost of every step [-].
        distance_weight: Cost per metre of midpoint travel [1/m].
        turn_weight: Cost per radian of foot rotation [1/rad].
        goal_tolerance_xy: Accepted distance of the last search foot from its goal pose [m].
        goal_tolerance_theta: Accepted heading error of the last search foot [rad].
        time_budget_s: Wall-clock budget of one :func:`plan` call [s].
        max_expansions: ARA* expansion budget of one :func:`plan` call, 0 for none [-]. Unlike the time
            budget it does not depend on the machine: a plan under it is the same everywhere.
        epsilon_initial: First ARA* heuristic inflation [-].
        epsilon_final: ARA* stops once a solution with this bound is proven [-].
        epsilon_step: Decrease of epsilon between ARA* iterations [-].
        lattice_xy: State-lattice cell size for duplicate detection [m].
        lattice_theta_bins: Number of heading bins of the state lattice [-].
        fast_path: Try the direct (search-free) step construction first.
        grid_heuristic: On maps with obstacles, use an 8-connected Dijkstra distance to the goal instead
            of the straight-line distance in the heuristic.
        reachability_check: Before searching, prove unreachability cheaply from map connectivity.

    """

    sole_length: float = 0.22
    sole_width: float = 0.11
    sole_clearance: float = 0.01
    foot_separation: float = 0.16
    dx_min: float = -0.12
    dx_max: float = 0.18
    # Narrower than the legs can reach: with hip roll limited to ±10°, wider or narrower stances and
    # larger turns put the full-body ZMP outside the soles (800-goal dataset: 97.6 % inside after
    # correction with 0.13-0.30 m / ±0.35 rad, 99.6 % with these bounds; docs/reference.md).
    dy_min: float = 0.15
    dy_max: float = 0.26
    dtheta_min: float = -0.25
    dtheta_max: float = 0.25
    actions: tuple[tuple[float, float, float], ...] = ()
    step_cost: float = 0.1
    distance_weight: float = 1.0
    turn_weight: float = 0.1
    goal_tolerance_xy: float = 0.05
    goal_tolerance_theta: float = 0.1
    time_budget_s: float = 1.0
    max_expansions: int = 0
    epsilon_initial: float = 3.0
    epsilon_final: float = 1.0
    epsilon_step: float = 0.5
    lattice_xy: float = 0.02
    lattice_theta_bins: int = 64
    fast_path: bool = True
    grid_heuristic: bool = True
    reachability_check: bool = True

    #: The lengths [m] that follow the robot's size (:func:`planner_config`); the soles come from the robot.
    LENGTHS: ClassVar[tuple[str, ...]] = ("sole_clearance", "dx_min", "dx_max", "dy_min", "dy_max",
                                          "goal_tolerance_xy", "lattice_xy")

    def __post_init__(self) -> None:
        self._check_types()
        self._check_ranges()
        self._check_actions()

    def _check_types(self) -> None:
        """Each field's type: bools, an int bin count, a tuple of actions, and finite numbers elsewhere."""
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name in ("fast_path", "grid_heuristic", "reachability_check"):
                if not isinstance(value, bool):
                    raise ValueError(f"PlannerConfig.{f.name} must be a bool, got {value!r}")
            elif f.name == "lattice_theta_bins":
                if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 8:
                    raise ValueError(f"PlannerConfig.lattice_theta_bins must be an int >= 8, got {value!r}")
            elif f.name == "actions":
                if not isinstance(value, tuple):
                    raise ValueError("PlannerConfig.actions must be a tuple of (dx, dy, dtheta) tuples")
            elif (
                isinstance(value, bool)
                or not isinstance(value, (int, float, np.floating, np.integer))
                or not math.isfinite(value)
            ):
                raise ValueError(f"PlannerConfig.{f.name} must be a finite number, got {value!r}")

    def _check_ranges(self) -> None:
        """The bounds' signs and order, soles that cannot overlap at dy_min, and the search's budgets."""

        def need(cond: bool, name: str, why: str) -> None:
            if not cond:
                raise ValueError(f"PlannerConfig.{name} {why}, got {getattr(self, name)!r}")

        need(self.sole_length > 0, "sole_length", "must be > 0")
        need(self.sole_width > 0, "sole_width", "must be > 0")
        need(self.sole_clearance >= 0, "sole_clearance", "must be >= 0")
        need(self.dx_max >= 0, "dx_max", "must be >= 0")
        need(self.dx_min <= 0, "dx_min", "must be <= 0")
        need(self.dx_max > self.dx_min, "dx_max", f"must exceed dx_min={self.dx_min}")
        need(self.dy_max > self.dy_min, "dy_max", f"must exceed dy_min={self.dy_min}")
        # With dy_min below this, two parallel soles would overlap (or be closer than the clearance).
        need(
            self.dy_min > self.sole_width + self.sole_clearance,
            "dy_min",
            "must exceed sole_width + clearance",
        )
        need(
            self.dy_min <= self.foot_separation <= self.dy_max,
            "foot_separation",
            f"must lie in [dy_min, dy_max] = [{self.dy_min}, {self.dy_max}]",
        )
        need(-math.pi / 2 < self.dtheta_min <= 0, "dtheta_min", "must lie in (-pi/2, 0]")
        need(0 <= self.dtheta_max < math.pi / 2, "dtheta_max", "must lie in [0, pi/2)")
        need(self.dtheta_max - self.dtheta_min > 0, "dtheta_max", "must exceed dtheta_min")
        need(self.step_cost > 0, "step_cost", "must be > 0")
        need(self.distance_weight >= 0, "distance_weight", "must be >= 0")
        need(self.turn_weight >= 0, "turn_weight", "must be >= 0")
        need(self.goal_tolerance_xy > 0, "goal_tolerance_xy", "must be > 0")
        need(self.goal_tolerance_theta > 0, "goal_tolerance_theta", "must be > 0")
        need(self.time_budget_s > 0, "time_budget_s", "must be > 0")
        need(isinstance(self.max_expansions, int) and not isinstance(self.max_expansions, bool)
             and self.max_expansions >= 0, "max_expansions", "must be an int >= 0 (0: no budget)")
        need(self.epsilon_final >= 1.0, "epsilon_final", "must be >= 1")
        need(self.epsilon_initial >= self.epsilon_final, "epsilon_initial", "must be >= epsilon_final")
        need(self.epsilon_step > 0, "epsilon_step", "must be > 0")
        need(self.lattice_xy > 0, "lattice_xy", "must be > 0")

    def _check_actions(self) -> None:
        """Each action is a finite (dx, dy, dtheta) inside the displacement bounds whose soles do not overlap."""
        for i, a in enumerate(self.actions):
            if len(a) != 3 or not all(isinstance(v, (int, float)) and math.isfinite(v) for v in a):
                raise ValueError(f"PlannerConfig.actions[{i}] must be a (dx, dy, dtheta) tuple, got {a!r}")
            dx, dy, dth = a
            if not (
                self.dx_min <= dx <= self.dx_max
                and self.dy_min <= dy <= self.dy_max
                and self.dtheta_min <= dth <= self.dtheta_max
            ):
                raise ValueError(f"PlannerConfig.actions[{i}] = {a!r} lies outside the displacement bounds")
            if _soles_overlap_np(np.array([dx]), np.array([dy]), np.array([dth]), self)[0]:
                raise ValueError(f"PlannerConfig.actions[{i}] = {a!r} makes the two soles overlap")

    @property
    def hip_offset(self) -> float:
        """Lateral offset of each sole centre from the midpoint, ``foot_separation / 2`` [m]."""
        return 0.5 * self.foot_separation

    def action_set(self) -> np.ndarray:
        """Return the discrete action set as a ``(K, 3)`` array of (dx [m], dy [m], dtheta [rad]).

        Unless :attr:`actions` is given, the set is derived from the bounds: six dx levels evenly spanning
        ``[dx_min, dx_max]`` times four dy levels (``dy_min``, the nominal separation, halfway to
        ``dy_max``, ``dy_max``) without rotation; plus turning by ``+/-dtheta/2`` and ``+/-dtheta`` combined
        with the five non-extreme-backward dx levels at the nominal separation (pushed outward to the next
        dy level if the soles would overlap), and turning in place at the wide separation. Overlapping
        displacements are dropped.
        """
        return _prepared(self).actions.copy()


def _soles_overlap_np(dx: np.ndarray, dy: np.ndarray, dth: np.ndarray, cfg: PlannerConfig) -> np.ndarray:
    """Return True where a swing sole at (dx, dy, dth) in the stance frame overlaps the stance sole.

    Separating-axis test on both soles inflated by half the clearance on every side, which is conservative:
    non-overlap of the inflated rectangles implies a gap of at least ``sole_clearance``.
    """
    hl = 0.5 * (cfg.sole_length + cfg.sole_clearance)
    hw = 0.5 * (cfg.sole_width + cfg.sole_clearance)
    c = np.cos(dth)
    s = np.sin(dth)
    ac = np.abs(c)
    as_ = np.abs(s)
    sep = np.abs(dx) > hl + hl * ac + hw * as_
    sep |= np.abs(dy) > hw + hl * as_ + hw * ac
    sep |= np.abs(dx * c + dy * s) > hl * ac + hw * as_ + hl
    sep |= np.abs(-dx * s + dy * c) > hl * as_ + hw * ac + hw
    return ~sep


def _soles_overlap(dx: float, dy: float, dth: float, hl: float, hw: float) -> bool:
    c = math.cos(dth)
    s = math.sin(dth)
    ac = abs(c)
    as_ = abs(s)
    return not (
        abs(dx) > hl + hl * ac + hw * as_
        or abs(dy) > hw + hl * as_ + hw * ac
        or abs(dx * c + dy * s) > hl * ac + hw * as_ + hl
        or abs(-dx * s + dy * c) > hl * as_ + hw * ac + hw
    )


def _midpoint_shift(dx: np.ndarray, dy: np.ndarray, dth: np.ndarray, h: float) -> np.ndarray:
    """Return how far a step moves the "virtual midpoint" (foot pose shifted inward by h) [m].

    The virtual midpoint of the last placed foot is where the midpoint would be if the other foot stood
    beside it at the nominal separation; it equals the start (goal) midpoint at the start (goal), so the
    sum of these shifts is bounded below by the start-goal distance, which keeps the heuristic admissible.
    """
    return np.hypot(dx + h * np.sin(dth), dy - h * np.cos(dth) - h)


@dataclass(frozen=True)
class _Prepared:
    actions: np.ndarray  # (K, 3) mirrored displacements
    costs: np.ndarray  # (K,)
    max_shift: float  # largest virtual-midpoint shift of any in-bounds step [m]
    jump: float  # largest travel of one foot centre over one of its swings [m]
    hl: float  # inflated half sole length [m]
    hw: float  # inflated half sole width [m]
    swing: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]] = field(default_factory=dict)


def _derive_actions(cfg: PlannerConfig) -> np.ndarray:
    sep = cfg.foot_separation
    dx_levels = np.linspace(cfg.dx_min, cfg.dx_max, 6)
    dy_levels = np.unique(np.array([cfg.dy_min, sep, 0.5 * (sep + cfg.dy_max), cfg.dy_max]))
    th_levels = [t for t in (cfg.dtheta_min, 0.5 * cfg.dtheta_min, 0.5 * cfg.dtheta_max, cfg.dtheta_max) if t]
    acts: list[tuple[float, float, float]] = [(dx, dy, 0.0) for dx in dx_levels for dy in dy_levels]
    wide = [dy for dy in dy_levels if dy >= sep]
    for th in th_levels:
        for dx in dx_levels[1:]:
            for dy in wide:  # the nominal separation, pushed outward where the toes/heels would touch
                if not _soles_overlap_np(np.array([dx]), np.array([dy]), np.array([th]), cfg)[0]:
                    acts.append((dx, dy, th))
                    break
        acts.append((0.0, 0.5 * (sep + cfg.dy_max), th))
    arr = np.unique(np.round(np.array(acts, dtype=np.float64), 12), axis=0)
    keep = ~_soles_overlap_np(arr[:, 0], arr[:, 1], arr[:, 2], cfg)
    return arr[keep]


@functools.lru_cache(maxsize=32)
def _prepared(cfg: PlannerConfig) -> _Prepared:
    acts = np.array(cfg.actions, dtype=np.float64).reshape(-1, 3) if cfg.actions else _derive_actions(cfg)
    if len(acts) == 0:
        raise ValueError("PlannerConfig.actions: no valid displacement left in the action set")
    h = cfg.hip_offset
    shift = _midpoint_shift(acts[:, 0], acts[:, 1], acts[:, 2], h)
    costs = cfg.step_cost + cfg.distance_weight * shift + cfg.turn_weight * np.abs(acts[:, 2])
    # The shift is convex in (dx, dy) for fixed dtheta, so its maximum sits on a corner; sample dtheta.
    th = np.linspace(cfg.dtheta_min, cfg.dtheta_max, 201)
    cx = np.array([cfg.dx_min, cfg.dx_max])
    cy = np.array([cfg.dy_min, cfg.dy_max])
    gx, gy, gt = np.meshgrid(cx, cy, th, indexing="ij")
    max_shift = float(_midpoint_shift(gx, gy, gt, h).max()) * 1.001 + 1e-6
    # One foot travels from its old pose (seen from the stance foot) to the new one: both are in-bounds
    # displacements from the stance foot; again convex in the positions, so corners and sampled angles.
    x1, y1, t1, x2, y2 = np.meshgrid(cx, cy, th, cx, cy, indexing="ij")
    # Old foot P, stance S = P (+) mirrored(x1, y1, t1), new foot = S (+) (x2, y2).
    sx, sy, st = x1, -y1, -t1
    nx = sx + np.cos(st) * x2 - np.sin(st) * y2
    ny = sy + np.sin(st) * x2 + np.cos(st) * y2
    jump = float(np.hypot(nx, ny).max()) + 0.01
    hl = 0.5 * (cfg.sole_length + cfg.sole_clearance)
    hw = 0.5 * (cfg.sole_width + cfg.sole_clearance)
    prep = _Prepared(acts, costs, max_shift, jump, hl, hw)
    for sign in (1, -1):  # +1: left swing foot (right stance), -1: right swing foot
        prep.swing[sign] = (acts[:, 0].copy(), sign * acts[:, 1], sign * acts[:, 2])
    return prep


DEFAULT_CONFIG = PlannerConfig()


def _sign(side: Side) -> int:
    return 1 if side == "left" else -1


def _feet_at(pose: Sequence[float], h: float) -> dict[int, tuple[float, float, float]]:
    """Return the left (+1) and right (-1) sole poses standing side by side around a midpoint pose."""
    x, y, th = float(pose[0]), float(pose[1]), wrap_angle(float(pose[2]))
    c, s = math.cos(th), math.sin(th)
    return {1: (x - s * h, y + c * h, th), -1: (x + s * h, y - c * h, th)}


def _relative(stance: tuple[float, float, float], foot: tuple[float, float, float], sign: int) -> Pose:
    """Return ``foot`` in the stance frame, mirrored for a right swing foot: (dx, dy, dtheta)."""
    c, s = math.cos(stance[2]), math.sin(stance[2])
    ex, ey = foot[0] - stance[0], foot[1] - stance[1]
    return (c * ex + s * ey, sign * (-s * ex + c * ey), sign * wrap_angle(foot[2] - stance[2]))


def _compose(stance: tuple[float, float, float], d: Pose, sign: int) -> tuple[float, float, float]:
    c, s = math.cos(stance[2]), math.sin(stance[2])
    dx, dy = d[0], sign * d[1]
    return (stance[0] + c * dx - s * dy, stance[1] + s * dx + c * dy, wrap_angle(stance[2] + sign * d[2]))


def _step_cost(d: Pose, cfg: PlannerConfig) -> float:
    h = cfg.hip_offset
    shift = math.hypot(d[0] + h * math.sin(d[2]), d[1] - h * math.cos(d[2]) - h)
    return cfg.step_cost + cfg.distance_weight * shift + cfg.turn_weight * abs(d[2])


def _within_bounds(d: Pose, cfg: PlannerConfig, tol: float = 1e-9) -> bool:
    return (
        cfg.dx_min - tol <= d[0] <= cfg.dx_max + tol
        and cfg.dy_min - tol <= d[1] <= cfg.dy_max + tol
        and cfg.dtheta_min - tol <= d[2] <= cfg.dtheta_max + tol
    )


def planner_config(robot: Robot | str, **overrides: Any) -> PlannerConfig:  # noqa: ANN401
    """The default planner config for ``robot``: its soles and hip offset, the step bounds sized for it.

    Lengths scale with the robot's leg (``biped.core.robot_dimensions.scaled``); the built-in robot gets the
    defaults.
    """
    dims = get_robot(robot).dims
    sized = scaled(PlannerConfig(), dims, lengths=PlannerConfig.LENGTHS, sole_length=dims.sole_size[0],
                   sole_width=dims.sole_size[1], foot_separation=2.0 * dims.hip_lateral)
    return replace(sized, **overrides) if overrides else sized
