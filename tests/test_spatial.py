"""Spatial scenarios: URDF robots (Baxter), spatial Jacobians, exact on ``baxter-wall``.

* every spatial Jacobian (tips, virtual objects; three references) and its derivative
  against finite differences, with the arms in the model's order and permuted;
* a planar dual arm written as a URDF and loaded as a spatial scenario gives, restricted
  to the plane, the planar model's matrices and true compliance;
* the grasp-stiffness identity in 3-D;
* exact on ``baxter-wall`` realises C* in the true closed chain with a positive-definite
  K_j, also through ``mpcc solve baxter-wall --method exact --json``;
* bad spatial input is refused with one line naming the field.
"""

from __future__ import annotations

import copy
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

import mpcc
from mpcc.analysis.compliance import grasp_stiffness, true_compliance
from mpcc.cli import main
from mpcc.models.build import build_system
from mpcc.models.robot import Robot
from mpcc.models.system import DualArmSystem
from mpcc.models.task_space import PLANAR
from mpcc.scenario.spatial import SpatialScenario
from mpcc.solve import desired_compliance, prepare
from tests.test_jacobians import assert_jacobian_fd

BUILTIN = "baxter-wall"


def baxter_data() -> dict[str, Any]:
    from importlib import resources

    text = resources.files("mpcc.scenario").joinpath("builtins", f"{BUILTIN}.yaml").read_text()
    return copy.deepcopy(yaml.safe_load(text))


def swapped(data: dict[str, Any]) -> dict[str, Any]:
    """The same scenario with the arms listed the other way round (right arm first)."""
    d = copy.deepcopy(data)
    d["arms"] = d["arms"][::-1]
    return d


@pytest.fixture(scope="module")
def baxter() -> SpatialScenario:
    sc = mpcc.load_any_scenario(BUILTIN)
    assert isinstance(sc, SpatialScenario)
    return sc


# -- kinematics ------------------------------------------------------------------------


@pytest.mark.parametrize("order", ["scenario", "swapped"])
def test_spatial_jacobians_against_finite_differences(order: str) -> None:
    data = baxter_data() if order == "scenario" else swapped(baxter_data())
    system = build_system(mpcc.scenario_from_dict(data))
    robot = system.robot
    assert robot.task.dim == 6 and robot.n_joints == 14
    assert (robot.order is None) == (order == "scenario")
    rng = np.random.default_rng(3)
    q = mpcc.scenario_from_dict(data).q + rng.normal(scale=0.1, size=14)
    frames = [a.tip for a in robot.arms] + [v.frame for v in system.virtual_objects]
    for frame in frames:
        for reference in ("local", "world", "local_world_aligned"):
            assert_jacobian_fd(robot, q, frame, reference)
    # each tip moves with its own arm's joints only
    for a in robot.arms:
        J = robot.jacobian(q, a.tip)
        others = np.ones(14, dtype=bool)
        others[a.joints] = False
        assert np.abs(J[:, others]).max() == 0.0
        assert np.linalg.matrix_rank(J[:, a.joints]) == 6


def test_arm_order_is_the_scenarios(baxter: SpatialScenario) -> None:
    """Listing the arms the other way round permutes K_j and nothing else."""
    a = mpcc.solve(baxter, "exact")
    b = mpcc.solve(mpcc.scenario_from_dict(swapped(baxter_data())), "exact")
    perm = np.r_[7:14, 0:7]
    np.testing.assert_allclose(b.q, a.q[perm], atol=1e-12)
    np.testing.assert_allclose(b.K_j, a.K_j[np.ix_(perm, perm)], rtol=1e-6, atol=1e-6)
    assert b.C_points is not None
    np.testing.assert_allclose(b.C_points, b.C_star, rtol=1e-6, atol=1e-12)


# -- a planar robot as a spatial scenario ------------------------------------------------


