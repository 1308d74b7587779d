"""The built-in scenarios on other robots than Baxter: dual-panda-box (two Pandas, one URDF
with two base poses) and talos-box (TALOS, one URDF holding both arms), tested like
baxter-wall: closed posture within the limits, the posture finder reproduces it, exact
realises C* (and the counting in their comments), and ``mpcc demo`` runs on them."""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import mpcc
from mpcc.analysis.spatial_statics import statics_for
from mpcc.demo_spatial import PUSH, run_spatial_demo, with_load
from mpcc.models.build import build_system
from mpcc.models.closure import tip_gaps
from mpcc.models.ik import position_limits
from mpcc.models.posture import close_system
from mpcc.scenario.load import builtin_scenarios
from mpcc.solve import declared_load, prepare
from tests.scenarios import builtin_dict

SCENARIOS = {"dual-panda-box": 0.34, "talos-box": 0.17}
"""Built-in → the smallest normalised limit margin its comments state."""


@pytest.fixture(scope="module", params=list(SCENARIOS))
def name(request: pytest.FixtureRequest) -> str:
    return str(request.param)


@pytest.fixture(scope="module")
def exact(name: str) -> mpcc.Solution:
    return mpcc.solve(name, "exact")


def test_listed_with_a_description(name: str) -> None:
    assert builtin_scenarios()[name].startswith(("Two Franka Emika Pandas", "PAL Robotics TALOS"))


def test_stored_posture_is_closed_within_the_limits(name: str, exact: mpcc.Solution) -> None:
    sc = mpcc.load_any_scenario(name)
    system = build_system(sc)
    assert not exact.closure.solved  # the stored q is used as it stands
    gaps = tip_gaps(system.robot, sc.q, system.object_pose, system.grasps)
    assert max(float(np.linalg.norm(g)) for g in gaps) <= 1e-12
    lim = position_limits(system.robot)
    assert np.all(np.isfinite(lim.lower)) and np.all(np.isfinite(lim.upper))
    margin = np.minimum(sc.q - lim.lower, lim.upper - sc.q) / (lim.upper - lim.lower)
    assert margin.min() >= SCENARIOS[name]


def test_the_posture_finder_reproduces_the_stored_posture(name: str) -> None:
    """The comments say q is `mpcc close` from the middle of the ranges: run it again."""
    sc = mpcc.load_any_scenario(name)
    closure = close_system(build_system(sc), [None, None])
    np.testing.assert_allclose(closure.q, sc.q, atol=1e-9)


def test_exact_realises_c_star(exact: mpcc.Solution) -> None:
    d = exact.synthesis.details
    assert d["realisable"] is True
    assert (d["free_motions"], d["controlled_coordinates"], d["rank_PN"]) == (13, 12, 12)
    assert exact.true.C is not None
    np.testing.assert_allclose(exact.true.C, exact.C_star, atol=1e-9 * np.abs(exact.C_star).max())
    assert np.linalg.eigvalsh(exact.K_j).min() > 0


def _solve(data: dict[str, Any]) -> mpcc.Solution:
    return mpcc.solve(mpcc.scenario_from_dict(data), "exact")


def test_the_counting_in_the_comments() -> None:
    """dual-panda-box's comments: a 6-D block on the forearm (link 5: five joints below)
    cannot be realised, nor a frictionless push with the tool centre point (on joint 7's
    axis, so joint 7 cannot move it along the normal), nor two rigid grasps."""
    base = builtin_dict("dual-panda-box")
    forearm = copy.deepcopy(base)
    forearm["virtual_objects"][0].update(link="panda_link5", point=[0.0, 0.0, 0.0])
    tcp = copy.deepcopy(base)
    tcp["arms"][0]["tip"] = {"frame": "panda_hand_tcp"}
    del tcp["arms"][0]["q"]  # the finder poses the TCP on the face
    rigid = copy.deepcopy(base)
    rigid["grasps"][0]["contact"] = "rigid"
    for data, rank in ((forearm, 11), (tcp, 11), (rigid, None)):
        d = _solve(data).synthesis.details
        assert d["realisable"] is False, data["arms"][0]["tip"]
        if rank is not None:
            assert d["rank_PN"] == rank
    assert _solve(rigid).synthesis.details["free_motions"] == 8  # 20 - 12 < 12


