r"""Compiled (numba) kernels: planar kinematics, the ``exact`` and ``paper`` stiffness, the
servo torque and the true compliance, in one call each, without allocation.

This module is the façade: the slots live in :mod:`.kernel_slots`, the kinematics in
:mod:`.kernel_kinematics`, the stiffnesses in :mod:`.kernel_exact` and
:mod:`.kernel_paper`; the tick, the torque and the true compliance are here.

The maths is that of :mod:`mpcc.control.planar` (kinematics) and
:mod:`mpcc.control.algebra` (stiffness); this module is its compiled form. Every kernel
takes the same packed arguments, built by :class:`mpcc.control.pack.PackedChain`:

* ``ip`` (int64): sizes, contact rows, virtual-object links, and the offsets (slots
  ``F_*`` and ``W_*`` below) of every block inside the two float arrays; its tail is
  integer scratch (pivots);
* ``fp`` (float64): the chain's constants and the settings (C*, its inverse and log
  determinant, k_p, k_int, B_j, q_ref, rtol);
* ``ws`` (float64): the workspace; K_j, the object pose and the tick's facts (slot
  ``W_OUT``) stay there between calls. :class:`PackedChain` places it in the same
  array as ``fp`` (after the constants), so :func:`tick` takes one array for both.

Packing everything into three arrays keeps numba's call overhead (it checks the type of
every argument) near 0.5 µs. The slots are declared in
:data:`mpcc.control.kernel_slots.PLANAR` (the reference for the layout); numba's cache of
these kernels keys on the layout (:func:`mpcc.control.layout.key_cache_on_layout`).

The ticks return a status: its code ``status & CODE`` is a
:class:`~mpcc.control.kernel_slots.Status` (OK, NOT_REALISABLE, BAD_SIZE, BAD_INPUT), the
bits above are :class:`~mpcc.control.kernel_slots.Flag` (SATURATED, JUMPED, RANK_DROP);
:func:`~mpcc.control.kernel_slots.describe` names them. The compiled code uses the plain
int values (:data:`OK`, …).
"""

from __future__ import annotations

import math

from numba import njit

from mpcc.control.kernel_exact import exact_stiffness
from mpcc.control.kernel_kinematics import internal_basis, kinematics
from mpcc.control.kernel_paper import paper_stiffness
from mpcc.control.kernel_slots import (
    BAD_INPUT,
    BAD_SIZE,
    CODE,
    F_B,
    F_BASES,
    F_C,
    F_CINV,
    F_CL,
    F_CLI,
    F_D,
    F_G,
    F_GO,
    F_GOPINV,
    F_GPL,
    F_LEN,
    F_QREF,
    F_RIGID,
    F_SCAL,
    F_TMAX,
    F_TRANSFER,
    F_VINT,
    F_VOOFF,
    F_W,
    I_L,
    I_LC,
    I_M1,
    I_M2,
    I_METHOD,
    I_NINT,
    I_NL,
    I_NVO,
    I_PIV,
    I_POSE,
    I_RIGID,
    I_ROWS,
    I_T,
    I_VOARM,
    I_VOLINK,
    JACOBI_MAX,
    JUMPED,
    N_OUT,
    N_SCAL,
    N_SLOTS,
    NOT_REALISABLE,
    O_JUMP,
    O_KI,
    O_KP,
    O_RANK,
    O_STATUS,
    O_ZERO,
    OK,
    RANK_DROP,
    S_ALPHA,
    S_JUMP,
    S_KI,
    S_KP,
    S_LOGDET,
    S_RANK0,
    S_RTOL,
    SATURATED,
    W_A,
    W_AT,
    W_BETA,
    W_BO,
    W_BQ,
    W_DG,
    W_DG2,
    W_DG3,
    W_E,
    W_EE,
    W_F1,
    W_F2,
    W_GW,
    W_JO,
    W_JVO,
    W_K,
    W_KF,
    W_KPREV,
    W_KS,
    W_LAM,
    W_LS,
    W_LW,
    W_M,
    W_MID,
    W_MQ,
    W_OUT,
    W_P,
    W_PHI,
    W_POSE,
    W_Q,
    W_Q1,
    W_QI,
    W_QS,
    W_RI,
    W_RT,
    W_S,
    W_SATMASK,
    W_TR,
    W_V,
    W_VH,
    W_VH2,
    W_VH3,
    W_WQ,
    W_X,
    W_Z,
    W_ZV,
    Flag,
    Method,
    Status,
    describe,
    matrix_view,
    vector_view,
)
from mpcc.control.layout import key_cache_on_layout
from mpcc.control.linalg_nb import FASTMATH, Arr, apply_q, cholesky, householder_qr

