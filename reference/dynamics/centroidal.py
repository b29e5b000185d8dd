r"""Centroidal trajectory optimisation over a footstep plan and its timing (casadi SX + IPOPT).

Given the knots of a walk (times, which foot is on the floor, the world corners of each sole) and the
LIPM plan's CoM as warm start and loose reference, :func:`optimize_centroidal` finds the CoM, the linear
and angular momentum and the contact forces at the 4 corners of every loaded sole that obey the
centroidal dynamics, keep every corner force in its friction pyramid (so each foot's CoP stays on its
sole) and use as little angular momentum and force variation as possible.

Notation (all in the world frame, z up): knot :math:`k = 0 \dots K-1` at :math:`t_k = t_0 + k\,\Delta t`;
CoM :math:`c_k` [m]; linear momentum :math:`l_k = m \dot c_k` [kg·m/s]; angular momentum about the CoM
:math:`\kappa_k` [kg·m²/s]; force :math:`f_{k,i}` [N] at contact point :math:`p_{k,i}` [m], one per
corner of each sole in contact at knot :math:`k` (a swinging foot has no force variables; its forces are
zero). The force of knot :math:`k` acts over :math:`[t_k, t_{k+1})`, so ``contact[k]`` is what holds on
that interval. The dynamics, discretised by semi-implicit (symplectic) Euler — momentum first, then the
CoM with the *new* momentum:

.. math::

    \dot l_k = \sum_i f_{k,i} - m g e_z, \qquad
    \dot\kappa_k = \sum_i (p_{k,i} - c_k) \times f_{k,i},

    l_{k+1} = l_k + \Delta t\, \dot l_k, \qquad
    \kappa_{k+1} = \kappa_k + \Delta t\, \dot\kappa_k, \qquad
    c_{k+1} = c_k + \frac{\Delta t}{m}\, l_{k+1}, \qquad k = 0 \dots K-2.

Constraints: the inner friction pyramid and unilaterality per corner, momentum-rate bounds per axis,
rest at both ends, and a CoM height band:

.. math::

    f^z_{k,i} \ge 0, \quad |f^x_{k,i}| \le \tfrac{\mu}{\sqrt 2} f^z_{k,i}, \quad
    |f^y_{k,i}| \le \tfrac{\mu}{\sqrt 2} f^z_{k,i},

    |\dot l^a_k| \le m\, \bar a^a, \quad |\dot\kappa^a_k| \le m\, \bar\tau^a \quad (a = x, y, z),
    \qquad |c^z_k - h| \le \delta h,

    c_0 = \bar c_0, \quad l_0 = \kappa_0 = 0, \qquad
    l_{K-1} = \kappa_{K-1} = 0, \quad \dot l_{K-1} = \dot\kappa_{K-1} = 0, \quad
    c^{xy}_{K-1} = \bar c^{xy}_{K-1},

where :math:`\bar c` is ``com_init`` and :math:`h` ``com_height``. With all corner forces unilateral the
ZMP of the plan (the CoP of all forces) lies in the convex hull of the loaded corners, i.e. in the support
polygon, and each foot's CoP on its sole; ``cop_margin`` moves the corners toward the sole centre first.
The objective, with every quantity per unit mass (so the weights do not depend on the robot) and summed
like an integral (times :math:`\Delta t`):

.. math::

    J = \Delta t \sum_k \Big( w_\kappa \lVert \kappa_k / m \rVert^2
        + w_{\Delta f} \sum_i \Big\lVert \frac{f_{k+1,i} - f_{k,i}}{m\,\Delta t} \Big\rVert^2
        + w_{\dot l} \lVert \dot l_k / m \rVert^2 + w_{\dot\kappa} \lVert \dot\kappa_k / m \rVert^2
        + w_c \lVert c_k - \bar c_k \rVert^2
        + w_{cop} \sum_i \Big\lVert \frac{f_{k,i} - \bar f_{k,s(i)}}{m} \Big\rVert^2
        + w_t \sum_i \Big\lVert \frac{f^{xy}_{k,i}}{m} \Big\rVert^2 \Big),

where :math:`\bar f_{k,s}` is the mean corner force of sole :math:`s` (the term pulls each foot's CoP to
its sole centre, which also makes the split of a static load between the feet the lever rule's) and the
force-rate term runs over :math:`k = 0 \dots K-2` with a swinging foot's forces taken as zero (so loading
and unloading are smooth). The last two terms are small regularisations that make the optimum unique: the
corner forces of one sole, and an internal force pushing the feet apart, are otherwise free.

The problem is built on casadi ``SX`` expressions from whole matrices (no per-knot Python loops) and
solved by IPOPT (``casadi.nlpsol``). Internally the variables are per unit mass (:math:`c`,
:math:`\dot c`, :math:`\kappa/m`, :math:`f/m`), which keeps IPOPT's problem well scaled, and the sums
:math:`\sum_i f_{k,i}/m` and :math:`\dot\kappa_k/m` are variables of their own (tied by equality
constraints), which keeps the Hessian sparse. :math:`J` is the squared norm of a residual affine in the
variables, so its Hessian is a constant computed once; only the bilinear :math:`c_k \times \sum_i f_{k,i}`
adds to it. The solver depends on the contact pattern, :math:`\Delta t` and the config only (the corners
and ``com_init`` are parameters), so walks with the same timing reuse one solver (an LRU cache of 16).

Warm start: ``com_init``; :math:`\dot c` by differences consistent with the discretisation; zero angular
momentum; the force :math:`m (\ddot{\bar c} + g e_z)` split between the feet by the lever rule of the
LIPM's ZMP on the segment between the sole centres, and equally over each sole's corners.

A failed solve (IPOPT does not converge, or the problem is infeasible) does not raise: the plan comes back
with ``success=False`` and IPOPT's ``status``, holding IPOPT's last iterate.
"""

