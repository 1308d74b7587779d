"""The true compliance of the closed chain against independent routes.

* the constraint A = [β_o, −G_o] and the map P against finite differences of a pure-NumPy
  planar model (tests/planar_reference.py, no Pinocchio);
* C_true (null-space formula) against the KKT solution of the constrained energy minimum
  on that independent model;
* zero-stiffness modes against the dimension of null(A) ∩ null(K);
* the object-only case against the classical grasp-stiffness formula;
* invariance when the whole scene is moved and rotated in the world.
"""

from __future__ import annotations

import copy

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import mpcc
from mpcc.analysis import grasp_stiffness, true_compliance
from tests.planar_reference import (
    ReferenceChain,
    fd_jacobian,
    reference_true_compliance,
    reference_zero_modes,
    rot,
)
from tests.scenarios import random_scenario, random_spd

seeds = st.integers(min_value=0, max_value=2**32 - 1)


def _prepare(d: dict):
    sc = mpcc.scenario_from_dict(d)
    system, closure, mats = mpcc.prepare(sc)
    assert not closure.solved  # random scenarios are closed by construction
    return sc, system, mats


@given(seeds)
def test_constraint_and_point_maps_match_finite_differences(seed: int) -> None:
    d = random_scenario(np.random.default_rng(seed))
    _, _, mats = _prepare(d)
    ref = ReferenceChain.from_dict(d)
    z0 = np.concatenate([ref.q, np.zeros(3)])
    np.testing.assert_allclose(mats.A, fd_jacobian(ref.constraint, z0), atol=1e-7)
    np.testing.assert_allclose(mats.P, fd_jacobian(ref.controlled, z0), atol=1e-7)


@given(seeds)
def test_true_compliance_matches_independent_kkt_solution(seed: int) -> None:
    rng = np.random.default_rng(seed)
    d = random_scenario(rng)
    _, _, mats = _prepare(d)
    K_j = random_spd(rng, mats.n_joints)
    tc = true_compliance(mats, K_j)
    assert tc.zero_stiffness_modes == 0
    assert tc.C is not None
    expected = reference_true_compliance(ReferenceChain.from_dict(d), K_j)
    assert expected is not None
    np.testing.assert_allclose(tc.C, expected, rtol=1e-5, atol=1e-9 * np.abs(expected).max())


@given(seeds, st.integers(min_value=1, max_value=6))
def test_zero_stiffness_modes_match_common_null_space(seed: int, rank_drop: int) -> None:
    """A K_j with some zero eigenvalues: the free motions are null(A) ∩ null(K)."""
    rng = np.random.default_rng(seed)
    d = random_scenario(rng)
    _, _, mats = _prepare(d)
    m = mats.n_joints
    u, _ = np.linalg.qr(rng.normal(size=(m, m)))
    w = rng.uniform(1.0, 50.0, size=m)
    w[: min(rank_drop, m - 1)] = 0.0
    K_j = (u * w) @ u.T
    tc = true_compliance(mats, K_j)
    expected = reference_zero_modes(ReferenceChain.from_dict(d), K_j)
    assert tc.zero_stiffness_modes == expected
    assert (tc.C is None) == (expected > 0)


@given(seeds)
def test_object_only_compliance_is_the_grasp_stiffness_formula(seed: int) -> None:
    rng = np.random.default_rng(seed)
    d = random_scenario(rng, n_vos=0)
    _, _, mats = _prepare(d)
    K_j = random_spd(rng, mats.n_joints)
    tc = true_compliance(mats, K_j)
    assert tc.C is not None
    K_o = grasp_stiffness(mats.beta_o, mats.G_o, K_j)
    # Both routes lose about eps·cond(K_o) (random grasps can be nearly singular).
    rtol = 1e-9 + 1e-13 * np.linalg.cond(K_o)
    np.testing.assert_allclose(tc.C, np.linalg.inv(K_o), rtol=rtol, atol=1e-14)


def test_grasp_stiffness_closed_form_two_rigid_springs() -> None:
    """Two one-joint 'arms' pushing a point object along x: springs in parallel.

    Prismatic-like behaviour from a revolute joint at distance r: a tip at r along y from
    the joint moves along -x by r dθ, so its x-stiffness is k / r². Two such springs in
    parallel hold the object's x with k1/r1² + k2/r2².
    """
    r1, r2, k1, k2 = 0.5, 0.4, 30.0, 12.0
    beta_o = np.array([[r1, 0.0], [0.0, r2]])  # each tip's x motion per joint (one row each)
    G_o = np.array([[1.0], [1.0]])
    K_j = np.diag([k1, k2])
    np.testing.assert_allclose(grasp_stiffness(beta_o, G_o, K_j), [[k1 / r1**2 + k2 / r2**2]])


