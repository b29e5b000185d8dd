r"""Dynamic feasibility of a whole-body motion: the contact forces that realise it, by one sparse QP.

For Pinocchio states :math:`(q_t, v_t, a_t)`, :math:`t = 0 \dots T-1` (free flyer, LOCAL convention: the
base twist in the trunk frame) and the planned contacts, inverse dynamics gives the generalised force the
motion needs,

.. math::

    \tau_t = M(q_t)\, a_t + h(q_t, v_t) = \mathrm{RNEA}(q_t, v_t, a_t) \in \mathbb{R}^{n_v},

whose first six rows :math:`\tau^b_t` (force [N] and moment about the trunk origin [N·m], trunk axes)
only the contacts can supply. Each sole in contact carries a force :math:`f_c` [N] (world axes) at each of
its 4 corners :math:`r_c = (\pm(L/2 - m), \pm(W/2 - m), 0)` in the sole frame (``cop_margin`` :math:`m`
moves them inward). With the sole-centre Jacobian :math:`J_s` in LOCAL_WORLD_ALIGNED a corner's Jacobian
and generalised force are

.. math::

    J_c = J_s^{lin} - [R_{world\_sole}\, r_c]_\times\, J_s^{ang}, \qquad
    \tau^b_t = \sum_c J_c[:, 0{:}6]^\top f_c + s_t,

where :math:`s_t` is the residual, zero for a feasible sample. The QP writes these six rows as the
equivalent wrench balance at :math:`p_{ref}`, the point on the floor below the CoM (floor height: the mean
height of the soles in contact), in world axes: force :math:`F^{need}_t` [N] and moment
:math:`M^{need}_t` [N·m] (``rnea``'s base rows rotated to the world and moved from the trunk origin), against
:math:`\sum_c f_c` and :math:`\sum_c (p_c - p_{ref}) \times f_c`. At that point a residual moment divided
by the weight is how far the ZMP would have to leave the support [m]. Forces keep to the inner friction
pyramid (flat ground, world z up), which implies :math:`f_{c,z} \ge 0` and so each foot's CoP on its
(shrunk) sole, a convex combination of its corners:

.. math::

    d_i^\top f_{c,xy} \le \mu \cos\tfrac{\pi}{8}\, f_{c,z}, \qquad
    d_i = (\cos\tfrac{i\pi}{4}, \sin\tfrac{i\pi}{4}),\ i = 0 \dots 7,

an octagonal pyramid whose edges lie on the friction cone (inside it, 92 % of its radius at worst; the
four-sided inner pyramid keeps only 71 % and, measured on turning walks, flags the swing leg's yaw moment
as infeasible where the cone is not exceeded).

All samples form one block-diagonal QP in the forces per unit weight :math:`\hat f = f / (m g)`, with the
balance soft through a heavily weighted quadratic slack :math:`s` (strongly convex: OSQP converges in a
few hundred iterations, where an exact L1 penalty stalled at its iteration limit on walks with CoPs near
the sole edges); a feasible sample keeps a residual of about (multiplier / :math:`w_s`), far below the
tolerances:

.. math::

    \min_{\hat f, s^\pm} \sum_t \Big( \sum_{\text{feet } k} \Big( w_{cop} \sum_{c \in k}
        \lVert \hat f_c - \bar{\hat f}_k \rVert^2
        + w_{m} \Big\lVert \sum_{c \in k} \frac{R\, r_c}{L/2} \times \hat f_c \Big\rVert^2 \Big)
        + \varepsilon \lVert \hat f_t \rVert^2 + \tfrac{w_s}{2} \lVert s_t \rVert^2 \Big)

    \text{s.t.} \quad
    \sum_c \begin{bmatrix} I \\ [p_c - p_{ref}]_\times / \ell \end{bmatrix} \hat f_c + s_t
    = \frac{1}{m g} \begin{bmatrix} F^{need}_t \\ M^{need}_t / \ell \end{bmatrix}, \qquad \ell = L / 2.

:math:`\bar{\hat f}_k` is the mean corner force of foot :math:`k`. The first term, the spread of a foot's
corner forces, is zero only when all four corners carry the same force: it pulls each foot's CoP to its
sole centre (a foot's moment about its centre is :math:`\sum_c r_c \times (f_c - \bar f_k)`, as
:math:`\sum_c r_c = 0`) and leaves no internal (twisting, feet-apart) forces; so a static double support
splits the weight by the lever rule with both CoPs at the sole centres, while in single support the
dynamics fix the CoP. The second term is the foot's moment about its sole centre itself (off by default:
alone it leaves 9 of a foot's 12 force directions to :math:`\varepsilon` and OSQP then needs several times
more iterations). The joint torques that realise the motion are

.. math::

    \tau^j_t = \tau_t[6{:}] - \sum_c J_c[:, 6{:}]^\top f_c \qquad \text{(returned in toolkit joint order)}.

Frames and units: world x forward, y left, z up; forces [N], moments [N·m], positions [m]. Corner order
per sole is the counter-clockwise one of :func:`biped.core.support.sole_corners`: (+x+y), (−x+y), (−x−y),
(+x−y) in the sole frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

import numpy as np
import pinocchio as pin
import qpsolvers

from biped.core.constants import GRAVITY, SIDES, SOLE_FRICTION
from biped.core.kinematics import RobotKinematics
from biped.core.robots import Robot
from biped.core.support import edge_signed_distances, polygon_edges
from biped.core.validate import AT_LEAST_ONE, NON_NEGATIVE, POSITIVE, Bound, check_fields, float_array
from reference.dynamics.contact_qp import solve_contact_qp

__all__ = ["ContactWrenchConfig", "ContactWrenches", "contact_wrenches", "mjcf_friction", "model_friction"]

_CORNERS = 4
#: Corner signs (x, y) in the sole frame, counter-clockwise as in ``biped.core.support.sole_corners``.
_CORNER_SIGNS = np.array([[1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0], [1.0, -1.0]])


def model_friction(robot: Robot) -> float:
    """Smallest sliding friction coefficient among the geoms of a robot's feet [-].

    MuJoCo gives a contact between two geoms of equal priority the larger of their two sliding frictions, so
    a foot geom's own value is a lower bound of every foot-floor contact's friction, whatever the floor's
    (the shipped scene's floor inherits the same ``friction="1 0.005 0.0001"`` default as the feet). Using
    the lower bound keeps the feasibility check conservative. A robot without MJCF gets the soles of
    ``biped.model.from_urdf``: :data:`~biped.core.constants.SOLE_FRICTION`.

    Raises:
        ValueError: The MJCF has no foot body or the foot bodies no geom (one line).
    """
    if robot.config.mjcf is None:
        return SOLE_FRICTION[0]
    return mjcf_friction(robot.config.mjcf, tuple(robot.foot_bodies.values()))


def mjcf_friction(mjcf_path: Path | str, foot_bodies: tuple[str, ...] = ("left_foot_link", "right_foot_link")) -> float:
    """Smallest sliding friction among the geoms of ``foot_bodies`` in an MJCF (see :func:`model_friction`).

    Raises:
        ValueError: The model has no such body or they carry no geom (one line).
    """
    import mujoco  # local: only this function needs MuJoCo

    model = mujoco.MjModel.from_xml_path(str(mjcf_path))
    values = []
    for body in foot_bodies:
        body_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, body)
        if body_id < 0:
            raise ValueError(f"mjcf_path {mjcf_path}: no body '{body}'")
        values.extend(model.geom_friction[model.geom_bodyid == body_id, 0].tolist())
    if not values:
        raise ValueError(f"mjcf_path {mjcf_path}: the foot bodies {', '.join(foot_bodies)} have no geom")
    return float(min(values))


@dataclass(frozen=True)
class ContactWrenchConfig:
    """Friction, tolerances, weights and OSQP settings of :func:`contact_wrenches`.

    The weights apply to the normalised problem (forces per unit weight ``m g``, moments per ``m g L/2``;
    see the module docstring), so one set serves any robot mass.

    Attributes:
        friction: Friction coefficient ``μ`` [-] of the inner octagonal pyramid ``d_i · f_xy <= μ cos(π/8) f_z`` per
            corner; :func:`model_friction` reads the MuJoCo model's (1.0 for the shipped robot).
        cop_margin: Distance [m] the force points move inward from each sole edge, so every foot's CoP
            keeps this margin; less than half the sole width.
        force_tol: A sample is feasible when its residual force is at most this [N]; None: 1 % of the
            weight ``m g`` (2.94 N for 30 kg). A feasible sample's residual is ~1e-4 m g or less (the slack's
            weight), so the tolerance only has to sit above that and below a meaningful violation: 1 % of
            the weight is a 0.1 m/s² CoM acceleration.
        moment_tol: Same for the residual moment about the floor point below the CoM [N·m]; None: the
            weight times 1 mm (0.29 N·m for 30 kg), i.e. the ZMP 1 mm outside the support.
        min_load: A foot counts as loaded (its CoP, CoP margin and friction use reported) when it carries at
            least this vertical force [N]; None: 1e-3 of the weight (0.29 N for 30 kg).
        force_weight: ``ε`` of ``ε ‖f/(m g)‖²`` [-]: makes the optimum unique (a foot's total force, the
            only direction the spread term leaves free, is split between two feet by the balance only up to
            an internal force). At 1e-3 of ``cop_weight`` it moves a lever-rule split by ~1e-4 of the load.
        cop_weight: ``w_cop`` of each foot's corner-force spread ``Σ_c ‖(f_c − f̄)/(m g)‖²`` [-], the term
            that pulls its CoP to the sole centre.
        moment_weight: ``w_m`` of each foot's ``‖M_sole/(m g L/2)‖²`` [-] (moment about the sole centre);
            0 by default, the spread term does its job better conditioned.
        residual_weight: ``w_s`` of the squared slack of the balance rows [-] (normalised units).
        solver: qpsolvers backend. ``"daqp"`` (default, dense active set) solves each sample's small QP
            on its own, about 40 µs each; ``"osqp"`` and ``"clarabel"`` solve the whole block-diagonal QP at
            once, measured 3-10x slower per walk (OSQP needs hundreds of iterations when CoPs sit near the
            sole edges).
        eps_abs: OSQP absolute tolerance on the normalised rows (1e-6 m g ≈ 0.3 mN for 30 kg).
        eps_rel: OSQP relative tolerance.
        max_iter: OSQP iteration limit; a walk needs a few hundred (polishing then refines the active set).
    """

    friction: float = 1.0
    cop_margin: float = 0.0
    force_tol: float | None = None
    moment_tol: float | None = None
    min_load: float | None = None
    force_weight: float = 1e-3
    cop_weight: float = 1.0
    moment_weight: float = 0.0
    residual_weight: float = 1e4
    solver: str = "daqp"
    eps_abs: float = 1e-6
    eps_rel: float = 1e-6
    max_iter: int = 20000

    BOUNDS: ClassVar[dict[str, Bound]] = {
        "friction": POSITIVE,
        "cop_margin": NON_NEGATIVE,
        "force_tol": POSITIVE,
        "moment_tol": POSITIVE,
        "min_load": POSITIVE,
        "force_weight": POSITIVE,
        "cop_weight": NON_NEGATIVE,
        "moment_weight": NON_NEGATIVE,
        "residual_weight": POSITIVE,
        "eps_abs": POSITIVE,
        "eps_rel": NON_NEGATIVE,
        "max_iter": AT_LEAST_ONE,
    }

    def __post_init__(self) -> None:
        check_fields(self)
        if self.solver not in qpsolvers.available_solvers:
            raise ValueError(
                f"ContactWrenchConfig.solver {self.solver!r} is not installed (available: "
                f"{', '.join(qpsolvers.available_solvers)})"
            )

    def tolerances(self, mass: float) -> tuple[float, float, float]:
        """``(force_tol [N], moment_tol [N·m], min_load [N])`` for a robot of ``mass`` [kg] (None → defaults)."""
        weight = mass * GRAVITY
        force_tol = 0.01 * weight if self.force_tol is None else self.force_tol
        moment_tol = weight * 0.001 if self.moment_tol is None else self.moment_tol
        min_load = 1e-3 * weight if self.min_load is None else self.min_load
        return force_tol, moment_tol, min_load


@dataclass(frozen=True)
class ContactWrenches:
    """Contact forces, feasibility and feed-forward torques along a trajectory of ``T`` samples.

    Feet are ordered (left, right) as ``SIDES``; world axes unless stated.

    Attributes:
        forces: ``(T, 2, 4, 3)`` corner forces [N] (zeros on a foot out of contact).
        corners: ``(T, 2, 4, 3)`` the points they act at [m] (the sole corners moved in by ``cop_margin``).
        foot_wrench: ``(T, 2, 6)`` each foot's total force [N] and moment about its sole centre [N·m].
        loaded: ``(T, 2)`` bool, the foot's vertical force is at least ``min_load``.
        cop: ``(T, 2, 2)`` each foot's CoP ``p_world_cop`` (x, y) on the horizontal plane through its sole
            centre [m]; NaN where the foot is not loaded.
        cop_margin: ``(T,)`` the smallest signed distance of a loaded foot's CoP to its (full) sole edge [m],
            > 0 inside; NaN where no foot is loaded.
        friction_use: ``(T,)`` the largest ``|F_xy| / (μ F_z)`` over the loaded feet, on each foot's total
            force (the true cone; at most 1 by the inner pyramid) [-]; NaN where no foot is loaded.
        residual: ``(T, 6)`` the base wrench the contacts leave unsupplied: force [N] and moment [N·m]
            about ``p_ref``, world axes (``rnea``'s base rows minus the contacts' share, moved there).
        p_ref: ``(T, 3)`` ``p_world_ref``, the floor point below the CoM the moments are taken about [m]
            (floor height: the mean height of the soles in contact).
        feasible: ``(T,)`` bool, residual force <= ``force_tol`` and residual moment <= ``moment_tol``.
        torques: ``(T, n_joints)`` feed-forward joint torques [N·m], toolkit joint order.
        torque_ratio: ``(T,)`` ``max_j |τ_j| / torque_limit_j`` [-].
        friction: The ``μ`` used [-].
        force_tol: The residual force tolerance used [N].
        moment_tol: The residual moment tolerance used [N·m].
    """

    forces: np.ndarray
    corners: np.ndarray
    foot_wrench: np.ndarray
    loaded: np.ndarray
    cop: np.ndarray
    cop_margin: np.ndarray
    friction_use: np.ndarray
    residual: np.ndarray
    p_ref: np.ndarray
    feasible: np.ndarray
    torques: np.ndarray
    torque_ratio: np.ndarray
    friction: float
    force_tol: float
    moment_tol: float

    def summary(self) -> dict[str, float]:
        """Worst friction use, smallest CoP margin [m], feasible share, share within torque limits, worst ratio.

        Friction use and CoP margin are NaN when no sample has a loaded foot.
        """
        has_load = self.loaded.any(axis=1)
        return {
            "friction_use_max": float(np.max(self.friction_use[has_load])) if has_load.any() else math.nan,
            "cop_margin_min": float(np.min(self.cop_margin[has_load])) if has_load.any() else math.nan,
            "feasible_share": float(np.mean(self.feasible)),
            "torque_within_share": float(np.mean(self.torque_ratio <= 1.0)),
            "torque_ratio_max": float(np.max(self.torque_ratio)),
        }


def contact_wrenches(
    kin: RobotKinematics,
    q: np.ndarray,
    v: np.ndarray,
    a: np.ndarray,
    contact: np.ndarray,
    torque_limits: np.ndarray,
    sole_size: tuple[float, float],
    config: ContactWrenchConfig | None = None,
) -> ContactWrenches:
    """Contact forces, residual wrench, feasibility and joint torques of a whole-body motion (one QP).

    Args:
        kin: The robot (Pinocchio model, data, sole frames, joint order).
        q: ``(T, nq)`` Pinocchio configurations (quaternion xyzw, unit), ``T >= 1``.
        v: ``(T, nv)`` Pinocchio velocities (base twist in the trunk frame).
        a: ``(T, nv)`` Pinocchio accelerations (e.g. from ``reference.walk.finite_difference_states``).
        contact: ``(T, 2)`` bool, (left, right) sole planned in contact.
        torque_limits: ``(n_joints,)`` joint torque limits [N·m], toolkit order (``RobotSpec.array("peak_torque")``).
        sole_size: Sole length (x) and width (y) [m].
        config: Friction, tolerances, weights (``ContactWrenchConfig()`` if None).

    Returns:
        The forces and what follows from them (:class:`ContactWrenches`).

    Raises:
        ValueError: One line naming the argument that is malformed.
        RuntimeError: OSQP returned no solution (one line with its status).
    """
    config = ContactWrenchConfig() if config is None else config
    if not isinstance(config, ContactWrenchConfig):
        raise ValueError(f"config must be a ContactWrenchConfig or None, got {type(config).__name__}")
    q, v, a, contact, torque_limits, half = _check_inputs(kin, q, v, a, contact, torque_limits, sole_size, config)
    force_tol, moment_tol, min_load = config.tolerances(kin.mass)
    weight = kin.mass * GRAVITY
    T, nv = v.shape

    tau, J, R_sole, p_sole, R_base, p_base, p_com = _pinocchio_pass(kin, q, v, a)
    r_world, G = _wrench_map(R_sole, half - config.cop_margin)

    # The base rows of RNEA moved to the floor point below the CoM, world axes.
    p_ref = _reference_point(p_com, p_sole, contact)
    f_need = np.einsum("tij,tj->ti", R_base, tau[:, 0:3])
    m_need = np.einsum("tij,tj->ti", R_base, tau[:, 3:6]) + np.cross(p_base - p_ref, f_need)
    lever = p_sole[:, :, None, :] - p_ref[:, None, None, :] + r_world  # (T, 2, 4, 3) p_ref -> corner
    x = solve_contact_qp(config, contact, np.concatenate([f_need, m_need], axis=1), lever, G, weight, half[0])

    forces = np.zeros((T, 2, 3 * _CORNERS))
    forces[contact] = weight * x[contact]
    foot_wrench = np.einsum("tsij,tsj->tsi", G, forces)
    forces = forces.reshape(T, 2, _CORNERS, 3)
    f_supplied = foot_wrench[:, :, 0:3].sum(axis=1)
    m_supplied = (foot_wrench[:, :, 3:6] + np.cross(p_sole - p_ref[:, None, :], foot_wrench[:, :, 0:3])).sum(axis=1)
    residual = np.concatenate([f_need - f_supplied, m_need - m_supplied], axis=1)
    feasible = (np.linalg.norm(residual[:, :3], axis=1) <= force_tol) & (
        np.linalg.norm(residual[:, 3:], axis=1) <= moment_tol
    )
    contact_tau = np.einsum("tsin,tsi->tn", J, foot_wrench)  # Σ_s J_s^T w_s = Σ_c J_c^T f_c
    torques = kin.joint_velocities(tau - contact_tau)
    torque_ratio = np.max(np.abs(torques) / torque_limits, axis=1)

    loaded, cop, cop_margin, friction_use = _sole_loads(foot_wrench, contact & (foot_wrench[..., 2] >= min_load),
                                                        R_sole, p_sole, half, config.friction)
    return ContactWrenches(
        forces=forces,
        corners=np.where(contact[:, :, None, None], r_world + p_sole[:, :, None, :], 0.0),
        foot_wrench=foot_wrench,
        loaded=loaded,
        cop=cop,
        cop_margin=cop_margin,
        friction_use=friction_use,
        residual=residual,
        p_ref=p_ref,
        feasible=feasible,
        torques=torques,
        torque_ratio=torque_ratio,
        friction=config.friction,
        force_tol=force_tol,
        moment_tol=moment_tol,
    )


def _wrench_map(R_sole: np.ndarray, half: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    r"""The corners and each foot's wrench map from its corner forces, at the sole centre, world axes.

    .. math:: w_s = \begin{bmatrix} \sum_c f_c \\ \sum_c r_c \times f_c \end{bmatrix} = G_s f_s,
              \quad G_s \in \mathbb{R}^{6 \times 12}

    ``R_sole`` ``(T, 2, 3, 3)``; ``half`` the corners' half length and width in the sole frame [m].
    Returns ``r_world`` ``(T, 2, 4, 3)`` (sole centre → corner) and ``G`` ``(T, 2, 6, 12)``.
    """
    T = len(R_sole)
    r_local = np.zeros((_CORNERS, 3))
    r_local[:, :2] = _CORNER_SIGNS * half
    r_world = np.einsum("tsij,cj->tsci", R_sole, r_local)  # (T, 2, 4, 3) sole centre -> corner
    G = np.zeros((T, 2, 6, _CORNERS, 3))
    G[:, :, 0:3] = np.eye(3)[None, None, :, None, :]
    G[:, :, 3:6] = _skew(r_world).transpose(0, 1, 3, 2, 4)  # (T, 2, 3, 4, 3): [r_c]× per corner
    return r_world, G.reshape(T, 2, 6, 3 * _CORNERS)


def _sole_loads(foot_wrench: np.ndarray, loaded: np.ndarray, R_sole: np.ndarray, p_sole: np.ndarray,
                half: np.ndarray, friction: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    r"""Each loaded sole's centre of pressure, and per sample the smallest CoP margin and the largest friction use.

    .. math:: p_{cop} = p_s + (-M_y, M_x) / F_z, \qquad u = \lVert F_{xy} \rVert / (\mu F_z)

    The margin is the CoP's signed distance to the whole sole's edges (inside > 0); NaN where no sole is
    loaded. Returns ``loaded`` (as given), ``cop`` ``(T, 2, 2)``, ``cop_margin`` ``(T,)``, ``friction_use`` ``(T,)``.
    """
    F, M = foot_wrench[..., :3], foot_wrench[..., 3:]
    with np.errstate(invalid="ignore", divide="ignore"):
        offset = np.stack([-M[..., 1], M[..., 0]], axis=-1) / F[..., 2:3]
        cop = np.where(loaded[..., None], p_sole[..., :2] + offset, np.nan)
        use = np.linalg.norm(F[..., :2], axis=-1) / (friction * F[..., 2])
    full = np.zeros((_CORNERS, 3))
    full[:, :2] = _CORNER_SIGNS * half
    sole_xy = (np.einsum("tsij,cj->tsci", R_sole, full) + p_sole[:, :, None, :])[..., :2]
    margin = edge_signed_distances(np.where(loaded[..., None], cop, 0.0), *polygon_edges(sole_xy))
    has_load = loaded.any(axis=1)
    cop_margin = np.where(has_load, np.min(np.where(loaded, margin, np.inf), axis=1), np.nan)
    friction_use = np.where(has_load, np.max(np.where(loaded, use, -np.inf), axis=1), np.nan)
    return loaded, cop, cop_margin, friction_use


# -- input checks ------------------------------------------------------------------------------------------
def _check_inputs(
    kin: RobotKinematics,
    q: object,
    v: object,
    a: object,
    contact: object,
    torque_limits: object,
    sole_size: object,
    config: ContactWrenchConfig,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The inputs as arrays (and the sole's half size), or a one-line ``ValueError`` naming the argument."""
    nq, nv = kin.model.nq, kin.model.nv
    q_arr = np.asarray(q) if not isinstance(q, str) else np.array([])
    if q_arr.ndim != 2 or len(q_arr) < 1:
        raise ValueError(f"q must be a (T, {nq}) array with T >= 1, got shape {q_arr.shape}")
    T = len(q_arr)
    q_arr = float_array("q", q_arr, (T, nq))
    if np.max(np.abs(np.linalg.norm(q_arr[:, 3:7], axis=1) - 1.0)) > 1e-5:
        raise ValueError("q[:, 3:7] must be unit quaternions (xyzw)")
    v_arr = float_array("v", v, (T, nv))
    a_arr = float_array("a", a, (T, nv))
    contact_arr = np.asarray(contact)
    if contact_arr.dtype != np.bool_:
        raise ValueError(f"contact must be a bool array, got dtype {contact_arr.dtype}")
    if contact_arr.shape != (T, 2):
        raise ValueError(f"contact must have shape {(T, 2)} (T = len(q)), got {contact_arr.shape}")
    limits = float_array("torque_limits", torque_limits, (len(kin.joint_names),))
    if not np.all(limits > 0.0):
        raise ValueError("torque_limits must be > 0")
    if isinstance(sole_size, (str, bytes)):
        raise ValueError(f"sole_size must be (length, width) [m], got {sole_size!r}")
    size = float_array("sole_size", sole_size, (2,))
    if not np.all(size > 0.0):
        raise ValueError(f"sole_size must be > 0, got {tuple(size.tolist())}")
    if 2.0 * config.cop_margin >= size.min():
        raise ValueError(f"config.cop_margin ({config.cop_margin:g} m) must be less than half the sole width")
    return q_arr, v_arr, a_arr, contact_arr.copy(), limits, size / 2.0