__all__ = [
    "BAD_INPUT",
    "BAD_SIZE",
    "CODE",
    "F_B",
    "F_BASES",
    "F_C",
    "F_CINV",
    "F_CL",
    "F_CLI",
    "F_D",
    "F_G",
    "F_GO",
    "F_GOPINV",
    "F_GPL",
    "F_LEN",
    "F_QREF",
    "F_RIGID",
    "F_SCAL",
    "F_TMAX",
    "F_TRANSFER",
    "F_VINT",
    "F_VOOFF",
    "F_W",
    "I_L",
    "I_LC",
    "I_M1",
    "I_M2",
    "I_METHOD",
    "I_NINT",
    "I_NL",
    "I_NVO",
    "I_PIV",
    "I_POSE",
    "I_RIGID",
    "I_ROWS",
    "I_T",
    "I_VOARM",
    "I_VOLINK",
    "JACOBI_MAX",
    "JUMPED",
    "NOT_REALISABLE",
    "N_OUT",
    "N_SCAL",
    "N_SLOTS",
    "OK",
    "O_JUMP",
    "O_KI",
    "O_KP",
    "O_RANK",
    "O_STATUS",
    "O_ZERO",
    "RANK_DROP",
    "SATURATED",
    "S_ALPHA",
    "S_JUMP",
    "S_KI",
    "S_KP",
    "S_LOGDET",
    "S_RANK0",
    "S_RTOL",
    "W_A",
    "W_AT",
    "W_BETA",
    "W_BO",
    "W_BQ",
    "W_DG",
    "W_DG2",
    "W_DG3",
    "W_E",
    "W_EE",
    "W_F1",
    "W_F2",
    "W_GW",
    "W_JO",
    "W_JVO",
    "W_K",
    "W_KF",
    "W_KPREV",
    "W_KS",
    "W_LAM",
    "W_LS",
    "W_LW",
    "W_M",
    "W_MID",
    "W_MQ",
    "W_OUT",
    "W_P",
    "W_PHI",
    "W_POSE",
    "W_Q",
    "W_Q1",
    "W_QI",
    "W_QS",
    "W_RI",
    "W_RT",
    "W_S",
    "W_SATMASK",
    "W_TR",
    "W_V",
    "W_VH",
    "W_VH2",
    "W_VH3",
    "W_WQ",
    "W_X",
    "W_Z",
    "W_ZV",
    "Flag",
    "Method",
    "Status",
    "clip_torque",
    "describe",
    "exact_stiffness",
    "filter_stiffness",
    "internal_basis",
    "kinematics",
    "paper_stiffness",
    "stiffness_change",
    "tick",
    "true_compliance",
]


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def clip_torque(ip: Arr, fp: Arr, ws: Arr, tau: Arr) -> bool:
    """Each entry of ``tau`` clipped to ± its effort limit (``F_TMAX``); True when one was
    (the clipped joints marked 1.0 in the ``W_SATMASK`` block, the others 0.0)."""
    m = ip[I_M1] + ip[I_M2]
    tmax = vector_view(fp, ip, F_TMAX, m)
    mask = vector_view(ws, ip, W_SATMASK, m)
    clipped = False
    for r in range(m):
        t = tau[r]
        mask[r] = 0.0
        if t > tmax[r]:
            t, mask[r], clipped = tmax[r], 1.0, True
        elif t < -tmax[r]:
            t, mask[r], clipped = -tmax[r], 1.0, True
        tau[r] = t
    return clipped


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def stiffness_change(ip: Arr, ws: Arr) -> tuple[float, float]:
    """:math:`\\|K_j - K_{prev}\\|_F^2` and :math:`\\|K_{prev}\\|_F^2` (``W_K``,
    ``W_KPREV``); the first is not finite when K_j has a non-finite entry."""
    m = ip[I_M1] + ip[I_M2]
    K = matrix_view(ws, ip, W_K, m, m)
    Kp = matrix_view(ws, ip, W_KPREV, m, m)
    d2 = 0.0
    n2 = 0.0
    for i in range(m):
        for j in range(m):
            d = K[i, j] - Kp[i, j]
            d2 += d * d
            n2 += Kp[i, j] * Kp[i, j]
    return d2, n2


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def filter_stiffness(ip: Arr, ws: Arr, alpha: float) -> None:
    """The first-order filter's step :math:`K_f \\leftarrow K_f + \\alpha (K_j - K_f)`
    (``W_KF``, ``W_K``)."""
    m = ip[I_M1] + ip[I_M2]
    K = matrix_view(ws, ip, W_K, m, m)
    Kf = matrix_view(ws, ip, W_KF, m, m)
    for i in range(m):
        for j in range(m):
            Kf[i, j] += alpha * (K[i, j] - Kf[i, j])


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def _torque(ip: Arr, fp: Arr, ws: Arr, q: Arr, dq: Arr, tau: Arr, filtered: bool) -> bool:
    """τ = K_j (q_ref − q) − B_j dq (the filtered K_j if ``filtered``), each entry clipped
    to ± its effort limit; True when one was (:func:`clip_torque`)."""
    m = ip[I_M1] + ip[I_M2]
    K = matrix_view(ws, ip, W_KF if filtered else W_K, m, m)
    B = matrix_view(fp, ip, F_B, m, m)
    qref = vector_view(fp, ip, F_QREF, m)
    e = vector_view(ws, ip, W_E, m)
    for j in range(m):
        e[j] = qref[j] - q[j]
    for r in range(m):
        t = 0.0
        for j in range(m):
            t += K[r, j] * e[j] - B[r, j] * dq[j]
        tau[r] = t
    return clip_torque(ip, fp, ws, tau)


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def _watch(ip: Arr, fp: Arr, ws: Arr, status: int) -> int:
    """After the stiffness: K_j's relative jump from ``W_KPREV`` (Frobenius, into the facts;
    a K_j with a non-finite entry is replaced by the previous one, status NOT_REALISABLE),
    and the JUMPED and RANK_DROP flags."""
    m = ip[I_M1] + ip[I_M2]
    scal = vector_view(fp, ip, F_SCAL, N_SCAL)
    out = vector_view(ws, ip, W_OUT, N_OUT)
    d2, n2 = stiffness_change(ip, ws)
    if not math.isfinite(d2):  # a stiffness divided by ~0: keep the last K_j
        K = matrix_view(ws, ip, W_K, m, m)
        Kp = matrix_view(ws, ip, W_KPREV, m, m)
        for i in range(m):
            for j in range(m):
                K[i, j] = Kp[i, j]
        status = NOT_REALISABLE
        d2 = 0.0
    jump = math.sqrt(d2 / n2) if n2 > 0.0 else 0.0
    out[O_JUMP] = jump
    if jump > scal[S_JUMP]:
        status |= JUMPED
    if status == NOT_REALISABLE or out[O_RANK] < scal[S_RANK0]:
        status |= RANK_DROP
    return status


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def measurement_status(q: Arr, dq: Arr, tau: Arr, m: int) -> int:
    """BAD_SIZE unless q, dq and tau have m entries, BAD_INPUT if q or dq has a NaN or an
    infinity, else OK (the first check of the planar and the spatial tick)."""
    if q.shape[0] != m or dq.shape[0] != m or tau.shape[0] != m:
        return BAD_SIZE
    for j in range(m):
        if not (math.isfinite(q[j]) and math.isfinite(dq[j])):
            return BAD_INPUT
    return OK


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def tick(ip: Arr, fp: Arr, q: Arr, dq: Arr, tau: Arr) -> int:
    """One control tick: kinematics at q, K_j(q) (``ip[I_METHOD]`` 0: exact, 1: paper)
    and τ = K_j (q_ref − q) − B_j dq (K_j filtered first when ``S_ALPHA`` < 1), clipped
    to the effort limits, into ``tau`` (m,).
    Returns the status: its code (``& CODE``) and the flags SATURATED, JUMPED, RANK_DROP.
    A q or dq with a non-finite entry returns BAD_INPUT before anything is computed.

    The constants and the workspace share ``fp`` here (five arguments: numba checks each
    one at every call)."""
    ws = fp
    method = ip[I_METHOD]
    m = ip[I_M1] + ip[I_M2]
    bad = measurement_status(q, dq, tau, m)
    if bad != OK:
        return bad
    K = matrix_view(ws, ip, W_K, m, m)
    Kp = matrix_view(ws, ip, W_KPREV, m, m)
    for i in range(m):
        for j in range(m):
            Kp[i, j] = K[i, j]
    kinematics(ip, fp, ws, q, method == 1)
    status = exact_stiffness(ip, fp, ws, K) if method == 0 else paper_stiffness(ip, fp, ws, K)
    status = _watch(ip, fp, ws, status)
    vector_view(ws, ip, W_OUT, N_OUT)[O_STATUS] = status & CODE
    alpha = fp[ip[F_SCAL] + S_ALPHA]
    if alpha < 1.0:  # first-order filter: K_f ← K_f + α (K_j − K_f)
        filter_stiffness(ip, ws, alpha)
    if _torque(ip, fp, ws, q, dq, tau, alpha < 1.0):
        status |= SATURATED
    return status


