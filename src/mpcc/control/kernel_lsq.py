r"""The compiled ``exact`` least squares, for the ticks where C* cannot be realised.

The compiled twin of :func:`mpcc.methods.psd_least_squares.psd_least_squares` (the
reference; ``tests/test_psd_least_squares.py`` holds them equal) lifted to the joint
stiffness as :class:`mpcc.methods.ExactMethod` does. With the point map on the allowed
motions :math:`A = M_\theta(I - \Pi_{int})` ``(nl, m)`` and its SVD
:math:`A = U\Sigma W^T` of rank r,

.. math::

   K_j = W_r X^{-1} W_r^T + k_p\,(I - \Pi_{int} - W_rW_r^T) + k_{int}\,\Pi_{int},

with X the closed-form optimum of :math:`\min_{X\succeq\epsilon I}
\|D(U_r\Sigma_r X\Sigma_rU_r^T - C^*)D\|_F` and, by default,
:math:`k_p = k_{int}` = the geometric mean of the eigenvalues of :math:`X^{-1}`.
Where A has full row rank the same K_j is the closed form of
:mod:`mpcc.control.algebra` (X is then :math:`\Sigma^{-1}U^TC^*U\Sigma^{-1}`).

:func:`lsq_exact_stiffness` first tries :func:`mpcc.control.kernel_lsq_schur.schur_stiffness`
(no SVD, no eigensolver: the usual case, A of full rank m − n_int and the bound not
binding, both certified) and takes the general path here (two SVDs, the projection on the
cone) only where that declines.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from mpcc.control.kernel_lsq_schur import lsq_workspace_size, schur_stiffness
from mpcc.control.layout import key_cache_on_layout
from mpcc.control.linalg_nb import Arr, cholesky, frobenius, lower_inverse


@njit(cache=True, error_model="numpy")
def lsq_task_compliance(B: Arr, C_star: Arr, D: Arr, eps: float) -> Arr:
    r"""X ``(r, r)``: the optimum of :math:`\min_{X\succeq\epsilon I}\|D(BXB^T - C^*)D\|_F`
    for B ``(nl, r)`` of full column rank, D ``(nl,)`` positive."""
    nl, r = B.shape
    DB = np.empty((nl, r))
    Ct = np.empty((nl, nl))
    for i in range(nl):
        for j in range(r):
            DB[i, j] = D[i] * B[i, j]
        for j in range(nl):
            Ct[i, j] = D[i] * C_star[i, j] * D[j]
    Ut, St, Vt = np.linalg.svd(DB, full_matrices=False)
    Utt = np.ascontiguousarray(Ut.T)
    shifted = Utt @ (Ct @ Ut)
    for i in range(r):
        shifted[i, i] -= eps * St[i] * St[i]
    lam, W = np.linalg.eigh(0.5 * (shifted + shifted.T))
    for c in range(r):
        w = math.sqrt(max(lam[c], 0.0))
        for i in range(r):
            W[i, c] *= w
    F = np.ascontiguousarray(Vt.T)
    for c in range(r):
        for i in range(r):
            F[i, c] /= St[c]
    G = F @ W
    X = G @ np.ascontiguousarray(G.T)
    for i in range(r):
        X[i, i] += eps
    return 0.5 * (X + X.T)


@njit(cache=True, error_model="numpy")
def lsq_exact_stiffness(
    A: Arr,
    Qi: Arr,
    C_star: Arr,
    D: Arr,
    posture: float,
    internal: float,
    rtol: float,
    c_norm: float = 0.0,
) -> tuple[Arr, float, float, int]:
    """``exact``'s K_j ``(m, m)`` N·m/rad through the least squares (module docstring).

    Args:
        A: Point map on the allowed motions ``(nl, m)``.
        Qi: Orthonormal basis of the internal directions ``(m, n_int)``.
        C_star: Desired compliance ``(nl, nl)``.
        D: Residual scaling ``(nl,)`` (:func:`mpcc.methods.exact.coordinate_scaling`).
        posture, internal: k_p and k_int, N·m/rad; NaN for the task scale.
        rtol: Relative rank tolerance on A's singular values.
        c_norm: :math:`\\|C^*\\|_2` when the caller keeps it (its largest singular value,
            for the floor :math:`\\epsilon`); 0: computed here (an SVD).

    Returns:
        K_j, k_p, k_int and the rank r of A.
    """
    nl, m = A.shape
    L, Li = np.zeros((nl, nl)), np.zeros((nl, nl))
    if cholesky(C_star, nl, L):
        lower_inverse(L, nl, Li)
        logdet = 0.0
        for i in range(nl):
            logdet += 2.0 * math.log(L[i, i])
        K = np.empty((m, m))
        bound = c_norm if c_norm > 0.0 else frobenius(C_star, nl, nl)
        work = np.empty(lsq_workspace_size(nl, m))
        piv = np.empty(m, dtype=np.int64)
        nint = Qi.shape[1]
        Qc = np.ascontiguousarray(Qi) if nint else np.zeros((m, 1))
        ok, kp, ki = schur_stiffness(
            A,
            Qc,
            nint,
            np.ascontiguousarray(Li.T) @ Li,
            Li,
            logdet,
            D,
            posture,
            internal,
            rtol,
            bound,
            work,
            piv,
            K,
        )
        if ok:
            return K, kp, ki, m - nint
    return lsq_general_stiffness(A, Qi, C_star, D, posture, internal, rtol, c_norm)


@njit(cache=True, error_model="numpy")
def lsq_general_stiffness(
    A: Arr,
    Qi: Arr,
    C_star: Arr,
    D: Arr,
    posture: float,
    internal: float,
    rtol: float,
    c_norm: float = 0.0,
) -> tuple[Arr, float, float, int]:
    """:func:`lsq_exact_stiffness` by the SVD of A, the closed form of
    :func:`lsq_task_compliance` and the eigen-decomposition of X (any rank, the bound
    binding or not; arguments and result as there)."""
    m = A.shape[1]
    U, s, Wt = np.linalg.svd(A, full_matrices=False)
    r = 0
    for i in range(s.size):
        if s[i] > rtol * s[0]:
            r += 1
    B = np.ascontiguousarray(U[:, :r]) * s[:r]
    norm = c_norm if c_norm > 0.0 else np.linalg.norm(C_star, 2)
    eps = 1e-9 * norm / (s[0] * s[0])
    X = lsq_task_compliance(B, C_star, D, eps)
    lam, V = np.linalg.eigh(X)
    scale = math.exp(-np.mean(np.log(lam)))
    kp = scale if math.isnan(posture) else posture
    ki = scale if math.isnan(internal) else internal
    W1 = np.ascontiguousarray(Wt[:r].T)  # (m, r)
    Wr = W1 @ V  # X⁻¹ = V Λ⁻¹ Vᵀ
    K = (Wr / lam) @ np.ascontiguousarray(Wr.T) - kp * (W1 @ np.ascontiguousarray(W1.T))
    if Qi.shape[1]:
        K += (ki - kp) * (Qi @ np.ascontiguousarray(Qi.T))
    for i in range(m):
        K[i, i] += kp
    return 0.5 * (K + K.T), kp, ki, r


__all__ = ["lsq_exact_stiffness", "lsq_general_stiffness", "lsq_task_compliance"]


key_cache_on_layout(globals())  # a kernel compiled for another layout is never loaded
