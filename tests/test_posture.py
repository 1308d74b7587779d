"""Limit-aware chain closure and the posture finder (models.ik, models.closure,
models.posture, ``mpcc close``), on baxter-wall with and without its q."""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

import mpcc
from mpcc.cli import main
from mpcc.models.build import build_system
from mpcc.models.closure import CLOSURE_TOL, close_chain, tip_gaps
from mpcc.models.ik import Limits, TipGoal, position_limits, solve_tip, tip_residual
from mpcc.models.posture import PostureOptions, close_system, point_map, tip_goal
from mpcc.models.system import DualArmSystem
from tests.scenarios import builtin_dict


def without_q(data: dict[str, Any]) -> dict[str, Any]:
    d = copy.deepcopy(data)
    for arm in d["arms"]:
        del arm["q"]
    return d


@pytest.fixture(scope="module")
def baxter() -> tuple[mpcc.SpatialScenario, DualArmSystem]:
    sc = mpcc.scenario_from_dict(builtin_dict("baxter-wall"))
    return sc, build_system(sc)


@pytest.fixture(scope="module")
def found() -> mpcc.Solution:
    return mpcc.solve(mpcc.scenario_from_dict(without_q(builtin_dict("baxter-wall"))), "exact")


def test_limits_are_the_urdf_ones(baxter: tuple[Any, DualArmSystem]) -> None:
    """Baxter's left_e1 is [-0.05, 2.618] in its URDF (the issue's example)."""
    sc, system = baxter
    lim = position_limits(system.robot)
    k = sc.arms[0].joints.index("left_e1")
    assert (lim.lower[k], lim.upper[k]) == pytest.approx((-0.05, 2.618), abs=1e-12)
    planar = build_system(mpcc.scenario_from_dict(builtin_dict()))
    assert np.all(np.isinf(position_limits(planar.robot).lower))  # planar arms: no limits


def test_residual_jacobian_matches_finite_differences(baxter: tuple[Any, DualArmSystem]) -> None:
    """The analytic Jacobian of [p* - p; max(0, cos a - z.n)] against central differences."""
    from mpcc.models.ik import _tip_jacobian

    sc, system = baxter
    robot = system.robot
    arm = robot.arms[1]
    n = np.array([0.0, 1.0, 0.0])  # the tip's z is 45 degrees off: a 30-degree cone is active
    goal = TipGoal(np.array([0.7, -0.1, 0.0]), n, float(np.cos(np.pi / 6)))
    q = sc.q.copy()
    assert tip_residual(robot, arm, q, goal)[3] > 0.05
    jac = _tip_jacobian(robot, arm, q, goal)
    eps = 1e-6
    fd = []
    for i in range(arm.joints.start, arm.joints.stop):
        e = np.zeros_like(q)
        e[i] = eps
        plus = tip_residual(robot, arm, q + e, goal)
        minus = tip_residual(robot, arm, q - e, goal)
        fd.append((plus - minus) / (2 * eps))
    np.testing.assert_allclose(jac, np.array(fd).T, atol=1e-8)


@settings(max_examples=15)
@given(
    seed=st.integers(0, 2**31),
    width=st.floats(0.05, 0.6),
)
def test_bounded_ik_never_leaves_the_box(seed: int, width: float) -> None:
    """From any start in any box, every joint stays inside it; when the goal is the tip at
    a posture inside the box and the start is near it, the tip reaches the goal."""
    sc = mpcc.scenario_from_dict(builtin_dict("baxter-wall"))
    robot = build_system(sc).robot
    rng = np.random.default_rng(seed)
    arm = robot.arms[int(rng.integers(2))]
    urdf = position_limits(robot)
    centre = np.clip(sc.q + rng.normal(0, 0.3, sc.q.size), urdf.lower + 0.7, urdf.upper - 0.7)
    box = Limits(centre - width, centre + width)
    q_true = rng.uniform(box.lower, box.upper)
    goal = TipGoal(robot.placement(q_true, arm.tip).translation.copy())
    start = np.clip(q_true + rng.normal(0, 0.1, q_true.size), box.lower, box.upper)
    q = solve_tip(robot, arm, start, goal, box)
    assert np.all(q >= box.lower) and np.all(q <= box.upper)
    np.testing.assert_array_equal(
        np.delete(q, np.r_[arm.joints]), np.delete(start, np.r_[arm.joints])
    )
    assert np.linalg.norm(tip_residual(robot, arm, q, goal)) <= 1e-9


