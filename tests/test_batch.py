"""Batched analysis against the library's per-posture reference."""

from __future__ import annotations

import numpy as np
import pytest

import mpcc
from mpcc.batch import BatchAnalysis, batch_stiffness, batch_true_compliance, closed_postures
from mpcc.methods import ExactMethod, PaperMethod, Problem
from mpcc.models.closure import tip_gaps
from mpcc.models.system import ChainMatrices, DualArmSystem
from mpcc.models.task_space import planar_placement
from tests.scenarios import random_scenario

BUILTIN = "planar-collision-avoidance"


def path_of_poses(ba: BatchAnalysis, rng: np.random.Generator, n: int) -> np.ndarray:
    pose0 = ba.chain.object_pose(ba.q0)
    return pose0 + np.cumsum(rng.normal(scale=[0.004, 0.004, 0.01], size=(n, 3)), axis=0)


def mats_at(
    ba: BatchAnalysis, q: np.ndarray, pose: np.ndarray
) -> tuple[DualArmSystem, ChainMatrices]:
    system, _, _ = mpcc.prepare(ba.scenario)
    posed = DualArmSystem(
        system.robot, planar_placement(*pose), system.grasps, system.virtual_objects
    )
    return posed, posed.matrices(q)


@pytest.mark.parametrize("contacts", [None, ("rigid", "point_with_friction"), ("rigid", "rigid")])
def test_closed_postures_close_the_chain(contacts: tuple[str, str] | None) -> None:
    rng = np.random.default_rng(3)
    if contacts is None:
        ba = BatchAnalysis(BUILTIN)
    else:
        d = random_scenario(rng, n_links=(6, 6), contacts=contacts, n_vos=0)
        ba = BatchAnalysis(mpcc.scenario_from_dict(d))
    poses = path_of_poses(ba, rng, 5)
    Q = closed_postures(ba, poses)
    np.testing.assert_allclose(ba.object_poses(Q), poses, atol=1e-9)
    for q, pose in zip(Q, poses, strict=True):
        posed, _ = mats_at(ba, q, pose)
        gaps = tip_gaps(posed.robot, q, posed.object_pose, posed.grasps)
        assert max(float(np.linalg.norm(g)) for g in gaps) < 1e-9


def test_batch_exact_and_true_compliance_match_the_library() -> None:
    rng = np.random.default_rng(11)
    ba = BatchAnalysis(BUILTIN)
    poses = path_of_poses(ba, rng, 6)
    Q = closed_postures(ba, poses)
    C_star = mpcc.desired_compliance(ba.scenario, ba.points)
    bs = ba.stiffness(Q)
    assert bs.ok.all()
    bc = ba.true_compliance(Q, bs.K)
    assert bc.bounded.all()
    np.testing.assert_allclose(bc.C, np.broadcast_to(C_star, bc.C.shape), rtol=1e-6, atol=1e-12)
    K_fixed = np.diag(rng.uniform(5.0, 50.0, size=10))
    fixed = ba.true_compliance(Q, K_fixed)
    paper = ba.stiffness(Q, "paper")
    for n in (0, 3, 5):
        _, mats = mats_at(ba, Q[n], poses[n])
        ref = ExactMethod().synthesize(Problem(mats, C_star, (1.0, 1.0)))
        np.testing.assert_allclose(bs.K[n], ref.K_j, atol=1e-10 * np.abs(ref.K_j).max())
        tc = mpcc.true_compliance(mats, K_fixed).C
        assert tc is not None
        np.testing.assert_allclose(fixed.C[n], tc, rtol=1e-9, atol=1e-12 * np.abs(tc).max())
        refp = PaperMethod().synthesize(Problem(mats, C_star, (1.0, 1.0)))
        np.testing.assert_allclose(paper.K[n], refp.K_j, atol=1e-7 * np.abs(refp.K_j).max())
    # the paper's K_j leaves free modes: unbounded, as the library says
    unb = ba.true_compliance(Q, paper.K)
    assert not unb.bounded.any()
    assert np.isnan(unb.C).all()
    _, mats0 = mats_at(ba, Q[0], poses[0])
    assert mpcc.true_compliance(mats0, paper.K[0]).zero_stiffness_modes > 0


def test_random_scenarios(rng: np.random.Generator) -> None:
    done = 0
    while done < 4:
        d = random_scenario(rng, n_links=(6, 7), n_vos=int(rng.integers(0, 2)))
        sc = mpcc.scenario_from_dict(d)
        try:
            ba = BatchAnalysis(sc)
        except mpcc.MpccError:
            continue
        Q = closed_postures(ba, path_of_poses(ba, rng, 3))
        K = np.array([np.diag(rng.uniform(5.0, 50.0, size=ba.n_joints)) for _ in Q])
        bc = batch_true_compliance(sc, Q, K)
        poses = ba.object_poses(Q)
        for n in range(len(Q)):
            _, mats = mats_at(ba, Q[n], poses[n])
            tc = mpcc.true_compliance(mats, K[n]).C
            assert tc is not None
            np.testing.assert_allclose(bc.C[n], tc, rtol=1e-8, atol=1e-11 * np.abs(tc).max())
        bs = batch_stiffness(sc, Q)
        C_star = mpcc.desired_compliance(sc, ba.points)
        for n in np.flatnonzero(bs.ok):
            _, mats = mats_at(ba, Q[n], poses[n])
            C = mpcc.true_compliance(mats, bs.K[n]).C
            np.testing.assert_allclose(C, C_star, rtol=1e-6, atol=1e-9 * np.abs(C_star).max())
        done += 1


def test_bad_shapes_are_refused() -> None:
    ba = BatchAnalysis(BUILTIN)
    with pytest.raises(mpcc.MethodError, match="postures"):
        ba.stiffness(np.zeros((3, 9)))
    with pytest.raises(mpcc.MethodError, match="K_j"):
        ba.true_compliance(np.zeros((3, 10)), np.zeros((2, 10, 10)))
    with pytest.raises(mpcc.MethodError, match="method"):
        ba.stiffness(np.zeros((1, 10)), "diagonal")