def _planar_urdf(planar: mpcc.Scenario) -> str:
    """A URDF of the planar scenario's arms (revolute z joints)."""
    out = ['<robot name="planar">', '  <link name="base"/>']
    for arm in planar.arms[::-1]:
        parent = "base"
        for i, link in enumerate(arm.links):
            if i == 0:
                xyz, yaw = f"{arm.base[0]} {arm.base[1]} 0", arm.base[2]
            else:
                xyz, yaw = f"{arm.links[i - 1].length} 0 0", 0.0
            child = f"{arm.name}_link{i + 1}"
            out += [
                f'  <link name="{child}"><inertial><mass value="{link.mass}"/>'
                f'<origin xyz="{link.com} 0 0"/><inertia ixx="{link.inertia}" ixy="0" ixz="0" '
                f'iyy="{link.inertia}" iyz="0" izz="{link.inertia}"/></inertial></link>',
                f'  <joint name="{arm.name}_q{i + 1}" type="revolute"><parent link="{parent}"/>'
                f'<child link="{child}"/><origin xyz="{xyz}" rpy="0 0 {yaw}"/>'
                '<axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>',
            ]
            parent = child
        out += [
            f'  <link name="{arm.name}_tip"/>',
            f'  <joint name="{arm.name}_tip_joint" type="fixed"><parent link="{parent}"/>'
            f'<child link="{arm.name}_tip"/>'
            f'<origin xyz="{arm.links[-1].length} 0 0"/></joint>',
        ]
    return "\n".join([*out, "</robot>"])


def _planar_as_spatial(planar: mpcc.Scenario, directory: Path) -> dict[str, Any]:
    """The spatial scenario (a dict) of ``planar``'s robot as a URDF (:func:`_planar_urdf`,
    written to ``directory``): its arms, object and virtual objects in the plane z = 0,
    rigid grasps, a compliance of 1e-3 everywhere."""
    urdf = directory / "planar.urdf"
    urdf.write_text(_planar_urdf(planar))
    return {
        "kind": "spatial",
        "robot": {"urdf": str(urdf)},
        "arms": [
            {
                "name": a.name,
                "joints": [f"{a.name}_q{i + 1}" for i in range(len(a.links))],
                "tip": {"frame": f"{a.name}_tip"},
                "q": list(a.q),
            }
            for a in planar.arms
        ],
        "object": {
            "pose": [planar.object.pose[0], planar.object.pose[1], 0, 0, 0, planar.object.pose[2]],
            "mass": planar.object.mass,
            "inertia": [1.0, 1.0, planar.object.inertia],
        },
        "grasps": [
            {"arm": g.arm, "point": [*g.point, 0], "normal": [*g.normal, 0], "contact": "rigid"}
            for g in planar.grasps
        ],
        "virtual_objects": [
            {
                "name": v.name,
                "arm": v.arm,
                "link": f"{v.arm}_link{v.link}",
                "point": [v.offset, 0, 0],
            }
            for v in planar.virtual_objects
        ],
        "compliance": {
            "object": [1e-3] * 6,
            "virtual_objects": {v.name: [1e-3] * 6 for v in planar.virtual_objects},
        },
    }


def test_planar_robot_as_spatial_scenario(tmp_path: Path) -> None:
    planar = mpcc.load_scenario("planar-collision-avoidance")
    data = _planar_as_spatial(planar, tmp_path)
    spatial = build_system(mpcc.scenario_from_dict(data))
    sys_p, closure, mats_p = prepare(planar)
    q = closure.q
    # The URDF robot restricted to the plane, with the planar grasps and virtual objects.
    r = spatial.robot
    as_planar = DualArmSystem(
        Robot(r.model, r.arms, PLANAR, None if r.order is None else list(r.order)),
        sys_p.object_pose,
        sys_p.grasps,
        sys_p.virtual_objects,
    )
    mats_s = as_planar.matrices(q)
    for name in ("beta_o", "G_o", "beta", "G", "A", "P"):
        np.testing.assert_allclose(getattr(mats_s, name), getattr(mats_p, name), atol=1e-12)
    for frame in [a.tip for a in sys_p.robot.arms] + [v.frame for v in sys_p.virtual_objects]:
        np.testing.assert_allclose(
            r.jacobian(q, frame)[[0, 1, 5]], sys_p.robot.jacobian(q, frame), atol=1e-12
        )
        np.testing.assert_allclose(
            r.jacobian_derivative(q, frame)[[0, 1, 5]],
            sys_p.robot.jacobian_derivative(q, frame),
            atol=1e-12,
        )
    sol = mpcc.solve(planar, "exact")
    ref = true_compliance(mats_p, sol.K_j).C
    got = true_compliance(mats_s, sol.K_j).C
    assert ref is not None and got is not None
    np.testing.assert_allclose(got, ref, rtol=1e-9, atol=1e-15)


# -- statics -----------------------------------------------------------------------------


def test_grasp_stiffness_identity_in_3d(baxter: SpatialScenario) -> None:
    """Object only, any SPD K_j: C_true = K_o⁻¹ with K_o the classical grasp stiffness."""
    _, _, mats = prepare(baxter, object_only=True)
    rng = np.random.default_rng(7)
    B = rng.normal(size=(14, 14))
    K_j = B @ B.T + 50.0 * np.eye(14)
    C = true_compliance(mats, K_j).C
    assert C is not None
    K_o = grasp_stiffness(mats.beta_o, mats.G_o, K_j)
    np.testing.assert_allclose(C @ K_o, np.eye(6), atol=1e-9)


