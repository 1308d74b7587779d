r"""The simulation loop's compiled steps (numba, cached on disk): a planar run's recorded
sample (:func:`record_sample`) and a servo-stiffness update of the tendons
(:func:`write_stiffness_terms`), each one call instead of a dozen small NumPy operations
at ~1 µs each.

A sample is one row of the :class:`~mpcc.simulation.state.Sampler`'s preallocated
``(capacity, width)`` buffer:

=========================  ==========================================================
columns                    quantity
=========================  ==========================================================
0                          time t, s
1                          kinetic plus servo spring energy, J
2 … 4                      the object's displacement [dx, dy, dφ] (its slide and hinge
                           joints: world axes), m, m, rad
5 … 5 + m − 1              joint displacements θ − θ(0), rad
then 3 per virtual object  [dx, dy, dφ] in the point's frame at t = 0 (m, m, rad; the
                           angle continuous across ±π)
then 2 per chain point     the arms' joint and tip positions (x, y), m
=========================  ==========================================================

Columns 2 … 5 + m + 3 n_vo − 1 are the displacement groups the
:class:`~mpcc.simulation.monitor.Monitor` watches, contiguous. The spring energy is
:math:`\tfrac12\,\Delta\theta^T K_j \Delta\theta` with the servo's current K_j.

The NumPy read-out took ~12.5 µs a sample, :func:`record_sample` ~1.2 µs; the NumPy and
LAPACK tendon update ~5.2 µs, through :func:`write_stiffness_terms` ~1.4 µs (timeit, warm,
``ServoTendons.set_stiffness`` as a whole).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from mpcc.control.linalg_nb import cholesky

Arr = np.ndarray

OBJECT, JOINTS = 2, 5
"""First columns of the object's and the joints' displacements."""


@njit(cache=True, error_model="numpy")
def record_sample(
    rows: Arr,
    k: int,
    t: float,
    qpos: Arr,
    xpos: Arr,
    site_xpos: Arr,
    xmat: Arr,
    energy: Arr,
    K: Arr,
    ix: Arr,
    cf: Arr,
) -> float:
    """Write sample ``k`` into ``rows[k]``; returns the spring energy, J.

    Args:
        rows: The sample buffer ``(capacity, width)`` (layout: the module docstring).
        k: The row to write (the previous row gives the angles' continuation).
        t: Time, s.
        qpos, xpos, site_xpos, xmat: MuJoCo's ``data.qpos``, ``data.xpos``
            ``(nbody, 3)``, ``data.site_xpos`` ``(nsite, 3)``, ``data.xmat``
            ``(nbody, 9)`` (derived quantities up to date).
        energy: ``data.energy`` ``(2,)`` (its kinetic part, J, is read).
        K: The servo's current K_j ``(m, m)``, N·m/rad.
        ix: Packed indices: [m, n_vo, n_pts, arm qpos (m), object qpos (3), virtual
            objects' bodies (n_vo), per point its kind (0 body, 1 site) (n_pts), per point
            its body or site id (n_pts)].
        cf: Packed constants: [θ(0) (m), the virtual objects' initial positions (2 n_vo,
            x then y each), their initial angles (n_vo)], rad, m.
    """
    m, n_vo, n_pts = ix[0], ix[1], ix[2]
    row = rows[k]
    spring = _joints(row, qpos, K, ix, cf, m)
    row[0] = t
    row[1] = energy[1] + spring
    for i in range(3):
        row[OBJECT + i] = qpos[ix[3 + m + i]]
    _virtual_objects(rows, k, xpos, xmat, ix, cf, m, n_vo)
    base = JOINTS + m + 3 * n_vo
    a_kind, a_id = 6 + m + n_vo, 6 + m + n_vo + n_pts
    for p in range(n_pts):
        src = xpos if ix[a_kind + p] == 0 else site_xpos
        i = ix[a_id + p]
        row[base + 2 * p] = src[i, 0]
        row[base + 2 * p + 1] = src[i, 1]
    return spring


@njit(inline="always")
def _joints(row: Arr, qpos: Arr, K: Arr, ix: Arr, cf: Arr, m: int) -> float:
    """The joints' displacements θ − θ(0) into ``row``; returns ½ ΔθᵀK_jΔθ, J."""
    for i in range(m):
        row[JOINTS + i] = qpos[ix[3 + i]] - cf[i]
    spring = 0.0
    for i in range(m):
        s = 0.0
        for j in range(m):
            s += K[i, j] * row[JOINTS + j]
        spring += row[JOINTS + i] * s
    return 0.5 * spring


@njit(inline="always")
def _virtual_objects(
    rows: Arr, k: int, xpos: Arr, xmat: Arr, ix: Arr, cf: Arr, m: int, n_vo: int
) -> None:
    """Each virtual object's displacement in its frame at t = 0 into ``rows[k]``: [dx, dy]
    turned by −φ(0), and its angle continued from the previous row past ±π."""
    row = rows[k]
    base = JOINTS + m
    for v in range(n_vo):
        b = ix[6 + m + v]
        a0 = cf[m + 2 * n_vo + v]
        c, s = math.cos(a0), math.sin(a0)
        dx = xpos[b, 0] - cf[m + 2 * v]
        dy = xpos[b, 1] - cf[m + 2 * v + 1]
        last = rows[k - 1, base + 3 * v + 2] if k > 0 else 0.0
        raw = math.atan2(xmat[b, 3], xmat[b, 0]) - a0 - last
        row[base + 3 * v] = c * dx + s * dy
        row[base + 3 * v + 1] = -s * dx + c * dy
        row[base + 3 * v + 2] = last + ((raw + math.pi) % (2 * math.pi) - math.pi)


@njit(cache=True, error_model="numpy")
def write_stiffness_terms(
    K: Arr,
    theta0: Arr,
    slots: Arr,
    prm: Arr,
    stiffness: Arr,
    damping: Arr,
    rest: Arr,
    S: Arr,
    L: Arr,
) -> bool:
    r"""Write K_j's Cholesky terms into servo tendons 0 … m − 1; False (nothing written)
    when K_j's symmetric part is not positive definite.

    With :math:`\tfrac12(K_j + K_j^T) = L L^T`, tendon i gets the coefficients
    :math:`l_i` (column i of L), unit stiffness, no damping and spring length
    :math:`l_i^T\theta(0)` (:mod:`mpcc.simulation.impedance`).

    Args:
        K: K_j ``(m, m)``, N·m/rad.
        theta0: The servo's rest posture θ(0) ``(m,)``, rad.
        slots: ``(m, m)`` indices into ``prm`` of each tendon's joint coefficients.
        prm: The model's ``wrap_prm``; stiffness, damping: its ``tendon_stiffness`` and
            ``tendon_damping``; rest: its ``tendon_lengthspring`` ``(ntendon, 2)``.
        S, L: ``(m, m)`` scratch.
    """
    m = K.shape[0]
    for i in range(m):
        for j in range(m):
            S[i, j] = 0.5 * (K[i, j] + K[j, i])
    if not cholesky(S, m, L):
        return False
    for i in range(m):
        r = 0.0
        for j in range(m):
            prm[slots[i, j]] = L[j, i]
            r += L[j, i] * theta0[j]
        stiffness[i] = 1.0
        damping[i] = 0.0
        rest[i, 0] = r
        rest[i, 1] = r
    return True