def test_closure_keeps_a_joint_at_its_limit(baxter: tuple[Any, DualArmSystem]) -> None:
    """A start at left_e1's upper limit, with the grasp point beyond what the start reaches
    without moving it past: unbounded IK moves e1 past the limit, limit-aware IK holds it
    and closes with the other six joints."""
    sc, system = baxter
    robot = system.robot
    k = sc.arms[0].joints.index("left_e1")
    lim = position_limits(robot)
    upper = lim.upper.copy()
    upper[k] = sc.q[k] - 0.1  # a tighter limit than the closed posture needs
    tight = Limits(lim.lower, upper)
    start = sc.q.copy()
    start[k] = upper[k]
    closure = close_chain(robot, start, system.object_pose, system.grasps, limits=tight)
    assert closure.solved and closure.gap_after <= 1e-9
    assert closure.q[k] <= upper[k]
    assert np.all(closure.q >= tight.lower) and np.all(closure.q <= tight.upper)
    unbounded = Limits(np.full_like(upper, -np.inf), np.full_like(upper, np.inf))
    free = close_chain(robot, start, system.object_pose, system.grasps, limits=unbounded)
    assert free.q[k] > upper[k] + 1e-3  # the old closure's answer leaves the tight limit


def test_closure_that_needs_to_leave_the_limits_is_refused(
    baxter: tuple[Any, DualArmSystem],
) -> None:
    sc, system = baxter
    robot = system.robot
    start = sc.q.copy()
    start[:7] += 0.3  # the left tip ~0.2 m off
    box = Limits(start - 0.01, start + 0.01)
    with pytest.raises(mpcc.ClosureError) as info:
        close_chain(robot, start, system.object_pose, system.grasps, limits=box)
    msg = info.value.message
    assert "arm 'left' cannot reach its grasp point within its joint limits" in msg
    assert "is at its" in msg and "limits [" in msg and "left_" in msg
    assert info.value.field == "grasps[0]"


def test_finder_closes_within_limits_and_realises_c_star(
    found: mpcc.Solution, baxter: tuple[Any, DualArmSystem]
) -> None:
    _, system = baxter
    robot = system.robot
    lim = position_limits(robot)
    q = found.q
    assert np.all(q >= lim.lower) and np.all(q <= lim.upper)
    gaps = tip_gaps(robot, q, system.object_pose, system.grasps)
    assert max(float(np.linalg.norm(g)) for g in gaps) <= 1e-12
    assert [p.arm for p in found.closure.found] == ["left", "right"]
    assert any("posture finder" in w for w in found.warnings)
    assert found.true.C is not None
    np.testing.assert_allclose(found.true.C, found.C_star, atol=1e-6 * np.abs(found.C_star).max())
    cone = np.cos(PostureOptions().approach_cone)
    for g in system.grasps:  # every tool meets its face from outside, within 45 degrees
        z = robot.placement(q, robot.arms[g.arm].tip).rotation[:, 2]
        n = g.world_placement(system.object_pose).rotation[:, 2]
        assert float(z @ n) >= cone - 1e-9


