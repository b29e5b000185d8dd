"""Footstep planner: a Python stand-in for ROS ``footstep_planner`` (SBPL, ARA* over footholds).

Plans an alternating sequence of sole poses for the 133 cm, 30 kg biped of Mou et al. (2023) from a
start midpoint pose to a goal midpoint pose, on an unbounded plane or on a 2D occupancy grid in the
ROS ``map_server`` convention.

Frames and conventions:
    * World (map) frame: x forward, y left, z up; angles in [rad], counter-clockwise positive.
    * A :class:`Footstep` is the pose of a sole centre. A *midpoint pose* is the pose halfway between the
      two feet when they stand side by side at the nominal separation.
    * Step displacements are expressed in the stance-foot frame and *mirrored* for a right swing foot,
      so that the lateral displacement ``dy`` is always positive (outward) and a positive ``dtheta``
      always turns the swing toe outward.

Only numpy, scipy, PyYAML, Pillow and the standard library are used: this is the lowest layer of the
toolkit and must not import ``biped``, ``learning`` or ``reference.walk``.
"""

from __future__ import annotations

import functools
import heapq
import json
import math
import time
import zipfile
from collections.abc import Sequence
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Literal

import numpy as np
import yaml
from PIL import Image
from scipy import ndimage
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

__all__ = [
    "DEFAULT_CONFIG",
    "Footstep",
    "FootstepPlan",
    "GoalInCollision",
    "GridMap",
    "PlannerConfig",
    "PlanningError",
    "PlanningTimeout",
    "Unreachable",
    "check_plan",
    "load_plan",
    "plan",
    "plan_cost",
    "plan_many",
    "sample_goals",
]

Side = Literal["left", "right"]
Pose = tuple[float, float, float]

_TWO_PI = 2.0 * math.pi
# Octile (8-connected) grid distances over-estimate Euclidean ones by at most this factor (at 22.5 deg).
_OCTILE_OVERESTIMATE = math.sqrt(4.0 - 2.0 * math.sqrt(2.0))


def _wrap(a: float) -> float:
    """Wrap an angle to [-pi, pi)."""
    return (a + math.pi) % _TWO_PI - math.pi


def _wrap_np(a: np.ndarray) -> np.ndarray:
    return (a + np.pi) % _TWO_PI - np.pi


def _one_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return text[0] if text else type(exc).__name__


# --------------------------------------------------------------------------------------------------
# Errors
# --------------------------------------------------------------------------------------------------


class PlanningError(ValueError):
    """Base class of all planning failures; the message is one line naming the reason."""


class GoalInCollision(PlanningError):
    """The start or goal feet overlap an obstacle or leave the map."""


class Unreachable(PlanningError):
    """No footstep sequence connects start and goal (open list exhausted or disconnected map)."""


class PlanningTimeout(PlanningError):
    """The search time budget ran out before any solution was found."""


# --------------------------------------------------------------------------------------------------
# Data types
# --------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Footstep:
    """Pose of one sole centre in the world (map) frame.

    Attributes:
        x: Forward position [m].
        y: Leftward position [m].
        theta: Heading, counter-clockwise from the world x axis [rad].
        side: Which foot, ``"left"`` or ``"right"``.

    """

    x: float
    y: float
    theta: float
    side: Side

    def __post_init__(self) -> None:
        if self.side not in ("left", "right"):
            raise ValueError(f"Footstep.side must be 'left' or 'right', got {self.side!r}")


_SIDES: tuple[Side, Side] = ("left", "right")


@dataclass
class FootstepPlan:
    """A planned footstep sequence.

    Attributes:
        steps: Footsteps in execution order. The first two entries are the initial stance feet (one
            left, one right) at ``start`` +/- half the foot separation, ordered so that sides alternate
            along the whole list: ``steps[1]`` is the first stance foot and, for every ``i >= 2``,
            ``steps[i]`` is a swing foot placed relative to the stance foot ``steps[i - 1]``.
        start: Start midpoint pose (x [m], y [m], theta [rad]).
        goal: Goal midpoint pose (x [m], y [m], theta [rad]).
        cost: Sum of the step costs (see :class:`PlannerConfig`) [-].
        expansions: Number of search-state expansions (0 for the direct fast path).
        epsilon: Sub-optimality bound reached: ``cost <= epsilon * optimal cost`` on the action lattice
            (for fast-path plans, ``cost`` divided by the admissible lower bound at the start) [-].
        planning_time_s: Wall-clock planning time [s].

    """

    steps: list[Footstep]
    start: Pose
    goal: Pose
    cost: float
    expansions: int
    epsilon: float
    planning_time_s: float

    @property
    def num_steps(self) -> int:
        """Number of footsteps actually taken (excluding the two initial feet)."""
        return max(len(self.steps) - 2, 0)

    def as_array(self) -> np.ndarray:
        """Return the steps as an ``(N, 4)`` float array of (x [m], y [m], theta [rad], side).

        Returns:
            Array whose last column is 0 for a left foot and 1 for a right foot.

        """
        out = np.empty((len(self.steps), 4), dtype=np.float64)
        for i, s in enumerate(self.steps):
            out[i] = (s.x, s.y, s.theta, 0.0 if s.side == "left" else 1.0)
        return out

    def save(self, path: str | Path) -> None:
        """Write the plan to ``path``; the format follows the suffix (``.json`` or ``.npz``).

        Args:
            path: Destination file.

        Raises:
            ValueError: Unknown suffix.

        """
        p = Path(path)
        suffix = p.suffix.lower()
        meta = {
            "start": [float(v) for v in self.start],
            "goal": [float(v) for v in self.goal],
            "cost": float(self.cost),
            "expansions": int(self.expansions),
            "epsilon": float(self.epsilon),
            "planning_time_s": float(self.planning_time_s),
        }
        if suffix == ".json":
            doc = {
                "format": "biped-omni footstep plan",
                "version": 1,
                **meta,
                "steps": [{"x": s.x, "y": s.y, "theta": s.theta, "side": s.side} for s in self.steps],
            }
            p.write_text(json.dumps(doc, indent=1) + "\n")
        elif suffix == ".npz":
            with p.open("wb") as fh:  # a file handle stops numpy from appending another suffix
                np.savez(fh, steps=self.as_array(), **{k: np.asarray(v) for k, v in meta.items()})
        else:
            raise ValueError(f"{p}: unknown plan file suffix {suffix!r} (expected .json or .npz)")


_PLAN_KEYS = ("steps", "start", "goal", "cost", "expansions", "epsilon", "planning_time_s")


def _plan_from_fields(p: Path, raw: dict[str, object]) -> FootstepPlan:
    for key in _PLAN_KEYS:
        if key not in raw:
            raise ValueError(f"{p}: missing key {key!r}")
    try:
        steps = np.asarray(raw["steps"], dtype=np.float64)
        start = np.asarray(raw["start"], dtype=np.float64)
        goal = np.asarray(raw["goal"], dtype=np.float64)
        scalars = {k: float(np.asarray(raw[k], dtype=np.float64)) for k in _PLAN_KEYS[3:]}
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{p}: non-numeric plan field ({_one_line(exc)})") from None
    if steps.ndim != 2 or steps.shape[1] != 4 or steps.shape[0] < 2:
        raise ValueError(f"{p}: 'steps' must have shape (N>=2, 4), got {steps.shape}")
    if start.shape != (3,) or goal.shape != (3,):
        raise ValueError(f"{p}: 'start' and 'goal' must have shape (3,), got {start.shape} and {goal.shape}")
    if not (np.isfinite(steps).all() and np.isfinite(start).all() and np.isfinite(goal).all()):
        raise ValueError(f"{p}: non-finite values in steps/start/goal")
    if not np.isin(steps[:, 3], (0.0, 1.0)).all():
        raise ValueError(f"{p}: step side column must be 0 (left) or 1 (right)")
    return FootstepPlan(
        steps=[Footstep(float(r[0]), float(r[1]), float(r[2]), _SIDES[int(r[3])]) for r in steps],
        start=(float(start[0]), float(start[1]), float(start[2])),
        goal=(float(goal[0]), float(goal[1]), float(goal[2])),
        cost=scalars["cost"],
        expansions=int(scalars["expansions"]),
        epsilon=scalars["epsilon"],
        planning_time_s=scalars["planning_time_s"],
    )