def test_exact_realises_c_star_on_baxter(baxter: SpatialScenario) -> None:
    sol = mpcc.solve(baxter, "exact")
    d = sol.synthesis.details
    assert d["realisable"] and d["rank_PN"] == 12 == d["controlled_coordinates"]
    assert d["free_motions"] == 13
    assert not sol.closure.solved and sol.closure.gap_after < 1e-9
    eig = np.linalg.eigvalsh(sol.K_j)
    assert eig.min() > 0
    np.testing.assert_allclose(sol.K_j, sol.K_j.T, atol=0)
    assert sol.true.C is not None
    C_star = desired_compliance(baxter, sol.points)
    assert np.abs(sol.true.C - C_star).max() <= 1e-6 * np.abs(C_star).max()
    assert sol.points == ["left_wrist", "object"]
    # only the box's weight: its geometric stiffness against K_j (tests/test_spatial_statics.py)
    assert [w[:46] for w in sol.warnings] == ["the geometric stiffness of the object's weight"]


@pytest.mark.parametrize("method", ["paper", "diagonal"])
def test_other_methods_run_on_baxter(baxter: SpatialScenario, method: str) -> None:
    sol = mpcc.solve(baxter, method)
    assert sol.K_j.shape == (14, 14)
    assert len(sol.true_errors) in (0, 2)


def test_compare_runs_on_baxter(baxter: SpatialScenario) -> None:
    from mpcc.compare import compare

    rows = {(r.method, r.object_only): r for r in compare(baxter, ["exact", "paper"]).rows}
    exact = rows[("exact", False)]
    assert exact.errors is not None and max(exact.errors.values()) < 1e-6


