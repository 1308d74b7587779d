r"""The compiled spatial servo tick: one call from q, dq to τ.

:func:`spatial_tick` evaluates, on the packed arguments of
:class:`mpcc.control.spatial_pack.SpatialPack`,

.. math:: \tau = K_j(q)\,(q_{ref} - q) - B_j\dot q + g(q) + \tau_o

in one compiled pass: the kinematics (:mod:`.kernel_spatial_kinematics`: joint and frame
placements of revolute joints about any fixed axis, LOCAL frame Jacobians, g(q)), the
object's pose and the chain's matrices (:mod:`.kernel_spatial_chain`), then K_j by the
planar controller's stiffness kernels, which take the same slots: ``exact``
(:func:`mpcc.control.kernel_exact.exact_stiffness`: the closed form, or the least
squares where C* is not realisable) and ``paper``
(:func:`mpcc.control.kernel_paper.paper_stiffness`).

Status: :data:`~mpcc.control.kernel_slots.OK`, ``NOT_REALISABLE`` (``exact`` could not
realise C* at q: K_j is its weighted least squares in closed form,
:mod:`mpcc.control.kernel_lsq`) or ``BAD_SIZE`` (nothing computed).
"""

from __future__ import annotations

from numba import njit

from mpcc.control.kernel_exact import exact_stiffness
from mpcc.control.kernel_paper import paper_stiffness
from mpcc.control.kernel_slots import (
    BAD_SIZE,
    F_B,
    F_QREF,
    I_M1,
    I_M2,
    I_METHOD,
    N_OUT,
    O_STATUS,
    W_E,
    W_K,
    W_OUT,
    _v1,
    _v2,
)
from mpcc.control.kernel_spatial_chain import chain_matrices, object_pose
from mpcc.control.kernel_spatial_kinematics import kinematics
from mpcc.control.linalg_nb import FASTMATH, Arr
from mpcc.control.spatial_slots import F_TAUO, W_GRAVT

__all__ = ["spatial_stiffness", "spatial_tick"]


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def _torque(ip: Arr, fp: Arr, q: Arr, dq: Arr, tau: Arr) -> None:
    """τ = K_j (q_ref − q) − B_j dq + g(q) + τ_o."""
    m = ip[I_M1] + ip[I_M2]
    K = _v2(fp, ip, W_K, m, m)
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
    status = exact_stiffness(ip, fp, ws, K) if method == 0 else paper_stiffness(ip, fp, ws, K)
    _v1(ws, ip, W_OUT, N_OUT)[O_STATUS] = status
    return status


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def spatial_tick(ip: Arr, fp: Arr, q: Arr, dq: Arr, tau: Arr) -> int:
    """One servo tick into ``tau`` ``(m,)`` N·m; returns the status (module docstring)."""
    m = ip[I_M1] + ip[I_M2]
    if dq.shape[0] != m or tau.shape[0] != m:
        return BAD_SIZE
    status = spatial_stiffness(ip, fp, q)
    if status != BAD_SIZE:
        _torque(ip, fp, q, dq, tau)
    return status
