r"""The compiled spatial servo tick: one call from q, dq to τ.

:func:`spatial_tick` evaluates, on the packed arguments of
:class:`mpcc.control.spatial_pack.SpatialPack`,

.. math:: \tau = K_j(q)\,(q_{ref} - q) - B_j\dot q + g(q) + \tau_o

in one compiled pass: the kinematics (:mod:`.kernel_spatial_kinematics`: joint and frame
placements of revolute joints about any fixed axis, LOCAL frame Jacobians, g(q)), the
object's pose and the chain's matrices (:mod:`.kernel_spatial_chain`), then K_j:
``exact`` by the planar controller's kernel, which takes the same slots
(:func:`mpcc.control.kernel_exact.exact_stiffness`: the closed form, or the least
squares where C* is not realisable), ``paper`` by its row-oriented arrangement
(:func:`mpcc.control.kernel_spatial_paper.spatial_paper_stiffness`: the maths of
:func:`mpcc.control.kernel_paper.paper_stiffness` with every loop along contiguous rows).

The fail-safe checks of :mod:`mpcc.control.safety` are in the same call, with the
planar tick's helpers (:mod:`mpcc.control.kernels`): q and dq finite (else ``BAD_INPUT``,
nothing computed), the last finite q kept (``W_QLAST``, for the hold torque), K_j's
relative jump from the previous tick's (``W_KPREV``), the rank against the reference rank,
the optional first-order filter on K_j (``W_KF``) and the clipping to the effort limits
(``F_TMAX``, the clipped joints in ``W_SATMASK``, counted in ``W_SATCOUNT``).

Status, its code (``& CODE``): :data:`~mpcc.control.kernel_slots.OK`, ``NOT_REALISABLE``
(``exact`` could not realise C* at q: K_j is its weighted least squares in closed form,
:mod:`mpcc.control.kernel_lsq`), ``BAD_SIZE`` or ``BAD_INPUT`` (nothing computed); its
flags: ``SATURATED``, ``JUMPED``, ``RANK_DROP`` (the rank below the reference rank),
:data:`~mpcc.control.spatial_slots.FEEDFORWARD_CUT` (g + τ_o alone beyond a clipped
joint's limit) and :data:`~mpcc.control.spatial_slots.HELD` (τ not finite: the caller
holds).
"""

from __future__ import annotations

import math

from numba import njit

from mpcc.control.kernel_exact import exact_stiffness
from mpcc.control.kernel_slots import (
    BAD_SIZE,
    F_B,
    F_QREF,
    F_SCAL,
    F_TMAX,
    I_M1,
    I_M2,
    I_METHOD,
    JUMPED,
    N_OUT,
    N_SCAL,
    O_JUMP,
    O_RANK,
    O_STATUS,
    OK,
    RANK_DROP,
    S_ALPHA,
    S_JUMP,
    S_RANK0,
    SATURATED,
    W_E,
    W_K,
    W_KF,
    W_KPREV,
    W_OUT,
    W_SATMASK,
    _v1,
    _v2,
)
from mpcc.control.kernel_spatial_chain import chain_matrices, object_pose
from mpcc.control.kernel_spatial_kinematics import kinematics
from mpcc.control.kernel_spatial_paper import spatial_paper_stiffness
from mpcc.control.kernels import (
    clip_torque,
    filter_stiffness,
    measurement_status,
    stiffness_change,
)
from mpcc.control.layout import key_cache_on_layout
from mpcc.control.linalg_nb import FASTMATH, Arr
from mpcc.control.spatial_slots import (
    F_TAUO,
    FEEDFORWARD_CUT,
    HELD,
    W_GRAVT,
    W_QLAST,
    W_SATCOUNT,
)

