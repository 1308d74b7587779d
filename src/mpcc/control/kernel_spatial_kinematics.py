r"""Compiled kinematics of a tree of revolute joints: placements, frame Jacobians, gravity.

What Pinocchio's ``forwardKinematics``, ``updateFramePlacements``,
``getFrameJacobian(LOCAL)`` and ``computeGeneralizedGravity`` give for a model whose
joints all turn about a fixed unit axis a of their own frame (Pinocchio's
``JointModelRX``, ``RY``, ``RZ``, ``RevoluteUnaligned``: URDF revolute joints), in one
compiled pass on the packed arguments of :mod:`mpcc.control.spatial_slots`:

* joint i: :math:`{}^oM_i = {}^oM_{\lambda(i)}\,M_i^{place}\,R_{a_i}(q_i)` with
  :math:`R_a(q) = \cos q\,I + \sin q\,[a]_\times + (1 - \cos q)\,a a^T`;
* frame f on joint i: :math:`{}^oM_f = {}^oM_i\,M_f`;
* its LOCAL Jacobian, column of each joint j supporting it, with the world axis
  :math:`z_j = R_j a_j`: :math:`[R_f^T(z_j \times (p_f - p_j));\ R_f^T z_j]` (``[v; ω]``
  at the frame's origin);
* the generalized gravity :math:`g_j = z_j \cdot \big((c_j^{sub} - m_j^{sub} p_j)
  \times (-\mathbf g)\big)`, with :math:`m^{sub}` and :math:`c^{sub}` the mass and first
  moment of the links distal of j.

Tested equal to Pinocchio to round-off (tests/test_spatial_tick.py).
"""

from __future__ import annotations

import math

from numba import njit

