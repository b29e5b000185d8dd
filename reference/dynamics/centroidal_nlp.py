"""The casadi problem of :func:`reference.dynamics.centroidal.optimize_centroidal`: built once per timing, cached.

The formulation is in ``centroidal``'s module docstring; this module builds it on SX expressions and hands
it to IPOPT (``casadi.nlpsol``), with the corner positions and the LIPM CoM as parameters, so walks of the
same timing (knots, contact pattern, knot spacing) and settings reuse one solver.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any, Protocol

import casadi as cs
import numpy as np

from biped.core.constants import GRAVITY

_CORNERS = 4
#: A foot's CoP is reported (not NaN) when its vertical force exceeds this share of m g.
_LOADED_SHARE = 1e-6
#: Solvers kept for reuse (one per contact pattern, knot spacing and config).
_CACHE_SIZE = 16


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



class CentroidalSettings(Protocol):
    """What the problem reads of :class:`~reference.dynamics.centroidal.CentroidalConfig` (hashable)."""

    friction: float
    com_height_band: float
    max_com_acceleration: float
    max_angular_rate: float
    w_angular_momentum: float
    w_force_rate: float
    w_linear_rate: float
    w_angular_rate: float
    w_com: float
    w_cop_center: float
    w_tangential: float

    def ipopt_options(self) -> dict[str, Any]:
        """IPOPT's options."""
        ...


@functools.lru_cache(maxsize=_CACHE_SIZE)
def nlp_problem(K: int, contact: bytes, dt: float, cfg: CentroidalSettings) -> Nlp:
    """The NLP of a contact pattern (``(K, 2)`` bool as bytes), knot spacing and config, built once."""
    return Nlp(np.frombuffer(contact, dtype=np.bool_).reshape(K, 2), dt, cfg)


class Nlp:
    """The casadi NLP and IPOPT solver of one contact pattern, knot spacing and config.

    The corner positions and the reference CoM are parameters, so walks with the same timing (the same
    number of steps) share one solver. Variables (per unit mass), stacked: ``C, V, H, S, T`` (each ``(3, K)``):
    CoM [m], CoM velocity [m/s], angular momentum / m [m²/s], ``Σ f / m`` [m/s²], ``κ̇ / m`` [m²/s²]; then
    ``A (3, n)``: force / m [m/s²] of the ``n`` loaded corner slots, slot ``(k * 2 + foot) * 4 + corner``.
    ``S`` and ``T`` are lifted (defined by equality constraints) so that the Hessian stays sparse.
    """

    def __init__(self, contact: np.ndarray, dt: float, cfg: CentroidalSettings) -> None:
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
        L_dot = S - cs.repmat(cs.DM([0.0, 0.0, g]), 1, K)  # l̇ / m
        constraints = _constraints(C, V, H, S, T, A, A24, A_full, P_full, L_dot, sum8, dt, cfg.friction)
        n_eq = 9 * (K - 1) + 6 * K
        self.lbg = np.concatenate([np.zeros(n_eq), np.full(4 * n, -np.inf)])
        self.ubg = np.zeros(n_eq + 4 * n)
        residual = _residual(C, H, T, A, A24, A_full, L_dot, c_ref, dt, cfg)
        self.solver = _solver(x, p, residual, constraints, cfg)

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


def _constraints(C: cs.SX, V: cs.SX, H: cs.SX, S: cs.SX, T: cs.SX, A: cs.SX, A24: cs.SX, A_full: cs.SX,
                 P_full: cs.SX, L_dot: cs.SX, sum8: cs.DM, dt: float, friction: float) -> cs.SX:
    r"""The semi-implicit Euler dynamics, the lifted wrench sums and the corners' linearised friction cones.

    .. math::

        v_{k+1} - v_k = dt\, \dot l_k / m, \quad h_{k+1} - h_k = dt\, \dot\kappa_k / m, \quad
        c_{k+1} - c_k = dt\, v_{k+1}, \quad |f_x|, |f_y| \le \tfrac{\mu}{\sqrt 2} f_z
    """
    pxf = cs.mtimes(sum8, cs.reshape(cs.cross(P_full, A_full), 24, A24.shape[1]))  # Σ p × f / m
    dyn = cs.vertcat(  # semi-implicit Euler
        V[:, 1:] - V[:, :-1] - dt * L_dot[:, :-1],
        H[:, 1:] - H[:, :-1] - dt * T[:, :-1],
        C[:, 1:] - C[:, :-1] - dt * V[:, 1:],
    )
    lifted = cs.vertcat(S - cs.mtimes(sum8, A24), T - pxf + cs.cross(C, S))
    mu = friction / math.sqrt(2.0)
    fric = cs.vertcat(
        A[0, :] - mu * A[2, :], -A[0, :] - mu * A[2, :], A[1, :] - mu * A[2, :], -A[1, :] - mu * A[2, :]
    )
    return cs.vertcat(cs.vec(dyn), cs.vec(lifted), cs.vec(fric))


def _residual(C: cs.SX, H: cs.SX, T: cs.SX, A: cs.SX, A24: cs.SX, A_full: cs.SX, L_dot: cs.SX, c_ref: cs.SX,
              dt: float, cfg: CentroidalSettings) -> cs.SX:
    """The weighted residual r whose ‖r‖² is the objective (momentum, force rates, CoM tracking, CoP spread)."""
    K = A24.shape[1]
    dA = A24[:, 1:] - A24[:, :-1]
    spread_op = cs.sparsify(cs.DM(np.eye(12) - np.kron(np.full((_CORNERS, _CORNERS), 1 / _CORNERS), np.eye(3))))
    spread = cs.mtimes(spread_op, cs.reshape(A_full, 12, 2 * K))  # corner minus sole mean, per sole
    return cs.vertcat(
        math.sqrt(dt * cfg.w_angular_momentum) * cs.vec(H),
        math.sqrt(cfg.w_force_rate / dt) * cs.vec(dA),
        math.sqrt(dt * cfg.w_linear_rate) * cs.vec(L_dot),
        math.sqrt(dt * cfg.w_angular_rate) * cs.vec(T),
        math.sqrt(dt * cfg.w_com) * cs.vec(C - c_ref),
        math.sqrt(dt * cfg.w_cop_center) * cs.vec(spread),
        math.sqrt(dt * cfg.w_tangential) * cs.vec(A[0:2, :]),
    )


def _solver(x: cs.SX, p: cs.SX, residual: cs.SX, constraints: cs.SX, cfg: CentroidalSettings) -> cs.Function:
    """IPOPT on ‖r‖² with the exact Lagrangian Hessian, the objective's part 2 RᵀR computed once.

    r is affine in x, so the objective's Hessian is a constant; casadi's own Hessian of ‖r‖² (AD with star
    colouring over all variables) was the largest part of the build.
    """
    R = cs.Function("residual_jacobian", [x, p], [cs.jacobian(residual, x)])(0, 0)
    lam_f, lam_g = cs.SX.sym("lam_f"), cs.SX.sym("lam_g", constraints.numel())
    hess = cs.triu(lam_f * cs.SX(2.0 * cs.mtimes(R.T, R)) + cs.hessian(cs.dot(lam_g, constraints), x)[0])
    lagrangian_hessian = cs.Function(
        "lagrangian_hessian", [x, p, lam_f, lam_g], [hess], ["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"]
    )
    return cs.nlpsol(
        "centroidal",
        "ipopt",
        {"x": x, "p": p, "f": cs.sumsqr(residual), "g": constraints},
        {"ipopt": cfg.ipopt_options(), "print_time": False, "hess_lag": lagrangian_hessian},
    )
