"""Method `exact`: positive-definite K_j whose true compliance is C*."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import mpcc
from mpcc.analysis import joint_motions, true_compliance
from mpcc.methods import ExactMethod, Problem
from mpcc.methods.exact import coordinate_scaling
from tests.planar_reference import ReferenceChain, reference_true_compliance
from tests.scenarios import random_scenario

seeds = st.integers(min_value=0, max_value=2**32 - 1)


def _problem(d: dict, weights: dict | None = None) -> tuple[Problem, mpcc.Scenario]:
    sc = mpcc.scenario_from_dict(d)
    _, _, mats = mpcc.prepare(sc)
    w = weights or {}
    C_star = mpcc.desired_compliance(sc, mats.points)
    return Problem(mats, C_star, tuple(w.get(p, 1.0) for p in mats.points)), sc


@given(seeds)
def test_exact_realises_c_star_with_a_positive_definite_stiffness(seed: int) -> None:
    rng = np.random.default_rng(seed)
    d = random_scenario(rng)
    pb, _ = _problem(d)
    syn = ExactMethod().synthesize(pb)
    if not syn.details["realisable"]:
        return  # checked in the least-squares tests
    assert np.linalg.eigvalsh(syn.K_j).min() > 0
    np.testing.assert_allclose(syn.K_j, syn.K_j.T, atol=0)
    C = true_compliance(pb.mats, syn.K_j).C
    assert C is not None
    np.testing.assert_allclose(C, pb.C_star, rtol=1e-6, atol=1e-9 * np.abs(pb.C_star).max())
    # ... and in the independent NumPy model (finite differences + KKT):
    ref = reference_true_compliance(ReferenceChain.from_dict(d), syn.K_j)
    assert ref is not None
    np.testing.assert_allclose(ref, pb.C_star, rtol=1e-4, atol=1e-6 * np.abs(pb.C_star).max())


def test_builtin_is_realised_to_machine_precision() -> None:
    sol = mpcc.solve("planar-collision-avoidance", "exact")
    assert sol.true.C is not None
    np.testing.assert_allclose(sol.true.C, sol.C_star, rtol=1e-12, atol=1e-15)
    assert sol.true.zero_stiffness_modes == 0
    assert np.linalg.eigvalsh(sol.K_j).min() > 0.1  # N·m/rad


@pytest.mark.parametrize("which", ["posture_stiffness", "internal_stiffness"])
def test_posture_and_internal_stiffness_change_k_j_but_not_the_compliance(which: str) -> None:
    pb, _ = _problem(mpcc.load_scenario("planar-collision-avoidance").model_dump())
    a = ExactMethod().synthesize(pb)
    b = ExactMethod(**{which: 500.0}).synthesize(pb)
    assert b.details[which] == 500.0
    assert np.abs(a.K_j - b.K_j).max() > 1.0
    Ca, Cb = true_compliance(pb.mats, a.K_j).C, true_compliance(pb.mats, b.K_j).C
    assert Ca is not None and Cb is not None
    np.testing.assert_allclose(Ca, Cb, rtol=1e-10, atol=1e-13 * np.abs(Ca).max())


def test_the_internal_direction_is_the_squeeze() -> None:
    """Joint motions outside the allowed ones change only the contact forces: a stiffness
    along them is the internal stiffness, and the object's equilibrium needs G_oᵀλ = 0."""
    pb, _ = _problem(mpcc.load_scenario("planar-collision-avoidance").model_dump())
    jm = joint_motions(pb.mats)
    assert jm.dim == 9 and jm.Q_internal.shape == (10, 1)
    # Torques along the internal direction are balanced by contact forces that squeeze:
    # τ = β_oᵀ λ with G_oᵀ λ = 0 (no net force on the object).
    lam, *_ = np.linalg.lstsq(pb.mats.beta_o.T, jm.Q_internal[:, 0], rcond=None)
    np.testing.assert_allclose(pb.mats.beta_o.T @ lam, jm.Q_internal[:, 0], atol=1e-10)
    np.testing.assert_allclose(pb.mats.G_o.T @ lam, 0.0, atol=1e-10)


