r"""exact's least squares in joint space without an SVD or an eigensolver (the usual tick).

Where the point map on the allowed motions :math:`A = M_\theta(I - \Pi_{int})` ``(nl, m)``
has full rank :math:`d = m - n_{int} \le nl` and the bound :math:`X \succeq \epsilon I` of
docs/derivations.md §16 does not bind, the least-squares K_j is (§16, *without the bound*)

.. math::

   K_j = A^T\Omega A + k_{int}\,\Pi_{int},\qquad
   \Omega = C^{*-1} - C^{*-1}N\,(N^TC^{*-1}N)^{-1}N^TC^{*-1},

with N = D⁻¹Q₂ ``(nl, nl - d)``, Q₂ an orthonormal basis of the left null space of DA (the
last columns of the Householder QR of :math:`DP_0`, :math:`P_0 = A\,T_0` and T₀ the
complement of the internal directions), and the task scale
:math:`\log\det X^{-1} = 2\log|\det R| - \log\det C^* - 2\sum\log D - \log\det N^TC^{*-1}N`.

:func:`schur_stiffness` certifies both conditions from norms it has at hand and returns
False (nothing written) where it cannot; the caller then takes the general path of
:mod:`mpcc.control.kernel_lsq` (SVD, projection on the cone):

* rank d with margin: :math:`1/(\|R^{-1}\|_F \max D) > (\mathrm{rtol} + 10^{-12})\|P_0\|_F`
  (a lower bound of :math:`\sigma_{min}(A)` above the rank threshold's upper bound, so
  the SVD's rank test gives d too);
* the bound not binding: :math:`\|A^T\Omega A\|_F \ge \lambda_{max}(X_u^{-1})` below
  :math:`1/\epsilon`'s lower bound :math:`\|P_0\|_F^2/(d\cdot10^{-9}\|C^*\|)`.
"""

from __future__ import annotations

import math

from numba import njit

