r"""Compiled spatial closed-chain matrices and the object's pose from the tips.

The maths of :class:`mpcc.control.spatial_chain.SpatialChain` (β_o, J_vo, the paper's β,
the point map :math:`M_\theta = [J_{vo,1}; \dots; G_o^+\beta_o]`) and of
:meth:`mpcc.control.SpatialController.object_pose` (a rigid tip, or the Kabsch fit of the
tips' points), on the frames and LOCAL Jacobians of
:mod:`mpcc.control.kernel_spatial_kinematics`. Twists are ``[v; ω]``; a placement T
(frame b → frame a) moves one by :math:`v_a = R v_b + p \times R\omega_b`,
:math:`\omega_a = R\omega_b`.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from mpcc.control.kernel_slots import (
    F_GOPINV,
    I_L,
    I_M1,
    I_M2,
    I_NL,
    I_NVO,
    W_BETA,
    W_BO,
    W_M,
    _v1,
    _v2,
    _v3,
)
from mpcc.control.kernel_spatial_kinematics import compose, compose_inverse
from mpcc.control.layout import key_cache_on_layout
from mpcc.control.linalg_nb import FASTMATH, Arr
from mpcc.control.spatial_slots import (
    F_ALEN,
    F_H,
    F_POSE0,
    F_REFP,
    F_SGPL,
    F_STRANS,
    F_T2O,
    I_GROWS,
    I_NF,
    I_SRIGID,
    I_VOSIDE,
    W_JL,
    W_KPTS,
    W_OMF,
    W_SPOSE,
    W_STR,
    W_T12,
    W_TIPJ,
    W_TMP,
)


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def _move_twists(T: Arr, Jb: Arr, Ja: Arr, m: int) -> None:
    """Ja (6, m) = Ad(T) Jb for a placement T (12,) (frame b → frame a)."""
    for c in range(m):
        w0, w1, w2 = Jb[3, c], Jb[4, c], Jb[5, c]
        v0, v1, v2 = Jb[0, c], Jb[1, c], Jb[2, c]
        r0 = T[0] * w0 + T[1] * w1 + T[2] * w2
        r1 = T[3] * w0 + T[4] * w1 + T[5] * w2
        r2 = T[6] * w0 + T[7] * w1 + T[8] * w2
        Ja[3, c], Ja[4, c], Ja[5, c] = r0, r1, r2
        Ja[0, c] = T[0] * v0 + T[1] * v1 + T[2] * v2 + T[10] * r2 - T[11] * r1
        Ja[1, c] = T[3] * v0 + T[4] * v1 + T[5] * v2 + T[11] * r0 - T[9] * r2
        Ja[2, c] = T[6] * v0 + T[7] * v1 + T[8] * v2 + T[9] * r1 - T[10] * r0


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def _kabsch(ip: Arr, fp: Arr, ws: Arr) -> None:
    """The rigid motion D carrying the tips' points from q_0 to now (least squares), then
    the pose D X_o(q_0)."""
    omf = _v2(ws, ip, W_OMF, ip[I_NF], 12)
    P0 = _v2(fp, ip, F_REFP, 8, 3)
    P1 = _v2(ws, ip, W_KPTS, 8, 3)
    a = fp[ip[F_ALEN]]
    for k in range(2):
        T = omf[k]
        for i in range(4):
            for r in range(3):
                P1[4 * k + i, r] = T[9 + r] + (a * T[3 * r + i - 1] if i > 0 else 0.0)
    c0, c1 = np.zeros(3), np.zeros(3)
    for k in range(8):
        for r in range(3):
            c0[r] += P0[k, r] / 8.0
            c1[r] += P1[k, r] / 8.0
    H = np.zeros((3, 3))
    for k in range(8):
        for r in range(3):
            for c in range(3):
                H[r, c] += (P0[k, r] - c0[r]) * (P1[k, c] - c1[c])
    U, _s, Vt = np.linalg.svd(H)
    d = 1.0 if np.linalg.det(Vt.T @ U.T) >= 0.0 else -1.0
    D = _v1(ws, ip, W_T12, 12)
    for r in range(3):
        for c in range(3):
            D[3 * r + c] = Vt[0, r] * U[c, 0] + Vt[1, r] * U[c, 1] + d * Vt[2, r] * U[c, 2]
    for r in range(3):
        D[9 + r] = c1[r] - (D[3 * r] * c0[0] + D[3 * r + 1] * c0[1] + D[3 * r + 2] * c0[2])
    compose(D, _v1(fp, ip, F_POSE0, 12), _v1(ws, ip, W_SPOSE, 12))


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def object_pose(ip: Arr, fp: Arr, ws: Arr) -> None:
    """The object's placement from the tips (a rigid grasp's tip, else the Kabsch fit)."""
    r = ip[I_SRIGID]
    if r >= 0:
        omf = _v2(ws, ip, W_OMF, ip[I_NF], 12)
        compose(omf[r], _v1(fp, ip, F_T2O, 12), _v1(ws, ip, W_SPOSE, 12))
    else:
        _kabsch(ip, fp, ws)


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def _grasp_jacobian(ip: Arr, fp: Arr, ws: Arr) -> None:
    """The tips' Jacobians in transmission axes and β_o ``(L, m)``."""
    m, L = ip[I_M1] + ip[I_M2], ip[I_L]
    pose = _v1(ws, ip, W_SPOSE, 12)
    gpl = _v2(fp, ip, F_SGPL, 2, 12)
    tr = _v2(ws, ip, W_STR, 2, 12)
    omf = _v2(ws, ip, W_OMF, ip[I_NF], 12)
    jl = _v3(ws, ip, W_JL, ip[I_NF], 6, m)
    tipj = _v3(ws, ip, W_TIPJ, 2, 6, m)
    H = _v2(fp, ip, F_H, L, 6)
    bo = _v2(ws, ip, W_BO, L, m)
    T = _v1(ws, ip, W_T12, 12)
    row = 0
    for k in range(2):
        compose(pose, gpl[k], tr[k])
        compose_inverse(tr[k], omf[k], T)
        _move_twists(T, jl[k], tipj[k], m)
        for h in range(row, row + ip[ip[I_GROWS] + k]):
            for c in range(m):
                t = 0.0
                for a in range(6):
                    t += H[h, a] * tipj[k, a, c]
                bo[h, c] = t
        row += ip[ip[I_GROWS] + k]


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def chain_matrices(ip: Arr, fp: Arr, ws: Arr, with_beta: bool) -> None:
    """β_o, M_θ and (``with_beta``) the paper's β at the pose of :func:`object_pose`."""
    m, L, nvo, nl = ip[I_M1] + ip[I_M2], ip[I_L], ip[I_NVO], ip[I_NL]
    _grasp_jacobian(ip, fp, ws)
    jl = _v3(ws, ip, W_JL, ip[I_NF], 6, m)
    tipj = _v3(ws, ip, W_TIPJ, 2, 6, m)
    bo = _v2(ws, ip, W_BO, L, m)
    M = _v2(ws, ip, W_M, nl, m)
    gpi = _v2(fp, ip, F_GOPINV, 6, L)
    for r in range(6):  # G_o⁺ β_o, the object's rows
        for c in range(m):
            t = 0.0
            for h in range(L):
                t += gpi[r, h] * bo[h, c]
            M[6 * nvo + r, c] = t
    for v in range(nvo):
        M[6 * v : 6 * v + 6, :] = jl[2 + v]
    if not with_beta:
        return
    beta = _v2(ws, ip, W_BETA, 12 * nvo + L, m)
    side = _v2(ip, ip, I_VOSIDE, max(nvo, 1), 4)
    trans = _v3(fp, ip, F_STRANS, max(nvo, 1), 6, 6)
    tr = _v2(ws, ip, W_STR, 2, 12)
    omf = _v2(ws, ip, W_OMF, ip[I_NF], 12)
    at = _v2(ws, ip, W_TMP, 6, m)
    T = _v1(ws, ip, W_T12, 12)
    for v in range(nvo):
        own, other, d0, d1 = side[v, 0], side[v, 1], side[v, 2], side[v, 3]
        for r in range(6):  # the transfer of the other tip's motion, minus own distal joints
            for c in range(m):
                t = -tipj[own, r, c] if d0 <= c < d1 else 0.0
                for a in range(6):
                    t += trans[v, r, a] * tipj[other, a, c]
                at[r, c] = t
        compose_inverse(omf[2 + v], tr[own], T)
        beta[12 * v : 12 * v + 6, :] = jl[2 + v]
        _move_twists(T, at, beta[12 * v + 6 : 12 * v + 12], m)
    beta[12 * nvo :, :] = bo


key_cache_on_layout(globals())  # a kernel compiled for another layout is never loaded