from __future__ import annotations

import functools
import math
import numbers
import time
from dataclasses import dataclass
from typing import ClassVar

import casadi as cs
import numpy as np

from biped.core.constants import GRAVITY
from biped.core.validate import AT_LEAST_ONE, NON_NEGATIVE, POSITIVE, Bound, check_fields

__all__ = ["CentroidalConfig", "CentroidalPlan", "optimize_centroidal"]

_CORNERS = 4
#: A foot's CoP is reported (not NaN) when its vertical force exceeds this share of m g.
_LOADED_SHARE = 1e-6
#: Solvers kept for reuse (one per contact pattern, knot spacing and config).
_CACHE_SIZE = 16


@dataclass(frozen=True)
class CentroidalConfig:
    """Constraints, weights and IPOPT settings of :func:`optimize_centroidal`.

    The weights multiply per-unit-mass quantities integrated over time (see the module docstring), so one
    set serves any robot mass; each has the units that make its term of ``J`` dimensionless. On a 3 s
    walk (30 kg, 0.15 m steps) the defaults give a peak ``|κ|`` of 0.02 kg·m²/s (6 without the angular
    term), a CoM within 1 cm of ``com_init`` (3 cm with ``w_com = 1``), and the force-rate term is most
    of ``J``: it spreads the load transfer of the short double supports (peak corner-force step 28 N per
    knot, 52 N without it).

    Attributes:
        friction: Friction coefficient ``μ`` of the inner pyramid ``|f_x|, |f_y| <= μ/√2 f_z`` [-].
        cop_margin: Distance [m] by which each sole's corners move inward (along both of its edges) before
            they carry forces: each foot's CoP keeps this margin to its sole's edges. Must be less than half
            the shortest sole edge.
        com_height_band: Half-width [m] of the allowed band of CoM heights around ``com_height``.
        max_com_acceleration: Bound per axis (x, y, z) of ``|l̇| / m`` [m/s²].
        max_angular_rate: Bound per axis (x, y, z) of ``|κ̇| / m`` [N·m/kg].
        w_angular_momentum: Weight of ``‖κ/m‖²``: the main objective, little angular momentum.
        w_force_rate: Weight of ``Σ‖Δf/(m Δt)‖²`` over the corners: smooth forces.
        w_linear_rate: Weight of ``‖l̇/m‖²``: small CoM accelerations.
        w_angular_rate: Weight of ``‖κ̇/m‖²``: small angular momentum rates.
        w_com: Weight of ``‖c - c_init‖²`` [per m²]: the loose pull toward the LIPM CoM that keeps the problem
            well posed (> 0).
        w_cop_center: Weight of the corner-force spread ``Σ‖(f_i - f̄_sole)/m‖²``: each foot's CoP toward its
            sole centre, and the corner forces of a sole unique.
        w_tangential: Weight of ``Σ‖f_xy/m‖²`` over the corners: no internal (feet-apart) forces.
        max_iter: IPOPT ``max_iter``.
        tol: IPOPT ``tol`` (scaled NLP error).
        constr_viol_tol: IPOPT ``constr_viol_tol`` (absolute, on the per-unit-mass constraints).
        print_level: IPOPT ``print_level`` (0 = silent).
        linear_solver: IPOPT ``linear_solver`` (``mumps`` ships with casadi).
    """

    friction: float = 1.0
    cop_margin: float = 0.0
    com_height_band: float = 0.03
    max_com_acceleration: tuple[float, float, float] = (6.0, 6.0, 6.0)
    max_angular_rate: tuple[float, float, float] = (1.0, 1.0, 1.0)
    w_angular_momentum: float = 1000.0
    w_force_rate: float = 1e-4
    w_linear_rate: float = 1e-3
    w_angular_rate: float = 1e-2
    w_com: float = 100.0
    w_cop_center: float = 1e-2
    w_tangential: float = 1e-3
    max_iter: int = 200
    tol: float = 1e-8
    constr_viol_tol: float = 1e-9
    print_level: int = 0
    linear_solver: str = "mumps"

    BOUNDS: ClassVar[dict[str, Bound]] = {
        "friction": POSITIVE,
        "cop_margin": NON_NEGATIVE,
        "com_height_band": POSITIVE,
        "max_com_acceleration": POSITIVE,
        "max_angular_rate": POSITIVE,
        "w_angular_momentum": NON_NEGATIVE,
        "w_force_rate": NON_NEGATIVE,
        "w_linear_rate": NON_NEGATIVE,
        "w_angular_rate": NON_NEGATIVE,
        "w_com": POSITIVE,
        "w_cop_center": NON_NEGATIVE,
        "w_tangential": NON_NEGATIVE,
        "max_iter": AT_LEAST_ONE,
        "tol": POSITIVE,
        "constr_viol_tol": POSITIVE,
        "print_level": Bound(0, 12),
    }

    def __post_init__(self) -> None:
        check_fields(self)
        if not self.linear_solver:
            raise ValueError("CentroidalConfig.linear_solver must be a non-empty string")

    def ipopt_options(self) -> dict[str, object]:
        """The IPOPT options of this config (``sb yes`` silences IPOPT's banner).

        With MUMPS, its permuting scaling (MC64) is off and its ordering is AMF: these KKT systems do not need
        the scaling, and the two cut the solve time by about a third in measurements.
        """
        options: dict[str, object] = {
            "max_iter": self.max_iter,
            "tol": self.tol,
            "constr_viol_tol": self.constr_viol_tol,
            "print_level": self.print_level,
            "sb": "yes",
            "linear_solver": self.linear_solver,
        }
        if self.linear_solver == "mumps":
            options["mumps_permuting_scaling"] = 0
            options["mumps_pivot_order"] = 2
        return options


