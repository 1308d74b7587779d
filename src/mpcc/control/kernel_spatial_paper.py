r"""The compiled ``paper`` stiffness of the spatial tick, on row-oriented factorizations.

The maths of :func:`mpcc.control.kernel_paper.paper_stiffness` (the paper's eqs. 32–49,
Z = 0, SVD-free), arranged so that every loop runs along contiguous rows
(:mod:`mpcc.control.linalg_rows`). With :math:`B = W\beta` ``(T, m)`` of rank s:

1. :func:`~mpcc.control.linalg_rows.lq_pivoted` on
   :math:`[B^T; (WG)^T]` ``(m + nl, T)``, pivoting among the m rows of :math:`B^T`:
   :math:`B\Pi = Q\,[R_1; 0]` with :math:`R_1 = L^T` ``(s, m)``, and
   :math:`X^T = ((WG)^T Q)_{:, :s}` in the same pass;
2. :func:`~mpcc.control.linalg_rows.rz_lower`: :math:`R_1 = [T\ 0]\,Z^T`, so
   :math:`B^+ = \Pi Z [T^{-1}; 0]\,Q_1^T` and the paper's
   :math:`C_j = (B^+WG)\,C^*\,(B^+WG)^T = Y C^* Y^T` with
   :math:`Y = \Pi Z [E; 0]`, :math:`E = T^{-1}X` ``(s, nl)``;
3. :math:`K_j` = the eigen pseudo-inverse of C_j (eq. 49) as :math:`P\,\mathrm{diag}(\pm1)P^T`,
   :math:`P = \Pi Z [F; 0]`:

   * s ≥ nl, no cut: with :math:`H = E^TE = L_HL_H^T`,
     :math:`F = E H^{-1}L_C^{-T}` (:math:`C^* = L_CL_C^T`): :math:`K_j = Y^{+T}C^{*-1}Y^+`;
   * s < nl, no cut: :math:`S = E C^* E^T = L_SL_S^T`, :math:`F = L_S^{-T}`;
   * otherwise (a cut, or a bound that cannot prove there is none):
     :math:`S = V\Lambda V^T`, :math:`F = V|\Lambda|^{-1/2}` on the kept eigenvalues.

   "No cut" is proved as in :func:`~mpcc.control.kernel_paper._no_cut` (the condition
   of C_j's non-zero block bounded by traces, then Frobenius norms).

The rank, the cut and the status are those of the planar kernel; tests/test_spatial_tick.py
holds K_j and τ equal to the library's (1e-7 relative).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from mpcc.control.kernel_paper import _gram_frobenius, _no_cut
from mpcc.control.kernel_slots import (
    F_C,
    F_CL,
    F_CLI,
    F_G,
    F_SCAL,
    F_W,
    I_M1,
    I_M2,
    I_NL,
    I_PIV,
    I_T,
    JACOBI_MAX,
    N_OUT,
    O_KI,
    O_KP,
    O_RANK,
    O_ZERO,
    OK,
    S_RTOL,
    W_BETA,
    W_DG2,
    W_EE,
    W_F1,
    W_F2,
    W_GW,
    W_LAM,
    W_LW,
    W_OUT,
    W_S,
    W_V,
    W_WQ,
    W_X,
    W_Z,
    _v1,
    _v2,
)
from mpcc.control.layout import key_cache_on_layout
from mpcc.control.linalg_nb import FASTMATH, Arr, cholesky, jacobi_eigh, lower_inverse
from mpcc.control.linalg_rows import apply_rz, axpy, dot, lq_pivoted, rz_lower
from mpcc.control.spatial_slots import W_PA, W_PN, W_PV, W_PZ

__all__ = ["spatial_paper_stiffness"]


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def spatial_paper_stiffness(ip: Arr, fp: Arr, ws: Arr, K: Arr) -> int:
    """The ``paper`` K_j (Z = 0) into ``K`` ``(m, m)`` from the workspace's β (module
    docstring); the rank s and the zero stiffness eigenvalues into the facts."""
    m = ip[I_M1] + ip[I_M2]
    nl, T = ip[I_NL], ip[I_T]
    out = _v1(ws, ip, W_OUT, N_OUT)
    rtol = fp[ip[F_SCAL] + S_RTOL]
    out[O_KP] = math.nan
    out[O_KI] = math.nan
    A = _v2(ws, ip, W_PA, m + nl, T)
    _load(ip, fp, ws, A)
    piv = _v1(ip, ip, I_PIV, m)
    scratch = _v1(ws, ip, W_PN, m + nl + T)
    s = lq_pivoted(
        A, m + nl, m, T, _v2(ws, ip, W_PV, min(m, T), T), _v1(ws, ip, W_DG2, m), piv, scratch, rtol
    )
    out[O_RANK] = s
    if s == 0:
        K[:, :] = 0.0
        out[O_ZERO] = m
        return OK
    Vz = _v2(ws, ip, W_PZ, m, m + 1)
    rz_lower(A, m, s, Vz, scratch)
    E = _v2(ws, ip, W_EE, s, nl)
    _solve_t(A, m, s, nl, E)
    ncol = nl if s >= nl else s
    F = _v2(ws, ip, W_Z, m, max(ncol, s))
    sign = _v1(ws, ip, W_LAM, max(nl, s))
    kept = _full_rank(ip, fp, ws, E, s, F) if s >= nl else _low_rank(ip, fp, ws, E, s, F)
    if kept < 0:
        kept = _eigen_cut(ip, fp, ws, E, s, F, sign, rtol)
    else:
        sign[:kept] = 1.0
    for i in range(s, m):
        for c in range(kept):
            F[i, c] = 0.0
    apply_rz(Vz, m, s, F, kept, scratch)
    positive = True
    for a in range(kept):
        positive = positive and sign[a] > 0.0
    for r in range(m):
        for c in range(r, m):
            if positive:
                t = dot(F[r], F[c], 0, kept)
            else:
                t = 0.0
                for a in range(kept):
                    t += F[r, a] * F[c, a] * sign[a]
            K[piv[r], piv[c]] = t
            K[piv[c], piv[r]] = t
    out[O_ZERO] = m - kept
    return OK


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def _load(ip: Arr, fp: Arr, ws: Arr, A: Arr) -> None:
    """A = [(Wβ)ᵀ; (WG)ᵀ] ``(m + nl, T)``."""
    m = ip[I_M1] + ip[I_M2]
    nl, T = ip[I_NL], ip[I_T]
    w = _v1(fp, ip, F_W, T)
    G = _v2(fp, ip, F_G, T, nl)
    beta = _v2(ws, ip, W_BETA, T, m)
    for r in range(T):
        wr = w[r]
        for j in range(m):
            A[j, r] = wr * beta[r, j]
        for c in range(nl):
            A[m + c, r] = wr * G[r, c]


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def _solve_t(A: Arr, m: int, s: int, nl: int, E: Arr) -> None:
    """E = T⁻¹ X ``(s, nl)``, T upper with Tᵀ in ``A[:s, :s]`` and Xᵀ in ``A[m:, :s]``."""
    for i in range(s - 1, -1, -1):
        for c in range(nl):
            E[i, c] = A[m + c, i]
        for k in range(i + 1, s):
            axpy(E[i], E[k], -A[k, i], 0, nl)
        inv = 1.0 / A[i, i]
        for c in range(nl):
            E[i, c] *= inv


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def _full_rank(ip: Arr, fp: Arr, ws: Arr, E: Arr, s: int, F: Arr) -> int:
    """s ≥ nl: F = E H⁻¹ L_C⁻ᵀ (returns nl), or −1 where H is not positive definite or
    no cut is not proved."""
    nl = ip[I_NL]
    C = _v2(fp, ip, F_C, nl, nl)
    CL = _v2(fp, ip, F_CL, nl, nl)
    CLI = _v2(fp, ip, F_CLI, nl, nl)
    H = _v2(ws, ip, W_GW, nl, nl)
    LH = _v2(ws, ip, W_LW, nl, nl)
    Li = _v2(ws, ip, W_WQ, nl, nl)
    F2 = _v2(ws, ip, W_F2, nl, nl)
    Wm = _v2(ws, ip, W_X, nl, nl)
    H[:, :] = 0.0
    for i in range(s):
        for a in range(nl):
            axpy(H[a], E[i], E[i, a], a, nl)
    t1 = 0.0
    for a in range(nl):
        t1 += H[a, a] * C[a, a]
        for b in range(a + 1, nl):
            H[b, a] = H[a, b]
            t1 += 2.0 * H[a, b] * C[a, b]
    if not cholesky(H, nl, LH):
        return -1
    lower_inverse(LH, nl, Li)
    t2 = 0.0
    for a in range(nl):  # F2 = L_H⁻¹ L_C⁻ᵀ; ‖F2‖² = tr(H⁻¹C*⁻¹), t1 = tr(H C*) = ‖L_Hᵀ L_C‖²
        for b in range(nl):
            u = dot(Li[a], CLI[b], 0, min(a, b) + 1)
            F2[a, b] = u
            t2 += u * u
    if not t1 * t2 * rtol_of(ip, fp) < 1.0:
        F1 = _v2(ws, ip, W_F1, nl, nl)
        for a in range(nl):
            for b in range(nl):
                t = 0.0
                for k in range(max(a, b), nl):
                    t += LH[k, a] * CL[k, b]
                F1[a, b] = t
        if not _gram_frobenius(F1, nl) * _gram_frobenius(F2, nl) * rtol_of(ip, fp) < 1.0:
            return -1
    Wm[:, :] = 0.0
    for k in range(nl):  # Wm = L_H⁻ᵀ F2 = H⁻¹ L_C⁻ᵀ
        for a in range(k + 1):
            axpy(Wm[a], F2[k], Li[k, a], 0, nl)
    for i in range(s):
        for b in range(nl):
            F[i, b] = 0.0
        for a in range(nl):
            axpy(F[i], Wm[a], E[i, a], 0, nl)
    return nl


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def rtol_of(ip: Arr, fp: Arr) -> float:
    """The rank tolerance (relative)."""
    return fp[ip[F_SCAL] + S_RTOL]


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def _sandwich(ip: Arr, fp: Arr, ws: Arr, E: Arr, s: int) -> Arr:
    """S = E C* Eᵀ ``(s, s)`` into the workspace (``W_F1`` scratch: E C*)."""
    nl = ip[I_NL]
    C = _v2(fp, ip, F_C, nl, nl)
    EC = _v2(ws, ip, W_F1, s, nl)
    S = _v2(ws, ip, W_S, s, s)
    for i in range(s):
        for b in range(nl):
            EC[i, b] = 0.0
        for a in range(nl):
            axpy(EC[i], C[a], E[i, a], 0, nl)
    for i in range(s):
        for j in range(i, s):
            t = dot(EC[i], E[j], 0, nl)
            S[i, j] = t
            S[j, i] = t
    return S


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def _low_rank(ip: Arr, fp: Arr, ws: Arr, E: Arr, s: int, F: Arr) -> int:
    """s < nl: F = L_S⁻ᵀ (returns s), or −1 where S is not positive definite or no cut
    is not proved."""
    S = _sandwich(ip, fp, ws, E, s)
    LS = _v2(ws, ip, W_LW, s, s)
    F1 = _v2(ws, ip, W_V, s, s)
    F2 = _v2(ws, ip, W_F2, s, s)
    if not cholesky(S, s, LS):
        return -1
    lower_inverse(LS, s, F2)
    for a in range(s):
        for b in range(s):
            F1[a, b] = LS[b, a]
    if not _no_cut(F1, F2, s, rtol_of(ip, fp)):
        return -1
    for i in range(s):
        for c in range(s):
            F[i, c] = F2[c, i]
    return s


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def _eigen_cut(ip: Arr, fp: Arr, ws: Arr, E: Arr, s: int, F: Arr, sign: Arr, rtol: float) -> int:
    """The eq. 49 cut on S = E C* Eᵀ = V Λ Vᵀ: F = V |Λ|^{-1/2}, signs of Λ, on the kept
    eigenvalues (returns their number)."""
    S = _sandwich(ip, fp, ws, E, s)
    V = _v2(ws, ip, W_V, s, s)
    lam = _v1(ws, ip, W_PN, s)
    if s <= JACOBI_MAX:
        jacobi_eigh(S, s, V, lam)
    else:  # LAPACK (allocates; Jacobi's sweeps cost O(s³) each)
        lw, vw = np.linalg.eigh(S)
        lam[:] = lw
        V[:, :] = vw
    lmax = 0.0
    for i in range(s):
        lmax = max(lmax, abs(lam[i]))
    kept = 0
    for i in range(s):
        if lmax > 0.0 and abs(lam[i]) > rtol * lmax:
            g = 1.0 / math.sqrt(abs(lam[i]))
            for j in range(s):
                F[j, kept] = V[j, i] * g
            sign[kept] = 1.0 if lam[i] > 0.0 else -1.0
            kept += 1
    return kept


key_cache_on_layout(globals())  # a kernel compiled for another layout is never loaded