# -- analysis ----------------------------------------------------------------------------
@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def true_compliance(ip: Arr, fp: Arr, ws: Arr, K: Arr, C: Arr) -> bool:
    """The true compliance (nl, nl) of the chain in the workspace for joint stiffness K into
    ``C``; False (C untouched) when NᵀKN is not positive definite: some allowed motion has
    a Cholesky pivot at or below rtol times the largest diagonal entry."""
    m = ip[I_M1] + ip[I_M2]
    nl, nint, L = ip[I_NL], ip[I_NINT], ip[I_L]
    d = m - nint
    scal = vector_view(fp, ip, F_SCAL, 4)
    M = matrix_view(ws, ip, W_M, nl, m)
    bo = matrix_view(ws, ip, W_BO, L, m)
    Vint = matrix_view(fp, ip, F_VINT, L, max(nint, 1))
    At = matrix_view(ws, ip, W_AT, m, max(nint, 1))
    Vh = matrix_view(ws, ip, W_VH, m, max(nint, 1))
    dg = vector_view(ws, ip, W_DG, max(nint, 1))
    QS = matrix_view(ws, ip, W_QS, m, m)
    piv = vector_view(ip, ip, I_PIV, m)
    # full Q of the QR of U = β_oᵀ V_int: its last d columns span the allowed motions
    for c in range(nint):
        for j in range(m):
            t = 0.0
            for r in range(L):
                t += bo[r, j] * Vint[r, c]
            At[j, c] = t
    if nint > 0:
        householder_qr(At, m, nint, Vh, dg, piv, False)
    for i in range(m):
        for j in range(m):
            QS[i, j] = 1.0 if i == j else 0.0
    apply_q(Vh, m, nint, QS[:, nint:], d, False)
    # Ks = Qsᵀ K Qs (d, d) on columns nint..m-1
    Ks = matrix_view(ws, ip, W_KS, m, m)
    Ls = matrix_view(ws, ip, W_LS, m, m)
    KQ = matrix_view(ws, ip, W_MQ, m, m)
    for i in range(m):
        for c in range(d):
            t = 0.0
            for j in range(m):
                t += K[i, j] * QS[j, nint + c]
            KQ[i, c] = t
    top = 0.0
    for a in range(d):
        for b in range(a, d):
            t = 0.0
            for i in range(m):
                t += QS[i, nint + a] * KQ[i, b]
            Ks[a, b] = t
            Ks[b, a] = t
        top = max(top, Ks[a, a])
    if not cholesky(Ks, d, Ls):
        return False
    for a in range(d):
        if Ls[a, a] * Ls[a, a] <= scal[S_RTOL] * top:
            return False
    # Y = Ls⁻¹ (M Qs)ᵀ (d, nl); C = Yᵀ Y
    Y = matrix_view(ws, ip, W_Q, m, nl)  # (d, nl) used; the exact method's Q buffer
    for p in range(nl):
        for a in range(d):
            t = 0.0
            for j in range(m):
                t += M[p, j] * QS[j, nint + a]
            for k in range(a):
                t -= Ls[a, k] * Y[k, p]
            Y[a, p] = t / Ls[a, a]
    for p in range(nl):
        for r in range(p, nl):
            t = 0.0
            for a in range(d):
                t += Y[a, p] * Y[a, r]
            C[p, r] = t
            C[r, p] = t
    return True


key_cache_on_layout(globals())  # a kernel compiled for another layout is never loaded