@dataclass(frozen=True)
class CentroidalPlan:
    """A centroidal trajectory and its contact forces at the knots (world frame).

    Attributes:
        t: ``(K,)`` knot times [s].
        com: ``(K, 3)`` CoM [m].
        com_vel: ``(K, 3)`` CoM velocity ``l / m`` [m/s].
        linear_momentum: ``(K, 3)`` linear momentum [kg·m/s].
        angular_momentum: ``(K, 3)`` angular momentum about the CoM [kg·m²/s].
        forces: ``(K, 2, 4, 3)`` force on each corner of the (left, right) sole [N]; zero on a swinging foot.
            Knot ``k``'s forces act over ``[t_k, t_{k+1})``.
        corners: ``(K, 2, 4, 3)`` the points the forces act at [m]: the input corners moved inward by
            ``cop_margin`` (zero on a swinging foot).
        linear_momentum_rate: ``(K, 3)`` ``l̇ = Σ f - m g e_z`` [N].
        angular_momentum_rate: ``(K, 3)`` ``κ̇ = Σ (p - c) × f`` [N·m].
        zmp: ``(K, 2)`` the CoP of all contact forces (the plan's ZMP on flat ground) [m].
        cop: ``(K, 2, 2)`` each foot's CoP [m]; NaN where the foot carries no vertical force.
        solve_time_s: IPOPT's wall time [s].
        build_time_s: Time to build the problem and the casadi solver [s].
        iterations: IPOPT iterations.
        status: IPOPT's return status (``Solve_Succeeded`` on success).
        success: Whether IPOPT converged; the arrays are IPOPT's last iterate either way.
    """

    t: np.ndarray
    com: np.ndarray
    com_vel: np.ndarray
    linear_momentum: np.ndarray
    angular_momentum: np.ndarray
    forces: np.ndarray
    corners: np.ndarray
    linear_momentum_rate: np.ndarray
    angular_momentum_rate: np.ndarray
    zmp: np.ndarray
    cop: np.ndarray
    solve_time_s: float
    build_time_s: float
    iterations: int
    status: str
    success: bool


