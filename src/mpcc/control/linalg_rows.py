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
* :func:`apply_rz` — :math:`B \leftarrow Z B` with that Z;
* :func:`lq_rows` — the L of an unpivoted LQ (``exact``'s :math:`AA^T = LL^T`);
* :func:`dot`, :func:`axpy`, :func:`axpy_square` — the row kernels they are made of,
  unrolled by four with four accumulators. The rows here are 5–30 long and their lengths
  known only at run time: the compiler's own vectorization of such loops runs them mostly
  in its scalar remainder loop (measured: the LQ of a 26 × 19 matrix 3× slower), the
  unrolled ones keep four independent multiply-adds in flight.

tests/test_linalg_rows.py checks them against SciPy's pivoted QR and against the
reconstructions they promise.
"""

from __future__ import annotations

import math

from numba import njit

from mpcc.control.linalg_nb import FASTMATH, Arr


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def dot(a: Arr, b: Arr, lo: int, hi: int) -> float:
    """Σ a[k] b[k] over k = lo … hi−1 (1-D arrays)."""
    s0 = s1 = s2 = s3 = 0.0
    k = lo
    while k + 4 <= hi:
        s0 += a[k] * b[k]
        s1 += a[k + 1] * b[k + 1]
        s2 += a[k + 2] * b[k + 2]
        s3 += a[k + 3] * b[k + 3]
        k += 4
    while k < hi:
        s0 += a[k] * b[k]
        k += 1
    return (s0 + s1) + (s2 + s3)


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def axpy(y: Arr, x: Arr, alpha: float, lo: int, hi: int) -> None:
    """y[k] += alpha x[k] over k = lo … hi−1 (1-D arrays)."""
    k = lo
    while k + 4 <= hi:
        y[k] += alpha * x[k]
        y[k + 1] += alpha * x[k + 1]
        y[k + 2] += alpha * x[k + 2]
        y[k + 3] += alpha * x[k + 3]
        k += 4
    while k < hi:
        y[k] += alpha * x[k]
        k += 1


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def axpy_square(y: Arr, x: Arr, alpha: float, lo: int, hi: int) -> float:
    """y[k] += alpha x[k] over k = lo … hi−1; returns Σ y[k]² of the new values."""
    s0 = s1 = s2 = s3 = 0.0
    k = lo
    while k + 4 <= hi:
        y0 = y[k] + alpha * x[k]
        y1 = y[k + 1] + alpha * x[k + 1]
        y2 = y[k + 2] + alpha * x[k + 2]
        y3 = y[k + 3] + alpha * x[k + 3]
        y[k], y[k + 1], y[k + 2], y[k + 3] = y0, y1, y2, y3
        s0 += y0 * y0
        s1 += y1 * y1
        s2 += y2 * y2
        s3 += y3 * y3
        k += 4
    while k < hi:
        y0 = y[k] + alpha * x[k]
        y[k] = y0
        s0 += y0 * y0
        k += 1
    return (s0 + s1) + (s2 + s3)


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
        nrm[i] = dot(A[i], A[i], 0, c)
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
        vn2 = v0 * v0 + dot(A[j], A[j], j + 1, c)
        inv = 1.0 / math.sqrt(vn2)
        V[j, j] = v0 * inv
        for k in range(j + 1, c):
            V[j, k] = A[j, k] * inv
            A[j, k] = 0.0
        A[j, j] = alpha
        diag[j] = alpha
        v = V[j]
        for i in range(j + 1, r):
            a = A[i]
            d = 2.0 * dot(a, v, j, c)
            a[j] -= d * v[j]
            t = axpy_square(a, v, -d, j + 1, c)
            if i < rp:  # the exact norm of the columns left, j + 1 … c − 1
                nrm[i] = t
    return min(rp, c)


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def lq_rows(A: Arr, r: int, c: int) -> None:
    """:func:`mpcc.control.linalg_nb.householder_lq` on the row kernels: the L of the LQ
    of ``A[:r, :c]`` (r ≤ c, no pivoting, Q not kept) in the lower triangle of
    ``A[:r, :r]``, so that A_in A_inᵀ = L Lᵀ."""
    for i in range(r):
        a = A[i]
        norm = math.sqrt(dot(a, a, i, c))
        if norm == 0.0:
            continue
        alpha = -norm if a[i] >= 0.0 else norm
        a[i] -= alpha  # row i now holds the reflection vector v
        vn2 = dot(a, a, i, c)
        if vn2 > 0.0:
            scale = 2.0 / vn2
            for k in range(i + 1, r):
                axpy(A[k], a, -scale * dot(A[k], a, i, c), i, c)
        a[i] = alpha
        for j in range(i + 1, c):
            a[j] = 0.0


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
        _reflect_rows(L, k, s, m, Vz[k], k, d)


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def apply_rz(Vz: Arr, m: int, s: int, B: Arr, n: int, d: Arr) -> None:
    """``B[:m, :n]`` ← Z B for the Z of :func:`rz_lower` (:math:`H_0` first); ``d``
    ``(n,)`` scratch."""
    for k in range(s):
        _reflect_rows(B, k, s, m, Vz[k], n, d)


@njit(cache=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def _reflect_rows(B: Arr, k: int, s: int, m: int, v: Arr, n: int, d: Arr) -> None:
    """Rows k, s … m−1 of ``B[:, :n]`` ← H B, H = I − 2 v vᵀ on those rows (v
    ``(m − s + 1,)``: row k first; all zero: H = I). ``d`` ``(n,)`` scratch."""
    if dot(v, v, 0, m - s + 1) == 0.0:
        return
    for c in range(n):
        d[c] = 0.0
    axpy(d, B[k], 2.0 * v[0], 0, n)
    for t in range(s, m):
        axpy(d, B[t], 2.0 * v[1 + t - s], 0, n)
    axpy(B[k], d, -v[0], 0, n)
    for t in range(s, m):
        axpy(B[t], d, -v[1 + t - s], 0, n)


__all__ = ["apply_rz", "axpy", "axpy_square", "dot", "lq_pivoted", "lq_rows", "rz_lower"]
