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

import numpy as np
from numba import njit

from mpcc.control import kernels as kn
from mpcc.control.kernel_slots import W_KS, W_M, W_QS, matrix_view
from mpcc.control.layout import key_cache_on_layout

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


@njit(cache=True, error_model="numpy")
def _resisted(ip, ws, d, k_norm, rtol, C):  # type: ignore[no-untyped-def]
    """Where :math:`N^T K_j N` is singular: its free modes, and whether the points'
    compliance over the resisted motions is finite (the free modes leave the points
    still, no negative mode), then written into ``C``; as
    :func:`mpcc.analysis.compliance.true_compliance`."""
    m = ip[kn.I_M1] + ip[kn.I_M2]
    nint = ip[kn.I_NINT]
    nl = C.shape[0]
    Ks = matrix_view(ws, ip, W_KS, m, m)[:d, :d].copy()
    kappa, V = np.linalg.eigh(Ks)
    tol = rtol * max(np.abs(kappa).max(), k_norm)
    free = np.abs(kappa) <= tol
    n_free = int(np.sum(free))
    if np.any(kappa < -tol) or n_free == 0:
        return n_free, False
    QS = matrix_view(ws, ip, W_QS, m, m)[:, nint:].copy()
    M = matrix_view(ws, ip, W_M, nl, m)
    YV = (M @ QS) @ V  # the points' motion along each mode (nl, d)
    seen = np.sqrt(np.sum(YV[:, free] ** 2))  # Frobenius norms: within sqrt(d) of the 2-norms
    if seen > 1e-6 * max(np.sqrt(np.sum(YV**2)), 1e-300):
        return n_free, False
    C[:, :] = 0.0
    for k in range(d):
        if not free[k]:
            for i in range(nl):
                for j in range(nl):
                    C[i, j] += YV[i, k] * YV[j, k] / kappa[k]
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
        w = np.linalg.eigvalsh(K)
        out[n, 3], out[n, 4] = w[0], w[-1]
        # the stiffness kernels only read M_θ and β_o: the kinematics hold for C_true
        if kn.true_compliance(ip, fp, ws, K, C):
            err = _block_error_max(C, C_star, l)
            out[n, 1] = 1.0
            out[n, 2] = err
            ok = err <= REALISED_RTOL if paper else status == kn.OK
        else:
            free, finite = _resisted(ip, ws, d, max(abs(w[0]), abs(w[-1])), rtol, C)
            out[n, 5] = free
            ok = status == kn.OK and not paper
            if finite:
                err = _block_error_max(C, C_star, l)
                out[n, 1] = 1.0
                out[n, 2] = err
                ok = err <= REALISED_RTOL if paper else ok
        out[n, 0] = 1.0 if ok else 0.0


key_cache_on_layout(globals())  # a kernel compiled for another layout is never loaded