def _three_virtual_objects() -> dict:
    d = mpcc.load_scenario("planar-collision-avoidance").model_dump()
    d["virtual_objects"] += [
        {"name": "vo2", "arm": "arm2", "link": 3, "offset": 0.1},
        {"name": "vo3", "arm": "arm1", "link": 2, "offset": 0.1},
    ]
    d["compliance"]["virtual_objects"].update(vo2=[0.01, 0.001, 0.01], vo3=[0.01, 0.001, 0.01])
    return d


def test_over_constrained_case_returns_the_least_squares_optimum_and_says_so() -> None:
    """12 controlled coordinates, 9 free motions: C* cannot be met."""
    d = _three_virtual_objects()
    pb, sc = _problem(d)
    syn = ExactMethod().synthesize(pb)
    det = syn.details
    assert det["realisable"] is False and det["rank_PN"] == 9
    assert "9 free motions for 12 controlled coordinates" in det["reason"]
    assert np.linalg.eigvalsh(syn.K_j).min() > 0
    C = true_compliance(pb.mats, syn.K_j).C
    assert C is not None

    D = coordinate_scaling(pb)  # the method's own weighting: relative, per coordinate

    def cost(C_: np.ndarray) -> float:
        return float(np.linalg.norm(D[:, None] * (C_ - pb.C_star) * D[None, :]))

    best = cost(C)
    # No other positive generalized compliance on the seen motions does better: perturb X.
    jm = joint_motions(pb.mats)
    U, s, Vt = np.linalg.svd(jm.M, full_matrices=False)
    X = Vt @ np.linalg.inv(jm.generalized_stiffness(syn.K_j)) @ Vt.T
    np.testing.assert_allclose(U @ np.diag(s) @ X @ np.diag(s) @ U.T, C, atol=1e-12)
    rng = np.random.default_rng(1)
    scale = 0.3 * np.linalg.eigvalsh(X).min()  # small enough to keep X + E positive
    tried = 0
    for _ in range(20):
        E = rng.normal(size=X.shape)
        E = scale * (E + E.T) / np.linalg.norm(E + E.T, 2)
        assert np.linalg.eigvalsh(X + E).min() > 0
        tried += 1
        assert cost(U @ np.diag(s) @ (X + E) @ np.diag(s) @ U.T) >= best * (1 - 1e-6)
    assert tried == 20
    sol = mpcc.solve(sc, "exact")
    assert any("cannot be realised" in w for w in sol.warnings)


def test_weights_steer_the_least_squares_residual() -> None:
    """Weighting the block the unweighted fit misses most (relative error) trades error
    away from it: its error falls by at least a fifth, another missed block's grows."""
    d = _three_virtual_objects()
    pb, _ = _problem(d)

    def block_errors(p: Problem) -> np.ndarray:
        C = true_compliance(p.mats, ExactMethod().synthesize(p).K_j).C
        assert C is not None
        blocks = [slice(i, i + 3) for i in range(0, C.shape[0], 3)]
        return np.array(
            [
                np.linalg.norm(C[b, b] - p.C_star[b, b]) / np.linalg.norm(p.C_star[b, b])
                for b in blocks
            ]
        )

    before = block_errors(pb)
    worst = int(np.argmax(before))
    missed = [i for i in np.flatnonzero(before > 1e-6) if i != worst]
    assert before[worst] > 0.1 and missed  # two blocks really are missed
    after = block_errors(_problem(d, {pb.mats.points[worst]: 100.0})[0])
    assert after[worst] < 0.8 * before[worst]
    assert max(after[i] for i in missed) > max(before[i] for i in missed)


def test_zero_compliance_is_refused() -> None:
    d = mpcc.load_scenario("planar-collision-avoidance").model_dump()
    d["compliance"]["object"] = [0.01, 0.0, 0.1]
    with pytest.raises(mpcc.MethodError, match="positive-definite C"):
        mpcc.solve(mpcc.scenario_from_dict(d), "exact")


def test_bad_option_is_refused() -> None:
    with pytest.raises(mpcc.MethodError, match="posture_stiffness: must be positive"):
        ExactMethod(posture_stiffness=-1.0)
