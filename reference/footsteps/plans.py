"""Footstep plans: the sole-pose and plan types, the planning errors, and plan files (JSON or ``.npz``)."""

from __future__ import annotations

import io
import json
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np

from biped.core.io import one_line, read_json, write_atomic

Side = Literal["left", "right"]
Pose = tuple[float, float, float]


class PlanningError(ValueError):
    """Base class of all planning failures; the message is one line naming the reason."""


class GoalInCollision(PlanningError):
    """The start or goal feet overlap an obstacle or leave the map."""


class Unreachable(PlanningError):
    """No footstep sequence connects start and goal (open list exhausted or disconnected map)."""


class PlanningTimeout(PlanningError):
    """The search time budget ran out before any solution was found."""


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
            write_atomic(p, json.dumps(doc, indent=1) + "\n")
        elif suffix == ".npz":
            buffer = io.BytesIO()  # in memory, then one atomic write (and no suffix appended by numpy)
            np.savez(buffer, steps=self.as_array(), **{k: np.asarray(v) for k, v in meta.items()})
            write_atomic(p, buffer.getvalue())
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
        raise ValueError(f"{p}: non-numeric plan field ({one_line(exc)})") from None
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
        doc = read_json(p, what="corrupt JSON plan")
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
        raise ValueError(f"{p}: corrupt .npz plan ({one_line(exc)})") from None
    return _plan_from_fields(p, raw)
