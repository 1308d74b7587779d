"""Compiled planar kinematics of both arms, the grasp and the virtual objects (the
maths of :mod:`mpcc.control.planar`), and the internal-force basis."""

from __future__ import annotations

import math

from numba import njit

from mpcc.control.kernel_slots import (
    F_BASES,
    F_GOPINV,
    F_GPL,
    F_LEN,
    F_RIGID,
    F_TRANSFER,
    F_VINT,
    F_VOOFF,
    I_L,
    I_LC,
    I_M1,
    I_M2,
    I_NINT,
    I_NL,
    I_NVO,
    I_POSE,
    I_RIGID,
    I_ROWS,
    I_T,
    I_VOARM,
    I_VOLINK,
    W_BETA,
    W_BO,
    W_JO,
    W_JVO,
    W_M,
    W_P,
    W_PHI,
    W_POSE,
    W_QI,
    W_TR,
    matrix_view,
    stack_view,
    vector_view,
)
from mpcc.control.layout import key_cache_on_layout
from mpcc.control.linalg_nb import FASTMATH, Arr


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def _frame_columns(
    P: Arr, prow: int, js: int, upto: int, px: float, py: float, ang: float, J: Arr
) -> None:
    """Columns js..js+upto-1 of a frame's twist Jacobian J (3, m), zero elsewhere in them."""
    c, s = math.cos(ang), math.sin(ang)
    for i in range(upto):
        vx = -(py - P[prow + i, 1])
        vy = px - P[prow + i, 0]
        J[0, js + i] = c * vx + s * vy
        J[1, js + i] = -s * vx + c * vy
        J[2, js + i] = 1.0


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def kinematics(ip: Arr, fp: Arr, ws: Arr, q: Arr, with_beta: bool) -> None:
    """Joint positions, object pose, β_o, J_vo, the point map M_θ and (``with_beta``) the
    the paper's β, into the workspace (see :meth:`PlanarChain.matrices`)."""
    m1, m2, nvo, L = ip[I_M1], ip[I_M2], ip[I_NVO], ip[I_L]
    m = m1 + m2
    nl = ip[I_NL]
    bases = matrix_view(fp, ip, F_BASES, 2, 3)
    lengths = vector_view(fp, ip, F_LEN, m)
    gpl = matrix_view(fp, ip, F_GPL, 2, 3)
    P = matrix_view(ws, ip, W_P, m + 2, 2)
    phi = vector_view(ws, ip, W_PHI, m)
    pose = vector_view(ws, ip, W_POSE, 3)
    tr = matrix_view(ws, ip, W_TR, 2, 3)
    Jo = stack_view(ws, ip, W_JO, 2, 3, m)
    bo = matrix_view(ws, ip, W_BO, L, m)
    M = matrix_view(ws, ip, W_M, nl, m)
    # forward kinematics: arm a's points are rows js + a .. js + a + n (n + 1 points)
    for a in range(2):
        js = 0 if a == 0 else m1
        n = m1 if a == 0 else m2
        pr = js + a
        x, y, ang = bases[a, 0], bases[a, 1], bases[a, 2]
        P[pr, 0] = x
        P[pr, 1] = y
        for i in range(n):
            ang += q[js + i]
            phi[js + i] = ang
            x += lengths[js + i] * math.cos(ang)
            y += lengths[js + i] * math.sin(ang)
            P[pr + i + 1, 0] = x
            P[pr + i + 1, 1] = y
    # object pose
    if ip[I_POSE] == 1:
        a = ip[I_RIGID]
        js = 0 if a == 0 else m1
        n = m1 if a == 0 else m2
        tx, ty, ta = P[js + a + n, 0], P[js + a + n, 1], phi[js + n - 1]
        off = vector_view(fp, ip, F_RIGID, 3)
        c, s = math.cos(ta), math.sin(ta)
        pose[0] = tx + c * off[0] - s * off[1]
        pose[1] = ty + s * off[0] + c * off[1]
        pose[2] = ta + off[2]
    else:
        t1x, t1y = P[m1, 0], P[m1, 1]
        t2x, t2y = P[m + 1, 0], P[m + 1, 1]
        dcx, dcy = gpl[1, 0] - gpl[0, 0], gpl[1, 1] - gpl[0, 1]
        dtx, dty = t2x - t1x, t2y - t1y
        ang = math.atan2(dcx * dty - dcy * dtx, dcx * dtx + dcy * dty)
        c, s = math.cos(ang), math.sin(ang)
        mx, my = 0.5 * (gpl[0, 0] + gpl[1, 0]), 0.5 * (gpl[0, 1] + gpl[1, 1])
        pose[0] = 0.5 * (t1x + t2x) - (c * mx - s * my)
        pose[1] = 0.5 * (t1y + t2y) - (s * mx + c * my)
        pose[2] = ang
    # transmission frames and tip Jacobians J_oa (3, m) in transmission axes
    c0, s0 = math.cos(pose[2]), math.sin(pose[2])
    Jo[:, :, :] = 0.0
    for a in range(2):
        tr[a, 0] = pose[0] + c0 * gpl[a, 0] - s0 * gpl[a, 1]
        tr[a, 1] = pose[1] + s0 * gpl[a, 0] + c0 * gpl[a, 1]
        tr[a, 2] = pose[2] + gpl[a, 2]
        js = 0 if a == 0 else m1
        n = m1 if a == 0 else m2
        _frame_columns(P, js + a, js, n, tr[a, 0], tr[a, 1], tr[a, 2], Jo[a])
    # beta_o: the transmitted rows, arm 1 first
    r = 0
    for a in range(2):
        for k in range(ip[I_LC + a]):
            row = ip[I_ROWS + 3 * a + k]
            for j in range(m):
                bo[r, j] = Jo[a, row, j]
            r += 1
    # virtual objects: J_vo rows of M and (with_beta) J_v rows of beta
    Jvo = stack_view(ws, ip, W_JVO, max(nvo, 1), 3, m)
    voff = vector_view(fp, ip, F_VOOFF, max(nvo, 1))
    T = ip[I_T]
    beta = matrix_view(ws, ip, W_BETA, T, m)
    transfer = stack_view(fp, ip, F_TRANSFER, max(nvo, 1), 3, 3)
    for i in range(nvo):
        a = ip[ip[I_VOARM] + i]
        link = ip[ip[I_VOLINK] + i]
        js = 0 if a == 0 else m1
        n = m1 if a == 0 else m2
        pr = js + a
        ang = phi[js + link - 1]
        vx = P[pr + link - 1, 0] + voff[i] * math.cos(ang)
        vy = P[pr + link - 1, 1] + voff[i] * math.sin(ang)
        Jvo[i, :, :] = 0.0
        _frame_columns(P, pr, js, link, vx, vy, ang, Jvo[i])
        for k in range(3):
            for j in range(m):
                M[3 * i + k, j] = Jvo[i, k, j]
        if with_beta:
            b = 1 - a
            # at_contact = transfer @ J_ob - distal(J_oa), then Ad(vo⁻¹ ∘ tr_a)
            cr, sr = math.cos(ang), math.sin(ang)
            dx, dy = tr[a, 0] - vx, tr[a, 1] - vy
            prx, pry = cr * dx + sr * dy, -sr * dx + cr * dy
            ca, sa = math.cos(tr[a, 2] - ang), math.sin(tr[a, 2] - ang)
            for j in range(m):
                w0 = transfer[i, 0, 0] * Jo[b, 0, j] + transfer[i, 0, 1] * Jo[b, 1, j]
                w0 += transfer[i, 0, 2] * Jo[b, 2, j]
                w1 = transfer[i, 1, 0] * Jo[b, 0, j] + transfer[i, 1, 1] * Jo[b, 1, j]
                w1 += transfer[i, 1, 2] * Jo[b, 2, j]
                w2 = transfer[i, 2, 0] * Jo[b, 0, j] + transfer[i, 2, 1] * Jo[b, 1, j]
                w2 += transfer[i, 2, 2] * Jo[b, 2, j]
                if js + link <= j < js + n:
                    w0 -= Jo[a, 0, j]
                    w1 -= Jo[a, 1, j]
                    w2 -= Jo[a, 2, j]
                beta[6 * i, j] = Jvo[i, 0, j]
                beta[6 * i + 1, j] = Jvo[i, 1, j]
                beta[6 * i + 2, j] = Jvo[i, 2, j]
                beta[6 * i + 3, j] = ca * w0 - sa * w1 + pry * w2
                beta[6 * i + 4, j] = sa * w0 + ca * w1 - prx * w2
                beta[6 * i + 5, j] = w2
    # object rows of M: G_o⁺ beta_o; object rows of beta: beta_o
    gpinv = matrix_view(fp, ip, F_GOPINV, 3, L)
    for k in range(3):
        for j in range(m):
            s = 0.0
            for r in range(L):
                s += gpinv[k, r] * bo[r, j]
            M[3 * nvo + k, j] = s
    if with_beta:
        for r in range(L):
            for j in range(m):
                beta[6 * nvo + r, j] = bo[r, j]


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def internal_basis(ip: Arr, fp: Arr, ws: Arr) -> None:
    """Orthonormal basis Qi (m, n_int) of the range of β_oᵀ V_int (twice-iterated
    modified Gram–Schmidt; n_int ≤ 3)."""
    m = ip[I_M1] + ip[I_M2]
    L, nint = ip[I_L], ip[I_NINT]
    if nint == 0:
        return
    bo = matrix_view(ws, ip, W_BO, L, m)
    V = matrix_view(fp, ip, F_VINT, L, nint)
    Qi = matrix_view(ws, ip, W_QI, m, nint)
    for c in range(nint):
        for j in range(m):
            s = 0.0
            for r in range(L):
                s += bo[r, j] * V[r, c]
            Qi[j, c] = s
        for _rep in range(2):
            for p in range(c):
                d = 0.0
                for j in range(m):
                    d += Qi[j, p] * Qi[j, c]
                for j in range(m):
                    Qi[j, c] -= d * Qi[j, p]
        nrm = 0.0
        for j in range(m):
            nrm += Qi[j, c] * Qi[j, c]
        nrm = math.sqrt(nrm)
        for j in range(m):
            Qi[j, c] = Qi[j, c] / nrm if nrm > 0.0 else 0.0


key_cache_on_layout(globals())  # a kernel compiled for another layout is never loaded
