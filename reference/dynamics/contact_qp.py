"""The contact-wrench QP of :mod:`reference.dynamics.contact_wrench`: its matrices and its solvers.

One QP per trajectory, block-diagonal over the samples (the formulation is in ``contact_wrench``'s module
docstring): solved sample by sample with a dense active-set solver (daqp, the default) or as one sparse
problem (OSQP, Clarabel), all through qpsolvers.
"""

from __future__ import annotations

import math
import warnings
from typing import Protocol

import numpy as np
import qpsolvers
import scipy.sparse as sp

__all__ = ["DENSE_SOLVERS", "ContactQpSettings", "solve_contact_qp"]

_CORNERS = 4
_NF = 2 * _CORNERS * 3  # force variables per sample (both feet, full layout)
_FACETS = 8  # facets of the inner friction pyramid per corner
_NVAR = _NF + 6  # plus the residual slack s (6)
#: qpsolvers backends that take dense matrices: the samples are then solved one by one.
DENSE_SOLVERS = ("daqp", "quadprog", "proxqp")


class ContactQpSettings(Protocol):
    """What the QP reads of :class:`~reference.dynamics.contact_wrench.ContactWrenchConfig`."""

    friction: float
    force_weight: float
    cop_weight: float
    moment_weight: float
    residual_weight: float
    solver: str
    eps_abs: float
    eps_rel: float
    max_iter: int


#: Non-zeros of ``[r]×``: (row, column, component of r, sign).
_SKEW_ENTRIES = ((0, 1, 2, -1.0), (0, 2, 1, 1.0), (1, 0, 2, 1.0), (1, 2, 0, -1.0), (2, 0, 1, -1.0), (2, 1, 0, 1.0))


def solve_contact_qp(
    config: ContactQpSettings,
    contact: np.ndarray,
    wrench: np.ndarray,
    lever: np.ndarray,
    G: np.ndarray,
    weight: float,
    half_length: float,
) -> np.ndarray:
    """Solve the block-diagonal QP; return the normalised foot forces ``(T, 2, 12)`` (zeros out of contact).

    Args:
        config: Weights, friction, OSQP settings.
        contact: ``(T, 2)`` feet in contact.
        wrench: ``(T, 6)`` the base wrench the contacts must supply, at the reference point, world axes.
        lever: ``(T, 2, 4, 3)`` reference point → corner [m].
        G: ``(T, 2, 6, 12)`` corner forces → foot wrench at the sole centre.
        weight: ``m g`` [N].
        half_length: Half the sole length [m], the moment scale ``ℓ``.

    Variables per sample (full layout): 24 corner forces ``f/(m g)`` (left corners, right corners; x, y, z
    each), then ``s+`` (6) and ``s-`` (6); a foot out of contact has its force variables and friction rows
    removed. Rows: 6 dynamics equalities per sample; 4 friction rows per loaded corner and 12 ``-s <= 0``.
    """
    T = len(contact)
    var = np.arange(T)[:, None] * _NVAR + np.arange(_NVAR)  # (T, 36)
    fvar = var[:, :_NF].reshape(T, 2, 3 * _CORNERS)
    keep = np.ones((T, _NVAR), dtype=bool)
    keep[:, :_NF] = np.repeat(contact, 3 * _CORNERS, axis=1)
    keep = keep.ravel()
    col = np.cumsum(keep) - 1  # full layout → kept variable
    P = _objective(config, contact, G / half_length, fvar, var[:, _NF:], col)
    Aeq, beq = _dynamics_rows(contact, wrench, lever, fvar, var[:, _NF:], col, weight, half_length)
    Gin = _friction_rows(config, fvar.reshape(T, 2, _CORNERS, 3)[contact].reshape(-1, 3), col)
    qvec, h = np.zeros(P.shape[0]), np.zeros(Gin.shape[0])
    if config.solver in DENSE_SOLVERS:
        x = _solve_dense(config, P, qvec, Gin, h, Aeq, beq, keep.reshape(T, _NVAR).sum(axis=1), contact)
    else:
        x = _solve_sparse(config, P, qvec, Gin, h, Aeq, beq, T)
    full = np.zeros(T * _NVAR)
    full[keep] = x
    return full.reshape(T, _NVAR)[:, :_NF].reshape(T, 2, 3 * _CORNERS)