from mpcc.control.kernel_slots import I_M1, I_M2, _v1, _v2, _v3
from mpcc.control.layout import key_cache_on_layout
from mpcc.control.linalg_nb import FASTMATH, Arr
from mpcc.control.spatial_slots import (
    F_AXIS,
    F_FPL,
    F_GRAV,
    F_INER,
    F_JPL,
    I_FPAR,
    I_JCOL,
    I_JPAR,
    I_NF,
    I_NJ,
    W_GRAVT,
    W_JL,
    W_OMF,
    W_OMI,
    W_SUB,
    W_TMP,
)


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def compose(a: Arr, b: Arr, out: Arr) -> None:
    """out = a * b for placements (12,) (rotation row-major, then translation)."""
    for r in range(3):
        for c in range(3):
            out[3 * r + c] = a[3 * r] * b[c] + a[3 * r + 1] * b[3 + c] + a[3 * r + 2] * b[6 + c]
        out[9 + r] = a[9 + r] + a[3 * r] * b[9] + a[3 * r + 1] * b[10] + a[3 * r + 2] * b[11]


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def compose_inverse(a: Arr, b: Arr, out: Arr) -> None:
    """out = a⁻¹ * b for placements (12,)."""
    for r in range(3):
        for c in range(3):
            out[3 * r + c] = a[r] * b[c] + a[3 + r] * b[3 + c] + a[6 + r] * b[6 + c]
        d0, d1, d2 = b[9] - a[9], b[10] - a[10], b[11] - a[11]
        out[9 + r] = a[r] * d0 + a[3 + r] * d1 + a[6 + r] * d2


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def _axis_rotation(x: float, y: float, z: float, q: float, out: Arr) -> None:
    """out[:9] = R_a(q) row-major, for the unit axis a = (x, y, z)."""
    c, s = math.cos(q), math.sin(q)
    t = 1.0 - c
    out[0], out[1], out[2] = c + t * x * x, t * x * y - s * z, t * x * z + s * y
    out[3], out[4], out[5] = t * x * y + s * z, c + t * y * y, t * y * z - s * x
    out[6], out[7], out[8] = t * x * z - s * y, t * y * z + s * x, c + t * z * z


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def joint_placements(ip: Arr, fp: Arr, ws: Arr, q: Arr) -> None:
    """World placements of every joint and of the evaluated frames at ``q`` (robot order)."""
    n, nf = ip[I_NJ], ip[I_NF]
    par = _v1(ip, ip, I_JPAR, n)
    col = _v1(ip, ip, I_JCOL, n)
    fpar = _v1(ip, ip, I_FPAR, nf)
    jpl = _v2(fp, ip, F_JPL, n, 12)
    axis = _v2(fp, ip, F_AXIS, n, 3)
    fpl = _v2(fp, ip, F_FPL, nf, 12)
    omi = _v2(ws, ip, W_OMI, n, 12)
    omf = _v2(ws, ip, W_OMF, nf, 12)
    tmp = _v1(ws, ip, W_TMP, 24)  # scratch: the joint's rotation, then M_i^place R_a(q)
    rot, loc = tmp[:12], tmp[12:]
    for i in range(n):
        _axis_rotation(axis[i, 0], axis[i, 1], axis[i, 2], q[col[i]], rot)
        a = jpl[i]
        for r in range(3):
            for c in range(3):
                loc[3 * r + c] = (
                    a[3 * r] * rot[c] + a[3 * r + 1] * rot[3 + c] + a[3 * r + 2] * rot[6 + c]
                )
            loc[9 + r] = a[9 + r]
        if par[i] < 0:
            omi[i, :] = loc
        else:
            compose(omi[par[i]], loc, omi[i])
    for f in range(nf):
        compose(omi[fpar[f]], fpl[f], omf[f])


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def frame_jacobians(ip: Arr, fp: Arr, ws: Arr) -> None:
    """The LOCAL Jacobian ``(6, m)`` of every evaluated frame (after
    :func:`joint_placements`), columns in robot order."""
    m = ip[I_M1] + ip[I_M2]
    n, nf = ip[I_NJ], ip[I_NF]
    par = _v1(ip, ip, I_JPAR, n)
    col = _v1(ip, ip, I_JCOL, n)
    fpar = _v1(ip, ip, I_FPAR, nf)
    omi = _v2(ws, ip, W_OMI, n, 12)
    omf = _v2(ws, ip, W_OMF, nf, 12)
    jl = _v3(ws, ip, W_JL, nf, 6, m)
    axis = _v2(fp, ip, F_AXIS, n, 3)
    for f in range(nf):
        J = jl[f]
        for r in range(6):
            for c in range(m):
                J[r, c] = 0.0
        R = omf[f]
        j = fpar[f]
        while j >= 0:
            o, a = omi[j], axis[j]
            zx = o[0] * a[0] + o[1] * a[1] + o[2] * a[2]
            zy = o[3] * a[0] + o[4] * a[1] + o[5] * a[2]
            zz = o[6] * a[0] + o[7] * a[1] + o[8] * a[2]
            dx, dy, dz = R[9] - o[9], R[10] - o[10], R[11] - o[11]
            vx, vy, vz = zy * dz - zz * dy, zz * dx - zx * dz, zx * dy - zy * dx
            k = col[j]
            for r in range(3):
                J[r, k] = R[r] * vx + R[3 + r] * vy + R[6 + r] * vz
                J[3 + r, k] = R[r] * zx + R[3 + r] * zy + R[6 + r] * zz
            j = par[j]


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def gravity(ip: Arr, fp: Arr, ws: Arr) -> None:
    """g(q) ``(m,)`` N·m into the workspace (after :func:`joint_placements`)."""
    n = ip[I_NJ]
    par = _v1(ip, ip, I_JPAR, n)
    col = _v1(ip, ip, I_JCOL, n)
    iner = _v2(fp, ip, F_INER, n, 4)
    grav = _v1(fp, ip, F_GRAV, 3)
    omi = _v2(ws, ip, W_OMI, n, 12)
    sub = _v2(ws, ip, W_SUB, n, 4)
    g = _v1(ws, ip, W_GRAVT, ip[I_M1] + ip[I_M2])
    axis = _v2(fp, ip, F_AXIS, n, 3)
    for i in range(n):
        o, mass = omi[i], iner[i, 0]
        sub[i, 0] = mass
        for r in range(3):  # mass times the centre of mass, world
            lever = o[3 * r] * iner[i, 1] + o[3 * r + 1] * iner[i, 2] + o[3 * r + 2] * iner[i, 3]
            sub[i, 1 + r] = mass * (o[9 + r] + lever)
    fx, fy, fz = -grav[0], -grav[1], -grav[2]
    for i in range(n - 1, -1, -1):  # parents come before their children
        o, a = omi[i], axis[i]
        zx = o[0] * a[0] + o[1] * a[1] + o[2] * a[2]
        zy = o[3] * a[0] + o[4] * a[1] + o[5] * a[2]
        zz = o[6] * a[0] + o[7] * a[1] + o[8] * a[2]
        dx = sub[i, 1] - sub[i, 0] * o[9]
        dy = sub[i, 2] - sub[i, 0] * o[10]
        dz = sub[i, 3] - sub[i, 0] * o[11]
        g[col[i]] = zx * (dy * fz - dz * fy) + zy * (dz * fx - dx * fz) + zz * (dx * fy - dy * fx)
        if par[i] >= 0:
            for r in range(4):
                sub[par[i], r] += sub[i, r]


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def kinematics(ip: Arr, fp: Arr, ws: Arr, q: Arr) -> None:
    """Placements, frame Jacobians and g(q) at ``q`` ``(m,)`` rad, robot order."""
    joint_placements(ip, fp, ws, q)
    frame_jacobians(ip, fp, ws)
    gravity(ip, fp, ws)


key_cache_on_layout(globals())  # a kernel compiled for another layout is never loaded
