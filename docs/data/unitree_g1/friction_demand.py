"""Which part of the G1's single-support wrench asks for more friction than μ = 1 gives (python this file).

``friction_probe.py`` found the G1's rejected walks (the gait scaled from the built-in robot) infeasible in
single support at the model's friction and feasible at 3x it. Here the wrench the stance sole must supply at
each of those samples (what the contact-wrench QP realised plus its residual, moved to the sole centre ``c``)
is split into three necessary conditions of the QP's octagonal friction pyramid, each a ratio that must not
exceed 1 (μ' = μ cos π/8, ρ the corners' distance from the centre, L × W the sole):

- ``horizontal``: |F_xy| / (μ' F_z), the net force's slip;
- ``yaw``: |M_z| / (μ' F_z ρ), the twist about the vertical (at most every corner's tangential force at ρ);
- ``cop``: the centre of pressure's distance from the centre over the half sole, max(|M_y| / (F_z L/2),
  |M_x| / (F_z W/2)), the moment in the sole's axes.

Only the yaw and the horizontal ratios grow with less friction; the CoP's does not. Each is necessary, none
sufficient: the corners share one budget. So each sample's wrench is also solved alone (four corner forces
in the QP's pyramid, least squares of the balance's misfit: ``qpsolvers`` with DAQP) at each friction of
``FRICTIONS``, realised within the QP's own tolerances. Per walk: the share of infeasible single-support
samples where each ratio exceeds 1, their medians, the yaw moment's median against the swing leg's (its
links' angular momentum rate about the vertical at ``c``), how many samples each friction realises, and the
same solve's share of the *feasible* single-support samples at the model's friction (the split's check).
Writes ``friction_demand.json`` beside this file.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import qpsolvers
from friction_probe import sized_walk_config, solved_walk

from biped.core.io import save_json
from biped.core.robots import get_robot
from reference import footsteps
from reference.walk import WalkGenerator

ROBOT = "unitree_g1"
#: Friction coefficients tried per sample: the model's 1, then more.
FRICTIONS = (1.0, 1.25, 1.5, 2.0, 3.0)
def realised(force: np.ndarray, moment: np.ndarray, corners: np.ndarray, mu: float, tolerances: tuple[float, float],
             ) -> bool:
    """Whether four corner forces in the octagonal pyramid of ``mu`` give ``force`` and ``moment`` (about the centre).

    Least squares of the balance's misfit in forces per unit load (a 1e-9 ridge: twelve forces, six equations),
    subject to the pyramid, as the contact-wrench QP of ``reference.dynamics.contact_wrench`` for one sole and
    one sample; realised when the misfit's force and moment are within that QP's ``tolerances`` [N], [N·m].
    """
    load = force[2]
    r = corners - corners.mean(axis=0)
    a = np.vstack([np.hstack([np.eye(3)] * 4),  # the sum of the forces
                   np.hstack([pin.skew(ri) for ri in r])])  # the sum of r x f
    b = np.concatenate([force, moment]) / load
    angles = np.arange(8) * np.pi / 4
    edge = np.stack([np.cos(angles), np.sin(angles), -mu * math.cos(math.pi / 8) * np.ones(8)], axis=1)
    g = np.kron(np.eye(4), edge)  # d_i . f_xy - mu' f_z <= 0, per corner
    unit = qpsolvers.solve_qp(a.T @ a + 1e-9 * np.eye(12), -a.T @ b, G=g, h=np.zeros(len(g)), solver="daqp")
    if unit is None:
        return False
    misfit = (a @ unit - b) * load
    return bool(np.linalg.norm(misfit[:3]) <= tolerances[0] and np.linalg.norm(misfit[3:]) <= tolerances[1])


def _needed_at_soles(wrenches: object, stance: np.ndarray, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(n, 3)`` force and moment about the stance sole's centre that the motion needs at ``rows``."""
    centre = wrenches.corners[rows, stance].mean(axis=1)
    supplied = wrenches.foot_wrench[rows, stance]
    residual = wrenches.residual[rows]
    force = supplied[:, :3] + residual[:, :3]
    moment = supplied[:, 3:] + residual[:, 3:] + np.cross(wrenches.p_ref[rows] - centre, residual[:, :3])
    return force, moment