def _objective(config: ContactQpSettings, contact: np.ndarray, G_scaled: np.ndarray, fvar: np.ndarray,
               svar: np.ndarray, col: np.ndarray) -> sp.csc_matrix:
    r"""The QP's Hessian over the kept variables: per loaded foot and per residual slack.

    .. math:: P_{foot} = 2 w_{spread} (I - \tfrac14 \mathbf{1}\mathbf{1}^T \otimes I_3)
              + 2 w_{moment} B^T B + 2 \varepsilon I

    with :math:`B` the moment rows of ``G_scaled`` (``G / ℓ``); each slack weighs ``residual_weight``.
    """
    T, n = len(contact), int(col[-1]) + 1
    B = G_scaled[:, :, 3:6]
    spread = np.eye(12) - np.kron(np.full((_CORNERS, _CORNERS), 1.0 / _CORNERS), np.eye(3))
    block = 2.0 * config.moment_weight * np.einsum("tski,tskj->tsij", B, B)
    block += 2.0 * config.cop_weight * spread + 2.0 * config.force_weight * np.eye(12)
    block = block[contact]  # (L, 12, 12)
    fv = fvar[contact]  # (L, 12)
    return sp.csc_matrix(
        (
            np.concatenate([block.ravel(), np.full(6 * T, config.residual_weight)]),
            (
                np.concatenate([np.repeat(col[fv], 12, axis=1).ravel(), col[svar.ravel()]]),
                np.concatenate([np.tile(col[fv], (1, 12)).ravel(), col[svar.ravel()]]),
            ),
        ),
        shape=(n, n),
    )


def _dynamics_rows(contact: np.ndarray, wrench: np.ndarray, lever: np.ndarray, fvar: np.ndarray, svar: np.ndarray,
                   col: np.ndarray, weight: float, half_length: float) -> tuple[sp.csc_matrix, np.ndarray]:
    r"""Six equalities per sample: the corner forces and the slack supply the base wrench.

    .. math:: \sum_c \begin{bmatrix} I \\ [r_c]_\times / \ell \end{bmatrix} f_c + s^+ - s^- =
              \begin{bmatrix} f_{need} \\ m_{need} / \ell \end{bmatrix} / (m g)
    """
    T, n = len(contact), int(col[-1]) + 1
    t_idx = np.arange(T)
    cv = fvar.reshape(T, 2, _CORNERS, 3)[contact]  # (L, 4, 3) corner variables
    lv = lever[contact] / half_length  # (L, 4, 3)
    row0 = 6 * np.repeat(t_idx, 2).reshape(T, 2)[contact]  # (L,) first dynamics row of the sample
    rows = [np.broadcast_to(row0[:, None, None] + np.arange(3), cv.shape)]
    cols = [cv]
    vals = [np.ones(cv.shape)]
    for i, j, k, sign in _SKEW_ENTRIES:
        rows.append(np.broadcast_to(row0[:, None] + 3 + i, cv.shape[:2]))
        cols.append(cv[:, :, j])
        vals.append(sign * lv[:, :, k])
    rows.append(6 * t_idx[:, None] + np.arange(6))
    cols.append(svar)
    vals.append(np.ones((T, 6)))
    Aeq = sp.csc_matrix(
        (
            np.concatenate([x.ravel() for x in vals]),
            (np.concatenate([x.ravel() for x in rows]), col[np.concatenate([x.ravel() for x in cols])]),
        ),
        shape=(6 * T, n),
    )
    scale = np.array([1.0, 1.0, 1.0, 1.0 / half_length, 1.0 / half_length, 1.0 / half_length]) / weight
    return Aeq, (wrench * scale).ravel()


