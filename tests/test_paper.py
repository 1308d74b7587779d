"""The paper's inverse method (eqs. 32-49) against its own algebraic properties."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
from hypothesis import given
from hypothesis import strategies as st

import mpcc
from mpcc.analysis import model_compliance, true_compliance
from mpcc.linalg import rank
from mpcc.methods import (
    Problem,
    eigen_pseudo_inverse,
    max_rank_decomposition,
    paper_joint_compliance,
)
from tests.scenarios import random_scenario, random_spd

seeds = st.integers(min_value=0, max_value=2**32 - 1)


def _problem(d: dict, weights: dict | None = None) -> Problem:
    sc = mpcc.scenario_from_dict(d)
    _, _, mats = mpcc.prepare(sc)
    w = weights or {}
    return Problem(
        mats, mpcc.desired_compliance(sc, mats.points), tuple(w.get(p, 1.0) for p in mats.points)
    )


@given(seeds)
def test_exact_case_realises_the_desired_model_compliance(seed: int) -> None:
    """Where β has full row rank (object only), C_real = C* (the paper's eq. 41)."""
    rng = np.random.default_rng(seed)
    pb = _problem(random_scenario(rng, n_vos=0))
    assert rank(pb.mats.beta) == pb.mats.beta.shape[0]
    syn = mpcc.PaperMethod().synthesize(pb)
    assert syn.details["case"] == "exact (eq. 41)"
    np.testing.assert_allclose(
        model_compliance(pb.mats, syn.C_j), pb.C_star, atol=1e-9 * np.abs(pb.C_star).max()
    )


@given(seeds)
def test_each_virtual_object_makes_beta_rank_deficient_by_its_arms_contact(seed: int) -> None:
    """Structural finding: the components that contact a transmits appear both in virtual
    arm 2 of a virtual object on arm a and in the grasp rows, so rank β ≤ T − l_c,a per
    virtual object however many joints the arms have; eq. 41 never applies with one."""
    rng = np.random.default_rng(seed)
    d = random_scenario(rng, n_links=(9, 9), n_vos=0)
    d["virtual_objects"] = [{"name": "v", "arm": "arm1", "link": 3, "offset": 0.05}]
    d["compliance"]["virtual_objects"] = {"v": [0.01, 0.001, 0.01]}
    pb = _problem(d)
    l_ca = {"frictionless": 1, "point_with_friction": 2, "rigid": 3}[d["grasps"][0]["contact"]]
    assert rank(pb.mats.beta) == pb.mats.beta.shape[0] - l_ca


def test_object_only_is_exact_in_the_model_but_leaves_the_chain_free() -> None:
    sol = mpcc.solve("planar-collision-avoidance", "paper", object_only=True)
    np.testing.assert_allclose(sol.C_model, sol.C_star, rtol=1e-9, atol=1e-15)
    # C_j has rank 3 (that of C*): K_j resists only 3 of the chain's 9 free motions.
    assert sol.true.zero_stiffness_modes == 6
    assert sol.true.C is None


def test_paper_setup_reproduces_the_first_numerical_study() -> None:
    """physics.md: β 10×10 of rank 7, K_j with 4 zero eigenvalues, 3 free motions, and a
    model compliance off by up to a factor of about two."""
    sol = mpcc.solve("planar-collision-avoidance", "paper")
    det = sol.synthesis.details
    assert det["beta_shape"] == [10, 10]
    assert det["beta_rank"] == 7
    assert det["zero_joint_stiffness_eigenvalues"] == 4
    assert sol.true.zero_stiffness_modes == 3
    ratio = np.diag(sol.C_model) / np.diag(sol.C_star)
    assert ratio.max() > 1.9 or ratio.min() < 0.55


@given(seeds)
def test_joint_compliance_does_not_depend_on_the_rank_decomposition(seed: int) -> None:
    """β = β_a β_b from a pivoted QR instead of the SVD gives the same C_j (eqs. 36-39)."""
    rng = np.random.default_rng(seed)
    pb = _problem(random_scenario(rng, n_vos=int(rng.integers(1, 3))))
    beta, G, W = pb.mats.beta, pb.mats.G, pb.transmission_weights()
    C_j, _ = paper_joint_compliance(beta, G, pb.C_star, W)
    s = rank(beta)
    qmat, rmat, piv = scipy.linalg.qr(beta, pivoting=True)
    beta_a = qmat[:, :s]
    beta_b = np.zeros((s, beta.shape[1]))
    beta_b[:, piv] = rmat[:s]
    np.testing.assert_allclose(beta_a @ beta_b, beta, atol=1e-12)
    wa = W @ beta_a
    wa_star = np.linalg.inv(wa.T @ wa) @ wa.T
    C_jb = wa_star @ W @ G @ pb.C_star @ G.T @ W.T @ wa_star.T
    bb = np.linalg.pinv(beta_b)
    np.testing.assert_allclose(bb @ C_jb @ bb.T, C_j, atol=1e-10 * np.abs(C_j).max())


@given(seeds)
def test_least_squares_solution_is_optimal(seed: int) -> None:
    """No symmetric perturbation of C_jb lowers the weighted objective (eq. 34)."""
    rng = np.random.default_rng(seed)
    pb = _problem(random_scenario(rng, n_vos=1), {"object": float(rng.uniform(0.2, 5.0))})
    beta, G, W = pb.mats.beta, pb.mats.G, pb.transmission_weights()
    beta_a, beta_b = max_rank_decomposition(beta)
    C_j, _ = paper_joint_compliance(beta, G, pb.C_star, W)
    C_jb = beta_b @ C_j @ beta_b.T
    C_tr = G @ pb.C_star @ G.T

    def objective(c: np.ndarray) -> float:
        return float(np.linalg.norm(W @ (C_tr - beta_a @ c @ beta_a.T) @ W.T))

    best = objective(C_jb)
    for _ in range(10):
        D = rng.normal(size=C_jb.shape)
        D = (D + D.T) * 1e-3 * np.abs(C_jb).max()
        assert objective(C_jb + D) >= best - 1e-12 * max(best, 1e-300)


def test_priority_weight_moves_the_error_to_the_other_block() -> None:
    d = mpcc.scenario.load_scenario("planar-collision-avoidance").model_dump()
    base = mpcc.solve(mpcc.scenario_from_dict(d), "paper")
    d["weights"] = {"object": 10.0, "vo1": 1.0}
    heavy = mpcc.solve(mpcc.scenario_from_dict(d), "paper")
    err = {e.name: e.relative_error for e in base.model_errors}
    err_w = {e.name: e.relative_error for e in heavy.model_errors}
    assert err_w["object"] < err["object"]
    assert err_w["vo1"] > err["vo1"]


def test_null_space_term_z_leaves_the_model_compliance_unchanged(rng: np.random.Generator) -> None:
    """Eq. 38: adding Z − β_b⁺β_b Z (β_b⁺β_b)ᵀ changes C_j but not β C_j βᵀ."""
    pb = _problem(mpcc.scenario.load_scenario("planar-collision-avoidance").model_dump())
    Z = random_spd(rng, pb.mats.n_joints, 1e-4, 1e-2)
    plain = mpcc.PaperMethod().synthesize(pb)
    with_z = mpcc.PaperMethod(Z=Z).synthesize(pb)
    assert np.abs(with_z.C_j - plain.C_j).max() > 1e-5
    np.testing.assert_allclose(
        model_compliance(pb.mats, with_z.C_j), model_compliance(pb.mats, plain.C_j), atol=1e-12
    )


@pytest.mark.parametrize("n_zero", [0, 1, 4])
def test_eigen_pseudo_inverse(n_zero: int, rng: np.random.Generator) -> None:
    """Eqs. 45-49: K_j = U Λ⁺ Uᵀ inverts the non-zero eigenvalues and keeps the zeros."""
    u, _ = np.linalg.qr(rng.normal(size=(6, 6)))
    lam = rng.uniform(0.01, 1.0, size=6)
    lam[:n_zero] = 0.0
    C_j = (u * lam) @ u.T
    K_j, zeros = eigen_pseudo_inverse(C_j)
    assert zeros == n_zero
    np.testing.assert_allclose(K_j @ C_j @ K_j, K_j, atol=1e-9 * np.abs(K_j).max())
    np.testing.assert_allclose(np.linalg.matrix_rank(K_j), 6 - n_zero)


def test_paper_stiffness_is_singular_whenever_c_star_is_smaller_than_the_joint_space() -> None:
    """Rank counting (Goswami & Peshkin): rank C_j ≤ nl < m, so K_j has m − nl zero
    eigenvalues at least — the paper's 'K_j is always non-singular' does not hold."""
    sol = mpcc.solve("planar-collision-avoidance", "paper")
    m, nl = sol.K_j.shape[0], sol.C_star.shape[0]
    eig = np.abs(np.linalg.eigvalsh(sol.K_j))
    assert np.count_nonzero(eig < 1e-9 * eig.max()) >= m - nl
    tc = true_compliance(mpcc.prepare(mpcc.load_scenario("planar-collision-avoidance"))[2], sol.K_j)
    assert tc.C is None
