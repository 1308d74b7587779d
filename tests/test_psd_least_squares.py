"""exact's weighted least squares in closed form against an independent convex program.

The closed form (mpcc.methods.psd_least_squares) must be feasible (X ⪰ εI) and reach an
objective no worse than cvxpy/Clarabel's semidefinite program, on random over-constrained
problems, including ones where the bound X ⪰ εI binds (targets with negative directions in
the scaled coordinates, or an ε large enough to bite).
"""

from __future__ import annotations

import warnings

import cvxpy as cp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import mpcc
from mpcc.methods.psd_least_squares import default_epsilon, psd_least_squares


def _convex_program(B: np.ndarray, C: np.ndarray, D: np.ndarray, eps: float) -> tuple[float, bool]:
    """The same problem as a semidefinite program: its objective and whether Clarabel
    called it optimal (rather than optimal_inaccurate)."""
    r = B.shape[1]
    Z = cp.Variable((r, r), PSD=True)  # X − εI (the same problem, better scaled for Clarabel)
    Dm = np.diag(D)
    residual = Dm @ (B @ (Z + eps * np.eye(r)) @ B.T - C) @ Dm
    scale = float(np.sum((Dm @ C @ Dm) ** 2))
    prob = cp.Problem(cp.Minimize(cp.sum_squares(residual) / scale))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # "solution may be inaccurate"
        prob.solve(solver=cp.CLARABEL)
    assert prob.status in ("optimal", "optimal_inaccurate")
    return float(prob.value) * scale, prob.status == "optimal"


def _random_case(rng: np.random.Generator, bind: bool) -> tuple[np.ndarray, ...]:
    nl = int(rng.integers(3, 10))
    r = int(rng.integers(1, nl))  # over-constrained: r < nl
    B = rng.normal(size=(nl, r)) * np.exp(rng.normal(size=r))
    G = rng.normal(size=(nl, nl))
    C = G @ G.T + 0.1 * np.eye(nl)
    D = np.exp(rng.normal(size=nl))
    eps = default_epsilon(C, float(np.linalg.norm(B, 2)))
    if bind:
        # a symmetric target with a negative direction inside range(DB): the bound binds
        Ut = np.linalg.svd(D[:, None] * B, full_matrices=False)[0]
        Ct = D[:, None] * C * D
        Ct = Ct - 2.0 * float(np.linalg.eigvalsh(Ct).max()) * (Ut[:, :1] @ Ut[:, :1].T)
        C = Ct / np.outer(D, D)
        eps = 1e-3 * float(np.linalg.norm(C, 2)) / float(np.linalg.norm(B, 2)) ** 2
    return B, C, D, np.array(eps)


@pytest.mark.parametrize("bind", [False, True])
@pytest.mark.parametrize("seed", range(20))
def test_closed_form_matches_the_convex_program(seed: int, bind: bool) -> None:
    rng = np.random.default_rng(1000 * seed + bind)
    B, C, D, eps_a = _random_case(rng, bind)
    eps = float(eps_a)
    sol = psd_least_squares(B, C, D, eps)
    # feasible: X ⪰ εI (round-off only)
    assert np.linalg.eigvalsh(sol.X).min() >= eps * (1.0 - 1e-9)
    np.testing.assert_allclose(sol.X, sol.X.T, rtol=0, atol=1e-14 * np.abs(sol.X).max())
    reference, accurate = _convex_program(B, C, D, eps)
    # no worse than the solver, within its tolerance (Clarabel: ~1e-8 relative)
    assert sol.objective <= reference * (1.0 + 1e-6) + 1e-12
    if accurate:  # where the solver says it converged, the same optimum to its accuracy
        np.testing.assert_allclose(sol.objective, reference, rtol=1e-3, atol=1e-10)
    if bind:
        assert sol.bound_active >= 1