def optimize_centroidal(
    t: np.ndarray,
    contact: np.ndarray,
    corners: np.ndarray,
    mass: float,
    com_init: np.ndarray,
    com_height: float,
    config: CentroidalConfig | None = None,
) -> CentroidalPlan:
    """Optimise the centroidal trajectory of a walk over its knots (see the module docstring).

    Args:
        t: ``(K,)`` knot times [s], uniformly spaced, ``K >= 2``.
        contact: ``(K, 2)`` bool, (left, right) sole in contact at each knot (on ``[t_k, t_{k+1})``); at
            least one at every knot.
        corners: ``(K, 2, 4, 3)`` world corners of each sole [m], counter-clockwise seen from above; read
            (and required finite) only where the sole is in contact.
        mass: Robot mass [kg].
        com_init: ``(K, 3)`` the LIPM plan's CoM [m]: warm start, loose reference, initial state
            (``com_init[0]``) and final xy (``com_init[-1]``).
        com_height: Nominal CoM height [m]; ``c_z`` stays within ``config.com_height_band`` of it.
        config: Weights, bounds and IPOPT settings (``CentroidalConfig()`` if None).

    Returns:
        The plan; ``success=False`` with IPOPT's ``status`` when IPOPT fails (no exception).

    Raises:
        ValueError: One line naming the argument that is malformed.
    """
    config = config or CentroidalConfig()
    if not isinstance(config, CentroidalConfig):
        raise ValueError(f"config must be a CentroidalConfig or None, got {type(config).__name__}")
    t, contact, corners, mass, com_init, com_height, dt = _check_inputs(
        t, contact, corners, mass, com_init, com_height, config
    )
    start = time.perf_counter()
    points = _shrink_corners(corners, contact, config.cop_margin)
    nlp = _nlp(len(t), contact.tobytes(), round(dt, 12), config)  # rounded: equal timings share a solver
    build_time = time.perf_counter() - start
    lbx, ubx = nlp.bounds(com_init, com_height)
    start = time.perf_counter()
    sol = nlp.solver(
        x0=nlp.warm_start(points, com_init, dt),
        p=nlp.parameters(points, com_init),
        lbx=lbx,
        ubx=ubx,
        lbg=nlp.lbg,
        ubg=nlp.ubg,
    )
    solve_time = time.perf_counter() - start
    stats = nlp.solver.stats()
    return nlp.plan(
        np.asarray(sol["x"]).ravel(),
        t,
        points,
        mass,
        solve_time_s=solve_time,
        build_time_s=build_time,
        iterations=int(stats.get("iter_count", -1)),
        status=str(stats.get("return_status", "unknown")),
        success=bool(stats.get("success", False)),
    )