def _swing_yaw_rate(walk: object, kin: object, swing: np.ndarray, rows: np.ndarray,
                    centre: np.ndarray) -> np.ndarray:
    r"""``(n,)`` rate [N·m] of the swing leg's angular momentum about the vertical through ``centre``.

    The leg's links are the subtree of its hip joint; its momentum is Pinocchio's per-body spatial momenta
    summed about the world origin (``L_O``, ``p``), the rates central differences over the walk's samples, and
    about the fixed point ``c``: :math:`\dot L_c = \dot L_O - c \times \dot p`.
    """
    model, data = kin.model, kin.data
    subtrees = [set(model.subtrees[model.getJointId(f"{side}_hip_pitch")]) for side in ("left", "right")]
    v = np.concatenate([walk.base_vel, walk.qd], axis=1)
    momentum = np.zeros((len(walk.t), 2, 6))  # (linear, angular about the origin), world axes
    for t in range(len(walk.t)):
        pin.forwardKinematics(model, data, kin.configuration(walk.base_pos[t], walk.base_quat[t], walk.q[t]), v[t])
        for leg, joints in enumerate(subtrees):
            for j in joints:
                h = data.oMi[j].act(model.inertias[j] * data.v[j])
                momentum[t, leg] += np.concatenate([h.linear, h.angular])
    rate = np.gradient(momentum, walk.dt, axis=0)[rows, swing]
    return rate[:, 5] - np.cross(centre, rate[:, :3])[:, 2]


def _check_of_the_split(walk: object, wrenches: object, single: np.ndarray, mu: float) -> float:
    """The share of the walk's *feasible* single-support samples that :func:`realised` realises at ``mu``.

    1 if the wrench is reconstructed and solved as the contact-wrench QP does.
    """
    rows = np.flatnonzero(single & wrenches.feasible)
    tolerances = (wrenches.force_tol, wrenches.moment_tol)
    stance = np.argmax(walk.contact[rows], axis=1)
    force, moment = _needed_at_soles(wrenches, stance, rows)
    corner = wrenches.corners[rows, stance]
    return float(np.mean([realised(force[i], moment[i], corner[i], mu, tolerances) for i in range(len(rows))]))


def walk_demand(generator: WalkGenerator, plan: object) -> dict[str, object]:
    """The ratios of one walk's infeasible single-support samples (see the module docstring)."""
    walk, wrenches = solved_walk(generator, plan)
    single = walk.contact.sum(axis=1) == 1
    rows = np.flatnonzero(single & ~wrenches.feasible)
    if not len(rows):
        return {"infeasible_single_support": 0}
    feasible_realised = _check_of_the_split(walk, wrenches, single, generator.wrench_config.friction)
    tolerances = (wrenches.force_tol, wrenches.moment_tol)
    stance = np.argmax(walk.contact[rows], axis=1)
    force, moment = _needed_at_soles(wrenches, stance, rows)
    mu = generator.wrench_config.friction * math.cos(math.pi / 8)
    corner = wrenches.corners[rows, stance]
    rho = np.linalg.norm(corner[:, 0] - corner.mean(axis=1), axis=1)
    length, width = get_robot(ROBOT).dims.sole_size
    yaw = walk.feet_yaw[rows, stance]  # the moment's horizontal part in the sole's axes (its length along x)
    m_sole = np.stack([np.cos(yaw) * moment[:, 0] + np.sin(yaw) * moment[:, 1],
                       -np.sin(yaw) * moment[:, 0] + np.cos(yaw) * moment[:, 1]], axis=1)
    ratios = {"horizontal": np.linalg.norm(force[:, :2], axis=1) / (mu * force[:, 2]),
              "yaw": np.abs(moment[:, 2]) / (mu * force[:, 2] * rho),
              "cop": np.maximum(np.abs(m_sole[:, 1]) / (force[:, 2] * length / 2),
                                np.abs(m_sole[:, 0]) / (force[:, 2] * width / 2))}
    swing_rate = _swing_yaw_rate(walk, generator.kin, 1 - stance, rows, corner.mean(axis=1))
    realised_at = {str(mu_k): int(sum(realised(force[i], moment[i], corner[i], mu_k, tolerances)
                                      for i in range(len(rows)))) for mu_k in FRICTIONS}
    return {
        "infeasible_single_support": int(len(rows)),
        "single_support": int(single.sum()),
        "over_1": {k: float(np.mean(r > 1.0)) for k, r in ratios.items()},
        "median": {k: float(np.median(r)) for k, r in ratios.items()},
        "yaw_moment_median_Nm": float(np.median(np.abs(moment[:, 2]))),
        "yaw_capacity_median_Nm": float(np.median(mu * force[:, 2] * rho)),
        "swing_leg_yaw_momentum_rate_median_Nm": float(np.median(np.abs(swing_rate))),
        "realised_at_friction": realised_at,
        "feasible_single_support_realised_at_model_friction": feasible_realised,
    }


def main() -> None:
    """Write ``friction_demand.json`` beside this file."""
    robot = get_robot(ROBOT)
    pcfg = footsteps.planner_config(robot)
    plans = [footsteps.plan((0.0, 0.0, 0.0), goal, None, pcfg)
             for goal in footsteps.sample_goals(3, *footsteps.goal_box(robot), seed=0)]
    generator = WalkGenerator(sized_walk_config(ROBOT))
    save_json(Path(__file__).with_name("friction_demand.json"),
              {"robot": ROBOT, "friction": generator.wrench_config.friction,
               "walks": [walk_demand(generator, p) for p in plans]})


if __name__ == "__main__":
    main()
