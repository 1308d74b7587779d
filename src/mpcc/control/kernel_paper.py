"""The compiled ``paper`` stiffness (the paper's eqs. 32–49, SVD-free; the maths of
:mod:`mpcc.control.algebra`)."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from mpcc.control.kernel_slots import (
    F_C,
    F_CINV,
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
    W_BQ,
    W_DG2,
    W_DG3,
    W_EE,
    W_F1,
    W_F2,
    W_GW,
    W_LAM,
    W_LW,
    W_OUT,
    W_Q1,
    W_RT,
    W_S,
    W_V,
    W_VH2,
    W_VH3,
    W_WQ,
    W_X,
    W_Z,
    W_ZV,
    _v1,
    _v2,
)
from mpcc.control.layout import key_cache_on_layout
from mpcc.control.linalg_nb import (
    FASTMATH,
    Arr,
    apply_q,
    cholesky,
    frobenius,
    householder_qr,
    jacobi_eigh,
    lower_inverse,
)


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def paper_stiffness(ip: Arr, fp: Arr, ws: Arr, K: Arr) -> int:
    """The ``paper`` K_j (Z = 0) into ``K`` (m, m) from the workspace's β.

    Column-pivoted QR of Wβ (rank s), X = Q_1ᵀ W G, thin QR R_1ᵀ = Z T, E = T⁻ᵀ X; then
    C_j = Y C* Yᵀ with Y = Π Z E (m, nl). When the eigen pseudo-inverse (eq. 49) cuts
    nothing but the exact zeros, which trace or Frobenius bounds on C_j's non-zero block
    prove cheaply (:func:`_no_cut`), K_j = Y⁺ᵀ C*⁻¹ Y⁺ in closed form (s ≥ nl; for
    s < nl, Π Z S⁻¹ Zᵀ Πᵀ with S = E C* Eᵀ); otherwise S = V Λ Vᵀ (Jacobi rotations up to
    :data:`JACOBI_MAX`, LAPACK beyond) and the cut is applied eigenvalue by eigenvalue.
    """
    m = ip[I_M1] + ip[I_M2]
    nl, T = ip[I_NL], ip[I_T]
    kk = min(T, m)
    out = _v1(ws, ip, W_OUT, N_OUT)
    scal = _v1(fp, ip, F_SCAL, 4)
    rtol = scal[S_RTOL]
    w = _v1(fp, ip, F_W, T)
    G = _v2(fp, ip, F_G, T, nl)
    C = _v2(fp, ip, F_C, nl, nl)
    Cinv = _v2(fp, ip, F_CINV, nl, nl)
    beta = _v2(ws, ip, W_BETA, T, m)
    Bq = _v2(ws, ip, W_BQ, T, m)
    Vh = _v2(ws, ip, W_VH2, T, m)
    dg = _v1(ws, ip, W_DG2, m)
    piv = _v1(ip, ip, I_PIV, 2 * m)
    for r in range(T):
        for j in range(m):
            Bq[r, j] = w[r] * beta[r, j]
    householder_qr(Bq, T, m, Vh, dg, piv, True)
    s = 0
    top = abs(dg[0])
    if top > 0.0:
        for i in range(kk):
            if abs(dg[i]) > rtol * top:
                s += 1
    out[O_RANK] = s
    out[O_KP] = math.nan
    out[O_KI] = math.nan
    if s == 0:
        K[:, :] = 0.0
        out[O_ZERO] = m
        return OK
    # X = (Qᵀ W G)[:s]
    XG = _v2(ws, ip, W_X, T, nl)
    for r in range(T):
        for c in range(nl):
            XG[r, c] = w[r] * G[r, c]
    apply_q(Vh, T, s, XG, nl, True)
    # R_1ᵀ (m, s) = Z Tm
    Rt = _v2(ws, ip, W_RT, m, s)
    Vh3 = _v2(ws, ip, W_VH3, m, s)
    dg3 = _v1(ws, ip, W_DG3, s)
    for i in range(s):
        for j in range(m):
            Rt[j, i] = Bq[i, j] if j >= i else 0.0
    householder_qr(Rt, m, s, Vh3, dg3, piv[m:], False)
    # E = Tm⁻ᵀ X (s, nl), Tm = Rt[:s, :s] upper
    E = _v2(ws, ip, W_EE, s, nl)
    for c in range(nl):
        for i in range(s):
            t = XG[i, c]
            for k in range(i):
                t -= Rt[k, i] * E[k, c]
            E[i, c] = t / Rt[i, i]
    closed = False
    F1 = _v2(ws, ip, W_F1, kk if s < nl else nl, kk if s < nl else nl)
    F2 = _v2(ws, ip, W_F2, kk if s < nl else nl, kk if s < nl else nl)
    if s >= nl:
        # H = EᵀE = YᵀY (nl, nl); no cut iff the eigenvalues of C*^½ H C*^½ (C_j's non-zero
        # ones) span less than 1/rtol; F1 = L_Hᵀ L_C, F2 = L_H⁻¹ L_C⁻ᵀ are its square roots
        H = _v2(ws, ip, W_GW, nl, nl)
        LH = _v2(ws, ip, W_LW, nl, nl)
        Li = _v2(ws, ip, W_WQ, nl, nl)
        CL = _v2(fp, ip, F_CL, nl, nl)
        CLI = _v2(fp, ip, F_CLI, nl, nl)
        for a in range(nl):
            for b in range(a, nl):
                t = 0.0
                for i in range(s):
                    t += E[i, a] * E[i, b]
                H[a, b] = t
                H[b, a] = t
        if cholesky(H, nl, LH):
            lower_inverse(LH, nl, Li)
            for a in range(nl):
                for b in range(nl):
                    t = 0.0
                    for k in range(max(a, b), nl):
                        t += LH[k, a] * CL[k, b]
                    F1[a, b] = t
                    u = 0.0
                    for k in range(min(a, b) + 1):
                        u += Li[a, k] * CLI[b, k]
                    F2[a, b] = u
            if _no_cut(F1, F2, nl, rtol):
                closed = True
                # Y = Π Z [E; 0] (m, nl), then P = Y L_H⁻ᵀ, Mid = L_H⁻¹ C*⁻¹ L_H⁻ᵀ
                YP = _v2(ws, ip, W_Z, m, nl)
                for i in range(m):
                    for c in range(nl):
                        YP[i, c] = E[i, c] if i < s else 0.0
                apply_q(Vh3, m, s, YP, nl, False)
                P = _v2(ws, ip, W_Q1, m, nl)
                for i in range(m):
                    for c in range(nl):
                        t = 0.0
                        for k in range(c + 1):
                            t += YP[i, k] * Li[c, k]
                        P[piv[i], c] = t
                Mid = _v2(ws, ip, W_S, nl, nl)
                for a in range(nl):
                    for b in range(a, nl):
                        t = 0.0
                        for i in range(a + 1):
                            u = 0.0
                            for j in range(b + 1):
                                u += Cinv[i, j] * Li[b, j]
                            t += Li[a, i] * u
                        Mid[a, b] = t
                        Mid[b, a] = t
                _congruence(P, m, nl, Mid, K, _v2(ws, ip, W_ZV, m, nl))
                out[O_ZERO] = m - nl
    else:
        # S = E C* Eᵀ (s, s) is C_j's non-zero block: K_j = Π Z S⁻¹ Zᵀ Πᵀ when nothing is cut
        S = _v2(ws, ip, W_S, s, s)
        LS = _v2(ws, ip, W_LW, s, s)
        _sandwich(E, C, s, nl, S)
        if cholesky(S, s, LS):
            lower_inverse(LS, s, F2)
            for a in range(s):
                for b in range(s):
                    F1[a, b] = LS[b, a]
            if _no_cut(F1, F2, s, rtol):
                closed = True
                # P = Π Z [L_S⁻ᵀ; 0] (m, s); K = P Pᵀ
                ZF = _v2(ws, ip, W_Z, m, s)
                for i in range(m):
                    for c in range(s):
                        ZF[i, c] = F2[c, i] if i < s else 0.0
                apply_q(Vh3, m, s, ZF, s, False)
                P = _v2(ws, ip, W_Q1, m, s)
                for i in range(m):
                    for c in range(s):
                        P[piv[i], c] = ZF[i, c]
                for r in range(m):
                    for c in range(r, m):
                        t = 0.0
                        for a in range(s):
                            t += P[r, a] * P[c, a]
                        K[r, c] = t
                        K[c, r] = t
                out[O_ZERO] = m - s
    if not closed:
        # S = E C* Eᵀ (s, s; already there when s < nl, cholesky keeps it): Jacobi
        # eigen-decomposition and the eq. 49 cut
        S = _v2(ws, ip, W_S, s, s)
        if s >= nl:
            _sandwich(E, C, s, nl, S)
        V = _v2(ws, ip, W_V, s, s)
        lam = _v1(ws, ip, W_LAM, s)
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
        ZV = _v2(ws, ip, W_Z, m, s)
        gam = _v1(ws, ip, W_DG3, s)
        for i in range(s):
            if lmax > 0.0 and abs(lam[i]) > rtol * lmax:
                for j in range(m):
                    ZV[j, kept] = V[j, i] if j < s else 0.0
                gam[kept] = 1.0 / lam[i]
                kept += 1
        for j in range(m):
            for c in range(kept, s):
                ZV[j, c] = 0.0
        apply_q(Vh3, m, s, ZV, kept, False)
        P = _v2(ws, ip, W_Q1, m, s)
        for i in range(m):
            for c in range(kept):
                P[piv[i], c] = ZV[i, c] * math.sqrt(abs(gam[c]))
        for r in range(m):
            for c in range(r, m):
                t = 0.0
                for a in range(kept):
                    t += P[r, a] * P[c, a] * (1.0 if gam[a] > 0 else -1.0)
                K[r, c] = t
                K[c, r] = t
        out[O_ZERO] = m - kept
    return OK


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def _gram_frobenius(F: Arr, n: int) -> float:
    """‖FᵀF‖_F for F (n, n)."""
    t = 0.0
    for a in range(n):
        for b in range(n):
            u = 0.0
            for k in range(n):
                u += F[k, a] * F[k, b]
            t += u * u
    return math.sqrt(t)


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def _no_cut(F: Arr, G: Arr, n: int, rtol: float) -> bool:
    """Whether every eigenvalue of A = FᵀF (n, n) exceeds rtol times the largest, given
    A⁻¹ = GᵀG: λ_max/λ_min ≤ tr A · tr A⁻¹ (within n²) or, when that is not enough,
    ≤ ‖A‖_F ‖A⁻¹‖_F (within n). Only proves: False may still have no cut."""
    t1 = frobenius(F, n, n) ** 2
    t2 = frobenius(G, n, n) ** 2
    if t1 * t2 * rtol < 1.0:
        return True
    return _gram_frobenius(F, n) * _gram_frobenius(G, n) * rtol < 1.0


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def _congruence(P: Arr, m: int, n: int, Mid: Arr, K: Arr, PM: Arr) -> None:
    """K (m, m) = P Mid Pᵀ for P (m, n) and a symmetric Mid (n, n); PM (m, n) scratch."""
    for r in range(m):
        for j in range(n):
            t = 0.0
            for a in range(n):
                t += P[r, a] * Mid[a, j]
            PM[r, j] = t
    for r in range(m):
        for c in range(r, m):
            t = 0.0
            for a in range(n):
                t += PM[r, a] * P[c, a]
            K[r, c] = t
            K[c, r] = t


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def _sandwich(E: Arr, C: Arr, s: int, nl: int, S: Arr) -> None:
    """S (s, s) = E C Eᵀ for E (s, nl) and a symmetric C (nl, nl)."""
    for i in range(s):
        for j in range(i, s):
            t = 0.0
            for a in range(nl):
                u = 0.0
                for b in range(nl):
                    u += C[a, b] * E[j, b]
                t += E[i, a] * u
            S[i, j] = t
            S[j, i] = t


key_cache_on_layout(globals())  # a kernel compiled for another layout is never loaded
