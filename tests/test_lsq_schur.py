"""exact's least squares without an SVD (mpcc.control.kernel_lsq_schur) against numpy.

The Schur-complement form K_j = AᵀΩA + k_int Π_int (docs/derivations.md §16, "without the
bound") must give the K_j and k_p of the closed form of §16 computed independently in
numpy (LAPACK's SVD of A, mpcc.methods.psd_least_squares, the lift of ExactMethod) on
random over-constrained problems, and decline (return False) where its certificates do not
hold: A of lower rank than m − n_int, or the bound X ⪰ εI binding; lsq_exact_stiffness
then still equals the reference through its general path.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mpcc.control import SpatialController
from mpcc.control import kernel_slots as kn
from mpcc.control.kernel_lsq import lsq_exact_stiffness
from mpcc.control.kernel_lsq_schur import lsq_workspace_size, schur_stiffness
from mpcc.linalg import numerical_rank
from mpcc.methods.exact import task_scale
from mpcc.methods.psd_least_squares import default_epsilon, psd_least_squares


def _problem(
    rng: np.random.Generator, m: int, nint: int, k: int, drop: int = 0
) -> tuple[np.ndarray, ...]:
    """A = M (I − Qi Qiᵀ) ``(nl, m)`` with nl = m − n_int + k (rank m − n_int − drop), an
    SPD C*, a positive D."""
    d = m - nint
    nl = d + k
    Qi = np.linalg.qr(rng.normal(size=(m, nint)))[0] if nint else np.zeros((m, 0))
    M = rng.normal(size=(nl, m)) * np.exp(0.5 * rng.normal(size=m))
    if drop:  # remove `drop` allowed directions from M's row space
        T = np.linalg.svd(np.eye(m) - Qi @ Qi.T)[0][:, :d]
        V = T @ np.linalg.qr(rng.normal(size=(d, drop)))[0]
        M = M - (M @ V) @ V.T
    A = M - (M @ Qi) @ Qi.T
    G = rng.normal(size=(nl, nl))
    C = 1e-3 * (G @ G.T / nl + 0.1 * np.eye(nl))
    D = np.exp(rng.normal(size=nl))
    return A, Qi, C, D


def _reference(
    A: np.ndarray, Qi: np.ndarray, C: np.ndarray, D: np.ndarray, kp: float = 0.0, ki: float = 0.0
) -> tuple:
    """K_j, k_p, the rank and the active bound count by the library's closed form (numpy);
    k_p, k_int of 0: the task scale."""
    m = A.shape[1]
    U, s, Wt = np.linalg.svd(A)
    r = numerical_rank(s, 1e-9)
    sol = psd_least_squares(U[:, :r] * s[:r], C, D, default_epsilon(C, float(s[0])))
    scale = task_scale(sol.X)
    kp, ki = kp or scale, ki or scale
    W1, Pi = Wt[:r].T, Qi @ Qi.T
    K = W1 @ np.linalg.solve(sol.X, W1.T) + kp * (np.eye(m) - Pi - W1 @ W1.T) + ki * Pi
    return 0.5 * (K + K.T), scale, r, sol.bound_active, float(np.linalg.cond(sol.X))


def _schur(A: np.ndarray, Qi: np.ndarray, C: np.ndarray, D: np.ndarray) -> tuple:
    nl, m = A.shape
    L = np.linalg.cholesky(C)
    Li = np.linalg.inv(L)
    K = np.full((m, m), np.nan)
    Qc = np.ascontiguousarray(Qi) if Qi.shape[1] else np.zeros((m, 1))
    ok, kp, ki = schur_stiffness(
        A, Qc, Qi.shape[1], Li.T @ Li, Li, 2.0 * float(np.log(np.diag(L)).sum()), D,
        np.nan, np.nan, 1e-9, float(np.linalg.norm(C, 2)),
        np.zeros(lsq_workspace_size(nl, m)), np.zeros(m, dtype=np.int64), K,
    )  # fmt: skip
    return ok, K, kp, ki


def _close(K: np.ndarray, K_ref: np.ndarray, tol: float = 1e-10) -> None:
    np.testing.assert_allclose(K, K_ref, rtol=0, atol=tol * float(np.abs(K_ref).max()))


@settings(max_examples=60, deadline=None)
@given(
    st.integers(0, 2**31 - 1),
    st.integers(4, 14),
    st.integers(0, 3),
    st.integers(0, 6),
)
def test_schur_form_equals_the_closed_form(seed: int, m: int, nint: int, k: int) -> None:
    """Full rank, bound not binding: K_j and k_p = the reference's to 1e-10 relative; the
    internal directions get k_int (= k_p by default), the rank is m − n_int."""
    A, Qi, C, D = _problem(np.random.default_rng(seed), m, nint, k)
    K_ref, kp_ref, r, active, _cond = _reference(A, Qi, C, D)
    assert r == m - nint and active == 0
    ok, K, kp, ki = _schur(A, Qi, C, D)
    assert ok
    np.testing.assert_allclose(kp, kp_ref, rtol=1e-10)
    assert ki == kp
    _close(K, K_ref)
    K2, kp2, _ki2, r2 = lsq_exact_stiffness(A, Qi, C, D, np.nan, np.nan, 1e-9)
    assert r2 == m - nint
    np.testing.assert_allclose(kp2, kp_ref, rtol=1e-10)
    _close(K2, K_ref)


def test_explicit_stiffnesses_are_used() -> None:
    """Given k_p and k_int: k_int along the internal directions, no posture term (A has
    full rank: no self-motion), k_p reported as given."""
    A, Qi, C, D = _problem(np.random.default_rng(3), 10, 2, 4)
    nl, m = A.shape
    L = np.linalg.cholesky(C)
    Li = np.linalg.inv(L)
    K = np.zeros((m, m))
    ok, kp, ki = schur_stiffness(
        A, Qi, 2, Li.T @ Li, Li, 2.0 * float(np.log(np.diag(L)).sum()), D, 40.0, 900.0,
        1e-9, float(np.linalg.norm(C, 2)), np.zeros(lsq_workspace_size(nl, m)),
        np.zeros(m, dtype=np.int64), K,
    )  # fmt: skip
    K_ref = _reference(A, Qi, C, D, 40.0, 900.0)[0]
    assert ok and (kp, ki) == (40.0, 900.0)
    _close(K, K_ref)
    np.testing.assert_allclose(Qi.T @ K @ Qi, 900.0 * np.eye(2), rtol=0, atol=1e-12 * 900.0)


@pytest.mark.parametrize("seed", range(4))
def test_declines_below_full_rank(seed: int) -> None:
    """rank A = m − n_int − 1: the Schur form declines; the general path gives the
    reference (with the posture stiffness on the self-motion)."""
    A, Qi, C, D = _problem(np.random.default_rng(seed), 12, 1, 3, drop=1)
    K_ref, kp_ref, r, _, _cond = _reference(A, Qi, C, D)
    assert r == 10
    assert not _schur(A, Qi, C, D)[0]
    K, kp, _ki, r2 = lsq_exact_stiffness(A, Qi, C, D, np.nan, np.nan, 1e-9)
    assert r2 == r
    np.testing.assert_allclose(kp, kp_ref, rtol=1e-10)
    _close(K, K_ref)


@pytest.mark.parametrize("seed", range(4))
def test_declines_where_the_bound_binds(seed: int) -> None:
    """C* whose scaled form has an eigenvalue 1e-13 of its norm along a direction of the
    seen range (still positive definite): X ⪰ εI binds; the Schur form declines and the
    general path (the projection on the translated cone) gives the reference, to what X's
    conditioning allows."""
    rng = np.random.default_rng(100 + seed)
    A, Qi, C, D = _problem(rng, 12, 1, 4)
    U = np.linalg.qr(D[:, None] * A)[0][:, :1]  # a direction of range(DA)
    Ct = D[:, None] * C * D
    Pu = np.eye(len(D)) - U @ U.T
    Ct = Pu @ Ct @ Pu + 1e-13 * float(np.linalg.norm(Ct, 2)) * (U @ U.T)
    C = 0.5 * (Ct + Ct.T) / np.outer(D, D)
    assert np.linalg.eigvalsh(C).min() > 0
    K_ref, kp_ref, _r, active, cond = _reference(A, Qi, C, D)
    assert active >= 1
    assert not _schur(A, Qi, C, D)[0]
    K, kp, _ki, _r2 = lsq_exact_stiffness(A, Qi, C, D, np.nan, np.nan, 1e-9)
    # X's eigenvalue ε is known to ~u‖X‖: both routes agree to ~κ(X)u (κ ~ 1e10–1e11 here)
    tol = 1e-15 * cond
    np.testing.assert_allclose(kp, kp_ref, rtol=tol)
    _close(K, K_ref, tol=tol)


def test_the_two_wrists_tick_takes_the_schur_form() -> None:
    """On baxter-wall-two-wrists (18 coordinates, 13 free motions) the certificates hold at
    seeded postures: the tick's least squares runs without an SVD."""
    ctl = SpatialController.from_scenario("baxter-wall-two-wrists", "exact")
    assert ctl._tick is not None
    pk = ctl._tick.pack
    m, nl, nint = pk.m, pk.nl, int(pk.ip[kn.I_NINT])
    rng = np.random.default_rng(5)
    for _ in range(5):
        ctl.update(ctl.q_ref + 0.03 * rng.standard_normal(m), np.zeros(m))
        A = pk.wview(kn.W_A, (nl, m)).copy()
        Qi = pk.wview(kn.W_QI, (m, max(nint, 1)))[:, :nint].copy()
        C = pk.fview(kn.F_C, (nl, nl)).copy()
        D = pk.fview(kn.F_D, (nl,)).copy()
        ok, K, _kp, _ki = _schur(A, Qi, C, D)
        assert ok
        _close(K, ctl.K_j, tol=1e-12)
