r"""ZMP correction as a quadratic program: the smallest CoM change that puts the full-body ZMP in its supports.

Each pass of the sequential QP linearises the full-body ZMP of the current whole-body motion with respect
to a horizontal CoM offset :math:`\delta_k \in \mathbb{R}^2` at every output sample :math:`k`, solves one QP
for the whole walk (qpsolvers, OSQP), and hands the new CoM targets back to the whole-body IK, which
re-solves the walk. docs/reference.md ("ZMP correction") states the formulation; in short:

.. math::

    z_x = c_x - \frac{h f_x + \dot L_y}{f_z}, \qquad z_y = c_y - \frac{h f_y - \dot L_x}{f_z},
    \qquad f = m \ddot c + m g e_z,\quad h = c_z - z_0 .

A CoM shift :math:`\delta` with the soles, the trunk orientation and the CoM height held is realised by
the least-norm joint motion :math:`\Delta q_k = P_k \delta_k`, :math:`P_k = J_k^{+} [0; I_2; 0]` with
:math:`J_k` the stacked Jacobians (soles' positions, trunk orientation, CoM) from Pinocchio. With
:math:`D` the second difference at the output rate and :math:`A_k` the angular rows of Pinocchio's
centroidal momentum matrix, the ZMP moves, to first order, by

.. math::

    \Delta z_k = \delta_k - \frac{1}{f_{z,k}}\Big(h_k\, m\, (D\delta)_k
        + S\, A_k \sum_j D_{kj} P_j \delta_j\Big),
    \qquad S = \begin{pmatrix} 0 & 1 & 0 \\ -1 & 0 & 0 \end{pmatrix}.

The QP (one per pass, over the whole walk):

.. math::

    \min_{\delta, s \ge 0}\ \tfrac12 w_o \lVert \delta \rVert^2 + \tfrac12 w_a \lVert D \delta \rVert^2
        + \tfrac12 w_s \lVert \delta - \delta^{(i)} \rVert^2 + \tfrac12 w_\ell \lVert s \rVert^2
    \quad \text{s.t.}\quad n_e^\top z_k(\delta) \ge n_e^\top v_e + \mu - s_k\ \ \forall e \in \mathcal{P}_k,
    \quad \lvert \delta - \delta^{(i)} \rvert \le r,

with :math:`n_e` the inward normal of edge :math:`e` of sample :math:`k`'s support polygon,
:math:`\mu` the margin, :math:`r` the trust region of one pass and :math:`s` a slack, heavily weighted, so
that a sample no CoM shift can fix does not make the QP infeasible (a squared slack keeps the problem
strongly convex, which OSQP solves in far fewer iterations than with an L1 slack).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
import qpsolvers
import scipy.sparse as sp

from biped.core.kinematics import RobotKinematics
from reference.walk.signals import second_difference_matrix

__all__ = ["ZmpLinearisation", "linearise_zmp", "solve_zmp_qp"]

_S = np.array([[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])  # angular momentum rate -> ZMP numerator (L̇_y, -L̇_x)


@dataclass(frozen=True)
class ZmpLinearisation:
    """The first-order map from CoM offsets ``δ (n, 2)`` to full-body ZMP changes, flattened ``[δ_0x, δ_0y, ...]``.

    Attributes:
        L: ``(2n, 2n)`` sparse sensitivity ``∂z / ∂δ``.
    """

    L: sp.csr_matrix


def linearise_zmp(
    kin: RobotKinematics,
    q: np.ndarray,
    p_world_com: np.ndarray,
    f_world: np.ndarray,
    dt: float,
    ground_z: float = 0.0,
) -> ZmpLinearisation:
    """Linearise the full-body ZMP along a walk (see the module docstring).

    Args:
        kin: The robot's Pinocchio model.
        q: ``(n, nq)`` Pinocchio configurations at the output samples.
        p_world_com: ``(n, 3)`` CoM [m].
        f_world: ``(n, 3)`` total contact force ``m c̈ + m g e_z`` [N].
        dt: Output sample period [s].
        ground_z: Floor height [m].
    """
    model, data = kin.model, kin.data
    n, nv = len(q), model.nv
    m = kin.mass
    P = np.empty((n, nv, 2))
    A_ang = np.empty((n, 3, nv))
    fids = [kin.foot_frame_ids[s] for s in ("left", "right")]
    J = np.zeros((n, 12, nv))
    J[:, 3:6, 3:6] = np.eye(3)  # trunk orientation: the free flyer's angular velocity (local frame)
    world = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    for k in range(n):
        pin.computeJointJacobians(model, data, q[k])
        pin.updateFramePlacements(model, data)
        J[k, 0:3] = pin.getFrameJacobian(model, data, fids[0], world)[:3]
        J[k, 6:9] = pin.getFrameJacobian(model, data, fids[1], world)[:3]
        J[k, 9:12] = pin.jacobianCenterOfMass(model, data, q[k], False)
        A_ang[k] = pin.computeCentroidalMap(model, data, q[k])[3:6]
    # least-norm motion for a unit CoM x / y shift, the rest held: P = Jᵀ (J Jᵀ)⁻¹ [e_9 e_10] (batched)
    JJt = np.einsum("kiv,kjv->kij", J, J) + 1e-9 * np.eye(12)
    rhs = np.zeros((n, 12, 2))
    rhs[:, 9, 0] = rhs[:, 10, 1] = 1.0
    P[:] = np.einsum("kiv,kic->kvc", J, np.linalg.solve(JJt, rhs))
    D = second_difference_matrix(n, dt)
    h = p_world_com[:, 2] - ground_z
    fz = f_world[:, 2]
    # angular term: ΔL̇_k = A_k Σ_j D_kj P_j δ_j  ->  block (k, j) = -S A_k P_j D_kj / f_z,k
    SA = np.einsum("ij,kjv->kiv", _S, A_ang)  # (n, 2, nv)
    Dc = D.tocoo()
    blocks = -np.einsum("kiv,kvc->kic", SA[Dc.row], P[Dc.col]) * (Dc.data / fz[Dc.row])[:, None, None]
    rows = (2 * Dc.row[:, None, None] + np.arange(2)[None, :, None]).repeat(2, axis=2)
    cols = (2 * Dc.col[:, None, None] + np.arange(2)[None, None, :]).repeat(2, axis=1)
    L_ang = sp.csr_matrix((blocks.ravel(), (rows.ravel(), cols.ravel())), shape=(2 * n, 2 * n))
    # linear term: δ - h m (D δ) / f_z, per axis
    scale = sp.diags(h * m / fz)
    L_lin = sp.kron(sp.identity(n) - scale @ D, sp.identity(2))
    return ZmpLinearisation(L=(L_lin + L_ang).tocsr())


def solve_zmp_qp(
    lin: ZmpLinearisation,
    zmp: np.ndarray,
    delta: np.ndarray,
    normals: np.ndarray,
    offsets: np.ndarray,
    dt: float,
    *,
    margin: float,
    offset_weight: float,
    acceleration_weight: float,
    step_weight: float,
    slack_weight: float,
    trust_region: float,
) -> np.ndarray:
    """One QP of the sequential correction: the new CoM offsets ``(n, 2)`` [m].

    Args:
        lin: The ZMP's linearisation at the current motion.
        zmp: ``(n, 2)`` current full-body ZMP [m].
        delta: ``(n, 2)`` current CoM offsets from the walk plan [m].
        normals: ``(n, k, 2)`` inward unit normals of each sample's support polygon edges.
        offsets: ``(n, k)`` ``n_e · v_e`` of each edge [m] (inside: ``n_e · z >= offset``).
        dt: Output sample period [s].
        margin: ZMP margin inside the polygons [m].
        offset_weight: Weight of ``‖δ‖²`` [1/m²].
        acceleration_weight: Weight of ``‖Dδ‖²`` [s⁴/m²].
        step_weight: Weight of ``‖δ − δ_current‖²`` [1/m²].
        slack_weight: Weight of the squared constraint slack ``‖s‖²`` [1/m²].
        trust_region: Largest change of one offset per pass [m].

    Raises:
        ValueError: A non-finite ZMP, offset or polygon (one line naming it).
        RuntimeError: OSQP found no solution (one line).
    """
    for name, arr in (("zmp", zmp), ("delta", delta), ("normals", normals), ("offsets", offsets)):
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"ZMP QP: {name} has non-finite values")
    n, k = offsets.shape
    nd = 2 * n
    D2 = sp.kron(second_difference_matrix(n, dt), sp.identity(2)).tocsr()
    d0 = delta.ravel()
    P_dd = (offset_weight + step_weight) * sp.identity(nd) + acceleration_weight * (D2.T @ D2)
    P = sp.block_diag([P_dd, slack_weight * sp.identity(n)], format="csc")
    q = np.concatenate([-step_weight * d0, np.zeros(n)])
    # n_e · (z + L (δ − δ0)) >= off + margin − s   <=>   −n_e L δ − s <= n_e · (z − L δ0) − off − margin
    rows = np.repeat(np.arange(n * k), 2)
    cols = 2 * np.repeat(np.arange(n), 2 * k) + np.tile([0, 1], n * k)
    N = sp.csr_matrix((normals.reshape(-1), (rows, cols)), shape=(n * k, nd))
    NL = N @ lin.L
    Sel = sp.csr_matrix((np.ones(n * k), (np.arange(n * k), np.repeat(np.arange(n), k))), shape=(n * k, n))
    G = sp.hstack([-NL, -Sel], format="csc")
    z = zmp.ravel()
    h = N @ z - NL @ d0 - offsets.ravel() - margin
    lb = np.concatenate([d0 - trust_region, np.zeros(n)])
    ub = np.concatenate([d0 + trust_region, np.full(n, np.inf)])
    settings = {"eps_abs": 1e-4, "eps_rel": 1e-4, "max_iter": 4000, "polishing": False, "raise_error": False}
    x = qpsolvers.solve_qp(P, q, G, h, lb=lb, ub=ub, solver="osqp", verbose=False, **settings)
    if x is None or not np.all(np.isfinite(x)):
        raise RuntimeError(f"ZMP QP ({n} samples, {n * k} half-planes): OSQP found no solution")
    return x[:nd].reshape(n, 2)
