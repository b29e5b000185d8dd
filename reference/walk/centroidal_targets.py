"""The centroidal path of the walk generator: optimise the CoM and momentum over the plan, then hand them to the IK.

``WalkConfig(optimizer="centroidal")`` replaces the LIPM CoM by the solution of
:func:`reference.dynamics.centroidal.optimize_centroidal` (casadi, IPOPT) over the same footsteps and timing,
warm-started from placo's LIPM plan. The knots are ``centroidal_dt`` apart; knot ``k``'s contacts are those of
the support part at ``t_k + dt/2`` (a knot's forces act over ``[t_k, t_{k+1})``), and a foot in contact acts
at the corners of the footstep it stands on. The whole-body IK then tracks the optimised CoM (a cubic spline
through the knots, so the CoM acceleration has no jumps at the knots) and its angular momentum about the CoM
(placo's centroidal momentum task, soft).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicSpline

from biped.core.support import sole_corners
from reference.dynamics.centroidal import CentroidalConfig, CentroidalPlan, optimize_centroidal
from reference.walk.supports import SupportSchedule, footstep_frame, footstep_in_contact, part_indices

__all__ = ["CentroidalTargets", "centroidal_targets"]


@dataclass(frozen=True)
class CentroidalTargets:
    """The optimised plan sampled at the IK rate.

    Attributes:
        com: ``(n, 3)`` CoM targets [m].
        angular_momentum: ``(n, 3)`` angular momentum about the CoM, world frame [kg·m²/s].
        plan: The optimiser's result at its knots.
    """

    com: np.ndarray
    angular_momentum: np.ndarray
    plan: CentroidalPlan


def knot_contacts(
    schedule: SupportSchedule, t_knots: np.ndarray, dt: float, sole_size: tuple[float, float], ground_z: float
) -> tuple[np.ndarray, np.ndarray]:
    """``contact (K, 2)`` and ``corners (K, 2, 4, 3)`` of the knots (NaN corners on a swinging foot)."""
    t_end = schedule.parts[-1].t1
    idx = part_indices(schedule.parts, np.minimum(t_knots + 0.5 * dt, t_end - 1e-9))
    contact = np.zeros((len(t_knots), 2), dtype=bool)
    corners = np.full((len(t_knots), 2, 4, 3), np.nan)
    cache: dict[int, np.ndarray] = {}
    for k, i in enumerate(idx):
        part = schedule.parts[i]
        for s, side in enumerate(("left", "right")):
            if not part.contact[s]:
                continue
            j = footstep_in_contact(schedule.steps, part, side)
            if j not in cache:
                st = schedule.steps[j]
                c = np.zeros((4, 3))
                c[:, :2] = sole_corners(footstep_frame(float(st.x), float(st.y), float(st.theta), ground_z), sole_size)
                c[:, 2] = ground_z
                cache[j] = c
            contact[k, s] = True
            corners[k, s] = cache[j]
    return contact, corners


def centroidal_targets(
    schedule: SupportSchedule,
    t: np.ndarray,
    com_lipm: np.ndarray,
    mass: float,
    com_height: float,
    dt: float,
    sole_size: tuple[float, float],
    ground_z: float,
    config: CentroidalConfig,
) -> CentroidalTargets:
    """Optimise the centroidal trajectory of a plan and sample it at the IK times ``t`` (see the module docstring).

    Args:
        schedule: The plan's support schedule.
        t: ``(n,)`` IK sample times [s].
        com_lipm: ``(n, 3)`` placo's LIPM CoM at ``t`` (warm start and loose reference) [m].
        mass: Robot mass [kg].
        com_height: Nominal CoM height [m].
        dt: Knot spacing [s].
        sole_size: Sole length and width [m].
        ground_z: Floor height [m].
        config: The optimiser's weights and settings.

    Raises:
        RuntimeError: IPOPT did not converge (one line with its status).
    """
    K = int(round(float(t[-1]) / dt)) + 1
    t_knots = np.arange(K) * dt
    contact, corners = knot_contacts(schedule, t_knots, dt, sole_size, ground_z)
    com_init = np.stack([np.interp(t_knots, t, com_lipm[:, i]) for i in range(3)], axis=1)
    plan = optimize_centroidal(t_knots, contact, corners, mass, com_init, com_height, config)
    if not plan.success:
        raise RuntimeError(f"centroidal optimisation over {K} knots failed: IPOPT {plan.status}")
    tt = np.clip(t, t_knots[0], t_knots[-1])
    com = CubicSpline(t_knots, plan.com, axis=0, bc_type="clamped")(tt)
    L = np.stack([np.interp(tt, t_knots, plan.angular_momentum[:, i]) for i in range(3)], axis=1)
    return CentroidalTargets(com=com, angular_momentum=L, plan=plan)
