r"""The extreme eigenvalues of a small symmetric matrix, compiled (numba), no allocation.

A sweep needs only K_j's eigenvalue range per sample. ``numpy.linalg.eigvalsh`` (LAPACK's
``dsyevd``) costs ~15 µs on a 10 × 10 matrix inside a numba loop, mostly call overhead and
workspace allocation. Here the matrix is reduced to a tridiagonal :math:`T = H^T A H` by
Householder reflections (:math:`\tfrac43 n^3` flops), whose eigenvalues are found by
implicit QL steps with Wilkinson's shift (the EISPACK ``tql1`` iteration, about two steps
per eigenvalue, :math:`O(n)` each). Both stages are backward stable: the eigenvalues are
accurate to a few ulps of :math:`\|A\|_2` absolute, as LAPACK's are (tests/test_sweep_symeig.py
checks them against ``eigvalsh``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

FASTMATH = {"contract", "reassoc", "nsz", "arcp"}
"""LLVM fast-math flags (FMA contraction, reassociation; NaN and Inf kept), as the
control kernels'."""


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def tridiagonalise(
    A: np.ndarray, n: int, a: np.ndarray, b: np.ndarray, v: np.ndarray, w: np.ndarray
) -> None:
    """Householder reduction of the symmetric ``A[:n, :n]`` (overwritten) to a tridiagonal
    with diagonal ``a`` ``(n,)`` and off-diagonal ``b`` (``b[i]`` couples ``a[i]`` and
    ``a[i+1]``); ``v``, ``w`` ``(n,)`` are scratch."""
    for k in range(n - 2):
        s = 0.0
        for i in range(k + 1, n):
            s += A[i, k] * A[i, k]
        norm = math.sqrt(s)
        a[k] = A[k, k]
        if norm == 0.0:
            b[k] = 0.0
            continue
        alpha = -norm if A[k + 1, k] >= 0.0 else norm
        b[k] = alpha
        for i in range(k + 1, n):
            v[i] = A[i, k]
        v[k + 1] -= alpha
        vtv = s - 2.0 * alpha * A[k + 1, k] + alpha * alpha  # ‖x − α e₁‖²
        beta = 2.0 / vtv
        # p = β A₂₂ v; w = p − (β/2)(vᵀp) v; A₂₂ ← A₂₂ − v wᵀ − w vᵀ
        vp = 0.0
        for i in range(k + 1, n):
            t = 0.0
            for j in range(k + 1, n):
                t += A[i, j] * v[j]
            w[i] = beta * t
            vp += v[i] * w[i]
        half = 0.5 * beta * vp
        for i in range(k + 1, n):
            w[i] -= half * v[i]
        for i in range(k + 1, n):
            for j in range(k + 1, n):
                A[i, j] -= v[i] * w[j] + w[i] * v[j]
    if n >= 2:
        a[n - 2] = A[n - 2, n - 2]
        b[n - 2] = A[n - 1, n - 2]
    a[n - 1] = A[n - 1, n - 1]


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def tridiagonal_eigenvalues(d: np.ndarray, e: np.ndarray, n: int) -> bool:
    """The eigenvalues of the symmetric tridiagonal with diagonal ``d`` ``(n,)`` and
    off-diagonal ``e`` ``(n,)`` (``e[i]`` couples ``d[i]`` and ``d[i+1]``; ``e[n-1]`` is
    ignored), into ``d`` unordered (``e`` destroyed), by implicit QL steps with
    Wilkinson's shift; False where 60 steps do not split off an eigenvalue."""
    e[n - 1] = 0.0
    for low in range(n):
        for _ in range(61):
            mm = low
            while mm < n - 1:
                dd = abs(d[mm]) + abs(d[mm + 1])
                if abs(e[mm]) + dd == dd:
                    break
                mm += 1
            if mm == low:
                break
            g = (d[low + 1] - d[low]) / (2.0 * e[low])
            r = math.sqrt(g * g + 1.0)
            g = d[mm] - d[low] + e[low] / (g + (r if g >= 0.0 else -r))
            s = c = 1.0
            p = 0.0
            i = mm - 1
            while i >= low:
                f = s * e[i]
                bb = c * e[i]
                r = math.sqrt(f * f + g * g)  # |f|, |g| < 1e150 (stiffnesses)
                e[i + 1] = r
                if r == 0.0:  # underflow: split here and start again
                    d[i + 1] -= p
                    e[mm] = 0.0
                    break
                s = f / r
                c = g / r
                g = d[i + 1] - p
                r = (d[i] - g) * s + 2.0 * c * bb
                p = s * r
                d[i + 1] = g + p
                g = c * r - bb
                i -= 1
            if i >= low:  # split by underflow
                continue
            d[low] -= p
            e[low] = g
            e[mm] = 0.0
        else:
            return False
    return True


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def extreme_eigenvalues(S: np.ndarray, n: int, work: np.ndarray) -> tuple[float, float]:
    """The smallest and largest eigenvalue of the symmetric ``S[:n, :n]`` (left intact);
    ``work`` ``(n + 4, n)`` is scratch. NaN where S holds a NaN or an infinity or the QL
    steps do not converge."""
    A = work[:n, :n]
    for i in range(n):
        for j in range(n):
            A[i, j] = S[i, j]
            if not math.isfinite(S[i, j]):
                return np.nan, np.nan
    d = work[n]
    e = work[n + 1]
    tridiagonalise(A, n, d, e, work[n + 2], work[n + 3])
    if not tridiagonal_eigenvalues(d, e, n):
        return np.nan, np.nan
    lo, hi = d[0], d[0]
    for i in range(1, n):
        lo = min(lo, d[i])
        hi = max(hi, d[i])
    return lo, hi