# -- Pinocchio -------------------------------------------------------------------------------------------------
def _pinocchio_pass(
    kin: RobotKinematics, q: np.ndarray, v: np.ndarray, a: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """RNEA, sole Jacobians (LOCAL_WORLD_ALIGNED), sole and base poses, CoM: the one loop over samples."""
    model, data = kin.model, kin.data
    T, nv = v.shape
    tau = np.empty((T, nv))
    J = np.empty((T, 2, 6, nv))
    R_sole = np.empty((T, 2, 3, 3))
    p_sole = np.empty((T, 2, 3))
    R_base = np.empty((T, 3, 3))
    p_base = np.empty((T, 3))
    p_com = np.empty((T, 3))
    frame_ids = [kin.foot_frame_ids[side] for side in SIDES]
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    position = pin.KinematicLevel.POSITION
    for t in range(T):
        tau[t] = pin.rnea(model, data, q[t], v[t], a[t])
        pin.computeJointJacobians(model, data, q[t])
        pin.updateFramePlacements(model, data)
        p_com[t] = pin.centerOfMass(model, data, position, False)
        for s, fid in enumerate(frame_ids):
            J[t, s] = pin.getFrameJacobian(model, data, fid, lwa)
            placement = data.oMf[fid]
            R_sole[t, s] = placement.rotation
            p_sole[t, s] = placement.translation
        R_base[t] = data.oMi[1].rotation
        p_base[t] = data.oMi[1].translation
    return tau, J, R_sole, p_sole, R_base, p_base, p_com


def _reference_point(p_com: np.ndarray, p_sole: np.ndarray, contact: np.ndarray) -> np.ndarray:
    """``(T, 3)`` the point on the floor below the CoM: floor height = mean height of the soles in contact.

    With no sole in contact, the lower sole's height.
    """
    n = contact.sum(axis=1)
    z_contact = np.sum(np.where(contact, p_sole[:, :, 2], 0.0), axis=1) / np.maximum(n, 1)
    z = np.where(n > 0, z_contact, p_sole[:, :, 2].min(axis=1))
    return np.concatenate([p_com[:, :2], z[:, None]], axis=1)


def _skew(r: np.ndarray) -> np.ndarray:
    """``[r]×`` ``(..., 3, 3)`` of vectors ``(..., 3)``."""
    out = np.zeros(r.shape + (3,))
    out[..., 0, 1], out[..., 0, 2] = -r[..., 2], r[..., 1]
    out[..., 1, 0], out[..., 1, 2] = r[..., 2], -r[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -r[..., 1], r[..., 0]
    return out