def test_cli_solve_json(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["solve", BUILTIN, "--method", "exact", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    K = np.array(out["joint_stiffness"])
    assert K.shape == (14, 14) and np.linalg.eigvalsh(K).min() > 0
    C, C_star = np.array(out["compliance"]), np.array(out["desired_compliance"])
    assert C.shape == (12, 12)
    assert np.abs(C - C_star).max() <= 1e-6 * np.abs(C_star).max()
    assert out["kind"] == "spatial" and out["task_dim"] == 6 and len(out["q"]) == 14


def test_load_aware_on_spatial(capsys: pytest.CaptureFixture[str]) -> None:
    """load-aware runs on baxter-wall with gravity alone (no declared load): the tangent
    compliance at the loaded equilibrium is C*, K_j positive definite, no warning."""
    assert main(["solve", BUILTIN, "--method", "load-aware", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["method"] == "load-aware"
    assert out["details"]["tangent_relative_error"] < 1e-9
    assert np.linalg.eigvalsh(np.array(out["joint_stiffness"])).min() > 0
    assert len(out["details"]["equilibrium_object_pose"]) == 6
    assert out["warnings"] == []
    assert isinstance(mpcc.load_scenario(BUILTIN), mpcc.SpatialScenario)  # both kinds


# -- bad input ---------------------------------------------------------------------------


def _set(path: tuple[Any, ...], value: Any) -> Any:
    def f(d: dict[str, Any]) -> None:
        for key in path[:-1]:
            d = d[key]
        d[path[-1]] = value

    return f


SWAPPED_TAIL = ["left_e1", "left_w0", "left_w1", "left_w2"]
BAD = [
    (_set(("arms", 0, "joints", 2), "left_e9"), "arms[0].joints[2]", "joints are head_pan"),
    (_set(("arms", 1, "joints", 0), "left_s0"), "arms[1].joints[0]", "already in arm"),
    (_set(("arms", 0, "tip", "frame"), "nowhere"), "arms[0].tip.frame", "left_gripper"),
    (_set(("arms", 0, "q"), [0.0] * 6), "arms[0].q", "7 joints"),
    (_set(("robot", "urdf"), "nao"), "robot.urdf", "built-ins are baxter"),
    (_set(("robot", "locked", "left_w2"), 0.0), "robot.locked.left_w2", "cannot be locked"),
    (_set(("robot", "locked", "tail"), 0.0), "robot.locked.tail", "unknown joint"),
    (_set(("grasps", 0, "contact"), "glue"), "grasps[0].contact", "soft_finger"),
    (_set(("grasps", 0, "point"), [0.0, 0.1]), "grasps[0].point", "3 numbers"),
    (_set(("object", "pose"), [0.7, 0, 0.05]), "object.pose", "[x, y, z, rx, ry, rz]"),
    (_set(("object", "inertia"), [1.0, -1.0, 1.0]), "object.inertia", "positive definite"),
    (_set(("virtual_objects", 0, "link"), "pelvis"), "virtual_objects[0].link", "left_wrist"),
    (_set(("virtual_objects", 0, "link"), "right_wrist"), "virtual_objects[0].link", "not moved"),
    (_set(("compliance", "object"), [1e-3] * 3), "compliance.object", "6 numbers"),
    (_set(("load",), {"object": [0.0] * 3}), "load.object", "[fx, fy, fz, mx, my, mz]"),
    (
        _set(("load",), {"virtual_objects": {"wrist": [0.0] * 6}}),
        "load.virtual_objects.wrist",
        "left_wrist",
    ),
    (_set(("gravity",), [0.0, -9.81]), "gravity", "3 numbers"),
    (_set(("arms", 0, "tipp"), {}), "arms[0].tipp", "did you mean 'tip'"),
    (
        _set(("arms", 0, "joints"), ["left_s0", "left_e0", "left_s1", *SWAPPED_TAIL]),
        "arms[0].joints",
        "base to tip",
    ),
]


@pytest.mark.parametrize(("mutate", "field", "word"), BAD, ids=[b[1] for b in BAD])
def test_bad_spatial_input(
    mutate: Any, field: str, word: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    data = baxter_data()
    mutate(data)
    with pytest.raises(mpcc.ScenarioError) as info:
        mpcc.scenario_from_dict(data)
    assert info.value.field == field, info.value
    assert word in info.value.message, info.value
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(data))
    assert main(["solve", str(path), "--json"]) != 0
    captured = capsys.readouterr()
    assert captured.out == ""
    line = captured.err.strip()
    assert len(line.splitlines()) == 1 and field in line


def test_spatial_chain_closes_by_inverse_kinematics() -> None:
    """Tips off their grasp points: close_chain brings them back (positions, 3-D)."""
    data = baxter_data()
    for arm in data["arms"]:
        arm["q"] = [x + 0.03 for x in arm["q"]]
    sol = mpcc.solve(mpcc.scenario_from_dict(data), "exact")
    assert sol.closure.solved and sol.closure.gap_before > 1e-2
    assert sol.closure.gap_after < 1e-6
    assert any("inverse kinematics" in w for w in sol.warnings)
    assert sol.true.C is not None
    assert np.abs(sol.true.C - sol.C_star).max() <= 1e-6 * np.abs(sol.C_star).max()


def test_baxter_wall_posture_is_reproducible(baxter: SpatialScenario) -> None:
    """The stored q is reach_poses from the untucked pose (docs/scenarios.md)."""
    from mpcc.models.urdf import build_spatial_robot, reach_poses

    robot, _ = build_spatial_robot(baxter)
    untucked = np.array([0.0, -0.55, 0.0, 1.28, 0.0, 0.26, 0.0] * 2)
    box = np.array(baxter.object.pose[:3])
    s = 1 / np.sqrt(2)

    def rot(z: list[float]) -> np.ndarray:
        y = np.array([0.0, 0.0, 1.0])
        return np.column_stack([np.cross(y, z), y, z])

    goals = [
        ("left", "left/tip", box + np.array([-0.04, 0.15, 0]), "left_gripper", rot([s, -s, 0])),
        ("right", "right/tip", box + np.array([-0.04, -0.15, 0]), "right_gripper", rot([s, s, 0])),
    ]
    q = reach_poses(robot, untucked, goals)
    np.testing.assert_allclose(q, baxter.q, atol=1e-6)


def test_robot_order_must_be_a_permutation(baxter: SpatialScenario) -> None:
    from mpcc.models.task_space import SPATIAL
    from mpcc.models.urdf import build_spatial_robot

    robot, _ = build_spatial_robot(baxter)
    with pytest.raises(mpcc.ModelError, match="permute"):
        Robot(robot.model, robot.arms, SPATIAL, [0] * 14)


def test_joint_labels_are_the_urdf_names(baxter: SpatialScenario) -> None:
    sol = mpcc.solve(baxter, "exact")
    assert sol.joints == [j for a in baxter.arms for j in a.joints]
    assert sol.joints[0] == "left_s0" and sol.joints[-1] == "right_w2"
    assert mpcc.SpatialController.from_scenario(baxter).joints == sol.joints