__all__ = ["spatial_stiffness", "spatial_tick"]


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def _torque(ip: Arr, fp: Arr, q: Arr, dq: Arr, tau: Arr, k_slot: int) -> None:
    """τ = K (q_ref − q) − B_j dq + g(q) + τ_o, K the block at ``k_slot`` (K_j or K_f)."""
    m = ip[I_M1] + ip[I_M2]
    K = _v2(fp, ip, k_slot, m, m)
    B = _v2(fp, ip, F_B, m, m)
    qref = _v1(fp, ip, F_QREF, m)
    g = _v1(fp, ip, W_GRAVT, m)
    tau_o = _v1(fp, ip, F_TAUO, m)
    e = _v1(fp, ip, W_E, m)
    for j in range(m):
        e[j] = qref[j] - q[j]
    for r in range(m):
        t = g[r] + tau_o[r]
        for j in range(m):
            t += K[r, j] * e[j] - B[r, j] * dq[j]
        tau[r] = t


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def _watch(ip: Arr, fp: Arr, status: int) -> int:
    """K_j's relative jump from ``W_KPREV`` (into the facts; K_j becomes the next tick's
    ``W_KPREV``), the JUMPED and RANK_DROP flags."""
    m = ip[I_M1] + ip[I_M2]
    scal = _v1(fp, ip, F_SCAL, N_SCAL)
    out = _v1(fp, ip, W_OUT, N_OUT)
    d2, n2 = stiffness_change(ip, fp)
    jump = math.sqrt(d2 / n2) if n2 > 0.0 else 0.0
    out[O_JUMP] = jump
    if jump > scal[S_JUMP]:
        status |= JUMPED
    if out[O_RANK] < scal[S_RANK0]:
        status |= RANK_DROP
    K = _v1(fp, ip, W_K, m * m)
    Kp = _v1(fp, ip, W_KPREV, m * m)
    for i in range(m * m):
        Kp[i] = K[i]
    return status


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def spatial_stiffness(ip: Arr, fp: Arr, q: Arr) -> int:
    """Kinematics, pose, matrices and K_j at ``q`` (``ip[I_METHOD]`` 0: exact, 1: paper)
    into the workspace; returns the status."""
    ws = fp
    m = ip[I_M1] + ip[I_M2]
    if q.shape[0] != m:
        return BAD_SIZE
    method = ip[I_METHOD]
    kinematics(ip, fp, ws, q)
    object_pose(ip, fp, ws)
    chain_matrices(ip, fp, ws, method == 1)
    K = _v2(ws, ip, W_K, m, m)
    if method == 0:
        status = exact_stiffness(ip, fp, ws, K)
    else:
        status = spatial_paper_stiffness(ip, fp, ws, K)
    _v1(ws, ip, W_OUT, N_OUT)[O_STATUS] = status
    return status


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def spatial_tick(ip: Arr, fp: Arr, q: Arr, dq: Arr, tau: Arr) -> int:
    """One servo tick into ``tau`` ``(m,)`` N·m with the safety checks; returns the status
    (module docstring)."""
    m = ip[I_M1] + ip[I_M2]
    bad = measurement_status(q, dq, tau, m)
    if bad != OK:
        return bad
    status = spatial_stiffness(ip, fp, q)
    q_last = _v1(fp, ip, W_QLAST, m)
    for j in range(m):
        q_last[j] = q[j]
    _torque(ip, fp, q, dq, tau, W_K)
    s = 0.0
    for j in range(m):
        s += tau[j] * tau[j]
    if not math.isfinite(s):  # no stiffness this tick: the caller holds
        return status | HELD
    status = _watch(ip, fp, status)
    alpha = fp[ip[F_SCAL] + S_ALPHA]
    if alpha < 1.0:  # τ with the filtered K_j
        filter_stiffness(ip, fp, alpha)
        _torque(ip, fp, q, dq, tau, W_KF)
    if clip_torque(ip, fp, fp, tau):
        status |= SATURATED | _count_saturation(ip, fp)
    return status


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def _count_saturation(ip: Arr, fp: Arr) -> int:
    """A clipped tick: the clipped joints counted (``W_SATCOUNT``); FEEDFORWARD_CUT (and
    counted) where, at a clipped joint, |g(q) + τ_o| alone exceeds the limit."""
    m = ip[I_M1] + ip[I_M2]
    g = _v1(fp, ip, W_GRAVT, m)
    tau_o = _v1(fp, ip, F_TAUO, m)
    tmax = _v1(fp, ip, F_TMAX, m)
    mask = _v1(fp, ip, W_SATMASK, m)
    counts = _v1(fp, ip, W_SATCOUNT, m + 1)
    cut = 0
    for r in range(m):
        if mask[r] != 0.0:
            counts[r] += 1.0
            if abs(g[r] + tau_o[r]) > tmax[r]:
                cut = FEEDFORWARD_CUT
    if cut:
        counts[m] += 1.0
    return cut


key_cache_on_layout(globals())  # a kernel compiled for another layout is never loaded
