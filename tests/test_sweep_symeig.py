"""The sweep's compiled extreme eigenvalues against LAPACK (numpy.linalg.eigvalsh)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mpcc.sweep.symeig import extreme_eigenvalues


def _check(S: np.ndarray) -> None:
    n = S.shape[0]
    w = np.linalg.eigvalsh(S)
    lo, hi = extreme_eigenvalues(S.copy(), n, np.empty((n + 4, n)))
    scale = max(np.abs(w).max(), 1e-300)
    np.testing.assert_allclose([lo, hi], [w[0], w[-1]], rtol=0, atol=1e-13 * scale)


@settings(max_examples=200, deadline=None)
@given(
    n=st.integers(1, 12),
    seed=st.integers(0, 2**32 - 1),
    spread=st.floats(0.0, 12.0),
    rank=st.integers(0, 12),
)
def test_random_symmetric_matrices(n: int, seed: int, spread: float, rank: int) -> None:
    """Random spectra over 12 decades, indefinite, with repeated and zero eigenvalues."""
    rng = np.random.default_rng(seed)
    Q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    lam = rng.choice([-1.0, 1.0], n) * 10.0 ** rng.uniform(-spread, 0.0, n)
    lam[min(rank, n) :] = 0.0
    if n > 2:
        lam[1] = lam[0]  # a repeated eigenvalue
    S = (Q * lam) @ Q.T
    _check(0.5 * (S + S.T))


@pytest.mark.parametrize("n", [1, 2, 3, 10])
def test_diagonal_zero_and_nan(n: int) -> None:
    d = np.arange(n, dtype=float) - 1.5
    lo, hi = extreme_eigenvalues(np.diag(d), n, np.empty((n + 4, n)))
    assert (lo, hi) == (d.min(), d.max())  # already tridiagonal and split: exact
    assert extreme_eigenvalues(np.zeros((n, n)), n, np.empty((n + 4, n))) == (0.0, 0.0)
    S = np.eye(n)
    S[0, 0] = np.nan
    assert np.isnan(extreme_eigenvalues(S, n, np.empty((n + 4, n)))).all()


def test_stiffness_like_matrix_and_input_untouched() -> None:
    """A 10 × 10 joint stiffness of the kind a sweep sees (N·m/rad, one soft direction)."""
    rng = np.random.default_rng(7)
    B = rng.standard_normal((10, 10))
    S = B @ B.T * 50.0 + np.outer(B[0], B[0]) * 1e4
    keep = S.copy()
    _check(S)
    extreme_eigenvalues(S, 10, np.empty((14, 10)))
    np.testing.assert_array_equal(S, keep)