# -- input checks ---------------------------------------------------------------------------------------
def _real(name: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(float(value)):
        raise ValueError(f"{name} must be a finite number, got {value!r}")
    if not float(value) > 0.0:
        raise ValueError(f"{name} must be > 0, got {value!r}")
    return float(value)


def _array(name: str, value: object, shape: tuple[int, ...]) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be an array of numbers") from None
    if arr.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {arr.shape}")
    return arr


def _check_inputs(
    t: object,
    contact: object,
    corners: object,
    mass: object,
    com_init: object,
    com_height: object,
    config: CentroidalConfig,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, float, np.ndarray, float, float]:
    """The inputs as arrays, or a one-line ``ValueError`` naming the first bad argument."""
    try:
        t_arr = np.asarray(t, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError("t must be an array of numbers") from None
    if t_arr.ndim != 1 or len(t_arr) < 2:
        raise ValueError(f"t must be a 1-D array of at least 2 knot times, got shape {t_arr.shape}")
    if not np.all(np.isfinite(t_arr)):
        raise ValueError("t must be finite")
    K = len(t_arr)
    steps = np.diff(t_arr)
    dt = float(t_arr[-1] - t_arr[0]) / (K - 1)
    if not dt > 0.0:
        raise ValueError(f"t must increase (dt = {dt:g} s)")
    if np.max(np.abs(steps - dt)) > 1e-9 + 1e-6 * dt:
        raise ValueError(f"t must be uniformly spaced: steps range over [{steps.min():.6g}, {steps.max():.6g}] s")
    contact_arr = np.asarray(contact)
    if contact_arr.dtype != np.bool_:
        raise ValueError(f"contact must be a bool array, got dtype {contact_arr.dtype}")
    if contact_arr.shape != (K, 2):
        raise ValueError(f"contact must have shape {(K, 2)} (K = len(t)), got {contact_arr.shape}")
    flight = np.flatnonzero(~contact_arr.any(axis=1))
    if len(flight):
        raise ValueError(f"contact must have a foot on the floor at every knot; none at knot {int(flight[0])}")
    corners_arr = _array("corners", corners, (K, 2, _CORNERS, 3))
    if not np.all(np.isfinite(corners_arr[contact_arr])):
        raise ValueError("corners must be finite where the sole is in contact")
    mass_f = _real("mass", mass)
    com_arr = _array("com_init", com_init, (K, 3))
    if not np.all(np.isfinite(com_arr)):
        raise ValueError("com_init must be finite")
    height = _real("com_height", com_height)
    if abs(com_arr[0, 2] - height) > config.com_height_band:
        raise ValueError(
            f"com_init[0] height {com_arr[0, 2]:.4f} m must lie within com_height {height:.4f} "
            f"± {config.com_height_band:g} m (it is the fixed initial state)"
        )
    return t_arr, contact_arr.copy(), corners_arr, mass_f, com_arr, height, dt


def _shrink_corners(corners: np.ndarray, contact: np.ndarray, margin: float) -> np.ndarray:
    """Loaded corners moved inward by ``margin`` along both adjacent edges; zeros on a swinging foot."""
    points = np.where(contact[:, :, None, None], corners, 0.0)
    if margin == 0.0:
        return points
    nxt = np.roll(points, -1, axis=2) - points
    prv = np.roll(points, 1, axis=2) - points
    len_n = np.linalg.norm(nxt, axis=-1, keepdims=True)
    len_p = np.linalg.norm(prv, axis=-1, keepdims=True)
    shortest = np.minimum(len_n, len_p)[contact]
    if shortest.size and 2.0 * margin >= shortest.min():
        raise ValueError(
            f"config.cop_margin ({margin:g} m) must be less than half the shortest sole edge ({shortest.min():.4g} m)"
        )
    with np.errstate(invalid="ignore", divide="ignore"):
        shift = margin * (nxt / len_n + prv / len_p)
    return np.where(contact[:, :, None, None], points + np.nan_to_num(shift), 0.0)


# -- the NLP ----------------------------------------------------------------------------------------------
@functools.lru_cache(maxsize=_CACHE_SIZE)
def _nlp(K: int, contact: bytes, dt: float, cfg: CentroidalConfig) -> _Nlp:
    """The NLP of a contact pattern (``(K, 2)`` bool as bytes), knot spacing and config, built once."""
    return _Nlp(np.frombuffer(contact, dtype=np.bool_).reshape(K, 2), dt, cfg)


class _Nlp:
    """The casadi NLP and IPOPT solver of one contact pattern, knot spacing and config.

    The corner positions and the reference CoM are parameters, so walks with the same timing (the same
    number of steps) share one solver. Variables (per unit mass), stacked: ``C, V, H, S, T`` (each ``(3, K)``):
    CoM [m], CoM velocity [m/s], angular momentum / m [m²/s], ``Σ f / m`` [m/s²], ``κ̇ / m`` [m²/s²]; then
    ``A (3, n)``: force / m [m/s²] of the ``n`` loaded corner slots, slot ``(k * 2 + foot) * 4 + corner``.
    ``S`` and ``T`` are lifted (defined by equality constraints) so that the Hessian stays sparse.
    """

    def __init__(self, contact: np.ndarray, dt: float, cfg: CentroidalConfig) -> None:
        K = len(contact)
        g = GRAVITY
        self.K, self.contact, self.cfg = K, contact, cfg
        self.slots = slots = np.flatnonzero(np.repeat(contact, _CORNERS, axis=1).reshape(-1))
        n = len(slots)
        x = cs.SX.sym("x", 15 * K + 3 * n)
        C, V, H, S, T = (cs.reshape(x[3 * K * j : 3 * K * (j + 1)], 3, K) for j in range(5))
        A = cs.reshape(x[15 * K :], 3, n)
        p = cs.SX.sym("p", 3 * n + 3 * K)
        P = cs.reshape(p[: 3 * n], 3, n)  # loaded corner positions [m]
        c_ref = cs.reshape(p[3 * n :], 3, K)  # reference CoM [m]
        A_full, P_full = cs.SX(3, 8 * K), cs.SX(3, 8 * K)  # structural zeros on a swinging foot
        A_full[:, slots.tolist()] = A
        P_full[:, slots.tolist()] = P

        # sums over the 8 corner slots of a knot: (24, K) layout, row = 3 * (foot * 4 + corner) + axis
        sum8 = cs.sparsify(cs.DM(np.kron(np.ones((1, 2 * _CORNERS)), np.eye(3))))  # (3, 24)
        A24 = cs.reshape(A_full, 24, K)
        pxf = cs.mtimes(sum8, cs.reshape(cs.cross(P_full, A_full), 24, K))  # Σ p × f / m
        L_dot = S - cs.repmat(cs.DM([0.0, 0.0, g]), 1, K)  # l̇ / m
        dyn = cs.vertcat(  # semi-implicit Euler
            V[:, 1:] - V[:, :-1] - dt * L_dot[:, :-1],
            H[:, 1:] - H[:, :-1] - dt * T[:, :-1],
            C[:, 1:] - C[:, :-1] - dt * V[:, 1:],
        )
        lifted = cs.vertcat(S - cs.mtimes(sum8, A24), T - pxf + cs.cross(C, S))
        mu = cfg.friction / math.sqrt(2.0)
        fric = cs.vertcat(
            A[0, :] - mu * A[2, :], -A[0, :] - mu * A[2, :], A[1, :] - mu * A[2, :], -A[1, :] - mu * A[2, :]
        )
        constraints = cs.vertcat(cs.vec(dyn), cs.vec(lifted), cs.vec(fric))
        n_eq = 9 * (K - 1) + 6 * K
        self.lbg = np.concatenate([np.zeros(n_eq), np.full(4 * n, -np.inf)])
        self.ubg = np.zeros(n_eq + 4 * n)

        dA = A24[:, 1:] - A24[:, :-1]
        spread_op = cs.sparsify(cs.DM(np.eye(12) - np.kron(np.full((_CORNERS, _CORNERS), 1 / _CORNERS), np.eye(3))))
        spread = cs.mtimes(spread_op, cs.reshape(A_full, 12, 2 * K))  # corner minus sole mean, per sole
        # J = ‖r‖²: r is affine in x, so the objective's Hessian 2 RᵀR is a constant, computed once here;
        # casadi's own Hessian of J (AD with star colouring over all variables) was the largest part of the build
        residual = cs.vertcat(
            math.sqrt(dt * cfg.w_angular_momentum) * cs.vec(H),
            math.sqrt(cfg.w_force_rate / dt) * cs.vec(dA),
            math.sqrt(dt * cfg.w_linear_rate) * cs.vec(L_dot),
            math.sqrt(dt * cfg.w_angular_rate) * cs.vec(T),
            math.sqrt(dt * cfg.w_com) * cs.vec(C - c_ref),
            math.sqrt(dt * cfg.w_cop_center) * cs.vec(spread),
            math.sqrt(dt * cfg.w_tangential) * cs.vec(A[0:2, :]),
        )
        R = cs.Function("residual_jacobian", [x, p], [cs.jacobian(residual, x)])(0, 0)
        lam_f, lam_g = cs.SX.sym("lam_f"), cs.SX.sym("lam_g", constraints.numel())
        hess = cs.triu(lam_f * cs.SX(2.0 * cs.mtimes(R.T, R)) + cs.hessian(cs.dot(lam_g, constraints), x)[0])
        lagrangian_hessian = cs.Function(
            "lagrangian_hessian", [x, p, lam_f, lam_g], [hess], ["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"]
        )
        self.solver = cs.nlpsol(
            "centroidal",
            "ipopt",
            {"x": x, "p": p, "f": cs.sumsqr(residual), "g": constraints},
            {"ipopt": cfg.ipopt_options(), "print_time": False, "hess_lag": lagrangian_hessian},
        )

    def parameters(self, points: np.ndarray, com_init: np.ndarray) -> np.ndarray:
        """The parameter vector: loaded corner positions ``(3, n)`` then the reference CoM ``(3, K)``."""
        return np.concatenate([points.reshape(-1, 3)[self.slots].ravel(), com_init.ravel()])

    def bounds(self, com_init: np.ndarray, com_height: float) -> tuple[np.ndarray, np.ndarray]:
        """Variable bounds: rest and ``com_init`` at both ends, the height band, rate bounds, ``f_z >= 0``."""
        K, n, cfg, inf = self.K, len(self.slots), self.cfg, np.inf
        lbC, ubC = np.full((3, K), -inf), np.full((3, K), inf)
        lbC[2], ubC[2] = com_height - cfg.com_height_band, com_height + cfg.com_height_band
        lbC[:, 0] = ubC[:, 0] = com_init[0]
        lbC[:2, -1] = ubC[:2, -1] = com_init[-1, :2]
        lbV, ubV = np.full((3, K), -inf), np.full((3, K), inf)
        lbV[:, [0, -1]] = ubV[:, [0, -1]] = 0.0
        acc = np.repeat(np.asarray(cfg.max_com_acceleration, dtype=np.float64)[:, None], K, axis=1)
        acc[:, -1] = 0.0  # at rest at the end: the forces balance gravity ...
        gravity = np.array([[0.0], [0.0], [GRAVITY]])
        tau = np.repeat(np.asarray(cfg.max_angular_rate, dtype=np.float64)[:, None], K, axis=1)
        tau[:, -1] = 0.0  # ... and have no moment about the CoM
        lbA, ubA = np.full((3, n), -inf), np.full((3, n), inf)
        lbA[2] = 0.0
        lower = (lbC, lbV, lbV, gravity - acc, -tau, lbA)
        upper = (ubC, ubV, ubV, gravity + acc, tau, ubA)
        return (
            np.concatenate([b.ravel(order="F") for b in lower]),
            np.concatenate([b.ravel(order="F") for b in upper]),
        )

    def warm_start(self, points: np.ndarray, com_init: np.ndarray, dt: float) -> np.ndarray:
        """LIPM CoM, finite-difference velocity, zero angular momentum, lever-rule forces on the corners."""
        K, contact = self.K, self.contact
        vel = np.zeros((K, 3))
        vel[1:-1] = np.diff(com_init, axis=0)[:-1] / dt  # semi-implicit Euler: c_{k+1} = c_k + dt v_{k+1}
        acc = np.zeros((K, 3))
        acc[:-1] = np.diff(vel, axis=0) / dt
        force = acc + np.array([0.0, 0.0, GRAVITY])  # Σ f / m per knot
        loaded = contact.astype(np.float64)  # (K, 2)
        ground = (points[..., 2].mean(axis=2) * loaded).sum(axis=1) / loaded.sum(axis=1)
        # the LIPM's ZMP (no angular momentum) on the segment between the sole centres sets the split
        lever = (com_init[:, 2:3] - ground[:, None]) / np.maximum(force[:, 2:3], 1e-3)
        zmp = com_init[:, :2] - lever * acc[:, :2]
        centre = points.mean(axis=2)[..., :2]  # (K, 2, 2) sole centres
        seg = centre[:, 0] - centre[:, 1]
        s = np.einsum("ki,ki->k", zmp - centre[:, 1], seg) / np.maximum(np.einsum("ki,ki->k", seg, seg), 1e-12)
        share_left = np.where(contact.all(axis=1), np.clip(s, 0.0, 1.0), loaded[:, 0])
        share = np.stack([share_left, 1.0 - share_left], axis=1)  # (K, 2)
        corner_force = np.repeat((share[:, :, None] * force[:, None, :] / _CORNERS)[:, :, None, :], _CORNERS, axis=2)
        T0 = np.cross(points - com_init[:, None, None, :], corner_force).sum(axis=(1, 2))  # κ̇ / m
        A0 = corner_force.reshape(-1, 3)[self.slots]  # (n, 3)
        blocks = (com_init, vel, np.zeros((K, 3)), force, T0, A0)
        return np.concatenate([b.ravel() for b in blocks])

    def plan(
        self,
        x: np.ndarray,
        t: np.ndarray,
        points: np.ndarray,
        mass: float,
        *,
        solve_time_s: float,
        build_time_s: float,
        iterations: int,
        status: str,
        success: bool,
    ) -> CentroidalPlan:
        """The :class:`CentroidalPlan` of a solution vector ``x`` (per unit mass) for a robot of ``mass``."""
        K, n = self.K, len(self.slots)
        com = x[0 : 3 * K].reshape(K, 3)
        vel = x[3 * K : 6 * K].reshape(K, 3)
        h = x[6 * K : 9 * K].reshape(K, 3)
        acc = np.zeros((2 * _CORNERS * K, 3))
        acc[self.slots] = x[15 * K :].reshape(n, 3)
        forces = mass * acc.reshape(K, 2, _CORNERS, 3)
        l_dot = forces.sum(axis=(1, 2)) - np.array([0.0, 0.0, mass * GRAVITY])
        k_dot = np.cross(points - com[:, None, None, :], forces).sum(axis=(1, 2))
        fz = forces[..., 2]
        foot_fz = fz.sum(axis=2)  # (K, 2)
        with np.errstate(invalid="ignore", divide="ignore"):
            cop = np.einsum("kfc,kfci->kfi", fz, points[..., :2]) / foot_fz[..., None]
            zmp = np.einsum("kfc,kfci->ki", fz, points[..., :2]) / fz.sum(axis=(1, 2))[:, None]
        cop[~self.contact | (foot_fz <= _LOADED_SHARE * mass * GRAVITY)] = np.nan
        return CentroidalPlan(
            t=t.copy(),
            com=com.copy(),
            com_vel=vel.copy(),
            linear_momentum=mass * vel,
            angular_momentum=mass * h,
            forces=forces,
            corners=points.copy(),
            linear_momentum_rate=l_dot,
            angular_momentum_rate=k_dot,
            zmp=zmp,
            cop=cop,
            solve_time_s=solve_time_s,
            build_time_s=build_time_s,
            iterations=iterations,
            status=status,
            success=success,
        )
