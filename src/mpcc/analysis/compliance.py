r"""Compliance of the dual-arm system for a given joint stiffness.

Two answers, and how far apart they are:

* :func:`model_compliance` — the paper's realised compliance (eq. 50),
  :math:`C_{real} = G^+ \beta C_j \beta^T (G^+)^T`, a property of its virtual-robot model;
* :func:`true_compliance` — the compliance of the real closed chain (``physics.md``). With
  z = [θ; X_o], N a basis of the null space of A = [β_o, −G_o] (the motions the grasp
  allows) and K = blkdiag(K_j, 0):

  .. math:: C_{true} = P N (N^T K N)^{-1} N^T P^T,

  infinite (``None``) when :math:`N^T K N` is singular; the dimension of its null space is
  the number of *zero-stiffness modes*, motions of the closed chain that nothing resists.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mpcc.linalg import RANK_RTOL, null_space, pinv, sym
from mpcc.models.system import ChainMatrices
from mpcc.types import Matrix


@dataclass(frozen=True)
class TrueCompliance:
    """The compliance of the real closed chain.

    Attributes:
        C: ``(nl, nl)`` compliance at the controlled points, or ``None`` when a motion of
            the closed chain meets no stiffness.
        zero_stiffness_modes: Number of independent free motions (0 when C is finite).
        negative_stiffness_modes: Number of motions with negative stiffness (an
            indefinite K_j: the equilibrium is unstable although C is finite).
        N: Basis of the allowed motions of z = [θ; X_o], ``(m + l, d)``.
        stiffness_eigenvalues: Eigenvalues of the generalized stiffness NᵀKN, ascending,
            ``(d,)``.
        free_modes_move_points: Whether some free motion moves a controlled point
            (``None`` when there is no free motion). When it does not, loads at the
            points do no work on the free motions: the points' displacement is still
            determined although the posture is not.
        C_stiff: With free motions that leave every point still, the points' compliance
            over the resisted motions, ``(nl, nl)``; ``None`` otherwise (and when C is
            finite, where it would equal C).
    """

    C: Matrix | None
    zero_stiffness_modes: int
    negative_stiffness_modes: int
    N: Matrix
    stiffness_eigenvalues: np.ndarray
    free_modes_move_points: bool | None = None
    C_stiff: Matrix | None = None

    @property
    def C_points(self) -> Matrix | None:
        """The controlled points' compliance: C, or, when the only free motions leave the
        points still, :attr:`C_stiff`; None when it is unbounded."""
        return self.C if self.C is not None else self.C_stiff


def model_compliance(mats: ChainMatrices, C_j: Matrix) -> Matrix:
    r"""The paper's realised multi-object compliance (eq. 50), ``(nl, nl)``.

    Args:
        C_j: Joint compliance ``(m, m)``; for a stiffness, pass its pseudo-inverse
            (the paper's eq. 40 read backwards).
    """
    g_pinv = pinv(mats.G)
    return sym(g_pinv @ mats.beta @ C_j @ mats.beta.T @ g_pinv.T)


def joint_compliance(K_j: Matrix, rtol: float = RANK_RTOL) -> Matrix:
    """C_j = K_j⁺, the joint compliance of a (possibly singular) symmetric stiffness."""
    w, u = np.linalg.eigh(sym(K_j))
    top = max(float(np.abs(w).max()), 0.0)
    inv = np.where(np.abs(w) > rtol * top, 1.0 / np.where(w == 0, 1.0, w), 0.0)
    return sym((u * inv) @ u.T)


def allowed_motions(mats: ChainMatrices, rtol: float = RANK_RTOL) -> Matrix:
    """Orthonormal basis N of the motions z = [θ; X_o] that the grasp allows, ``(m+l, d)``."""
    return null_space(mats.A, rtol)


def true_compliance(mats: ChainMatrices, K_j: Matrix, rtol: float = RANK_RTOL) -> TrueCompliance:
    r"""The true compliance of the closed chain with joint stiffness ``K_j`` ``(m, m)``.

    An eigenvalue :math:`\kappa_i` of :math:`N^T K N` counts as zero when
    :math:`|\kappa_i| \le \mathrm{rtol}\cdot\max(\max_i|\kappa_i|, \|K_j\|_2)`, and as
    negative below minus that.
    """
    m, l = mats.n_joints, mats.task_dim
    N = allowed_motions(mats, rtol)
    K = np.zeros((m + l, m + l))
    K[:m, :m] = sym(K_j)
    KN = sym(N.T @ K @ N)
    kappa, V = np.linalg.eigh(KN)
    scale = max(float(np.abs(kappa).max(initial=0.0)), float(np.linalg.norm(K_j, 2)))
    tol = rtol * scale
    free = np.abs(kappa) <= tol if scale > 0 else np.ones_like(kappa, dtype=bool)
    zero = int(np.count_nonzero(free))
    negative = int(np.count_nonzero(kappa < -tol))
    PN = mats.P @ N
    if zero:
        # Does a free motion move a controlled point? (relative to how much motions do)
        seen = float(np.linalg.norm(PN @ V[:, free], 2))
        moves = seen > 1e-6 * max(float(np.linalg.norm(PN, 2)), 1e-300)
        C_stiff = None
        if not moves:
            W = PN @ V[:, ~free]
            C_stiff = sym((W / kappa[~free]) @ W.T)
        return TrueCompliance(None, zero, negative, N, kappa, moves, C_stiff)
    C = sym(PN @ np.linalg.solve(KN, PN.T))
    return TrueCompliance(C, 0, negative, N, kappa)


def grasp_stiffness(beta_o: Matrix, G_o: Matrix, K_j: Matrix) -> Matrix:
    r"""Classical grasp stiffness :math:`K_o = G_o^T (\beta_o K_j^{-1} \beta_o^T)^{-1} G_o`.

    The object-only special case of :func:`true_compliance` for an invertible K_j (the
    formula of SynGrasp with rigid contacts, :math:`C_c = 0`), ``(l, l)``.
    """
    return sym(G_o.T @ np.linalg.solve(beta_o @ np.linalg.solve(K_j, beta_o.T), G_o))
