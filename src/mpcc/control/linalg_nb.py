"""Small dense linear algebra for the compiled kernels (numba, in place, no allocation).

Every routine works on caller-provided buffers, loops explicitly (the matrices are at
most a few tens of rows: calling BLAS/LAPACK would cost more in overhead than the
arithmetic) and is compiled once and cached on disk (``cache=True``).

* :func:`householder_qr` — QR of a tall matrix by Householder reflections (optionally with
  column pivoting, the rank-revealing QR of Businger & Golub, norms recomputed exactly);
* :func:`householder_lq` — the L of an LQ factorisation, row by row;
* :func:`apply_q` — Q or Qᵀ of a factorisation applied to a matrix (Q itself: applied
  to the identity);
* :func:`jacobi_eigh` — eigen-decomposition of a small symmetric matrix by cyclic Jacobi
  rotations (accurate to a few ulps of the matrix norm, like LAPACK's ``dsyev``);
* :func:`cholesky`, :func:`lower_inverse`, :func:`frobenius`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

Arr = np.ndarray
"""Any float or int array (numba types them at compile time)."""

FASTMATH = {"contract", "reassoc", "nsz", "arcp"}
"""LLVM fast-math flags: FMA contraction and reassociation, but NaN and Inf kept
(``math.isnan`` must keep working).
"""

JACOBI_SWEEPS = 60
"""Upper bound on Jacobi sweeps (a 30×30 matrix converges in about 10)."""


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def householder_qr(A: Arr, r: int, c: int, Vh: Arr, diag: Arr, piv: Arr, pivoting: bool) -> None:
    """In-place QR of ``A[:r, :c]`` (r ≥ 1), column-pivoted if ``pivoting``.

    On return the upper triangle of ``A[:k, :c]`` (k = min(r, c)) holds R (columns in
    pivot order), ``diag[:k]`` its diagonal, ``Vh[:, j]`` the unit Householder vector of
    step j (zero above row j; a zero vector means no reflection) and ``piv[:c]`` the
    column order (identity without pivoting): ``A_in[:, piv] = Q R``.
    """
    k = min(r, c)
    for j in range(c):
        piv[j] = j
    for j in range(k):
        if pivoting:
            best, arg = -1.0, j
            for col in range(j, c):
                s = 0.0
                for i in range(j, r):
                    s += A[i, col] * A[i, col]
                if s > best:
                    best, arg = s, col
            if arg != j:
                for i in range(r):
                    t = A[i, j]
                    A[i, j] = A[i, arg]
                    A[i, arg] = t
                t2 = piv[j]
                piv[j] = piv[arg]
                piv[arg] = t2
        norm = 0.0
        for i in range(j, r):
            norm += A[i, j] * A[i, j]
        norm = math.sqrt(norm)
        for i in range(r):
            Vh[i, j] = 0.0
        if norm == 0.0:
            diag[j] = 0.0
            continue
        alpha = -norm if A[j, j] >= 0.0 else norm
        vnorm2 = 0.0
        for i in range(j, r):
            v = A[i, j] - alpha if i == j else A[i, j]
            Vh[i, j] = v
            vnorm2 += v * v
        vn = math.sqrt(vnorm2)
        if vn == 0.0:
            diag[j] = A[j, j]
            continue
        for i in range(j, r):
            Vh[i, j] /= vn
        A[j, j] = alpha
        for i in range(j + 1, r):
            A[i, j] = 0.0
        diag[j] = alpha
        for col in range(j + 1, c):
            d = 0.0
            for i in range(j, r):
                d += Vh[i, j] * A[i, col]
            d *= 2.0
            for i in range(j, r):
                A[i, col] -= d * Vh[i, j]


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def householder_lq(A: Arr, r: int, c: int) -> None:
    """In-place LQ of ``A[:r, :c]`` (r ≤ c) by Householder reflections from the right,
    row by row (contiguous access); Q is not kept. On return the lower triangle of
    ``A[:r, :r]`` holds L with A_in = L Q (so A_in A_inᵀ = L Lᵀ)."""
    for i in range(r):
        norm = 0.0
        for j in range(i, c):
            norm += A[i, j] * A[i, j]
        norm = math.sqrt(norm)
        if norm == 0.0:
            continue
        alpha = -norm if A[i, i] >= 0.0 else norm
        A[i, i] -= alpha  # row i now holds the reflection vector v
        vn2 = 0.0
        for j in range(i, c):
            vn2 += A[i, j] * A[i, j]
        if vn2 > 0.0:
            scale = 2.0 / vn2
            for k in range(i + 1, r):
                d = 0.0
                for j in range(i, c):
                    d += A[i, j] * A[k, j]
                d *= scale
                for j in range(i, c):
                    A[k, j] -= d * A[i, j]
        A[i, i] = alpha
        for j in range(i + 1, c):
            A[i, j] = 0.0


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def apply_q(Vh: Arr, r: int, nref: int, B: Arr, ncols: int, transpose: bool) -> None:
    """``B[:r, :ncols]`` ← Qᵀ B (``transpose``) or Q B, with Q = H_0 ... H_{nref-1} the
    reflections of :func:`householder_qr`."""
    for step in range(nref):
        h = step if transpose else nref - 1 - step
        for col in range(ncols):
            d = 0.0
            for i in range(h, r):
                d += Vh[i, h] * B[i, col]
            if d != 0.0:
                d *= 2.0
                for i in range(h, r):
                    B[i, col] -= d * Vh[i, h]


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def cholesky(A: Arr, n: int, L: Arr) -> bool:
    """Lower Cholesky factor of ``A[:n, :n]`` into ``L``; False if not positive definite."""
    for j in range(n):
        s = A[j, j]
        for k in range(j):
            s -= L[j, k] * L[j, k]
        if not s > 0.0:
            return False
        d = math.sqrt(s)
        L[j, j] = d
        for i in range(j + 1, n):
            t = A[i, j]
            for k in range(j):
                t -= L[i, k] * L[j, k]
            L[i, j] = t / d
        for i in range(j):
            L[i, j] = 0.0
    return True


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def lower_inverse(L: Arr, n: int, Li: Arr) -> None:
    """Inverse of the lower-triangular ``L[:n, :n]`` (non-singular) into ``Li``."""
    for j in range(n):
        for i in range(n):
            Li[i, j] = 0.0
        Li[j, j] = 1.0 / L[j, j]
        for i in range(j + 1, n):
            t = 0.0
            for k in range(j, i):
                t += L[i, k] * Li[k, j]
            Li[i, j] = -t / L[i, i]


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def jacobi_eigh(S: Arr, n: int, V: Arr, lam: Arr) -> None:
    """Eigen-decomposition of the symmetric ``S[:n, :n]`` (destroyed): eigenvalues into
    ``lam[:n]``, unit eigenvectors into the columns of ``V[:n, :n]``."""
    for i in range(n):
        for j in range(n):
            V[i, j] = 1.0 if i == j else 0.0
    total = 0.0
    for i in range(n):
        for j in range(n):
            total += S[i, j] * S[i, j]
    for _sweep in range(JACOBI_SWEEPS):
        off = 0.0
        for p in range(n - 1):
            for q in range(p + 1, n):
                off += S[p, q] * S[p, q]
        if off <= 1e-32 * total:
            break
        for p in range(n - 1):
            for q in range(p + 1, n):
                apq = S[p, q]
                if apq == 0.0:
                    continue
                theta = (S[q, q] - S[p, p]) / (2.0 * apq)
                t = 1.0 / (abs(theta) + math.sqrt(theta * theta + 1.0))
                if theta < 0.0:
                    t = -t
                c = 1.0 / math.sqrt(t * t + 1.0)
                s = t * c
                for k in range(n):
                    skp = S[k, p]
                    skq = S[k, q]
                    S[k, p] = c * skp - s * skq
                    S[k, q] = s * skp + c * skq
                for k in range(n):
                    spk = S[p, k]
                    sqk = S[q, k]
                    S[p, k] = c * spk - s * sqk
                    S[q, k] = s * spk + c * sqk
                S[p, q] = 0.0
                S[q, p] = 0.0
                for k in range(n):
                    vkp = V[k, p]
                    vkq = V[k, q]
                    V[k, p] = c * vkp - s * vkq
                    V[k, q] = s * vkp + c * vkq
    for i in range(n):
        lam[i] = S[i, i]


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def frobenius(A: Arr, r: int, c: int) -> float:
    """Frobenius norm of ``A[:r, :c]``."""
    s = 0.0
    for i in range(r):
        for j in range(c):
            s += A[i, j] * A[i, j]
    return math.sqrt(s)


def _self_test() -> float:
    """Largest error of the routines on a random case (for the tests; compiles them)."""
    rng = np.random.default_rng(0)
    r, c = 7, 4
    A = rng.normal(size=(r, c))
    W = A.copy()
    Vh, d, piv = np.zeros((r, c)), np.zeros(c), np.zeros(c, dtype=np.int64)
    householder_qr(W, r, c, Vh, d, piv, True)
    Q = np.eye(r)[:, :c].copy()
    apply_q(Vh, r, c, Q, c, False)
    err = float(np.abs(Q @ np.triu(W[:c]) - A[:, piv]).max())
    S = A.T @ A
    V, lam = np.zeros((c, c)), np.zeros(c)
    jacobi_eigh(S.copy(), c, V, lam)
    err = max(err, float(np.abs((V * lam) @ V.T - S).max()))
    L, Li = np.zeros((c, c)), np.zeros((c, c))
    cholesky(S, c, L)
    lower_inverse(L, c, Li)
    err = max(err, float(np.abs(L @ L.T - S).max()), float(np.abs(Li @ L - np.eye(c)).max()))
    return err
