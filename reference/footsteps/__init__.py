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

Modules, lowest first:
    * :mod:`~reference.footsteps.plans`: :class:`Footstep`, :class:`FootstepPlan`, plan files, the errors.
    * :mod:`~reference.footsteps.config`: :class:`PlannerConfig` (per robot: :func:`planner_config`), the
      action set, stance-frame step geometry.
    * :mod:`~reference.footsteps.grid` and :mod:`~reference.footsteps.grid_io`: :class:`GridMap` and its
      map_server files.
    * :mod:`~reference.footsteps.check`: :func:`check_plan`, :func:`plan_cost`.
    * :mod:`~reference.footsteps.heuristic`, :mod:`~reference.footsteps.fast_path`,
      :mod:`~reference.footsteps.ara`: the search pieces behind :mod:`~reference.footsteps.planner`
      (:func:`plan`, :func:`plan_many`).
    * :mod:`~reference.footsteps.goals`: :func:`sample_goals`, :func:`goal_box`.

Only numpy, scipy, PyYAML, Pillow, the standard library and ``biped.core`` are used: this is the lowest
layer above ``biped.core`` and must not import other ``biped`` modules, ``learning`` or ``reference.walk``.
"""

from reference.footsteps.check import check_plan, plan_cost
from reference.footsteps.config import DEFAULT_CONFIG, PlannerConfig, planner_config
from reference.footsteps.goals import goal_box, sample_goals
from reference.footsteps.grid import GridMap
from reference.footsteps.planner import plan, plan_many
from reference.footsteps.plans import (
    Footstep,
    FootstepPlan,
    GoalInCollision,
    PlanningError,
    PlanningTimeout,
    Unreachable,
    load_plan,
)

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
    "goal_box",
    "planner_config",
    "sample_goals",
]
