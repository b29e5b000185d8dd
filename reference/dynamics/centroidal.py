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

import math
import numbers
import time
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from biped.core.validate import AT_LEAST_ONE, NON_NEGATIVE, POSITIVE, Bound, check_fields, float_array
from reference.dynamics.centroidal_nlp import CentroidalPlan, nlp_problem

__all__ = ["CentroidalConfig", "CentroidalPlan", "optimize_centroidal"]

_CORNERS = 4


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
    nlp = nlp_problem(len(t), contact.tobytes(), round(dt, 12), config)  # rounded: equal timings share a solver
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
    corners_arr = float_array("corners", corners, (K, 2, _CORNERS, 3), finite=False)
    if not np.all(np.isfinite(corners_arr[contact_arr])):
        raise ValueError("corners must be finite where the sole is in contact")
    mass_f = _real("mass", mass)
    com_arr = float_array("com_init", com_init, (K, 3))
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