from mpcc.control.kernel_slots import lsq_workspace_size
from mpcc.control.layout import key_cache_on_layout
from mpcc.control.linalg_nb import FASTMATH, Arr, cholesky, householder_qr
from mpcc.control.linalg_rows import dot


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def _complement(A: Arr, Qi: Arr, nint: int, D: Arr, work: Arr, piv: Arr, At: Arr, Pt: Arr) -> float:
    """At ``(m, nl)`` = Aᵀ and Pt ``(d, nl)`` = (D A T₀)ᵀ, T₀ the last d columns of the
    Householder Q of Qi (orthonormal, ⊥ Qi); returns ‖A T₀‖_F."""
    nl, m = A.shape
    d, ni = m - nint, max(nint, 1)
    Qc = work[: m * ni].reshape((m, ni))
    Vq = work[m * ni : 2 * m * ni].reshape((m, ni))
    dq = work[2 * m * ni : 2 * m * ni + ni]
    row = work[2 * m * ni + ni : 2 * m * ni + ni + m]
    if nint:
        for j in range(m):
            for c in range(nint):
                Qc[j, c] = Qi[j, c]
        householder_qr(Qc, m, nint, Vq, dq, piv, False)
    nrm = 0.0
    for i in range(nl):
        for j in range(m):
            row[j] = A[i, j]
            At[j, i] = A[i, j]
        for h in range(nint):  # row ← row H_h (H = H_0 ... H_{nint-1})
            s = 0.0
            for j in range(h, m):
                s += row[j] * Vq[j, h]
            s *= 2.0
            for j in range(h, m):
                row[j] -= s * Vq[j, h]
        for j in range(d):
            v = row[nint + j]
            nrm += v * v
            Pt[j, i] = D[i] * v
    return math.sqrt(nrm)


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def _qr_rows(Pt: Arr, d: int, nl: int, Vt: Arr) -> float:
    """Householder QR of P = Ptᵀ ``(nl, d)``, row by row: on return the lower triangle of
    ``Pt[:, :d]`` is Rᵀ and ``Vt[j, j:]`` the unit reflector of step j; returns log|det R|,
    NaN where a column is dependent."""
    log_r = 0.0
    for j in range(d):
        x = Pt[j]
        v = Vt[j]
        norm = math.sqrt(dot(x, x, j, nl))
        if norm == 0.0:
            return math.nan
        alpha = -norm if x[j] >= 0.0 else norm
        for i in range(j):
            v[i] = 0.0
        for i in range(j, nl):
            v[i] = x[i]
        v[j] -= alpha
        vn = math.sqrt(dot(v, v, j, nl))
        for i in range(j, nl):
            v[i] /= vn
        x[j] = alpha
        log_r += math.log(norm)
        for c in range(j + 1, d):
            y = Pt[c]
            s = 2.0 * dot(v, y, j, nl)
            for i in range(j, nl):
                y[i] -= s * v[i]
    return log_r


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def _inverse_norm(Pt: Arr, d: int, Ri: Arr) -> float:
    """‖R⁻¹‖_F from Rᵀ (the lower triangle of ``Pt[:, :d]``), row by row of (Rᵀ)⁻¹."""
    total = 0.0
    for i in range(d):
        r = Ri[i]
        for j in range(d):
            r[j] = 0.0
        r[i] = 1.0
        for k in range(i):
            w = Pt[i, k]
            rk = Ri[k]
            for j in range(k + 1):
                r[j] -= w * rk[j]
        inv = 1.0 / Pt[i, i]
        for j in range(i + 1):
            r[j] *= inv
        total += dot(r, r, 0, i + 1)
    return math.sqrt(total)


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def _left_null(Vt: Arr, d: int, nl: int, Nt: Arr) -> None:
    """Nt ``(nl - d, nl)``: the rows are the last nl − d columns of Q = H_0 ... H_{d-1}."""
    for c in range(nl - d):
        y = Nt[c]
        for i in range(nl):
            y[i] = 1.0 if i == d + c else 0.0
        for h in range(d - 1, -1, -1):
            v = Vt[h]
            s = 2.0 * dot(v, y, h, nl)
            for i in range(h, nl):
                y[i] -= s * v[i]


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def _omega_factor(Cinv: Arr, D: Arr, Nt: Arr, k: int, Gm: Arr, Lg: Arr, Zt: Arr) -> float:
    r"""Zt ``(k, nl)`` with :math:`Z Z^T = C^{*-1}N(N^TC^{*-1}N)^{-1}N^TC^{*-1}`, N = D⁻¹Q₂
    (Nt = Q₂ᵀ on entry becomes Nᵀ); returns log det NᵀC*⁻¹N, NaN where it is not
    positive definite."""
    nl = Cinv.shape[0]
    for c in range(k):
        y, z = Nt[c], Zt[c]
        for i in range(nl):
            y[i] /= D[i]
        for i in range(nl):
            z[i] = dot(Cinv[i], y, 0, nl)
    for a in range(k):
        for b in range(a, k):
            Gm[a, b] = Gm[b, a] = dot(Nt[a], Zt[b], 0, nl)
    if not cholesky(Gm, k, Lg):
        return math.nan
    logdet = 0.0
    for j in range(k):  # Zt ← Lg⁻¹ Zt
        z = Zt[j]
        for a in range(j):
            w = Lg[j, a]
            za = Zt[a]
            for i in range(nl):
                z[i] -= w * za[i]
        inv = 1.0 / Lg[j, j]
        for i in range(nl):
            z[i] *= inv
        logdet += 2.0 * math.log(Lg[j, j])
    return logdet


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def _task_stiffness(At: Arr, Cli: Arr, Zt: Arr, k: int, Yt: Arr, Y2: Arr, K: Arr) -> float:
    """K ``(m, m)`` = AᵀC*⁻¹A − (AᵀZ)(AᵀZ)ᵀ = AᵀΩA (C*⁻¹ = CliᵀCli, Cli lower; Yt = (Cli A)ᵀ,
    Y2 = AᵀZ scratch); returns ‖K‖_F."""
    m, nl = At.shape
    for r in range(m):
        a, y = At[r], Yt[r]
        for i in range(nl):
            y[i] = dot(Cli[i], a, 0, i + 1)
        for c in range(k):
            Y2[r, c] = dot(Zt[c], a, 0, nl)
    nrm = 0.0
    for r in range(m):
        for c in range(r, m):
            v = dot(Yt[r], Yt[c], 0, nl) - dot(Y2[r], Y2[c], 0, k)
            K[r, c] = K[c, r] = v
            nrm += v * v if r == c else 2.0 * v * v
    return math.sqrt(nrm)


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def schur_stiffness(
    A: Arr,
    Qi: Arr,
    nint: int,
    Cinv: Arr,
    Cli: Arr,
    logdet_c: float,
    D: Arr,
    posture: float,
    internal: float,
    rtol: float,
    c_bound: float,
    work: Arr,
    piv: Arr,
    K: Arr,
) -> tuple[bool, float, float]:
    """exact's least-squares K_j into ``K`` ``(m, m)`` where both certificates hold (module
    docstring); (False, NaN, NaN) and ``K`` undefined elsewhere.

    Args:
        A: Point map on the allowed motions ``(nl, m)``.
        Qi: Orthonormal internal directions ``(m, ≥ n_int)`` (the first ``nint`` columns).
        nint: n_int.
        Cinv, Cli: C*⁻¹ ``(nl, nl)`` and its factor: C*⁻¹ = CliᵀCli, Cli lower.
        logdet_c: log det C*.
        D: Residual scaling ``(nl,)``.
        posture, internal: k_p and k_int, N·m/rad; NaN for the task scale.
        rtol: Relative rank tolerance on A's singular values.
        c_bound: An upper bound of :math:`\\|C^*\\|_2` (its value, or :math:`\\|C^*\\|_F`).
        work: ``lsq_workspace_size(nl, m)`` floats; piv: ≥ m ints (scratch).

    Returns:
        Whether K was written, k_p and k_int (N·m/rad).
    """
    nl, m = A.shape
    d, nan = m - nint, math.nan
    k = nl - d
    if d < 1 or k < 0:
        return False, nan, nan
    kk, o = max(k, 1), 0
    At = work[o : o + m * nl].reshape((m, nl))
    o += m * nl
    Pt = work[o : o + d * nl].reshape((d, nl))
    o += d * nl
    Vt = work[o : o + d * nl].reshape((d, nl))
    o += d * nl
    Ri = work[o : o + d * d].reshape((d, d))
    o += d * d
    Nt = work[o : o + kk * nl].reshape((kk, nl))
    o += kk * nl
    Zt = work[o : o + kk * nl].reshape((kk, nl))
    o += kk * nl
    Gm = work[o : o + kk * kk].reshape((kk, kk))
    o += kk * kk
    Lg = work[o : o + kk * kk].reshape((kk, kk))
    o += kk * kk
    Yt = work[o : o + m * nl].reshape((m, nl))
    o += m * nl
    Y2 = work[o : o + m * kk].reshape((m, kk))
    o += m * kk
    p_norm = _complement(A, Qi, nint, D, work[o:], piv, At, Pt)
    log_r = _qr_rows(Pt, d, nl, Vt)
    d_max = 0.0
    for i in range(nl):
        d_max = max(d_max, D[i])
    if not (rtol + 1e-12) * p_norm * d_max * _inverse_norm(Pt, d, Ri) < 1.0:
        return False, nan, nan  # rank d not certain (or NaN): the SVD decides
    log_g = 0.0
    if k:
        _left_null(Vt, d, nl, Nt)
        log_g = _omega_factor(Cinv, D, Nt, k, Gm, Lg, Zt)
        if math.isnan(log_g):
            return False, nan, nan
    k_norm = _task_stiffness(At, Cli, Zt, k, Yt, Y2, K)
    if not k_norm * (1.0 + 1e-6) * 1e-9 * c_bound * d <= p_norm * p_norm:
        return False, nan, nan  # the bound X ⪰ εI may bind
    log_d = 0.0
    for i in range(nl):
        log_d += math.log(D[i])
    scale = math.exp((2.0 * log_r - logdet_c - 2.0 * log_d - log_g) / d)
    kp = scale if math.isnan(posture) else posture
    ki = scale if math.isnan(internal) else internal
    for r in range(m):
        for c in range(m):
            t = 0.0
            for a in range(nint):
                t += Qi[r, a] * Qi[c, a]
            K[r, c] += ki * t
    return True, kp, ki


__all__ = ["lsq_workspace_size", "schur_stiffness"]


key_cache_on_layout(globals())  # a kernel compiled for another layout is never loaded