def load_plan(path: str | Path) -> FootstepPlan:
    """Read a plan written by :meth:`FootstepPlan.save`.

    Args:
        path: A ``.json`` or ``.npz`` file.

    Returns:
        The plan.

    Raises:
        ValueError: One line naming the file and the problem (missing, corrupt, unknown suffix,
            missing key, wrong shape).

    """
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix not in (".json", ".npz"):
        raise ValueError(f"{p}: unknown plan file suffix {suffix!r} (expected .json or .npz)")
    if not p.is_file():
        raise ValueError(f"{p}: no such plan file")
    if suffix == ".json":
        try:
            doc = json.loads(p.read_text())
        except (UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise ValueError(f"{p}: corrupt JSON plan ({_one_line(exc)})") from None
        if not isinstance(doc, dict):
            raise ValueError(f"{p}: plan JSON must be an object, got {type(doc).__name__}")
        steps = doc.get("steps")
        if isinstance(steps, list):
            rows = []
            for i, s in enumerate(steps):
                if not isinstance(s, dict) or not {"x", "y", "theta", "side"} <= s.keys():
                    raise ValueError(f"{p}: step {i} must be an object with keys x, y, theta, side")
                if s["side"] not in _SIDES:
                    raise ValueError(f"{p}: step {i} side must be 'left' or 'right', got {s['side']!r}")
                rows.append([s["x"], s["y"], s["theta"], 0.0 if s["side"] == "left" else 1.0])
            doc = {**doc, "steps": rows if rows else np.zeros((0, 4))}
        return _plan_from_fields(p, doc)
    try:
        with np.load(p, allow_pickle=False) as npz:
            raw = {k: npz[k] for k in npz.files}
    except (zipfile.BadZipFile, OSError, ValueError, EOFError, KeyError) as exc:
        raise ValueError(f"{p}: corrupt .npz plan ({_one_line(exc)})") from None
    return _plan_from_fields(p, raw)


# --------------------------------------------------------------------------------------------------
# Configuration
# --------------------------------------------------------------------------------------------------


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
    epsilon_initial: float = 3.0
    epsilon_final: float = 1.0
    epsilon_step: float = 0.5
    lattice_xy: float = 0.02
    lattice_theta_bins: int = 64
    fast_path: bool = True
    grid_heuristic: bool = True
    reachability_check: bool = True

    def __post_init__(self) -> None:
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
        need(self.epsilon_final >= 1.0, "epsilon_final", "must be >= 1")
        need(self.epsilon_initial >= self.epsilon_final, "epsilon_initial", "must be >= epsilon_final")
        need(self.epsilon_step > 0, "epsilon_step", "must be > 0")
        need(self.lattice_xy > 0, "lattice_xy", "must be > 0")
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
    x, y, th = float(pose[0]), float(pose[1]), _wrap(float(pose[2]))
    c, s = math.cos(th), math.sin(th)
    return {1: (x - s * h, y + c * h, th), -1: (x + s * h, y - c * h, th)}


def _relative(stance: tuple[float, float, float], foot: tuple[float, float, float], sign: int) -> Pose:
    """Return ``foot`` in the stance frame, mirrored for a right swing foot: (dx, dy, dtheta)."""
    c, s = math.cos(stance[2]), math.sin(stance[2])
    ex, ey = foot[0] - stance[0], foot[1] - stance[1]
    return (c * ex + s * ey, sign * (-s * ex + c * ey), sign * _wrap(foot[2] - stance[2]))


def _compose(stance: tuple[float, float, float], d: Pose, sign: int) -> tuple[float, float, float]:
    c, s = math.cos(stance[2]), math.sin(stance[2])
    dx, dy = d[0], sign * d[1]
    return (stance[0] + c * dx - s * dy, stance[1] + s * dx + c * dy, _wrap(stance[2] + sign * d[2]))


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


# --------------------------------------------------------------------------------------------------
# Occupancy grid
# --------------------------------------------------------------------------------------------------


class GridMap:
    """2D occupancy grid in the ROS ``map_server`` convention (True = occupied).

    ``occupancy[iy, ix]`` covers the world square ``[ox + ix*res, ox + (ix+1)*res) x [oy + iy*res, ...)``:
    row 0 is the bottom of the map (smallest y), as in a ``nav_msgs/OccupancyGrid``. (A map_server
    *image* is stored the other way up; :meth:`from_yaml` and :meth:`save_yaml` flip it.) Everything outside
    the array counts as occupied.

    Sole collision checks are conservative: the grid is dilated by one cell (8-neighbourhood) and each sole
    is sampled at a spacing of at most one cell, so an overlap with an occupied cell is never missed, while
    poses up to about one cell from an obstacle may be rejected.
    """

    def __init__(
        self, occupancy: np.ndarray, resolution: float, origin: Sequence[float] = (0.0, 0.0, 0.0)
    ) -> None:
        """Build a map from a boolean array (see :meth:`from_array`)."""
        occ = np.asarray(occupancy)
        if occ.ndim != 2 or occ.shape[0] == 0 or occ.shape[1] == 0:
            raise ValueError(f"GridMap occupancy must be a non-empty 2D array, got shape {occ.shape}")
        if occ.dtype != np.bool_:
            if not np.issubdtype(occ.dtype, np.number) or not np.isin(occ, (0, 1)).all():
                raise ValueError("GridMap occupancy must be boolean (or 0/1), True = occupied")
            occ = occ.astype(bool)
        if isinstance(resolution, bool) or not math.isfinite(float(resolution)) or float(resolution) <= 0:
            raise ValueError(f"GridMap resolution must be a finite number > 0 [m/cell], got {resolution!r}")
        org = np.asarray(origin, dtype=np.float64).reshape(-1)
        if org.shape != (3,) or not np.isfinite(org).all():
            raise ValueError(f"GridMap origin must be (x, y, yaw) [m, m, rad], got {origin!r}")
        if abs(org[2]) > 1e-9:
            raise ValueError(f"GridMap origin yaw must be 0 (rotated maps are not supported), got {org[2]!r}")
        self._occ = np.array(occ, dtype=bool, copy=True)
        self._occ.setflags(write=False)
        self._res = float(resolution)
        self._origin = (float(org[0]), float(org[1]), 0.0)
        self._cache: dict[object, object] = {}

    # --- constructors -----------------------------------------------------------------------------
    @classmethod
    def from_array(
        cls, occ: np.ndarray, resolution: float, origin: Sequence[float] = (0.0, 0.0, 0.0)
    ) -> GridMap:
        """Build a map from ``occ[iy, ix]`` (row 0 at the origin's y, i.e. the bottom of the map).

        Args:
            occ: Boolean (or 0/1) array, True = occupied.
            resolution: Cell size [m/cell].
            origin: World pose (x [m], y [m], yaw [rad]) of the lower-left corner of cell (0, 0); yaw
                must be 0.

        """
        return cls(occ, resolution, origin)

    @classmethod
    def empty(
        cls,
        width_m: float,
        height_m: float,
        resolution: float = 0.05,
        origin: Sequence[float] = (0.0, 0.0, 0.0),
    ) -> GridMap:
        """Build an obstacle-free map covering ``width_m`` x ``height_m`` [m] from ``origin``."""
        if not (width_m > 0 and height_m > 0):
            raise ValueError(f"GridMap.empty size must be > 0, got {width_m!r} x {height_m!r} m")
        if not resolution > 0:
            raise ValueError(f"GridMap resolution must be > 0 [m/cell], got {resolution!r}")
        nx = max(1, int(math.ceil(width_m / resolution - 1e-9)))
        ny = max(1, int(math.ceil(height_m / resolution - 1e-9)))
        return cls(np.zeros((ny, nx), dtype=bool), resolution, origin)

    @classmethod
    def from_yaml(cls, path: str | Path, unknown_is_occupied: bool = True) -> GridMap:
        """Read a ROS ``map_server`` map (YAML plus PGM/PNG image).

        Keys: ``image`` (resolved against the YAML's folder when relative), ``resolution`` [m/cell],
        ``origin`` [x, y, yaw], ``negate`` (default 0), ``occupied_thresh`` (0.65), ``free_thresh`` (0.196),
        ``mode`` (``trinary``, ``scale`` or ``raw``). The image's row 0 is the top (largest y) of the map.

        Args:
            path: The YAML file.
            unknown_is_occupied: Treat cells that are neither free nor occupied as occupied.

        Raises:
            ValueError: One line naming the file and the problem.

        """
        p = Path(path)
        try:
            meta = yaml.safe_load(p.read_text())
        except FileNotFoundError:
            raise ValueError(f"{p}: no such map file") from None
        except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
            raise ValueError(f"{p}: unreadable map YAML ({_one_line(exc)})") from None
        if not isinstance(meta, dict):
            raise ValueError(f"{p}: map YAML must be a mapping")
        for key in ("image", "resolution", "origin"):
            if key not in meta:
                raise ValueError(f"{p}: missing key {key!r}")
        try:
            res = float(meta["resolution"])
            origin = [float(v) for v in meta["origin"]]
            negate = int(meta.get("negate", 0))
            occ_th = float(meta.get("occupied_thresh", 0.65))
            free_th = float(meta.get("free_thresh", 0.196))
        except (TypeError, ValueError) as exc:
            raise ValueError(f"{p}: bad map value ({_one_line(exc)})") from None
        mode = str(meta.get("mode", "trinary"))
        if mode not in ("trinary", "scale", "raw"):
            raise ValueError(f"{p}: unknown map mode {mode!r} (expected trinary, scale or raw)")
        if len(origin) != 3:
            raise ValueError(f"{p}: origin must be [x, y, yaw], got {meta['origin']!r}")
        img_path = Path(str(meta["image"]))
        if not img_path.is_absolute():
            img_path = p.parent / img_path
        try:
            with Image.open(img_path) as im:
                has_alpha = im.mode in ("RGBA", "LA", "PA") or "transparency" in im.info
                rgba = np.asarray(im.convert("RGBA"), dtype=np.float64)
        except FileNotFoundError:
            raise ValueError(f"{p}: map image {img_path} not found") from None
        except OSError as exc:
            raise ValueError(f"{p}: unreadable map image {img_path} ({_one_line(exc)})") from None
        value = rgba[..., :3].mean(axis=2)  # map_server averages the colour channels
        if negate:
            value = 255.0 - value
        if mode == "raw":
            occ_p = np.where(value <= 100.0, value / 100.0, np.nan)
        else:
            occ_p = (255.0 - value) / 255.0
        occupied = occ_p > occ_th
        free = occ_p < free_th
        if has_alpha:
            transparent = rgba[..., 3] == 0
            occupied &= ~transparent
            free &= ~transparent
        grid = occupied | (~free if unknown_is_occupied else np.zeros_like(occupied))
        try:
            return cls(grid[::-1], res, origin)  # image row 0 is the top of the map
        except ValueError as exc:
            raise ValueError(f"{p}: {_one_line(exc)}") from None

    def save_yaml(self, path: str | Path) -> None:
        """Write the map as map_server YAML plus a trinary PGM beside it (``<stem>.pgm``).

        Args:
            path: Destination ``.yaml`` file.

        """
        p = Path(path)
        img_path = p.with_suffix(".pgm")
        pixels = np.where(self._occ[::-1], 0, 254).astype(np.uint8)
        Image.fromarray(pixels, mode="L").save(img_path)
        meta = {
            "image": img_path.name,
            "resolution": self._res,
            "origin": [self._origin[0], self._origin[1], 0.0],
            "negate": 0,
            "occupied_thresh": 0.65,
            "free_thresh": 0.196,
            "mode": "trinary",
        }
        p.write_text(yaml.safe_dump(meta, sort_keys=False))

    # --- properties -------------------------------------------------------------------------------
    @property
    def occupancy(self) -> np.ndarray:
        """Read-only ``(rows, cols)`` boolean array, row 0 at the bottom of the map."""
        return self._occ

    @property
    def resolution(self) -> float:
        """Cell size [m/cell]."""
        return self._res

    @property
    def origin(self) -> Pose:
        """World pose (x [m], y [m], yaw [rad]) of the lower-left corner of cell (0, 0)."""
        return self._origin

    @property
    def shape(self) -> tuple[int, int]:
        """Array shape (rows, cols)."""
        return (int(self._occ.shape[0]), int(self._occ.shape[1]))

    @property
    def width_m(self) -> float:
        """Extent along world x [m]."""
        return self._occ.shape[1] * self._res

    @property
    def height_m(self) -> float:
        """Extent along world y [m]."""
        return self._occ.shape[0] * self._res

    @property
    def is_empty(self) -> bool:
        """True when no cell is occupied (the map border still bounds the feet)."""
        if "empty" not in self._cache:
            self._cache["empty"] = not bool(self._occ.any())
        return bool(self._cache["empty"])

    # --- queries ----------------------------------------------------------------------------------
    def world_to_cell(self, x: np.ndarray | float, y: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
        """Return integer cell indices (ix, iy) of world points (may lie outside the array)."""
        ix = np.floor((np.asarray(x, dtype=np.float64) - self._origin[0]) / self._res).astype(np.intp)
        iy = np.floor((np.asarray(y, dtype=np.float64) - self._origin[1]) / self._res).astype(np.intp)
        return ix, iy

    def occupied(self, x: np.ndarray | float, y: np.ndarray | float) -> np.ndarray:
        """Return True where world points (x [m], y [m]) fall on an occupied cell or off the map."""
        ix, iy = self.world_to_cell(x, y)
        return self._lookup(self._occ, ix, iy)

    @staticmethod
    def _lookup(grid: np.ndarray, ix: np.ndarray, iy: np.ndarray) -> np.ndarray:
        inside = (ix >= 0) & (iy >= 0) & (ix < grid.shape[1]) & (iy < grid.shape[0])
        out = np.ones(np.shape(ix), dtype=bool)
        out[inside] = grid[iy[inside], ix[inside]]
        return out

    def _dilated(self) -> np.ndarray:
        d = self._cache.get("dilated")
        if d is None:
            # Border value 1: cells next to the map edge are as unsafe as cells next to an obstacle.
            d = ndimage.binary_dilation(self._occ, structure=np.ones((3, 3), bool), border_value=1)
            self._cache["dilated"] = d
        return d  # type: ignore[return-value]

    def _clearance(self) -> np.ndarray:
        """Distance [m] from each cell centre to the nearest centre of a dilated-occupied cell."""
        c = self._cache.get("clearance")
        if c is None:
            dil = self._dilated()
            c = ndimage.distance_transform_edt(~dil) * self._res if dil.any() else np.full(dil.shape, np.inf)
            self._cache["clearance"] = c
        return c  # type: ignore[return-value]

    def _sole_samples(self, length: float, width: float) -> np.ndarray:
        key = ("samples", length, width)
        pts = self._cache.get(key)
        if pts is None:
            # Odd counts put one sample on the sole centre (used by the reachability check); spacing is at
            # most one cell, so any covered cell is within one cell of a sample (hence the dilation).
            nl = 2 * int(math.ceil(0.5 * length / self._res)) + 1
            nw = 2 * int(math.ceil(0.5 * width / self._res)) + 1
            u, v = np.meshgrid(
                np.linspace(-0.5 * length, 0.5 * length, nl), np.linspace(-0.5 * width, 0.5 * width, nw)
            )
            pts = np.stack([u.ravel(), v.ravel()])
            self._cache[key] = pts
        return pts  # type: ignore[return-value]

    def soles_free(
        self,
        x: np.ndarray | float,
        y: np.ndarray | float,
        theta: np.ndarray | float,
        length: float = DEFAULT_CONFIG.sole_length,
        width: float = DEFAULT_CONFIG.sole_width,
    ) -> np.ndarray:
        """Return True where a sole rectangle is collision-free (batched over broadcast x, y, theta).

        Args:
            x: Sole centre x [m].
            y: Sole centre y [m].
            theta: Sole heading [rad].
            length: Sole length [m].
            width: Sole width [m].

        Returns:
            Boolean array of the broadcast shape; False where the sole touches an occupied cell (with the
            one-cell safety dilation) or leaves the map.

        """
        bx, by, bt = np.broadcast_arrays(
            np.asarray(x, dtype=np.float64),
            np.asarray(y, dtype=np.float64),
            np.asarray(theta, dtype=np.float64),
        )
        shape = bx.shape
        bx, by, bt = bx.ravel(), by.ravel(), bt.ravel()
        return self._free_cs(bx, by, np.cos(bt), np.sin(bt), length, width).reshape(shape)

    def _free_cs(
        self, x: np.ndarray, y: np.ndarray, c: np.ndarray, s: np.ndarray, length: float, width: float
    ) -> np.ndarray:
        res = self._res
        ix = np.floor((x - self._origin[0]) / res).astype(np.intp)
        iy = np.floor((y - self._origin[1]) / res).astype(np.intp)
        rows, cols = self._occ.shape
        inside = (ix >= 0) & (iy >= 0) & (ix < cols) & (iy < rows)
        out = np.zeros(x.shape, dtype=bool)
        if not inside.any():
            return out
        clear = self._clearance()
        # Quick accept: nothing dilated-occupied within reach of the sole's farthest sample.
        reach = 0.5 * math.hypot(length, width) + 2.0 * res
        cl = np.zeros(x.shape)
        cl[inside] = clear[iy[inside], ix[inside]]
        quick = cl > reach
        out[quick] = True
        rest = np.flatnonzero(inside & ~quick)
        if rest.size:
            pts = self._sole_samples(length, width)
            cr, sr = c[rest, None], s[rest, None]
            px = x[rest, None] + cr * pts[0] - sr * pts[1]
            py = y[rest, None] + sr * pts[0] + cr * pts[1]
            jx = np.floor((px - self._origin[0]) / res).astype(np.intp)
            jy = np.floor((py - self._origin[1]) / res).astype(np.intp)
            ok = (jx >= 0) & (jy >= 0) & (jx < cols) & (jy < rows)
            dil = self._dilated()
            hit = np.ones(px.shape, dtype=bool)
            hit[ok] = dil[jy[ok], jx[ok]]
            out[rest] = ~hit.any(axis=1)
        return out

    def _distance_field(self, goal_xy: tuple[float, float], passage: float) -> tuple[np.ndarray, float]:
        """Return an 8-connected Dijkstra distance field [m] to the goal and its cell size [m].

        The field runs through cells farther than ``passage`` [m] from every occupied cell (and the map
        edge), since the midpoint between two soles cannot pass closer to a wall than about half a sole
        length; cells within ``passage`` of the goal are let in so the goal always connects. Cells outside
        the field take the value of the nearest field cell minus the distance to it, so there is no cheap
        "hole" for a weighted search to dive into. Large maps are coarsened first (a coarse cell belongs
        to the field when any of its cells does, keeping the distances optimistic) to stay near 250k cells.
        Cells cut off from the goal are inf.
        """
        key = ("field", goal_xy, round(passage, 9))
        hit = self._cache.get(key)
        if hit is not None:
            return hit  # type: ignore[return-value]
        res = self._res
        raw_free = ~self._occ
        clear = ndimage.distance_transform_edt(np.pad(raw_free, 1, constant_values=False))[1:-1, 1:-1] * res
        rows0, cols0 = raw_free.shape
        yy, xx = np.ogrid[0:rows0, 0:cols0]
        near_goal = (
            np.hypot(
                self._origin[0] + (xx + 0.5) * res - goal_xy[0],
                self._origin[1] + (yy + 0.5) * res - goal_xy[1],
            )
            <= passage + res
        )
        free = (clear > passage) | (raw_free & near_goal)
        k = max(1, math.ceil(math.sqrt(self._occ.size / 250_000)))
        if k > 1:
            pad = np.zeros((-(-rows0 // k) * k, -(-cols0 // k) * k), dtype=bool)
            pad[:rows0, :cols0] = free
            free = pad.reshape(pad.shape[0] // k, k, pad.shape[1] // k, k).any(axis=(1, 3))
        cell = res * k
        rows, cols = free.shape
        gx = int(np.clip(math.floor((goal_xy[0] - self._origin[0]) / cell), 0, cols - 1))
        gy = int(np.clip(math.floor((goal_xy[1] - self._origin[1]) / cell), 0, rows - 1))
        nodes = free.copy()
        nodes[gy, gx] = True
        n = int(nodes.sum())
        index = np.full((rows, cols), -1, dtype=np.int64)
        index[nodes] = np.arange(n)
        src: list[np.ndarray] = []
        dst: list[np.ndarray] = []
        wts: list[np.ndarray] = []
        for dr, dc, w in ((0, 1, 1.0), (1, 0, 1.0), (1, 1, math.sqrt(2.0)), (1, -1, math.sqrt(2.0))):
            a = index[0 : rows - dr, max(0, -dc) : cols - max(0, dc)]
            b = index[dr:rows, max(0, dc) : cols + min(0, dc)]
            m = (a >= 0) & (b >= 0)
            src.append(a[m])
            dst.append(b[m])
            wts.append(np.full(int(m.sum()), w * cell))
        graph = coo_matrix(
            (np.concatenate(wts), (np.concatenate(src), np.concatenate(dst))), shape=(n, n)
        ).tocsr()
        dist = dijkstra(graph, directed=False, indices=int(index[gy, gx]))
        fld = np.full((rows, cols), np.inf)
        fld[nodes] = dist
        if not nodes.all():
            gap, (iy, ix) = ndimage.distance_transform_edt(~nodes, return_indices=True)
            fld = np.where(nodes, fld, np.maximum(fld[iy, ix] - gap * cell, 0.0))
        fld.setflags(write=False)
        fields_cached = [c for c in self._cache if isinstance(c, tuple) and c[0] == "field"]
        if len(fields_cached) >= 16:  # keep per-goal fields from piling up in long-lived maps
            for c in fields_cached:
                del self._cache[c]
        self._cache[key] = (fld, cell)
        return fld, cell

    def _foot_components(self, radius: float, half_width: float) -> np.ndarray:
        """Label cells that sole centres can reach by chains of jumps no longer than ``2 * radius``.

        A sole contains the disc of radius ``half_width`` around its centre, so no free sole centre lies
        in a cell closer than ``half_width - res*sqrt(2)`` to a raw-occupied cell (or the map edge). Growing
        the remaining cells by ``radius`` and labelling the result connects every pair of centres within
        ``2 * radius``: different labels prove that no footstep chain joins two cells.
        """
        key = ("components", round(radius, 9), round(half_width, 9))
        lab = self._cache.get(key)
        if lab is None:
            res = self._res
            padded = np.pad(~self._occ, 1, constant_values=False)  # outside the map is occupied
            clear = ndimage.distance_transform_edt(padded)[1:-1, 1:-1] * res
            centres = clear > half_width - res * math.sqrt(2.0)
            if not centres.any():
                lab = np.zeros(centres.shape, dtype=np.int32)
            else:
                grown = ndimage.distance_transform_edt(~centres) * res <= radius
                lab, _ = ndimage.label(grown, structure=np.ones((3, 3), bool))
            self._cache[key] = lab
        return lab  # type: ignore[return-value]

    def __repr__(self) -> str:
        return (
            f"GridMap(shape={self.shape}, resolution={self._res}, origin={self._origin}, "
            f"occupied={int(self._occ.sum())})"
        )


# --------------------------------------------------------------------------------------------------
# Plan checking and cost
# --------------------------------------------------------------------------------------------------


def plan_cost(steps: Sequence[Footstep], config: PlannerConfig = DEFAULT_CONFIG) -> float:
    """Return the summed step cost of a footstep sequence (steps[2:] relative to their predecessors)."""
    total = 0.0
    for i in range(2, len(steps)):
        sign = _sign(steps[i].side)
        d = _relative(
            (steps[i - 1].x, steps[i - 1].y, steps[i - 1].theta),
            (steps[i].x, steps[i].y, steps[i].theta),
            sign,
        )
        total += _step_cost(d, config)
    return total


def check_plan(
    plan: FootstepPlan, grid: GridMap | None = None, config: PlannerConfig = DEFAULT_CONFIG
) -> list[str]:
    """Return every constraint violation of a plan (an empty list means the plan is valid).

    Checks: the two initial feet stand at ``start`` +/- half the separation; sides alternate; every step
    is within the displacement bounds relative to the previous foot; the soles never overlap (with the
    clearance); the last two feet stand at the goal within tolerance; every sole is free on ``grid``.

    Args:
        plan: The plan to check.
        grid: Occupancy grid, or None for an unbounded free plane.
        config: Limits to check against.

    Returns:
        Human-readable violations, one string each.

    """
    out: list[str] = []
    steps = plan.steps
    if len(steps) < 2:
        return [f"plan has {len(steps)} footsteps; it needs at least the two initial feet"]
    h = config.hip_offset
    start_feet = _feet_at(plan.start, h)
    goal_feet = _feet_at(plan.goal, h)
    if steps[0].side == steps[1].side:
        out.append(f"initial feet are both {steps[0].side}")
    for i in (0, 1):
        ref = start_feet[_sign(steps[i].side)]
        if (
            math.hypot(steps[i].x - ref[0], steps[i].y - ref[1]) > 1e-6
            or abs(_wrap(steps[i].theta - ref[2])) > 1e-6
        ):
            out.append(f"step {i}: initial {steps[i].side} foot is not at start +/- foot_separation/2")
    prep = _prepared(config)
    for i in range(2, len(steps)):
        prev, cur = steps[i - 1], steps[i]
        if cur.side == prev.side:
            out.append(f"step {i}: {cur.side} foot follows a {prev.side} foot; feet must alternate")
            continue
        d = _relative((prev.x, prev.y, prev.theta), (cur.x, cur.y, cur.theta), _sign(cur.side))
        for name, v, lo, hi in (
            ("dx", d[0], config.dx_min, config.dx_max),
            ("dy", d[1], config.dy_min, config.dy_max),
            ("dtheta", d[2], config.dtheta_min, config.dtheta_max),
        ):
            if not lo - 1e-9 <= v <= hi + 1e-9:
                out.append(f"step {i}: {name}={v:.4f} outside [{lo}, {hi}]")
        if _soles_overlap(d[0], d[1], d[2], prep.hl, prep.hw):
            out.append(f"step {i}: soles overlap (closer than {config.sole_clearance} m)")
    for s in steps[-2:]:
        g = goal_feet[_sign(s.side)]
        err_xy = math.hypot(s.x - g[0], s.y - g[1])
        err_th = abs(_wrap(s.theta - g[2]))
        if err_xy > config.goal_tolerance_xy + 1e-9 or err_th > config.goal_tolerance_theta + 1e-9:
            out.append(f"final {s.side} foot misses its goal pose by {err_xy:.3f} m, {err_th:.3f} rad")
    if steps[-1].side == steps[-2].side:
        out.append("the last two feet are on the same side")
    if grid is not None:
        arr = plan.as_array()
        free = grid.soles_free(arr[:, 0], arr[:, 1], arr[:, 2], config.sole_length, config.sole_width)
        for i in np.flatnonzero(~free):
            out.append(f"step {int(i)}: sole collides with an obstacle or leaves the map")
    return out


# --------------------------------------------------------------------------------------------------
# Planning
# --------------------------------------------------------------------------------------------------


def _as_pose(v: Sequence[float] | np.ndarray, name: str) -> Pose:
    arr = np.asarray(v, dtype=np.float64).reshape(-1)
    if arr.shape != (3,) or not np.isfinite(arr).all():
        raise ValueError(f"{name} must be a finite (x, y, theta) pose, got {v!r}")
    return (float(arr[0]), float(arr[1]), _wrap(float(arr[2])))


class _Heuristic:
    """Admissible-ish cost-to-go of the last placed foot (vectorised).

    Uses the virtual midpoint (foot shifted inward by the hip offset): distance and heading to the goal,
    both weighted as in the step cost, plus the step constant times a lower bound on the remaining number
    of steps (distance over the largest midpoint shift per step, heading error over the largest turn).
    """

    def __init__(self, goal: Pose, cfg: PlannerConfig, grid: GridMap | None) -> None:
        prep = _prepared(cfg)
        self.gx, self.gy, self.gth = goal
        self.h = cfg.hip_offset
        self.wd = cfg.distance_weight
        self.wt = cfg.turn_weight
        self.ws = cfg.step_cost
        self.inv_shift = 1.0 / prep.max_shift
        self.inv_turn = 1.0 / max(cfg.dtheta_max, -cfg.dtheta_min)
        self.field: np.ndarray | None = None
        if grid is not None and cfg.grid_heuristic and not grid.is_empty:
            passage = 0.5 * cfg.sole_length - grid.resolution
            self.field, self.cell = grid._distance_field((goal[0], goal[1]), passage)
            self.ox, self.oy = grid.origin[0], grid.origin[1]

    def __call__(
        self, x: np.ndarray, y: np.ndarray, c: np.ndarray, s: np.ndarray, th: np.ndarray, sign: int
    ) -> np.ndarray:
        mx = x + (sign * self.h) * s
        my = y - (sign * self.h) * c
        d = np.hypot(mx - self.gx, my - self.gy)
        if self.field is not None:
            ix = np.floor((mx - self.ox) / self.cell).astype(np.intp)
            iy = np.floor((my - self.oy) / self.cell).astype(np.intp)
            rows, cols = self.field.shape
            inside = (ix >= 0) & (iy >= 0) & (ix < cols) & (iy < rows)
            f = np.full(d.shape, -np.inf)
            f[inside] = self.field[iy[inside], ix[inside]]
            # Both the state and the goal sit anywhere inside their cells; inf (cut off from the goal on
            # the raw grid, e.g. straddling a thin obstacle) falls back to the straight line.
            f = np.where(np.isfinite(f), f / _OCTILE_OVERESTIMATE - self.cell * math.sqrt(2.0), -np.inf)
            d = np.maximum(d, f)
        dth = np.abs(_wrap_np(th - self.gth))
        return self.wd * d + self.wt * dth + self.ws * np.maximum(d * self.inv_shift, dth * self.inv_turn)

    def scalar(self, foot: tuple[float, float, float], sign: int) -> float:
        th = np.array([foot[2]])
        return float(self(np.array([foot[0]]), np.array([foot[1]]), np.cos(th), np.sin(th), th, sign)[0])


def _final_step(
    foot: tuple[float, float, float],
    sign: int,
    goal_feet: dict[int, tuple[float, float, float]],
    cfg: PlannerConfig,
) -> float | None:
    """Return the cost of squaring up (other foot to its goal pose) from ``foot``, or None if not allowed."""
    prep = _prepared(cfg)
    g = goal_feet[sign]
    if math.hypot(foot[0] - g[0], foot[1] - g[1]) > cfg.goal_tolerance_xy:
        return None
    if abs(_wrap(foot[2] - g[2])) > cfg.goal_tolerance_theta:
        return None
    d = _relative(foot, goal_feet[-sign], -sign)
    if not _within_bounds(d, cfg, tol=0.0) or _soles_overlap(d[0], d[1], d[2], prep.hl, prep.hw):
        return None
    return _step_cost(d, cfg)


def _greedy(
    start_feet: dict[int, tuple[float, float, float]],
    goal_feet: dict[int, tuple[float, float, float]],
    first: int,
    cfg: PlannerConfig,
    max_steps: int,
    pace_turn: bool,
    scale: float = 1.0,
) -> tuple[list[tuple[float, float, float]], float] | None:
    """Construct steps directly: each swing foot reaches for its goal pose, clipped to the limits.

    With ``pace_turn`` the turn is spread over the estimated number of remaining translation steps
    instead of being taken as early as possible (turning early makes a diagonal walk sideways, slowly).
    ``scale`` < 1 shrinks the limits toward the nominal stance (used to even out step lengths).
    Returns the swing-foot poses and their total cost, or None if it does not converge in ``max_steps``.
    """
    h = cfg.hip_offset
    sep = cfg.foot_separation
    dx_lo, dx_hi = scale * cfg.dx_min, scale * cfg.dx_max
    dy_lo, dy_hi = sep - scale * (sep - cfg.dy_min), sep + scale * (cfg.dy_max - sep)
    th_lo, th_hi = scale * cfg.dtheta_min, scale * cfg.dtheta_max
    lat_cap = 0.5 * (dy_hi - dy_lo)  # average lateral midpoint travel per step [m]
    prep = _prepared(cfg)
    feet = dict(start_feet)
    out: list[tuple[float, float, float]] = []
    cost = 0.0
    sign = first
    at_goal = {
        s: math.dist(feet[s][:2], goal_feet[s][:2]) < 1e-9 and abs(_wrap(feet[s][2] - goal_feet[s][2])) < 1e-9
        for s in (1, -1)
    }
    for _ in range(max_steps):
        stance = feet[-sign]
        want = _relative(stance, goal_feet[sign], sign)
        turn = want[2]
        if pace_turn:
            # Remaining midpoint travel in the stance frame, in steps (an ellipse of per-step capacity).
            gx = goal_feet[sign][0] - sign * h * math.sin(goal_feet[sign][2])
            gy = goal_feet[sign][1] + sign * h * math.cos(goal_feet[sign][2])
            m = _relative(stance, (gx, gy, 0.0), 1)
            lx = m[0] / (dx_hi if m[0] >= 0 else -dx_lo) if dx_hi > 0 and dx_lo < 0 else 0.0
            ly = (m[1] - h) / lat_cap
            turn /= max(1.0, math.hypot(lx, ly))
        d = (
            min(max(want[0], dx_lo), dx_hi),
            min(max(want[1], dy_lo), dy_hi),
            min(max(turn, th_lo), th_hi),
        )
        exact = d == want
        if _soles_overlap(d[0], d[1], d[2], prep.hl, prep.hw):
            exact = False
            # Push outward first, then give up some of the turn; dtheta = 0 at dy_min never overlaps.
            dys = np.linspace(d[1], cfg.dy_max, 9)
            scales = np.array([1.0, 0.75, 0.5, 0.25, 0.0])
            gy, gs = np.meshgrid(dys, scales, indexing="ij")
            gt = gs * d[2]
            bad = _soles_overlap_np(np.full(gy.shape, d[0]), gy, gt, cfg)
            score = (gy - d[1]) / (cfg.dy_max - cfg.dy_min) + (1.0 - gs)
            score[bad] = np.inf
            k = np.unravel_index(int(np.argmin(score)), score.shape)
            if not np.isfinite(score[k]):
                return None
            d = (d[0], float(gy[k]), float(gt[k]))
        new = goal_feet[sign] if exact else _compose(stance, d, sign)
        cost += _step_cost(d if not exact else want, cfg)
        feet[sign] = new
        out.append(new)
        at_goal[sign] = exact
        if at_goal[sign] and at_goal[-sign]:
            return out, cost
        sign = -sign
    return None


def _fast_path(
    start: Pose, goal: Pose, grid: GridMap | None, cfg: PlannerConfig, heur: _Heuristic
) -> tuple[list[Footstep], float] | None:
    """Return the cheapest collision-free direct construction (steps, cost), or None.

    Four variants (either first swing foot, eager or paced turning) at the full limits; the cheapest is
    then evened out: the limits are shrunk (bisection) as far as the step count and cost (+1 %) allow, so
    that a 3 m walk takes 17 equal steps rather than 16 maximal ones and a short one.
    """
    h = cfg.hip_offset
    start_feet = _feet_at(start, h)
    goal_feet = _feet_at(goal, h)
    lb = max(math.dist(start[:2], goal[:2]) * heur.inv_shift, abs(_wrap(goal[2] - start[2])) * heur.inv_turn)
    max_steps = int(3.0 * lb) + 12

    def build(first: int, poses: list[tuple[float, float, float]]) -> list[Footstep] | None:
        name: dict[int, Side] = {1: "left", -1: "right"}
        steps = [Footstep(*start_feet[first], name[first]), Footstep(*start_feet[-first], name[-first])]
        sign = first
        for pose in poses:
            steps.append(Footstep(pose[0], pose[1], pose[2], name[sign]))
            sign = -sign
        if grid is not None:
            arr = np.array([(s.x, s.y, s.theta) for s in steps[2:]])
            if not grid.soles_free(arr[:, 0], arr[:, 1], arr[:, 2], cfg.sole_length, cfg.sole_width).all():
                return None
        return steps

    best: tuple[list[Footstep], float, int, bool] | None = None
    for first, pace in ((1, False), (-1, False), (1, True), (-1, True)):
        res = _greedy(start_feet, goal_feet, first, cfg, max_steps, pace)
        if res is None or (best is not None and res[1] >= best[1]):
            continue
        steps = build(first, res[0])
        if steps is not None:
            best = (steps, res[1], first, pace)
    if best is None:
        return None
    steps, cost, first, pace = best
    n = len(steps) - 2
    lo, hi = 0.5, 1.0
    for _ in range(6):
        mid = 0.5 * (lo + hi)
        res = _greedy(start_feet, goal_feet, first, cfg, n, pace, mid)
        cand = build(first, res[0]) if res is not None and res[1] <= 1.01 * best[1] else None
        if cand is None or res is None:
            lo = mid
        else:
            hi = mid
            steps, cost = cand, res[1]
    return steps, cost


class _AraStar:
    """ARA* (Likhachev et al. 2003) over continuous foot poses with lattice-keyed duplicate detection.

    A node is an immutable record (pose, side, g, parent); each lattice key points at its best node, so a
    path always consists of exact action displacements even after a key's pose is improved.
    """

    def __init__(
        self, start: Pose, goal: Pose, grid: GridMap | None, cfg: PlannerConfig, heur: _Heuristic
    ) -> None:
        self.cfg = cfg
        self.grid = grid
        self.heur = heur
        self.prep = _prepared(cfg)
        h = cfg.hip_offset
        self.start_feet = _feet_at(start, h)
        self.goal_feet = _feet_at(goal, h)
        self.nx: list[float] = []
        self.ny: list[float] = []
        self.nth: list[float] = []
        self.nsign: list[int] = []
        self.ng: list[float] = []
        self.nh: list[float] = []
        self.npar: list[int] = []
        self.nkey: list[int] = []
        self.best: dict[int, int] = {}
        self.heap: list[tuple[float, int]] = []
        self.open_keys: set[int] = set()
        self.closed: set[int] = set()
        self.incons: set[int] = set()
        self.g_goal = math.inf
        self.goal_node = -1
        self.expansions = 0
        self.inv_lat = 1.0 / cfg.lattice_xy
        self.inv_bin = cfg.lattice_theta_bins / _TWO_PI

    def _key(self, x: float, y: float, th: float, sign: int) -> int:
        ix = int(math.floor(x * self.inv_lat + 0.5)) + (1 << 20)
        iy = int(math.floor(y * self.inv_lat + 0.5)) + (1 << 20)
        it = int(math.floor(th * self.inv_bin + 0.5)) % self.cfg.lattice_theta_bins
        return (ix << 40) | (iy << 19) | (it << 1) | (sign > 0)

    def _add(
        self, x: float, y: float, th: float, sign: int, g: float, hv: float, parent: int, key: int
    ) -> int:
        idx = len(self.ng)
        self.nx.append(x)
        self.ny.append(y)
        self.nth.append(th)
        self.nsign.append(sign)
        self.ng.append(g)
        self.nh.append(hv)
        self.npar.append(parent)
        self.nkey.append(key)
        self.best[key] = idx
        return idx

    def _try_goal(self, idx: int) -> None:
        c = _final_step(
            (self.nx[idx], self.ny[idx], self.nth[idx]), self.nsign[idx], self.goal_feet, self.cfg
        )
        if c is not None and self.ng[idx] + c < self.g_goal - 1e-12:
            self.g_goal = self.ng[idx] + c
            self.goal_node = idx

    def seed(self, eps: float) -> None:
        # Either foot may be the first stance foot: the search picks the first swing side itself.
        for sign in (1, -1):
            f = self.start_feet[sign]
            hv = self.heur.scalar(f, sign)
            key = self._key(f[0], f[1], f[2], sign)
            idx = self._add(f[0], f[1], f[2], sign, 0.0, hv, -1, key)
            heapq.heappush(self.heap, (eps * hv, idx))
            self.open_keys.add(key)
            self._try_goal(idx)

    def improve_path(self, eps: float, deadline: float) -> bool:
        """Run weighted A* until the goal is proven eps-optimal; return False on timeout."""
        heap = self.heap
        best, closed, open_keys, incons = self.best, self.closed, self.open_keys, self.incons
        nx, ny, nth, nsign, ng, nkey = self.nx, self.ny, self.nth, self.nsign, self.ng, self.nkey
        cfg, grid, heur = self.cfg, self.grid, self.heur
        swing = self.prep.swing
        costs = self.prep.costs
        length, width = cfg.sole_length, cfg.sole_width
        tol_xy, tol_th = cfg.goal_tolerance_xy, cfg.goal_tolerance_theta
        inv_lat, inv_bin, nbins = self.inv_lat, self.inv_bin, cfg.lattice_theta_bins
        offset = float(1 << 20)
        perf = time.perf_counter
        heappush, heappop = heapq.heappush, heapq.heappop
        while heap:
            if self.g_goal <= heap[0][0]:
                return True
            if perf() > deadline:
                return False
            _, n = heappop(heap)
            key = nkey[n]
            if best[key] != n or key in closed:
                continue  # stale entry: the key was improved or already expanded in this iteration
            open_keys.discard(key)
            closed.add(key)
            self.expansions += 1
            x, y, th, g = nx[n], ny[n], nth[n], ng[n]
            sign = -nsign[n]
            adx, ady, adth = swing[sign]
            c, s = math.cos(th), math.sin(th)
            sx = x + c * adx - s * ady
            sy = y + s * adx + c * ady
            sth = _wrap_np(th + adth)
            cs, ss = np.cos(sth), np.sin(sth)
            sg = g + costs
            hv = heur(sx, sy, cs, ss, sth, sign)
            valid = sg + hv < self.g_goal  # cannot improve the incumbent otherwise
            if grid is not None:
                valid &= grid._free_cs(sx, sy, cs, ss, length, width)
            idxs = np.flatnonzero(valid)
            if idxs.size == 0:
                continue
            gf = self.goal_feet[sign]
            near = (np.hypot(sx - gf[0], sy - gf[1]) <= tol_xy) & (np.abs(_wrap_np(sth - gf[2])) <= tol_th)
            kx = np.floor(sx * inv_lat + 0.5) + offset
            ky = np.floor(sy * inv_lat + 0.5) + offset
            kt = np.floor(sth * inv_bin + 0.5) % nbins
            keys = (
                (kx.astype(np.int64) << 40)
                | (ky.astype(np.int64) << 19)
                | (kt.astype(np.int64) << 1)
                | int(sign > 0)
            ).tolist()
            sgl, hvl = sg.tolist(), hv.tolist()
            sxl, syl, sthl = sx.tolist(), sy.tolist(), sth.tolist()
            nearl = near.tolist()
            for i in idxs.tolist():
                k = keys[i]
                gi = sgl[i]
                b = best.get(k)
                if b is not None and ng[b] <= gi:
                    continue
                idx = self._add(sxl[i], syl[i], sthl[i], sign, gi, hvl[i], n, k)
                if k in closed:
                    incons.add(k)
                else:
                    heappush(heap, (gi + eps * hvl[i], idx))
                    open_keys.add(k)
                if nearl[i]:
                    self._try_goal(idx)
        return True

    def bound(self) -> float:
        """Return g(goal) / min(g + h) over OPEN and INCONS: the proven sub-optimality of the incumbent."""
        if not math.isfinite(self.g_goal):
            return math.inf
        lo = self.g_goal
        for k in self.open_keys | self.incons:
            b = self.best[k]
            v = self.ng[b] + self.nh[b]
            if v < lo:
                lo = v
        return self.g_goal / lo if lo > 0 else 1.0

    def reprioritise(self, eps: float) -> None:
        keys = self.open_keys | self.incons
        self.heap = [(self.ng[self.best[k]] + eps * self.nh[self.best[k]], self.best[k]) for k in keys]
        heapq.heapify(self.heap)
        self.open_keys = keys
        self.incons = set()
        self.closed = set()

    def path(self) -> list[Footstep]:
        chain = []
        n = self.goal_node
        while n >= 0:
            chain.append(n)
            n = self.npar[n]
        chain.reverse()
        first_stance = self.nsign[chain[0]]
        name = {1: "left", -1: "right"}
        steps = [
            Footstep(*self.start_feet[-first_stance], name[-first_stance]),  # type: ignore[arg-type]
            Footstep(*self.start_feet[first_stance], name[first_stance]),  # type: ignore[arg-type]
        ]
        for n in chain[1:]:
            steps.append(Footstep(self.nx[n], self.ny[n], self.nth[n], name[self.nsign[n]]))  # type: ignore[arg-type]
        last = -self.nsign[chain[-1]]
        steps.append(Footstep(*self.goal_feet[last], name[last]))  # type: ignore[arg-type]
        return steps


def _fmt(p: Pose) -> str:
    return f"({p[0]:.3f}, {p[1]:.3f}, {p[2]:.3f})"


def plan(
    start: Sequence[float] | np.ndarray,
    goal: Sequence[float] | np.ndarray,
    grid: GridMap | None = None,
    config: PlannerConfig = DEFAULT_CONFIG,
) -> FootstepPlan:
    """Plan alternating footsteps from a start to a goal midpoint pose.

    The feet start side by side at +/- ``foot_separation/2`` around ``start`` and end side by side at
    ``goal`` (the last search foot within the goal tolerance, the final squaring-up step exact). The direct
    fast path is tried first; if it is disabled, fails to converge, or collides, ARA* searches the action
    lattice until epsilon reaches ``epsilon_final`` or the time budget runs out.

    Args:
        start: Start midpoint pose (x [m], y [m], theta [rad]).
        goal: Goal midpoint pose (x [m], y [m], theta [rad]).
        grid: Occupancy grid, or None for an unbounded obstacle-free plane.
        config: Planner parameters.

    Returns:
        A plan satisfying :func:`check_plan`.

    Raises:
        GoalInCollision: Start or goal feet overlap an obstacle or leave the map.
        Unreachable: No footstep sequence connects start and goal.
        PlanningTimeout: The time budget ran out before any solution was found.
        ValueError: Malformed start or goal.

    """
    t0 = time.perf_counter()
    deadline = t0 + config.time_budget_s
    s = _as_pose(start, "start")
    g = _as_pose(goal, "goal")
    h = config.hip_offset
    start_feet = _feet_at(s, h)
    goal_feet = _feet_at(g, h)
    if grid is not None:
        for what, pose, feet in (("start", s, start_feet), ("goal", g, goal_feet)):
            arr = np.array([feet[1], feet[-1]])
            free = grid.soles_free(arr[:, 0], arr[:, 1], arr[:, 2], config.sole_length, config.sole_width)
            if not free.all():
                bad = " and ".join(
                    n for n, ok in zip(("left", "right"), free.tolist(), strict=True) if not ok
                )
                raise GoalInCollision(
                    f"{what} pose {_fmt(pose)}: {bad} foot overlaps an obstacle or leaves the map"
                )

    def result(steps: list[Footstep], cost: float, expansions: int, eps: float) -> FootstepPlan:
        return FootstepPlan(steps, s, g, float(cost), int(expansions), float(eps), time.perf_counter() - t0)

    if (
        math.dist(s[:2], g[:2]) <= config.goal_tolerance_xy
        and abs(_wrap(g[2] - s[2])) <= config.goal_tolerance_theta
    ):
        # Already there: just the two stance feet.
        return result([Footstep(*start_feet[1], "left"), Footstep(*start_feet[-1], "right")], 0.0, 0, 1.0)

    plain = _Heuristic(g, config, None)  # straight-line bounds: cheap, and all the fast path needs
    if config.fast_path:
        fast = _fast_path(s, g, grid, config, plain)
        if fast is not None:
            steps, cost = fast
            lower = plain.scalar(start_feet[1], 1)
            return result(steps, cost, 0, max(1.0, cost / lower) if lower > 0 else 1.0)

    if grid is not None and config.reachability_check and not grid.is_empty:
        prep = _prepared(config)
        lab = grid._foot_components(
            0.5 * (prep.jump + grid.resolution * math.sqrt(2.0)) + grid.resolution, 0.5 * config.sole_width
        )
        for sign, name in ((1, "left"), (-1, "right")):
            a = grid.world_to_cell(start_feet[sign][0], start_feet[sign][1])
            b = grid.world_to_cell(goal_feet[sign][0], goal_feet[sign][1])
            la, lb = int(lab[int(a[1]), int(a[0])]), int(lab[int(b[1]), int(b[0])])
            if la == 0 or la != lb:
                raise Unreachable(
                    f"goal {_fmt(g)} unreachable from start {_fmt(s)}: the {name} foot cannot cross the "
                    f"obstacles between them (map connectivity, max foot travel {prep.jump:.2f} m)"
                )

    search = _AraStar(s, g, grid, config, _Heuristic(g, config, grid))
    eps = config.epsilon_initial
    search.seed(eps)
    proven = math.inf  # best proven bound of the incumbent
    steps_best: list[Footstep] | None = None
    cost_best = math.inf
    while True:
        finished = search.improve_path(eps, deadline)
        if math.isfinite(search.g_goal):
            if search.g_goal < cost_best:
                cost_best = search.g_goal
                steps_best = search.path()
            proven = min(eps if finished else proven, search.bound())
        if not finished:
            break
        if steps_best is None:
            raise Unreachable(
                f"goal {_fmt(g)} unreachable from start {_fmt(s)}: open list exhausted after "
                f"{search.expansions} expansions"
            )
        if eps <= config.epsilon_final + 1e-12 or proven <= config.epsilon_final + 1e-12:
            break
        eps = max(config.epsilon_final, eps - config.epsilon_step)
        search.reprioritise(eps)
    if steps_best is None:
        raise PlanningTimeout(
            f"no footstep plan from {_fmt(s)} to {_fmt(g)} within the {config.time_budget_s:g} s budget "
            f"({search.expansions} expansions at epsilon={eps:g})"
        )
    return result(steps_best, plan_cost(steps_best, config), search.expansions, max(1.0, proven))


def plan_many(
    goals: np.ndarray | Sequence[Sequence[float]],
    grid: GridMap | None = None,
    config: PlannerConfig = DEFAULT_CONFIG,
    start: Sequence[float] = (0.0, 0.0, 0.0),
) -> list[FootstepPlan]:
    """Plan from one start to each of many goals (sequentially).

    Args:
        goals: ``(n, 3)`` goal midpoint poses (x [m], y [m], theta [rad]).
        grid: Occupancy grid, or None for an unbounded free plane.
        config: Planner parameters.
        start: Common start midpoint pose.

    Returns:
        One plan per goal, in order.

    Raises:
        PlanningError: The first failing goal, with its index prefixed to the message.

    """
    arr = np.asarray(goals, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise ValueError(f"goals must have shape (n, 3), got {arr.shape}")
    out = []
    for i, goal in enumerate(arr):
        try:
            out.append(plan(start, goal, grid, config))
        except PlanningError as exc:
            raise type(exc)(f"goal {i} {_fmt(tuple(goal))}: {exc}") from exc
    return out


def sample_goals(
    n: int = 800,
    low: Sequence[float] = (0.0, -1.0, -math.pi / 2),
    high: Sequence[float] = (1.0, 1.0, math.pi / 2),
    seed: int | None = 0,
) -> np.ndarray:
    """Draw goal midpoint poses uniformly from a box.

    The default box reads Mou et al. (2023) with a forward range: the paper's goals span (0, -1, -pi/2) to
    (0, 1, pi/2), which taken literally never walks forward; see ``docs/footsteps.md``.

    Args:
        n: Number of goals.
        low: Lower corner (x [m], y [m], theta [rad]).
        high: Upper corner (x [m], y [m], theta [rad]).
        seed: Seed of ``numpy.random.default_rng``.

    Returns:
        ``(n, 3)`` array of (x [m], y [m], theta [rad]).

    """
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0:
        raise ValueError(f"n must be an int >= 0, got {n!r}")
    lo = np.asarray(low, dtype=np.float64).reshape(-1)
    hi = np.asarray(high, dtype=np.float64).reshape(-1)
    if lo.shape != (3,) or hi.shape != (3,) or not (np.isfinite(lo).all() and np.isfinite(hi).all()):
        raise ValueError(f"low and high must be finite (x, y, theta) triples, got {low!r} and {high!r}")
    if (lo > hi).any():
        raise ValueError(f"low must be <= high componentwise, got {low!r} and {high!r}")
    return np.random.default_rng(seed).uniform(lo, hi, size=(int(n), 3))
