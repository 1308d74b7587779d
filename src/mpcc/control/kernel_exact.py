"""The compiled ``exact`` stiffness (the maths of :mod:`mpcc.control.algebra`)."""

from __future__ import annotations

import math

from numba import njit

from mpcc.control.kernel_kinematics import internal_basis
from mpcc.control.kernel_lsq import lsq_general_stiffness
from mpcc.control.kernel_lsq_schur import lsq_workspace_size, schur_stiffness
from mpcc.control.kernel_slots import (
    F_C,
    F_CINV,
    F_CLI,
    F_D,
    F_SCAL,
    I_M1,
    I_M2,
    I_NINT,
    I_NL,
    I_PIV,
    N_OUT,
    N_SCAL,
    NOT_REALISABLE,
    O_KI,
    O_KP,
    O_RANK,
    O_ZERO,
    OK,
    S_CNORM,
    S_KI,
    S_KP,
    S_LOGDET,
    S_RTOL,
    W_A,
    W_AT,
    W_LSQ,
    W_M,
    W_MID,
    W_OUT,
    W_Q,
    W_QI,
    W_RI,
    _v1,
    _v2,
)
from mpcc.control.layout import key_cache_on_layout
from mpcc.control.linalg_nb import FASTMATH, Arr, frobenius, lower_inverse
from mpcc.control.linalg_rows import axpy, lq_rows


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def exact_stiffness(ip: Arr, fp: Arr, ws: Arr, K: Arr) -> int:
    """The ``exact`` K_j into ``K`` (m, m) from the workspace's M_θ and β_o (see
    :func:`mpcc.control.algebra.exact_stiffness`).

    Where C* is realisable: K = Aᵀ (C*⁻¹ − k_p (AAᵀ)⁻¹) A + k_p I + (k_int − k_p) Qi Qiᵀ
    with AAᵀ = LLᵀ from the Householder LQ of A (L only: the QR of Aᵀ, row by row, on the
    unrolled row kernels of :mod:`mpcc.control.linalg_rows`), status OK. Elsewhere exact's
    weighted least squares (:mod:`mpcc.control.kernel_lsq_schur`, or the general path of
    :mod:`mpcc.control.kernel_lsq` where it declines), status NOT_REALISABLE, in
    the pack's workspace block ``W_LSQ``.
    """
    m = ip[I_M1] + ip[I_M2]
    nl, nint = ip[I_NL], ip[I_NINT]
    A = _v2(ws, ip, W_A, nl, m)
    Qi = _v2(ws, ip, W_QI, m, max(nint, 1))
    internal_basis(ip, fp, ws)
    point_map_on_allowed_motions(ip, ws, A, Qi)
    if nl > m - nint or not _realisable_closed_form(ip, fp, ws, A):
        return _least_squares(ip, fp, ws, K, A, Qi)
    _closed_form(ip, fp, ws, K, A, Qi)
    return OK


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def point_map_on_allowed_motions(ip: Arr, ws: Arr, A: Arr, Qi: Arr) -> None:
    """A = M_θ (I − Qi Qiᵀ) ``(nl, m)`` into ``A``."""
    m = ip[I_M1] + ip[I_M2]
    nl, nint = ip[I_NL], ip[I_NINT]
    M = _v2(ws, ip, W_M, nl, m)
    for i in range(nl):
        for j in range(m):
            A[i, j] = M[i, j]
        for c in range(nint):
            d = 0.0
            for j in range(m):
                d += M[i, j] * Qi[j, c]
            for j in range(m):
                A[i, j] -= d * Qi[j, c]


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def _realisable_closed_form(ip: Arr, fp: Arr, ws: Arr, A: Arr) -> bool:
    """The LQ of A (L and L⁻¹ into the workspace) and whether L passes the rank test
    ‖L‖_F ‖L⁻¹‖_F ≤ 1/rtol."""
    m = ip[I_M1] + ip[I_M2]
    nl = ip[I_NL]
    L = _v2(ws, ip, W_AT, nl, m)
    Li = _v2(ws, ip, W_RI, nl, nl)
    scal = _v1(fp, ip, F_SCAL, 4)
    for i in range(nl):
        for j in range(m):
            L[i, j] = A[i, j]
    lq_rows(L, nl, m)
    nr = 0.0
    for i in range(nl):
        if L[i, i] == 0.0:
            return False
        for j in range(i + 1):
            nr += L[i, j] * L[i, j]
    lower_inverse(L, nl, Li)
    return not math.sqrt(nr) * frobenius(Li, nl, nl) > 1.0 / scal[S_RTOL]


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def _closed_form(ip: Arr, fp: Arr, ws: Arr, K: Arr, A: Arr, Qi: Arr) -> None:
    """K from the LQ factor L of A (realisable case)."""
    m = ip[I_M1] + ip[I_M2]
    nl, nint = ip[I_NL], ip[I_NINT]
    scal = _v1(fp, ip, F_SCAL, 4)
    out = _v1(ws, ip, W_OUT, N_OUT)
    L = _v2(ws, ip, W_AT, nl, m)
    WA = _v2(ws, ip, W_Q, nl, m)
    Li = _v2(ws, ip, W_RI, nl, nl)
    Wm = _v2(ws, ip, W_MID, nl, nl)
    Cinv = _v2(fp, ip, F_CINV, nl, nl)
    logdet = 0.0
    for i in range(nl):
        logdet += 2.0 * math.log(abs(L[i, i]))
    k = math.exp((logdet - scal[S_LOGDET]) / nl)
    kp = k if math.isnan(scal[S_KP]) else scal[S_KP]
    ki = k if math.isnan(scal[S_KI]) else scal[S_KI]
    # Wm = C*⁻¹ − kp L⁻ᵀL⁻¹  (L⁻¹ lower: row a of L⁻¹ adds to rows i ≤ a, columns ≤ a)
    Wm[:, :] = 0.0
    for a in range(nl):
        for i in range(a + 1):
            axpy(Wm[i], Li[a], -kp * Li[a, i], 0, a + 1)
    for i in range(nl):
        for j in range(i, nl):
            v = Cinv[i, j] + Wm[i, j]
            Wm[i, j] = v
            Wm[j, i] = v
    # WA = Wm A (row by row)
    for i in range(nl):
        for j in range(m):
            WA[i, j] = 0.0
        for a in range(nl):
            axpy(WA[i], A[a], Wm[i, a], 0, m)
    # K = Aᵀ WA + kp I + (ki − kp) Qi Qiᵀ: upper triangle by outer products, then mirrored
    dk = ki - kp
    for r in range(m):
        for c in range(r, m):
            t = kp if r == c else 0.0
            for a in range(nint):
                t += dk * Qi[r, a] * Qi[c, a]
            K[r, c] = t
    for a in range(nl):
        for r in range(m):
            axpy(K[r], WA[a], A[a, r], r, m)
    for r in range(m):
        for c in range(r + 1, m):
            K[c, r] = K[r, c]
    out[O_KP] = kp
    out[O_KI] = ki
    out[O_RANK] = nl
    out[O_ZERO] = 0


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def _least_squares(ip: Arr, fp: Arr, ws: Arr, K: Arr, A: Arr, Qi: Arr) -> int:
    """exact's weighted least squares into K (C* not realisable); NOT_REALISABLE."""
    m = ip[I_M1] + ip[I_M2]
    nl, nint = ip[I_NL], ip[I_NINT]
    scal = _v1(fp, ip, F_SCAL, N_SCAL)
    out = _v1(ws, ip, W_OUT, N_OUT)
    C = _v2(fp, ip, F_C, nl, nl)
    D = _v1(fp, ip, F_D, nl)
    work = _v1(ws, ip, W_LSQ, lsq_workspace_size(nl, m))
    c_norm = scal[S_CNORM]
    ok, kp, ki = schur_stiffness(
        A,
        Qi,
        nint,
        _v2(fp, ip, F_CINV, nl, nl),
        _v2(fp, ip, F_CLI, nl, nl),
        scal[S_LOGDET],
        D,
        scal[S_KP],
        scal[S_KI],
        scal[S_RTOL],
        c_norm if c_norm > 0.0 else frobenius(C, nl, nl),
        work,
        _v1(ip, ip, I_PIV, m),
        K,
    )
    r = m - nint
    if not ok:
        Kl, kp, ki, r = lsq_general_stiffness(
            A.copy(), Qi[:, :nint].copy(), C.copy(), D.copy(), scal[S_KP], scal[S_KI],
            scal[S_RTOL], c_norm,
        )  # fmt: skip
        for i in range(m):
            for j in range(m):
                K[i, j] = Kl[i, j]
    out[O_KP] = kp
    out[O_KI] = ki
    out[O_RANK] = r
    out[O_ZERO] = 0
    return NOT_REALISABLE


key_cache_on_layout(globals())  # a kernel compiled for another layout is never loaded