def test_finder_score_is_the_stated_one(
    found: mpcc.Solution, baxter: tuple[Any, DualArmSystem]
) -> None:
    """min(2 * normalised margin, min(1, sigma_min / 0.05)), recomputed from the URDF's
    limits and the point map's singular values; the stored posture scores lower."""
    sc, system = baxter
    lo, hi = (
        np.asarray(a, dtype=float)
        for a in (system.robot.model.lowerPositionLimit, system.robot.model.upperPositionLimit)
    )
    for k, p in enumerate(found.closure.found):
        cols = system.robot.arms[k].joints
        x = found.q[cols]
        margin = np.min(np.minimum(x - lo[cols], hi[cols] - x) / (hi[cols] - lo[cols]))
        sigma = np.linalg.svd(point_map(system, found.q, k), compute_uv=False)[-1]
        assert p.margin == pytest.approx(margin, abs=1e-12)
        assert p.sigma_min == pytest.approx(sigma, rel=1e-9)
        assert p.score == pytest.approx(min(2 * margin, min(1.0, sigma / 0.05)), rel=1e-9)
        xs = sc.q[cols]
        stored = np.min(np.minimum(xs - lo[cols], hi[cols] - xs) / (hi[cols] - lo[cols]))
        assert p.margin > stored  # the stored q (reached from the untucked pose) is nearer a limit


def test_finder_is_deterministic(found: mpcc.Solution, baxter: tuple[Any, DualArmSystem]) -> None:
    _, system = baxter
    again = close_system(system, [None, None])
    np.testing.assert_array_equal(again.q, found.q)


def test_finder_starts_from_q_init(baxter: tuple[Any, DualArmSystem]) -> None:
    """With q_init and no restarts, the finder's only start is q_init."""
    sc, system = baxter
    q0 = sc.q[7:] + 0.05
    closure = close_system(system, [sc.q[:7], None], [None, q0], PostureOptions(restarts=0))
    (p,) = closure.found
    assert (p.arm, p.start, p.starts) == ("right", "q_init", 1)
    np.testing.assert_array_equal(closure.q[:7], sc.q[:7])  # the given arm is left alone
    assert np.abs(closure.q[7:] - q0).max() < 1.0


def test_unreachable_object_is_refused_naming_arm_and_starts() -> None:
    data = without_q(builtin_dict("baxter-wall"))
    data["object"]["pose"][0] = 2.5  # beyond both arms' reach
    with pytest.raises(mpcc.ClosureError) as info:
        mpcc.solve(mpcc.scenario_from_dict(data), "exact")
    msg = info.value.message
    assert "cannot reach its grasp point (z axis within 45° of the inward normal) within" in msg
    assert "within its joint limits from 9 starts" in msg


@pytest.mark.parametrize(
    ("mutate", "field", "word"),
    [
        (lambda a: a.update(q_init=[0.0] * 7), "arms[0].q_init", "not both"),
        (lambda a: (a.pop("q"), a.update(q_init=[0.0] * 3)), "arms[0].q_init", "has 3 values"),
    ],
)
def test_bad_q_init_is_refused(mutate: Any, field: str, word: str) -> None:
    data = builtin_dict("baxter-wall")
    mutate(data["arms"][0])
    with pytest.raises(mpcc.ScenarioError) as info:
        mpcc.scenario_from_dict(data)
    assert info.value.field == field and word in info.value.message


