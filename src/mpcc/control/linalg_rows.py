r"""Row-oriented Householder factorizations for the compiled kernels (numba, in place).

The routines of :mod:`mpcc.control.linalg_nb` walk down columns of row-major arrays; these
work on the transposed matrix so that every inner loop runs along a contiguous row (the
compiler vectorizes it) and keeps independent accumulators:

* :func:`lq_pivoted` — the LQ factorization :math:`\Pi^T A = [L\ 0]\,Q^T` of
  ``A[:rp, :c]`` with row pivoting (the transpose of the column-pivoted QR of Businger &
  Golub: the QR :math:`A^T\Pi = Q\,[L^T; 0]`), the pivot norms recomputed exactly in the
  update loop, stopping at the numerical rank; the reflections are applied to further rows
  ``A[rp:r]`` in the same pass (they receive :math:`A_{rp:r}\,Q`);
* :func:`rz_lower` — the orthogonal reduction of a lower-trapezoidal ``L (m, s)`` to
  :math:`Z^T L = [T^T; 0]` (the transpose of LAPACK's ``dtzrzf``), each reflection acting on
  row k and the m − s tail rows only;
* :func:`apply_rz` — :math:`B \leftarrow Z B` with that Z.

tests/test_linalg_rows.py checks them against SciPy's pivoted QR and against the
reconstructions they promise.
"""

from __future__ import annotations

import math

from numba import njit

from mpcc.control.linalg_nb import FASTMATH, Arr


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def lq_pivoted(
    A: Arr, r: int, rp: int, c: int, V: Arr, diag: Arr, piv: Arr, nrm: Arr, rtol: float
) -> int:
    """Row-pivoted Householder LQ of ``A[:rp, :c]``; returns the numerical rank s.

    Step j picks, among rows j … rp−1, the row of largest norm over columns j … c−1,
    swaps it to row j (``piv`` records the original row of each position) and reflects
    columns j … c−1 of rows j … r−1 from the right so that row j becomes
    ``(L[j, :j], diag[j], 0, …)``. It stops before the first pivot norm ≤ ``rtol`` times
    the first (with pivoting the norms do not grow, so this is the count of |L_jj| >
    rtol |L_00|, the usual rank test of the pivoted QR).

    On return ``A[:rp, :s]`` holds L (lower trapezoidal, rows in pivot order),
    ``V[j, j:c]`` the unit reflection vector of step j, ``diag[:s]`` L's diagonal and
    ``A[rp:r, :]`` the extra rows times the reflections :math:`H_0 \\cdots H_{s-1}`.
    ``nrm`` ``(rp,)`` is scratch.
    """
    for i in range(rp):
        piv[i] = i
        t = 0.0
        for k in range(c):
            t += A[i, k] * A[i, k]
        nrm[i] = t
    top = -1.0
    for j in range(min(rp, c)):
        best, arg = -1.0, j
        for i in range(j, rp):
            if nrm[i] > best:
                best, arg = nrm[i], i
        norm = math.sqrt(best)
        if j == 0:
            top = norm
        if not norm > rtol * top or norm == 0.0:
            return j
        if arg != j:
            for k in range(c):
                x = A[j, k]
                A[j, k] = A[arg, k]
                A[arg, k] = x
            nrm[arg] = nrm[j]
            p = piv[j]
            piv[j] = piv[arg]
            piv[arg] = p
        alpha = -norm if A[j, j] >= 0.0 else norm
        v0 = A[j, j] - alpha
        vn2 = v0 * v0
        for k in range(j + 1, c):
            vn2 += A[j, k] * A[j, k]
        inv = 1.0 / math.sqrt(vn2)
        V[j, j] = v0 * inv
        for k in range(j + 1, c):
            V[j, k] = A[j, k] * inv
            A[j, k] = 0.0
        A[j, j] = alpha
        diag[j] = alpha
        for i in range(j + 1, r):
            d = 0.0
            for k in range(j, c):
                d += A[i, k] * V[j, k]
            d *= 2.0
            A[i, j] -= d * V[j, j]
            t = 0.0
            for k in range(j + 1, c):
                x = A[i, k] - d * V[j, k]
                A[i, k] = x
                t += x * x
            if i < rp:  # the exact norm of the columns left, j + 1 … c − 1
                nrm[i] = t
    return min(rp, c)


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def rz_lower(L: Arr, m: int, s: int, Vz: Arr, d: Arr) -> None:
    """:math:`Z^T L = [T^T; 0]` for the lower-trapezoidal ``L[:m, :s]`` (s ≤ m), in place.

    For k = s−1 … 0 the reflection :math:`H_k` acts on row k and rows s … m−1 and zeroes
    ``L[s:m, k]``; :math:`Z = H_{s-1} \\cdots H_0`. ``Vz[k, :m-s+1]`` is its unit vector
    (entry 0 for row k, then the tail rows; all zero: no reflection). On return
    ``L[:s, :s]`` holds :math:`T^T` (lower triangular) and ``L[s:m, :s]`` zeros.
    ``d`` ``(s,)`` is scratch.
    """
    p = m - s + 1
    for k in range(s - 1, -1, -1):
        tail = 0.0
        for t in range(s, m):
            tail += L[t, k] * L[t, k]
        for t in range(p):
            Vz[k, t] = 0.0
        if tail == 0.0:
            continue
        x0 = L[k, k]
        norm = math.sqrt(x0 * x0 + tail)
        alpha = -norm if x0 >= 0.0 else norm
        v0 = x0 - alpha
        inv = 1.0 / math.sqrt(v0 * v0 + tail)
        Vz[k, 0] = v0 * inv
        for t in range(s, m):
            Vz[k, 1 + t - s] = L[t, k] * inv
            L[t, k] = 0.0
        L[k, k] = alpha
        for i in range(k):
            d[i] = Vz[k, 0] * L[k, i]
        for t in range(s, m):
            vt = Vz[k, 1 + t - s]
            for i in range(k):
                d[i] += vt * L[t, i]
        for i in range(k):
            d[i] *= 2.0
        vk = Vz[k, 0]
        for i in range(k):
            L[k, i] -= vk * d[i]
        for t in range(s, m):
            vt = Vz[k, 1 + t - s]
            for i in range(k):
                L[t, i] -= vt * d[i]


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def apply_rz(Vz: Arr, m: int, s: int, B: Arr, n: int, d: Arr) -> None:
    """``B[:m, :n]`` ← Z B for the Z of :func:`rz_lower` (:math:`H_0` first); ``d``
    ``(n,)`` scratch."""
    p = m - s + 1
    for k in range(s):
        if Vz[k, 0] == 0.0:
            nz = False
            for t in range(1, p):
                nz = nz or Vz[k, t] != 0.0
            if not nz:
                continue
        vk = Vz[k, 0]
        for c in range(n):
            d[c] = vk * B[k, c]
        for t in range(s, m):
            vt = Vz[k, 1 + t - s]
            for c in range(n):
                d[c] += vt * B[t, c]
        for c in range(n):
            d[c] *= 2.0
        for c in range(n):
            B[k, c] -= vk * d[c]
        for t in range(s, m):
            vt = Vz[k, 1 + t - s]
            for c in range(n):
                B[t, c] -= vt * d[c]


__all__ = ["apply_rz", "lq_pivoted", "rz_lower"]
