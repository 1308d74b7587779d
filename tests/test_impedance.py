"""Damping and inertia at the controlled points (issue: multi-point impedance)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import mpcc
from mpcc.analysis.apparent_inertia import apparent_inertia, chain_inertia, point_inertias
from mpcc.analysis.impedance import ratio_damping, spd_sqrt
from mpcc.errors import ScenarioError
from mpcc.methods.damping_synthesis import synthesize_damping
from tests.planar_reference import PlanarArm, ReferenceChain, fd_jacobian
from tests.planar_reference import reference_true_compliance as reference_mobility
from tests.scenarios import random_scenario, random_spd

seeds = st.integers(min_value=0, max_value=2**32 - 1)


def _with_damping(d: dict, rng: np.random.Generator) -> dict:
    """The scenario with a random diagonal desired damping at every point."""

    def diag() -> list[float]:
        return [float(rng.uniform(5, 80)), float(rng.uniform(5, 80)), float(rng.uniform(0.5, 8))]

    names = [v["name"] for v in d["virtual_objects"]]
    return {**d, "damping": {"object": diag(), "virtual_objects": {n: diag() for n in names}}}


@settings(max_examples=30, deadline=None)
@given(seeds)
def test_realised_point_damping_from_b_j_by_the_kkt_route_equals_d_star(seed: int) -> None:
    rng = np.random.default_rng(seed)
    d = _with_damping(random_scenario(rng), rng)
    sol = mpcc.solve(mpcc.scenario_from_dict(d), "exact")
    assert sol.impedance is not None and sol.impedance.damping is not None
    syn = sol.impedance.damping
    assert np.linalg.eigvalsh(syn.B_j).min() > 0  # positive definite: every motion damped
    if not syn.details["realisable"]:
        assert any("desired damping D*" in w for w in sol.warnings)
        return
    # Independent route: finite-difference constraint and point Jacobians, KKT solve.
    Y = reference_mobility(ReferenceChain.from_dict(d, sol.q), syn.B_j)
    assert Y is not None
    D = np.linalg.inv(Y)
    np.testing.assert_allclose(D, syn.D_star, rtol=1e-4, atol=1e-6 * np.abs(syn.D_star).max())
    assert syn.realised.damping is not None
    np.testing.assert_allclose(syn.realised.damping, syn.D_star, rtol=1e-7, atol=1e-9 * 80)


def test_unrealisable_damping_is_the_least_squares_fit_and_says_so() -> None:
    rng = np.random.default_rng(3)
    d = _with_damping(random_scenario(rng, n_links=(3, 3), n_vos=2), rng)
    sol = mpcc.solve(mpcc.scenario_from_dict(d), "exact")
    syn = sol.impedance.damping
    assert not syn.details["realisable"]
    assert syn.details["solver"] == "weighted least squares (closed form)"
    assert np.linalg.eigvalsh(syn.B_j).min() > 0
    assert syn.realised.damping is None  # 9 coordinates, fewer free motions: Y singular
    assert any("the desired damping D* cannot be realised" in w for w in sol.warnings)


def test_ratio_formula_is_2_zeta_sqrt_lambda_k_when_they_commute() -> None:
    rng = np.random.default_rng(0)
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    lam, kap = rng.uniform(0.5, 5, 3), rng.uniform(10, 1000, 3)
    Lambda, K = (q * lam) @ q.T, (q * kap) @ q.T
    D = ratio_damping(Lambda, K, 0.7)
    np.testing.assert_allclose(D, (q * (1.4 * np.sqrt(lam * kap))) @ q.T, rtol=1e-12)


@given(seeds)
def test_ratio_damping_gives_every_mode_of_the_point_the_ratio(seed: int) -> None:
    """Non-commuting Λ, K*: the modes of Λ ẍ + D ẋ + K x = 0 all have ratio ζ."""
    rng = np.random.default_rng(seed)
    Lambda, K = random_spd(rng, 3, 0.1, 10), random_spd(rng, 3, 10, 1e4)
    zeta = float(rng.uniform(0.05, 2.0))
    D = ratio_damping(Lambda, K, zeta)
    # Λ-normalised modes: K φ = ω² Λ φ, φᵀΛφ = 1 ⇒ φᵀ D φ = 2 ζ ω and D is diagonal there.
    w2, Phi = np.linalg.eigh(np.linalg.inv(spd_sqrt(Lambda)) @ K @ np.linalg.inv(spd_sqrt(Lambda)))
    Phi = np.linalg.inv(spd_sqrt(Lambda)) @ Phi
    np.testing.assert_allclose(
        Phi.T @ D @ Phi, np.diag(2 * zeta * np.sqrt(w2)), atol=1e-9 * np.sqrt(w2).max()
    )


def _reference_arm_inertia(d: dict, q: np.ndarray) -> np.ndarray:
    """Σ m J_cᵀJ_c + I J_ωᵀJ_ω of each planar arm, centres of mass by finite differences."""
    blocks = []
    start = 0
    for a in d["arms"]:
        n = len(a["links"])
        arm = PlanarArm(tuple(a["base"]), [lk["length"] for lk in a["links"]])
        qa = q[start : start + n]
        M = np.zeros((n, n))
        for k, lk in enumerate(a["links"]):
            J = fd_jacobian(
                lambda x, k=k, lk=lk, arm=arm: np.array(
                    [*arm.point(x, k + 1, lk["com"])[0], arm.point(x, k + 1, lk["com"])[1]]
                ),
                qa,
            )
            M += lk["mass"] * J[:2].T @ J[:2] + lk["inertia"] * np.outer(J[2], J[2])
        blocks.append(M)
        start += n
    return np.block(
        [
            [blocks[0], np.zeros((blocks[0].shape[0], blocks[1].shape[0]))],
            [np.zeros((blocks[1].shape[0], blocks[0].shape[0])), blocks[1]],
        ]
    )


@settings(max_examples=15, deadline=None)
@given(seeds)
def test_apparent_inertia_against_a_kkt_route_and_reference_link_inertias(seed: int) -> None:
    rng = np.random.default_rng(seed)
    d = random_scenario(rng)
    sc = mpcc.scenario_from_dict(d)
    system, closure, mats = mpcc.prepare(sc)
    M_z = chain_inertia(sc, system, closure.q)
    m = mats.n_joints
    np.testing.assert_allclose(
        M_z[:m, :m], _reference_arm_inertia(d, closure.q), rtol=1e-5, atol=1e-7
    )
    ai = apparent_inertia(mats, M_z)
    # KKT: [M_z Aᵀ; A 0] [a; λ] = [Pᵀ f; 0], with the reference chain's own A and P.
    chain = ReferenceChain.from_dict(d, closure.q)
    z0 = np.concatenate([closure.q, np.zeros(3)])
    A, P = fd_jacobian(chain.constraint, z0), fd_jacobian(chain.controlled, z0)
    r = A.shape[0]
    kkt = np.block([[M_z, A.T], [A, np.zeros((r, r))]])
    sol = np.linalg.lstsq(kkt, np.vstack([P.T, np.zeros((r, P.shape[0]))]), rcond=1e-12)[0]
    Y = P @ sol[: m + 3]
    for i, name in enumerate(ai.points):
        rows = slice(3 * i, 3 * i + 3)
        ref = Y[rows, rows]  # Λ_i⁻¹ by the KKT route
        np.testing.assert_allclose(ai.inverse[name], ref, rtol=1e-4, atol=1e-6 * np.abs(Y).max())
        lam = ai.Lambda[name]
        if lam is None:  # the chain cannot move the point in some direction
            assert np.linalg.eigvalsh(ref).min() < 1e-6 * np.abs(Y).max()
        else:
            np.testing.assert_allclose(lam @ ai.inverse[name], np.eye(3), atol=1e-8)


def test_apparent_inertia_does_not_depend_on_the_basis_of_motions() -> None:
    rng = np.random.default_rng(7)
    sc = mpcc.scenario_from_dict(random_scenario(rng, n_vos=1))
    system, closure, mats = mpcc.prepare(sc)
    ai = apparent_inertia(mats, chain_inertia(sc, system, closure.q))
    R = rng.normal(size=(ai.N.shape[1],) * 2)  # any invertible change of basis
    NR = ai.N @ R
    M_z = chain_inertia(sc, system, closure.q)
    other = point_inertias(mats.P, NR, NR.T @ M_z @ NR, 3)
    for name, lam in zip(ai.points, other, strict=True):
        assert lam is not None
        np.testing.assert_allclose(lam, ai.Lambda[name], rtol=1e-9)


def test_damping_synthesis_is_exact_with_mobility_in_place_of_compliance() -> None:
    rng = np.random.default_rng(11)
    sc = mpcc.scenario_from_dict(random_scenario(rng, n_links=(4, 4), n_vos=0))
    _, _, mats = mpcc.prepare(sc)
    D_star = random_spd(rng, 3, 1.0, 50.0)
    syn = synthesize_damping(mats, D_star, (1.0,))
    np.testing.assert_allclose(syn.realised.damping, D_star, rtol=1e-8)
    assert syn.details["posture_damping"] > 0 and syn.details["internal_damping"] > 0


def test_ratio_block_uses_the_points_inertia_and_stiffness() -> None:
    rng = np.random.default_rng(5)
    d = random_scenario(rng, n_links=(4, 4), n_vos=0)
    d["damping"] = {"object": {"ratio": 0.3}}
    sol = mpcc.solve(mpcc.scenario_from_dict(d), "exact")
    lam = sol.impedance.inertia.Lambda["object"]
    expect = ratio_damping(lam, np.linalg.inv(sol.C_star), 0.3)
    np.testing.assert_allclose(sol.impedance.damping.D_star, expect, rtol=1e-12)
    np.testing.assert_allclose(sol.impedance.damping.realised.damping, expect, rtol=1e-7)


@pytest.mark.parametrize(
    ("change", "field", "words"),
    [
        ({"simulation": {"damping_ratio": 0.5}}, "damping", "simulation.damping_ratio"),
        ({"simulation": {"damping": 3.0}}, "damping", "simulation.damping"),
        ({"damping": {"object": [1.0, 2.0]}}, "damping.object", "3 numbers"),
        ({"damping": {"object": [1.0, -2.0, 1.0]}}, "damping.object", "positive definite"),
        ({"damping": {"object": {"ratio": -1}}}, "damping.object", "positive"),
        ({"damping": {"object": {"zeta": 1}}}, "damping.object", "ratio"),
        (
            {"damping": {"object": [1, 1, 1], "virtual_objects": {"nope": [1, 1, 1]}}},
            "damping.virtual_objects.nope",
            "virtual objects are",
        ),
    ],
)
def test_bad_damping_is_refused_naming_the_field(change: dict, field: str, words: str) -> None:
    d = random_scenario(np.random.default_rng(1), n_vos=0)
    d.setdefault("damping", {"object": [1.0, 1.0, 1.0]})
    d.update(change)
    with pytest.raises(ScenarioError) as exc:
        mpcc.scenario_from_dict(d)
    assert exc.value.field == field, str(exc.value)
    assert words in str(exc.value)


def test_solve_json_carries_the_impedance_keys() -> None:
    import json

    from mpcc.report.json import solution_to_json

    rng = np.random.default_rng(5)
    d = _with_damping(random_scenario(rng, n_links=(4, 4), n_vos=0), rng)
    out = json.loads(solution_to_json(mpcc.solve(mpcc.scenario_from_dict(d), "exact")))
    B = np.array(out["joint_damping"])
    assert B.shape == (8, 8) and np.linalg.eigvalsh(B).min() > 0
    np.testing.assert_allclose(out["damping_points"], out["desired_damping"], rtol=1e-7, atol=1e-9)
    assert set(out["apparent_inertia"]) == {"object"}
    no_damping = json.loads(
        solution_to_json(mpcc.solve(mpcc.scenario_from_dict(random_scenario(rng))))
    )
    assert "apparent_inertia" in no_damping and "joint_damping" not in no_damping


def test_ratio_at_a_point_the_chain_cannot_move_everywhere_is_refused() -> None:
    from mpcc.errors import MethodError

    rng = np.random.default_rng(4)
    d = random_scenario(rng, n_links=(4, 4), n_vos=1)
    d["virtual_objects"][0].update(link=1, offset=0.05)  # on the first link: a circle only
    d["damping"] = {"object": [10.0, 10.0, 1.0], "virtual_objects": {"vo1": {"ratio": 1.0}}}
    sc = mpcc.scenario_from_dict(d)
    with pytest.raises(MethodError) as exc:
        mpcc.solve(sc, "exact")
    assert exc.value.field == "damping.virtual_objects.vo1"
    d["damping"]["virtual_objects"]["vo1"] = [10.0, 10.0, 1.0]
    sol = mpcc.solve(mpcc.scenario_from_dict(d), "exact")
    assert sol.impedance.inertia.Lambda["vo1"] is None
    assert np.linalg.matrix_rank(sol.impedance.inertia.inverse["vo1"], tol=1e-9) == 1


def test_spatial_object_damping_by_a_kkt_solve_equals_d_star() -> None:
    """Baxter (14 joints, 8 free motions): the object's 6×6 damping, realisable."""
    from importlib import resources

    import yaml

    text = resources.files("mpcc.scenario").joinpath("builtins", "baxter-wall.yaml").read_text()
    d = yaml.safe_load(text)
    d.pop("simulation", None)
    vos = d["compliance"].get("virtual_objects", {})
    D_obj = random_spd(np.random.default_rng(8), 6, 2.0, 60.0)
    d["damping"] = {"object": D_obj.tolist(), "virtual_objects": {k: {"ratio": 1.0} for k in vos}}
    sol = mpcc.solve(mpcc.scenario_from_dict(d), "exact", object_only=True)
    syn = sol.impedance.damping
    assert syn.details["realisable"] and np.linalg.eigvalsh(syn.B_j).min() > 0
    _, _, mats = mpcc.prepare(mpcc.scenario_from_dict(d), object_only=True)
    m, r = mats.n_joints, mats.A.shape[0]
    B = np.zeros((m + 6, m + 6))
    B[:m, :m] = syn.B_j
    kkt = np.block([[B, mats.A.T], [mats.A, np.zeros((r, r))]])
    sol_kkt = np.linalg.lstsq(kkt, np.vstack([mats.P.T, np.zeros((r, 6))]), rcond=1e-13)[0]
    np.testing.assert_allclose(np.linalg.inv(mats.P @ sol_kkt[: m + 6]), D_obj, rtol=1e-6)
