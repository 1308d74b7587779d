"""The row-oriented factorizations (mpcc.control.linalg_rows) against independent routes.

``lq_pivoted`` against SciPy's column-pivoted QR of the transpose (LAPACK ``dgeqp3``: the
same pivots, |R|'s diagonal, the reconstruction Πᵀ A = [L 0] Qᵀ with Q from the stored
reflections, the extra rows times Q, and the rank of rank-deficient matrices);
``rz_lower`` and ``apply_rz`` by Z's orthogonality, Z [Tᵀ; 0] = L and |det T| against
LAPACK's QR of L. The spatial ``paper`` kernel built on them is held equal to the library's
SVD route in tests/test_spatial_tick.py.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sla
from hypothesis import given, settings
from hypothesis import strategies as st

from mpcc.control.linalg_nb import householder_lq
from mpcc.control.linalg_rows import apply_rz, lq_pivoted, lq_rows, rz_lower


def _q_from_reflections(V: np.ndarray, s: int, c: int) -> np.ndarray:
    """Q = H_0 ⋯ H_{s-1} (c, c) from the unit vectors in V's rows."""
    Q = np.eye(c)
    for j in range(s):
        v = np.zeros(c)
        v[j:] = V[j, j:]
        Q = Q @ (np.eye(c) - 2.0 * np.outer(v, v))
    return Q


def _lq(A: np.ndarray, rp: int, rtol: float = 1e-9) -> tuple[np.ndarray, ...]:
    r, c = A.shape
    W = A.copy()
    k = min(rp, c)
    V, d = np.zeros((k, c)), np.zeros(k)
    piv, nrm = np.zeros(rp, np.int64), np.zeros(rp)
    s = lq_pivoted(W, r, rp, c, V, d, piv, nrm, rtol)
    return W, V, d, piv, s


SHAPES = [(r, extra, c) for r in (1, 3, 8, 14, 16) for extra in (0, 5, 12) for c in (1, 6, 19)]


@pytest.mark.parametrize(("r", "extra", "c"), SHAPES)
def test_lq_pivoted_is_the_pivoted_qr_of_the_transpose(r: int, extra: int, c: int) -> None:
    rng = np.random.default_rng(100 * r + 10 * extra + c)
    A = rng.standard_normal((r + extra, c))
    W, V, d, piv, s = _lq(A, r)
    assert s == min(r, c)  # random: full rank
    _q, R, p = sla.qr(A[:r].T, pivoting=True, mode="economic")
    np.testing.assert_array_equal(piv[:s], p[:s])
    np.testing.assert_allclose(np.abs(d[:s]), np.abs(np.diag(R)[:s]), rtol=1e-10, atol=1e-12)
    Q = _q_from_reflections(V, s, c)
    L = np.tril(W[:r, :s])
    np.testing.assert_allclose(L @ Q[:, :s].T, A[:r][piv[:r]], atol=1e-12)
    np.testing.assert_allclose(W[r:], A[r:] @ Q, atol=1e-12)


@pytest.mark.parametrize(("r", "c", "rank"), [(14, 19, 13), (14, 19, 7), (8, 5, 3), (6, 6, 1)])
def test_lq_pivoted_stops_at_the_numerical_rank(r: int, c: int, rank: int) -> None:
    rng = np.random.default_rng(r * c + rank)
    A = rng.standard_normal((r, rank)) @ rng.standard_normal((rank, c))
    W, V, _d, piv, s = _lq(A, r)
    assert s == rank == np.linalg.matrix_rank(A)
    Q = _q_from_reflections(V, s, c)
    np.testing.assert_allclose(np.tril(W[:r, :s]) @ Q[:, :s].T, A[piv[:r]], atol=1e-12)
    assert _lq(np.zeros((r, c)), r)[4] == 0


@settings(max_examples=40, deadline=None)
@given(m=st.integers(1, 16), gap=st.integers(0, 8), seed=st.integers(0, 2**31 - 1))
def test_rz_reduces_a_lower_trapezoid_orthogonally(m: int, gap: int, seed: int) -> None:
    s = max(m - gap, 1)
    rng = np.random.default_rng(seed)
    L = np.tril(rng.standard_normal((m, s)))
    W = L.copy()
    Vz, d = np.zeros((m, m + 1)), np.zeros(m)
    rz_lower(W, m, s, Vz, d)
    np.testing.assert_array_equal(W[s:], 0.0)
    Tt = W[:s, :s]
    np.testing.assert_array_equal(np.triu(Tt, 1), np.triu(L[:s, :s], 1))  # still lower
    Z = np.eye(m)
    apply_rz(Vz, m, s, Z, m, d)
    np.testing.assert_allclose(Z.T @ Z, np.eye(m), atol=1e-13)
    np.testing.assert_allclose(Z @ np.vstack([Tt, np.zeros((m - s, s))]), L, atol=1e-12)
    # |det T| = the volume of L's columns: |det R| of LAPACK's QR of L
    R = np.linalg.qr(L, mode="r")
    np.testing.assert_allclose(
        np.sum(np.log(np.abs(np.diag(Tt)))), np.sum(np.log(np.abs(np.diag(R)))), atol=1e-10
    )


@pytest.mark.parametrize(("r", "c"), [(1, 1), (3, 7), (12, 14), (13, 13), (6, 30)])
def test_lq_rows_factors_a_a_transpose(r: int, c: int) -> None:
    """L Lᵀ = A Aᵀ, L lower with the diagonal of LAPACK's Cholesky factor of A Aᵀ up to
    signs, and the column-walking householder_lq's factor to round-off."""
    rng = np.random.default_rng(r * 31 + c)
    A = rng.standard_normal((r, c))
    W, W2 = A.copy(), A.copy()
    lq_rows(W, r, c)
    householder_lq(W2, r, c)
    L = np.tril(W[:, :r])
    np.testing.assert_array_equal(W[:, r:], 0.0)
    np.testing.assert_allclose(L @ L.T, A @ A.T, atol=1e-12)
    np.testing.assert_allclose(np.abs(np.diag(L)), np.diag(np.linalg.cholesky(A @ A.T)), rtol=1e-10)
    np.testing.assert_allclose(L, np.tril(W2[:, :r]), atol=1e-12)