def test_mpcc_demo_runs_and_its_claims_hold(name: str, tmp_path: Path) -> None:
    """A 3 s load-aware demo (gravity and the demo's push): the box follows C*·F (claim a,
    10 %), the wrist moves across its axis less than half as much with MPCC as with
    object-only control (claim b), and MuJoCo's box displacement matches the library's
    nonlinear statics under the same load and K_j to 1 % (an independent route; the
    tangent prediction under the weight alone misses the push's own geometric stiffness,
    7.5 % on talos-box)."""
    data = run_spatial_demo(name, tmp_path, duration=3.0, methods=["load-aware"])
    for f in ("results.json", "report.md", "scene.png", "displacements.png"):
        assert (tmp_path / f).stat().st_size > 0, f
    claims = data["claims"]["load-aware"]
    assert claims["a"]["holds"] and claims["b"]["left_wrist"]["holds"]
    assert not any(r["diverged"] for r in data["runs"])
    sc = with_load(mpcc.load_any_scenario(name), PUSH)
    sol = mpcc.solve(sc, "load-aware")
    system, closure, _ = prepare(sc)
    statics = statics_for(system, closure.q, sol.K_j, declared_load(sc))
    statics_box = statics.displacements(statics.solve().z)["object"]
    run = next(r for r in data["runs"] if not r["object_only"])
    sim = np.asarray(run["object_displacement"])
    assert np.linalg.norm(sim[:3] - statics_box[:3]) <= 0.01 * np.linalg.norm(statics_box[:3])
    np.testing.assert_allclose(sim[3:], statics_box[3:], atol=1e-5)  # rad


def test_closure_from_perturbed_postures_stays_within_talos_limits() -> None:
    """The issue's TALOS case: from 20 random starts around talos-box's q (normal,
    σ = 0.4 rad, clipped into the limits) the closure always closes within the URDF's
    limits, where the same iterations without limits leave them from some starts."""
    from mpcc.models.closure import close_chain
    from mpcc.models.ik import Limits

    sc = mpcc.load_any_scenario("talos-box")
    system = build_system(sc)
    robot = system.robot
    lim = position_limits(robot)
    free = Limits(np.full(sc.n_joints, -np.inf), np.full(sc.n_joints, np.inf))
    rng = np.random.default_rng(11)
    left_limits = 0
    for _ in range(20):
        q0 = np.clip(sc.q + rng.normal(0.0, 0.4, sc.n_joints), lim.lower, lim.upper)
        closed = close_chain(robot, q0, system.object_pose, system.grasps)
        assert closed.gap_after <= 1e-6
        assert np.all(closed.q >= lim.lower) and np.all(closed.q <= lim.upper)
        unbounded = close_chain(robot, q0, system.object_pose, system.grasps, limits=free).q
        left_limits += bool(np.any(unbounded < lim.lower) or np.any(unbounded > lim.upper))
    assert left_limits >= 1


def test_the_finder_starts_inside_the_limits_where_the_neutral_pose_is_not() -> None:
    """Panda's joint 4 has limits [-3.07, -0.07] rad and neutral 0: the finder's first
    start is the middle of the ranges, inside them."""
    import pinocchio as pin

    from mpcc.models.posture import PostureOptions, _starts

    system = build_system(mpcc.load_any_scenario("dual-panda-box"))
    robot = system.robot
    lim = position_limits(robot)
    k = 3  # left/panda_joint4
    assert lim.lower[k] == pytest.approx(-3.0718, abs=1e-4)
    assert lim.upper[k] == pytest.approx(-0.0698, abs=1e-4)
    order = np.arange(robot.n_joints) if robot.order is None else robot.order
    neutral = np.asarray(pin.neutral(robot.model))[order]  # the robot's joint order
    assert not lim.lower[k] <= neutral[k] <= lim.upper[k]
    label, first = _starts(lim, robot.arms[0].joints, None, PostureOptions(), 0)[0]
    assert label == "middle of the ranges"
    np.testing.assert_allclose(first, 0.5 * (lim.lower[:7] + lim.upper[:7]), atol=0)
