r"""Per-sample figures of a method at closed postures, in one compiled loop.

At each posture the kernels of :mod:`mpcc.control.kernels` give the method's K_j
(``exact``: the closed form where C* is realisable, its weighted least squares elsewhere,
as :class:`mpcc.ExactMethod`; ``paper``: :class:`mpcc.PaperMethod`) and the true
compliance :math:`C = P N (N^T K_j N)^{-1} N^T P^T` of the closed chain. Per sample:

* ``realisable``: ``exact``: the point map has full row rank (C* is met exactly);
  ``paper``: C_true meets every block of C* within :data:`REALISED_RTOL`;
* ``bounded``: the controlled points' compliance is finite: :math:`N^T K_j N` is
  positive definite (Cholesky pivots above rtol), or its free modes leave the points
  still and none is negative, and the compliance over the resisted motions is used (as
  :attr:`mpcc.Solution.C_points`);
* ``error_max``: :math:`\max_i \|C_{ii} - C^*_{ii}\|_F / \|C^*_{ii}\|_F` over the blocks
  (NaN where unbounded);
* ``k_min``, ``k_max``: K_j's extreme eigenvalues, N·m/rad;
* ``free_modes``: eigenvalues :math:`\kappa` of :math:`N^T K_j N` with
  :math:`|\kappa| \le \mathrm{rtol}\max(\max|\kappa|, \|K_j\|_2)` (0 where it is positive definite).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from mpcc.control import kernels as kn
from mpcc.control.kernel_slots import W_KS, W_M, W_QS, matrix_view
from mpcc.control.layout import key_cache_on_layout
from mpcc.control.linalg_nb import FASTMATH, jacobi_eigh
from mpcc.sweep.symeig import extreme_eigenvalues

REALISED_RTOL = 1e-6
"""Largest block error that counts as C* met (``paper``'s ``realisable``)."""
FIELDS = ("realisable", "bounded", "error_max", "k_min", "k_max", "free_modes")
"""The per-method columns, in the order of :func:`evaluate_batch`'s output."""


@njit(cache=True, error_model="numpy")
def _block_error_max(C: np.ndarray, Cs: np.ndarray, l: int) -> float:
    worst = 0.0
    for b in range(C.shape[0] // l):
        num = 0.0
        den = 0.0
        for i in range(b * l, (b + 1) * l):
            for j in range(b * l, (b + 1) * l):
                num += (C[i, j] - Cs[i, j]) ** 2
                den += Cs[i, j] ** 2
        worst = max(worst, np.sqrt(num / den))
    return worst


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def _resisted(ip, ws, d, k_norm, rtol, C, work):  # type: ignore[no-untyped-def]
    """Where :math:`N^T K_j N` is singular: its free modes, and whether the points'
    compliance over the resisted motions is finite (the free modes leave the points
    still, no negative mode), then written into ``C``; as
    :func:`mpcc.analysis.compliance.true_compliance`. ``work`` ``(2m + 2 + nl, max(m, nl))`` is
    scratch; the eigen-decomposition is by Jacobi rotations (:func:`jacobi_eigh`)."""
    m = ip[kn.I_M1] + ip[kn.I_M2]
    nint = ip[kn.I_NINT]
    nl = C.shape[0]
    Ks = matrix_view(ws, ip, W_KS, m, m)
    S = work[:m]
    V = work[m : 2 * m]
    kappa = work[2 * m]
    free = work[2 * m + 1]
    YV = work[2 * m + 2 : 2 * m + 2 + nl]
    for i in range(d):
        for j in range(d):
            S[i, j] = Ks[i, j]
    jacobi_eigh(S, d, V, kappa)
    top = k_norm
    for k in range(d):
        top = max(top, abs(kappa[k]))
    tol = rtol * top
    n_free = 0
    negative = False
    for k in range(d):
        free[k] = 1.0 if abs(kappa[k]) <= tol else 0.0
        n_free += int(free[k])
        negative = negative or kappa[k] < -tol
    if negative or n_free == 0:
        return n_free, False
    QS = matrix_view(ws, ip, W_QS, m, m)
    M = matrix_view(ws, ip, W_M, nl, m)
    # the points' motion along each mode: YV = M Q_s V (nl, d); S reused for M Q_s
    total = 0.0
    seen = 0.0  # Frobenius norms: within sqrt(d) of the 2-norms
    for i in range(nl):
        for a in range(d):
            t = 0.0
            for j in range(m):
                t += M[i, j] * QS[j, nint + a]
            S[0, a] = t
        for k in range(d):
            t = 0.0
            for a in range(d):
                t += S[0, a] * V[a, k]
            YV[i, k] = t
            total += t * t
            seen += t * t * free[k]
    if math.sqrt(seen) > 1e-6 * max(math.sqrt(total), 1e-300):
        return n_free, False
    for i in range(nl):
        for j in range(nl):
            t = 0.0
            for k in range(d):
                if free[k] == 0.0:
                    t += YV[i, k] * YV[j, k] / kappa[k]
            C[i, j] = t
    return n_free, True


@njit(cache=True, error_model="numpy")
def evaluate_batch(  # type: ignore[no-untyped-def]
    ip, fp, ws, Q, valid, paper, C_star, l, rtol, out
) -> None:
    """Fill ``out`` ``(N, 6)`` (:data:`FIELDS`) at the postures ``Q`` ``(N, m)`` where
    ``valid``; NaN / 0 elsewhere. ``C_star`` ``(nl, nl)`` is the packed C*."""
    m = Q.shape[1]
    nl = C_star.shape[0]
    d = m - ip[kn.I_NINT]
    K = np.empty((m, m))
    C = np.empty((nl, nl))
    work = np.empty((m + 4, m))
    scratch = np.empty((2 * m + 2 + nl, max(m, nl)))
    for n in range(Q.shape[0]):
        out[n, :] = np.nan
        out[n, 0] = 0.0
        out[n, 1] = 0.0
        out[n, 5] = 0.0
        if not valid[n]:
            continue
        kn.kinematics(ip, fp, ws, Q[n], paper)
        status = kn.paper_stiffness(ip, fp, ws, K) if paper else kn.exact_stiffness(ip, fp, ws, K)
        for i in range(m):
            for j in range(i):
                K[i, j] = K[j, i] = 0.5 * (K[i, j] + K[j, i])
        k_min, k_max = extreme_eigenvalues(K, m, work)
        out[n, 3], out[n, 4] = k_min, k_max
        # the stiffness kernels only read M_θ and β_o: the kinematics hold for C_true
        if kn.true_compliance(ip, fp, ws, K, C):
            err = _block_error_max(C, C_star, l)
            out[n, 1] = 1.0
            out[n, 2] = err
            ok = err <= REALISED_RTOL if paper else status == kn.OK
        else:
            free, finite = _resisted(ip, ws, d, max(abs(k_min), abs(k_max)), rtol, C, scratch)
            out[n, 5] = free
            ok = status == kn.OK and not paper
            if finite:
                err = _block_error_max(C, C_star, l)
                out[n, 1] = 1.0
                out[n, 2] = err
                ok = err <= REALISED_RTOL if paper else ok
        out[n, 0] = 1.0 if ok else 0.0


key_cache_on_layout(globals())  # a kernel compiled for another layout is never loaded
