"""Walk pattern generation: a footstep plan becomes a validated whole-body joint trajectory.

Pipeline (see ``docs/reference.md``)::

    FootstepPlan ──► placo supports ──► WalkPatternGenerator (LIPM, ZMP in the supports)
        ──► KinematicsSolver + WalkTasks at the IK rate (100 Hz) ──► q(t)
        ──► finite differences ──► full-body ZMP (Pinocchio centroidal dynamics)
        ──► ZMP correction (shift the CoM target, re-solve) ──► subsample to the output rate (50 Hz)

Timing follows ``biped.core.gait.GaitConfig``: single support ``swing_steps`` (12 × 20 ms = 0.24 s), double
support ``stance_steps`` (3 × 20 ms = 0.06 s), so one gait cycle is 0.6 s, and the first half period of the
gait function (right foot swinging) is matched to every right swing. placo adds a longer double support
at the start and at the end of a walk (``startend_double_support_duration``).

The legs have no ankle roll (5 DoF each): the foot position tasks are hard, the foot roll/pitch tasks soft
(weight 0.01), so a foot placed off its hip's line rolls with the leg (up to about 0.2 rad; reported as
``foot_tilt_max``); the foot yaw has its own stiffer task (weight 1).

Frames: world x forward, y left, z up. A :class:`WalkTrajectory` stores the base in Pinocchio's free-flyer
convention (quaternion xyzw, twist in the trunk frame); ``qpos()`` / ``qvel()`` give MuJoCo's layout
(quaternion wxyz, world-frame linear velocity, trunk-frame angular velocity).

Modules: :mod:`~reference.walk.config` (:class:`WalkConfig`), :mod:`~reference.walk.trajectory` (the codes,
:class:`WalkValidation`, :class:`WalkTrajectory`), :mod:`~reference.walk.signals` (finite differences, the LIPM
smoother), :mod:`~reference.walk.supports` (support phases, contacts and polygons per sample),
:mod:`~reference.walk.generator` (placo, the IK passes, :func:`generate_walk`) and
:mod:`~reference.walk.assemble` (the output trajectory and its validation).
"""

import importlib
from typing import Any

#: The package's names and the submodule each lives in. They load on first use (PEP 562), so that reading
#: a config (``reference.walk.config``) does not load placo and the solvers (a command's ``--help``).
_EXPORTS = {
    "WalkConfig": "config", "walk_config": "config",
    "WalkGenerator": "generator", "generate_walk": "generator",
    "finite_difference_states": "signals",
    "SIDE_CODES": "trajectory", "SUPPORT_CODES": "trajectory", "FootstepLike": "trajectory",
    "WalkGenerationError": "trajectory", "WalkTrajectory": "trajectory", "WalkValidation": "trajectory",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:  # noqa: ANN401 - whatever the submodule defines
    """``reference.walk.NAME``: the name from its submodule, imported on first use."""
    if name not in _EXPORTS:
        raise AttributeError(f"module 'reference.walk' has no attribute '{name}'")
    return getattr(importlib.import_module(f"reference.walk.{_EXPORTS[name]}"), name)