def _friction_rows(config: ContactQpSettings, corner_vars: np.ndarray, col: np.ndarray) -> sp.csc_matrix:
    r"""Per loaded corner the inner friction octagon, :math:`d_i \cdot f_t - \mu \cos(\pi/8) f_z \le 0`.

    The 8 directions are :math:`d_i = (\cos i\pi/4, \sin i\pi/4)`: the octagon's vertices lie on the cone,
    so it is inside it. ``corner_vars`` ``(K, 3)`` are the loaded corners' variables in the full layout.
    """
    n = int(col[-1]) + 1
    angles = np.arange(_FACETS) * (2.0 * math.pi / _FACETS)
    facet = np.stack(
        [np.cos(angles), np.sin(angles), np.full(_FACETS, -config.friction * math.cos(math.pi / _FACETS))], axis=1
    )  # (8, 3)
    K = len(corner_vars)
    fr_cols = np.broadcast_to(corner_vars[:, None, :], (K, _FACETS, 3))
    fr_vals = np.broadcast_to(facet, (K, _FACETS, 3))
    g_rows = np.repeat(np.arange(_FACETS * K), 3)
    return sp.csc_matrix((fr_vals.ravel(), (g_rows, col[fr_cols.ravel()])), shape=(_FACETS * K, n))


def _solve_dense(config: ContactQpSettings, P: sp.csc_matrix, qvec: np.ndarray, Gin: sp.csc_matrix, h: np.ndarray,
                 Aeq: sp.csc_matrix, beq: np.ndarray, counts: np.ndarray, contact: np.ndarray) -> np.ndarray:
    """The samples are independent: one small dense QP each (an active-set solver takes ~40 µs on one).

    Raises:
        RuntimeError: The solver found no solution at some sample (one line).
    """
    T = len(counts)
    c0 = np.concatenate([[0], np.cumsum(counts)])
    g0 = np.concatenate([[0], np.cumsum(_FACETS * _CORNERS * contact.sum(axis=1))])
    Pb = _dense_blocks(P, c0, c0, T)
    Ab = _dense_blocks(Aeq, 6 * np.arange(T + 1), c0, T)
    Gb = _dense_blocks(Gin, g0, c0, T)
    x = np.empty(int(c0[-1]))
    for t in range(T):
        nc, ng = counts[t], g0[t + 1] - g0[t]
        cs = slice(c0[t], c0[t + 1])
        xt = qpsolvers.solve_qp(  # contiguous copies: daqp reads the raw buffers
            np.ascontiguousarray(Pb[t, :nc, :nc]),
            qvec[cs],
            np.ascontiguousarray(Gb[t, :ng, :nc]) if ng else None,
            h[g0[t] : g0[t + 1]] if ng else None,
            np.ascontiguousarray(Ab[t, :6, :nc]),
            beq[6 * t : 6 * t + 6],
            solver=config.solver,
        )
        if xt is None:
            raise RuntimeError(f"contact_wrenches: {config.solver} found no solution at sample {t} of {T}")
        x[cs] = xt
    return x


def _dense_blocks(M: sp.spmatrix, row0: np.ndarray, col0: np.ndarray, T: int) -> np.ndarray:
    """``(T, rows, cols)`` dense diagonal blocks of a block-diagonal sparse matrix, zero-padded.

    Block ``t`` holds rows ``row0[t]:row0[t+1]`` and columns ``col0[t]:col0[t+1]``.
    """
    coo = M.tocoo()
    block = np.searchsorted(row0, coo.row, side="right") - 1
    out = np.zeros((T, int(np.diff(row0).max(initial=1)), int(np.diff(col0).max(initial=1))))
    np.add.at(out, (block, coo.row - row0[block], coo.col - col0[block]), coo.data)
    return out


def _solve_sparse(
    config: ContactQpSettings,
    P: sp.csc_matrix,
    qvec: np.ndarray,
    Gin: sp.csc_matrix,
    h: np.ndarray,
    Aeq: sp.csc_matrix,
    beq: np.ndarray,
    T: int,
) -> np.ndarray:
    """The whole block-diagonal QP in one sparse solve (OSQP, Clarabel)."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        options: dict[str, object] = {}
        if config.solver == "osqp":
            options = {
                "eps_abs": config.eps_abs,
                "eps_rel": config.eps_rel,
                "max_iter": config.max_iter,
                "polishing": True,
                "raise_error": False,
            }
        x = qpsolvers.solve_qp(P, qvec, Gin, h, Aeq, beq, solver=config.solver, verbose=False, **options)
    why = "; ".join(str(w.message) for w in caught if "OSQP exited" in str(w.message))
    if x is None or why:  # also a solve stopped at max_iter: its forces would be inaccurate
        why = why or "no status"
        raise RuntimeError(f"contact_wrenches: {config.solver} found no solution for {T} samples ({why})")
    return x