@given(seeds, st.floats(-3.0, 3.0), st.floats(-2.0, 2.0), st.floats(-2.0, 2.0))
def test_true_compliance_invariant_under_moving_the_whole_scene(
    seed: int, angle: float, tx: float, ty: float
) -> None:
    rng = np.random.default_rng(seed)
    d = random_scenario(rng)
    _, _, mats = _prepare(d)
    K_j = random_spd(rng, mats.n_joints)
    C = true_compliance(mats, K_j).C
    moved = copy.deepcopy(d)
    R, t = rot(angle), np.array([tx, ty])
    for arm in moved["arms"]:
        x, y, a = arm["base"]
        arm["base"] = [*(R @ [x, y] + t).tolist(), a + angle]
    x, y, a = d["object"]["pose"]
    moved["object"]["pose"] = [*(R @ [x, y] + t).tolist(), a + angle]
    _, _, mats2 = _prepare(moved)
    C2 = true_compliance(mats2, K_j).C
    assert C is not None and C2 is not None
    np.testing.assert_allclose(C2, C, rtol=1e-9, atol=1e-12 * np.abs(C).max())


@given(seeds)
def test_compliances_are_symmetric_positive_semidefinite(seed: int) -> None:
    rng = np.random.default_rng(seed)
    d = random_scenario(rng)
    sol = mpcc.solve(mpcc.scenario_from_dict(d), "paper")
    for C in [sol.C_model] + ([sol.true.C] if sol.true.C is not None else []):
        np.testing.assert_allclose(C, C.T, atol=1e-12 * np.abs(C).max())
        assert np.linalg.eigvalsh(C).min() >= -1e-9 * np.abs(C).max()
    K_j = random_spd(rng, sol.K_j.shape[0])
    _, _, mats = mpcc.prepare(mpcc.scenario_from_dict(d))
    C = true_compliance(mats, K_j).C
    assert C is not None
    np.testing.assert_allclose(C, C.T, atol=1e-12 * np.abs(C).max())
    assert np.linalg.eigvalsh(C).min() >= -1e-9 * np.abs(C).max()


@pytest.mark.parametrize("seed", range(5))
def test_rigid_grasp_virtual_arms_agree_on_the_constraint_manifold(seed: int) -> None:
    """With rigid grasps, both virtual arms of a virtual object (corrected eq. 20) give it
    the same motion for every joint motion the closed chain allows."""
    rng = np.random.default_rng(seed)
    d = random_scenario(rng, contacts=("rigid", "rigid"), n_vos=2)
    d["virtual_objects"] = [
        {"name": "on1", "arm": "arm1", "link": 2, "offset": 0.05},
        {"name": "on2", "arm": "arm2", "link": 1, "offset": 0.02},
    ]
    d["compliance"]["virtual_objects"] = {"on1": [0.01, 0.01, 0.1], "on2": [0.01, 0.01, 0.1]}
    _, _, mats = _prepare(d)
    N = mpcc.analysis.allowed_motions(mats)
    dtheta = N[: mats.n_joints]
    l = mats.task_dim
    for J_v, J_vo in zip(mats.J_v, mats.J_vo, strict=True):
        np.testing.assert_allclose(J_v[:l] @ dtheta, J_vo @ dtheta, atol=1e-12)
        np.testing.assert_allclose(J_v[l:] @ dtheta, J_vo @ dtheta, atol=1e-10)


@pytest.mark.parametrize("object_only", [False, True])
def test_compliance_over_stiff_modes_is_the_limit_of_a_regularised_stiffness(
    object_only: bool,
) -> None:
    """The paper's K_j leaves free motions that do not move the points: their compliance is
    the ε → 0 limit of the compliance with K_j + ε I (first order in ε)."""
    sol = mpcc.solve("planar-collision-avoidance", "paper", object_only=object_only)
    assert sol.true.C is None and sol.true.free_modes_move_points is False
    C_stiff = sol.true.C_stiff
    assert C_stiff is not None
    _, _, mats = mpcc.prepare(mpcc.load_scenario("planar-collision-avoidance"), object_only)
    errors = []
    for eps in (1e-2, 1e-3):
        C_eps = true_compliance(mats, sol.K_j + eps * np.eye(10)).C
        assert C_eps is not None
        errors.append(np.abs(C_eps - C_stiff).max() / np.abs(C_stiff).max())
    assert errors[1] < 2e-3
    np.testing.assert_allclose(errors[0] / errors[1], 10.0, rtol=0.1)  # linear convergence


def test_free_modes_that_move_the_object_leave_its_compliance_unbounded() -> None:
    """With arm 1's joints limp, the object can swing about arm 2's point contact."""
    _, _, mats = mpcc.prepare(mpcc.load_scenario("planar-collision-avoidance"))
    K_j = np.diag([0.0] * 5 + [50.0] * 5)
    tc = true_compliance(mats, K_j)
    assert tc.C is None and tc.C_stiff is None
    assert tc.free_modes_move_points is True
    assert tc.zero_stiffness_modes == 4  # 9 free motions, arm 2's 5 joints resist 5