def test_bound_binds_as_a_translated_cone_not_as_clipping() -> None:
    """Where the bound binds, the optimum differs from clipping the unbounded optimum's
    eigenvalues at ε afterwards, and beats it."""
    rng = np.random.default_rng(7)
    B, C, D, eps_a = _random_case(rng, bind=True)
    eps = float(eps_a)
    sol = psd_least_squares(B, C, D, eps)
    free = psd_least_squares(B, C, D, 0.0)  # ε = 0: projection on the PSD cone
    X_free = np.linalg.lstsq(D[:, None] * B, (D[:, None] * C * D), rcond=None)[0]
    X_free = np.linalg.lstsq(D[:, None] * B, X_free.T, rcond=None)[0]  # unbounded optimum
    lam, W = np.linalg.eigh(0.5 * (X_free + X_free.T))
    X_clip = (W * np.maximum(lam, eps)) @ W.T
    DB = D[:, None] * B
    Ct = D[:, None] * C * D

    def obj(X: np.ndarray) -> float:
        return float(np.sum((DB @ X @ DB.T - Ct) ** 2))

    assert sol.objective < obj(X_clip) * (1.0 - 1e-6)
    assert free.objective <= sol.objective * (1.0 + 1e-12)


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**31 - 1))
def test_first_order_optimality(seed: int) -> None:
    """KKT of the convex problem: the gradient G = 2BᵀD(DBXBᵀD − DC*D)DB is ⪰ 0, and
    vanishes on the directions where X is strictly above ε (complementarity)."""
    rng = np.random.default_rng(seed)
    B, C, D, eps_a = _random_case(rng, bind=bool(seed % 2))
    eps = float(eps_a)
    X = psd_least_squares(B, C, D, eps).X
    DB = D[:, None] * B
    G = 2.0 * DB.T @ (DB @ X @ DB.T - D[:, None] * C * D) @ DB
    G = 0.5 * (G + G.T)
    scale = float(np.linalg.norm(DB, 2) ** 2 * np.linalg.norm(D[:, None] * C * D, 2))
    assert np.linalg.eigvalsh(G).min() >= -1e-9 * scale
    slack = X - eps * np.eye(X.shape[0])
    np.testing.assert_allclose(G @ slack, 0.0, atol=1e-9 * scale * np.linalg.norm(slack, 2))


def test_exact_on_an_over_constrained_scenario_uses_the_closed_form() -> None:
    """baxter-wall-two-wrists (18 controlled coordinates, 13 free motions): the library
    answers with the closed-form least squares and a finite, positive-definite K_j (its
    optimality is checked on random problems above)."""
    sol = mpcc.solve("baxter-wall-two-wrists", method="exact")
    assert sol.synthesis.details["realisable"] is False
    assert sol.synthesis.details["solver"] == "weighted least squares (closed form)"
    assert np.all(np.isfinite(sol.K_j))
    assert np.linalg.eigvalsh(sol.K_j).min() > 0


def test_default_epsilon_scales_with_the_problem() -> None:
    C = np.diag([1e-3, 2e-3])
    np.testing.assert_allclose(default_epsilon(C, 2.0), 1e-9 * 2e-3 / 4.0, rtol=1e-14)
    np.testing.assert_allclose(default_epsilon(10 * C, 2.0), 10 * default_epsilon(C, 2.0))


def test_compiled_lsq_stiffness_equals_the_library() -> None:
    """The controllers' compiled least squares (control.kernel_lsq) gives the library's
    exact K_j on the over-constrained built-in, at its closed posture."""
    from mpcc.control.kernel_lsq import lsq_exact_stiffness
    from mpcc.linalg import null_space, pinv
    from mpcc.methods.exact import coordinate_scaling
    from mpcc.solve import desired_compliance

    sc = mpcc.load_any_scenario("baxter-wall-two-wrists")
    system, _closure, mats = mpcc.prepare(sc)
    sol = mpcc.solve(sc, method="exact")
    M = np.vstack([*mats.J_vo, pinv(mats.G_o) @ mats.beta_o])
    U = mats.beta_o.T @ null_space(mats.G_o.T)
    Qi = np.linalg.qr(U)[0] if U.shape[1] else np.zeros((M.shape[1], 0))
    A = M - (M @ Qi) @ Qi.T
    C_star = desired_compliance(sc, mats.points)
    problem = mpcc.methods.Problem(mats, C_star, tuple([1.0] * len(mats.points)), system)
    D = coordinate_scaling(problem)
    K, kp, ki, r = lsq_exact_stiffness(A, Qi, C_star, D, np.nan, np.nan, 1e-9)
    assert ki == kp  # both default to the task scale
    assert r == sol.synthesis.details["rank_PN"]
    np.testing.assert_allclose(kp, sol.synthesis.details["posture_stiffness"], rtol=1e-9)
    np.testing.assert_allclose(K, sol.K_j, rtol=0, atol=1e-9 * np.abs(sol.K_j).max())