def test_close_writes_a_scenario_that_is_closed(
    tmp_path: Path, found: mpcc.Solution, capsys: pytest.CaptureFixture[str]
) -> None:
    src = tmp_path / "noq.yaml"
    data = without_q(builtin_dict("baxter-wall"))
    data["arms"][1]["q_init"] = [0.0, -0.55, 0.0, 1.28, 0.0, 0.26, 0.0]
    src.write_text(yaml.safe_dump(data))
    out = tmp_path / "closed.yaml"
    assert main(["close", str(src), "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "left: found from" in printed and "limit margin" in printed and "wrote" in printed
    written = yaml.safe_load(out.read_text())
    assert all("q_init" not in a and len(a["q"]) == 7 for a in written["arms"])
    sol = mpcc.solve(mpcc.scenario_from_dict(written), "exact")
    assert not sol.closure.solved  # the written q closes the chain as it stands
    assert sol.closure.gap_after <= CLOSURE_TOL
    np.testing.assert_allclose(sol.q[:7], found.q[:7], atol=1e-11)  # left: same search


def test_close_failure_writes_nothing(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    data = without_q(builtin_dict("baxter-wall"))
    data["object"]["pose"][0] = 2.5
    src = tmp_path / "far.yaml"
    src.write_text(yaml.safe_dump(data))
    out = tmp_path / "closed.yaml"
    assert main(["close", str(src), "--out", str(out)]) == 2
    captured = capsys.readouterr()
    assert captured.out == "" and not out.exists()
    assert captured.err.count("\n") == 1 and "grasps[" in captured.err


def test_tip_goal_is_the_contact_frame(baxter: tuple[Any, DualArmSystem]) -> None:
    _, system = baxter
    for g in system.grasps:
        goal = tip_goal(system, g, np.pi / 4)
        world = system.object_pose * g.placement
        np.testing.assert_allclose(goal.point, world.translation, atol=1e-15)
        assert goal.axis is not None
        np.testing.assert_allclose(goal.axis, world.rotation[:, 2], atol=1e-15)
        assert goal.cos_cone == pytest.approx(np.sqrt(0.5))


def test_close_rewrites_relative_urdf_paths_for_the_written_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """dual-panda-box with its own copy of the Panda URDF beside it (relative path), the
    left arm's q perturbed: the written file, in another folder, finds the URDF and is
    closed; the summary says which arm inverse kinematics moved."""
    import shutil

    from mpcc.scenario.robots import resolve_urdf

    src = tmp_path / "src"
    (src / "urdf").mkdir(parents=True)
    shutil.copy(resolve_urdf("panda", None), src / "urdf" / "my_panda.urdf")
    data = builtin_dict("dual-panda-box")
    for arm in data["arms"]:
        arm["robot"]["urdf"] = "urdf/my_panda.urdf"
    data["arms"][0]["q"] = [x + 0.02 for x in data["arms"][0]["q"]]
    (src / "sc.yaml").write_text(yaml.safe_dump(data))
    (tmp_path / "out").mkdir()
    out = tmp_path / "out" / "closed.yaml"
    assert main(["close", str(src / "sc.yaml"), "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "left: given q, closed by inverse kinematics" in printed
    assert "right: given q, already closed" in printed
    written = yaml.safe_load(out.read_text())
    assert [a["robot"]["urdf"] for a in written["arms"]] == ["../src/urdf/my_panda.urdf"] * 2
    sol = mpcc.solve(mpcc.load_any_scenario(out), "exact")
    assert not sol.closure.solved
    ref = mpcc.solve("dual-panda-box", "exact")
    np.testing.assert_allclose(sol.q[7:], ref.q[7:], atol=0)  # the right arm was not moved


def test_object_only_runs_at_the_same_found_posture(found: mpcc.Solution) -> None:
    """The finder scores with the virtual objects, also for --object-only (compare runs
    both on one posture)."""
    sc = mpcc.scenario_from_dict(without_q(builtin_dict("baxter-wall")))
    oo = mpcc.solve(sc, "exact", object_only=True)
    np.testing.assert_array_equal(oo.q, found.q)


def test_a_joint_given_outside_its_limits_does_not_move_further_out(
    baxter: tuple[Any, DualArmSystem],
) -> None:
    """q0 puts left_e1 0.1 rad past a (tightened) upper limit, tips off: the closure may
    bring it back but never past q0, and every other joint stays within its limits."""
    sc, system = baxter
    robot = system.robot
    k = sc.arms[0].joints.index("left_e1")
    lim = position_limits(robot)
    upper = lim.upper.copy()
    upper[k] = sc.q[k]
    start = sc.q + 0.02
    start[k] = upper[k] + 0.1
    closure = close_chain(
        robot, start, system.object_pose, system.grasps, limits=Limits(lim.lower, upper)
    )
    assert closure.solved and closure.gap_after <= 1e-9
    assert closure.q[k] <= start[k]
    others = np.arange(sc.n_joints) != k
    assert np.all(closure.q[others] >= lim.lower[others])
    assert np.all(closure.q[others] <= upper[others])
