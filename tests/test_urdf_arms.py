"""Arms from their own URDFs (``arms[k].robot``), built-in robot names, URDF paths.

* baxter-wall written with a robot per arm (the Baxter URDF twice, base identity, each
  arm's other joints locked) gives the top-level form's numbers: q, K_j, C_true, the
  contact forces under load and MuJoCo's steady displacements under gravity and load;
* two Pandas (one URDF name, two base poses, the same joint names) against an independent
  implementation of the classic grasp-stiffness formula
  :math:`K_o = \\sum_k Ad_k^T H_k^T (H_k J_k K_{q,k}^{-1} J_k^T H_k^T)^{-1} H_k Ad_k`
  for four contact pairings and random block-diagonal joint stiffnesses;
* a rigid motion of the whole set-up (bases and object) leaves every body-frame
  compliance unchanged;
* the two forms cannot be mixed, relative URDF paths resolve against the scenario's
  folder, a missing file names the path it tried, and every built-in robot's suggested
  arm is a chain of its URDF.
"""

from __future__ import annotations

import copy
import shutil
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
import pytest
import yaml

import mpcc
from mpcc.models.build import build_system
from mpcc.scenario.robots import BUILTIN_ROBOTS, read_model, resolve_urdf
from mpcc.scenario.spatial import SpatialScenario
from mpcc.solve import prepare
from tests.test_spatial import baxter_data

PANDA_JOINTS = [f"panda_joint{i}" for i in range(1, 8)]
PANDA_Q = (
    [-0.07723371351637, 0.2717201069094, -0.2390235758587, -2.195505056493,
     -1.775129492012, 1.811030134825, 0.1382797716155],
    [-0.07649608994748, 0.2204309483704, 0.09586141566435, -2.261113285355,
     1.81221237128, 1.779409541022, 1.417685106725],
)  # fmt: skip
"""Postures (rad) putting the tool centre points on the box's side faces, gripper z into
the face (mpcc.models.urdf.reach_poses); the closure refines them."""


def per_arm(data: dict[str, Any]) -> dict[str, Any]:
    """baxter-wall with a robot per arm: the Baxter URDF twice at the identity base, each
    arm locking its own gripper's fingers (the other joints default to the same 0)."""
    d = copy.deepcopy(data)
    top = d.pop("robot")
    for arm in d["arms"]:
        mine = {k: v for k, v in top["locked"].items() if k.startswith(arm["name"][0] + "_")}
        arm["robot"] = {"urdf": top["urdf"], "base": [0.0] * 6, "locked": mine}
    return d


def dual_panda(contacts: tuple[str, str] = ("rigid", "rigid"), shift: pin.SE3 | None = None) -> Any:
    """Two Pandas holding a box between their tool centre points (world: z up)."""
    T = pin.SE3.Identity() if shift is None else shift

    def pose(x: list[float]) -> list[float]:
        M = T * pin.SE3(np.asarray(pin.exp3(np.array(x[3:]))), np.array(x[:3]))
        return [*M.translation.tolist(), *np.asarray(pin.log3(M.rotation)).tolist()]

    arms = []
    for k, base in enumerate(([0.0, 0.45, 0.0, 0, 0, 0], [0.02, -0.45, 0.0, 0, 0, 0.3])):
        arms.append(
            {
                "name": f"arm{k + 1}",
                "robot": {"urdf": "panda", "base": pose(base)},
                "joints": list(PANDA_JOINTS),
                "tip": {"frame": "panda_hand_tcp"},
                "q": list(PANDA_Q[k]),
            }
        )
    return {
        "name": "dual-panda-test",
        "kind": "spatial",
        "arms": arms,
        "object": {"pose": pose([0.5, 0.0, 0.3, 0, 0, 0]), "mass": 1.0, "inertia": [0.0067] * 3},
        "grasps": [
            {"arm": "arm1", "point": [0, 0.1, 0], "normal": [0, -1, 0], "contact": contacts[0]},
            {"arm": "arm2", "point": [0, -0.1, 0], "normal": [0, 1, 0], "contact": contacts[1]},
        ],
        "compliance": {"object": [1e-3, 1e-3, 1e-3, 1e-2, 1e-2, 1e-2]},
        "gravity": (T.rotation @ np.array([0.0, 0.0, -9.81])).tolist(),
    }


# -- the same set-up written either way -------------------------------------------------


@pytest.fixture(scope="module")
def both_forms() -> tuple[SpatialScenario, SpatialScenario]:
    a = mpcc.scenario_from_dict(baxter_data())
    b = mpcc.scenario_from_dict(per_arm(baxter_data()))
    assert isinstance(a, SpatialScenario) and isinstance(b, SpatialScenario)
    return a, b


@pytest.mark.parametrize("method", ["exact", "load-aware"])
def test_per_arm_baxter_gives_the_top_level_numbers(
    both_forms: tuple[SpatialScenario, SpatialScenario], method: str
) -> None:
    top = both_forms[0]
    a, b = (mpcc.solve(s, method) for s in both_forms)
    np.testing.assert_allclose(b.q, a.q, rtol=0, atol=1e-13)
    scale = float(np.abs(a.K_j).max())
    np.testing.assert_allclose(b.K_j, a.K_j, rtol=0, atol=1e-10 * scale)
    assert a.C_points is not None and b.C_points is not None
    np.testing.assert_allclose(
        b.C_points, a.C_points, rtol=0, atol=1e-10 * np.abs(a.C_points).max()
    )
    assert b.joints == [f"{arm.name}/{j}" for arm in top.arms for j in arm.joints]
    if method == "load-aware":
        ca_all, cb_all = a.contacts.entries, b.contacts.entries
        assert ca_all is not None and cb_all is not None
        for ca, cb in zip(ca_all, cb_all, strict=True):
            np.testing.assert_allclose(cb["normal_force"], ca["normal_force"], rtol=1e-9)


def test_per_arm_baxter_simulates_like_the_top_level(
    both_forms: tuple[SpatialScenario, SpatialScenario],
) -> None:
    """MuJoCo with gravity and a load on the box and the wrist: the same steady state."""
    from mpcc.simulation.spatial import simulate_spatial

    settings = {
        "load": {
            "object": [2.0, 0, -1.0, 0, 0.1, 0],
            "virtual_objects": {"left_wrist": [0, 1.0, 0, 0, 0, 0]},
        },
        "steady_tolerance": 1e-5,
    }
    ra, rb = (simulate_spatial(s, "exact", settings=settings) for s in both_forms)
    assert not ra.diverged and not rb.diverged
    da, db = ra.to_dict(), rb.to_dict()
    for key in ("object_displacement", "virtual_object_displacements"):
        got, want = np.asarray(_flat(db[key])), np.asarray(_flat(da[key]))
        assert float(np.abs(want).max()) > 1e-6
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-9 * float(np.abs(want).max()))


CLOCK = ("wall_time", "real_time_factor")
"""Wall-clock entries of a run (not physics: they differ between any two runs)."""


def _flat(v: Any) -> list[float]:
    if isinstance(v, dict):
        return [x for k in sorted(v) if k not in CLOCK for x in _flat(v[k])]
    if isinstance(v, list):
        return [x for item in v for x in _flat(item)]
    return [] if v is None or isinstance(v, str) else [float(v)]


def test_locked_joints_are_listed(both_forms: tuple[SpatialScenario, SpatialScenario]) -> None:
    a, b = (build_system(s).robot.locked for s in both_forms)
    assert a["l_gripper_l_finger_joint"] == 0.020833 and a["head_pan"] == 0.0
    assert b["left/l_gripper_l_finger_joint"] == 0.020833
    assert b["right/left_s0"] == 0.0  # the left arm of the right arm's Baxter
    assert set(a) == {"head_pan"} | {f"{s}_gripper_{f}_finger_joint" for s in "lr" for f in "lr"}


def test_a_revalidated_scenario_keeps_its_names(
    both_forms: tuple[SpatialScenario, SpatialScenario],
) -> None:
    """The loaded per-arm scenario holds arm-qualified names; validating its dump again
    accepts them and gives the same scenario."""
    b = both_forms[1]
    again = mpcc.scenario_from_dict(b.model_dump(mode="json"))
    assert again == b


# -- two Pandas against the classic grasp-stiffness formula ----------------------------


def _skew(v: np.ndarray) -> np.ndarray:
    return np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])


ROWS = {
    "frictionless": [2],
    "point_with_friction": [0, 1, 2],
    "soft_finger": [0, 1, 2, 5],
    "rigid": list(range(6)),
}


def classic_object_compliance(
    sc: SpatialScenario, q: np.ndarray, K: list[np.ndarray]
) -> np.ndarray:
    """C_o = K_o⁻¹, K_o = Σ Adᵀ Hᵀ (H J K_q⁻¹ Jᵀ Hᵀ)⁻¹ H Ad, written from scratch: J the tip
    Jacobian in a contact frame (z along the world normal), Ad the object twist (object
    frame, at its origin) to the contact frame's twist at the contact point."""
    system = build_system(sc)
    robot = system.robot
    R_o = np.asarray(pin.exp3(np.array(sc.object.pose[3:])))
    K_o = np.zeros((6, 6))
    for k, g in enumerate(sorted(sc.grasps, key=lambda g: [a.name for a in sc.arms].index(g.arm))):
        n = np.asarray(g.normal)
        x = np.cross(n, [1.0, 0, 0] if abs(n[0]) < 0.9 else [0, 1.0, 0])
        x /= np.linalg.norm(x)
        R_oc = np.column_stack([x, np.cross(n, x), n])  # contact axes in the object frame
        R_c = R_o @ R_oc
        cols = robot.arm(sc.arms[k].name).joints
        J_wa = robot.jacobian(q, robot.arm(sc.arms[k].name).tip, "local_world_aligned")[:, cols]
        J = np.vstack([R_c.T @ J_wa[:3], R_c.T @ J_wa[3:]])
        s = np.asarray(g.point)
        Ad = np.block([[R_oc.T, -R_oc.T @ _skew(s)], [np.zeros((3, 3)), R_oc.T]])
        H = np.eye(6)[ROWS[g.contact]]
        K_c = np.linalg.inv(H @ J @ np.linalg.solve(K[k], J.T) @ H.T)
        K_o += Ad.T @ H.T @ K_c @ H @ Ad
    return np.linalg.inv(K_o)


PAIRS = [
    ("rigid", "rigid"),
    ("rigid", "frictionless"),
    ("soft_finger", "soft_finger"),
    ("point_with_friction", "rigid"),
]


@pytest.mark.parametrize("contacts", PAIRS, ids=["+".join(p) for p in PAIRS])
def test_two_pandas_match_the_classic_grasp_stiffness(contacts: tuple[str, str]) -> None:
    sc = mpcc.scenario_from_dict(dual_panda(contacts))
    assert isinstance(sc, SpatialScenario)
    system, closure, _ = prepare(sc)
    tips = [system.robot.placement(closure.q, a.tip).translation for a in system.robot.arms]
    np.testing.assert_allclose(np.linalg.norm(tips[0] - tips[1]), 0.2, atol=1e-9)
    rng = np.random.default_rng(11)
    K = []
    for _ in range(2):
        A = rng.standard_normal((7, 7))
        K.append(A @ A.T + 20.0 * np.eye(7))  # N·m/rad, coupled within an arm
    K_j = np.block([[K[0], np.zeros((7, 7))], [np.zeros((7, 7)), K[1]]])
    sol = mpcc.analyze(sc, K_j)
    assert sol.true.C is not None
    expected = classic_object_compliance(sc, closure.q, K)
    np.testing.assert_allclose(sol.true.C, expected, rtol=0, atol=1e-9 * np.abs(expected).max())


def test_a_rigid_motion_of_the_set_up_changes_no_body_frame_compliance() -> None:
    shift = pin.SE3(np.asarray(pin.exp3(np.array([0.3, -0.2, 1.1]))), np.array([0.4, -1.0, 0.7]))
    a = mpcc.solve(mpcc.scenario_from_dict(dual_panda()), "exact")
    b = mpcc.solve(mpcc.scenario_from_dict(dual_panda(shift=shift)), "exact")
    np.testing.assert_allclose(b.q, a.q, rtol=0, atol=1e-9)
    np.testing.assert_allclose(b.K_j, a.K_j, rtol=1e-7, atol=1e-7 * np.abs(a.K_j).max())
    assert a.C_points is not None and b.C_points is not None
    np.testing.assert_allclose(b.C_points, a.C_points, rtol=0, atol=1e-9 * np.abs(a.C_points).max())


# -- forms, paths and built-in names ---------------------------------------------------


def _error(data: dict[str, Any], **kw: Any) -> mpcc.ScenarioError:
    with pytest.raises(mpcc.ScenarioError) as info:
        mpcc.scenario_from_dict(data, **kw)
    return info.value


def test_the_two_forms_cannot_be_mixed() -> None:
    d = per_arm(baxter_data())
    d["robot"] = baxter_data()["robot"]
    e = _error(d)
    assert e.field == "arms[0].robot" and "top-level robot" in e.message and "not both" in e.message
    d = per_arm(baxter_data())
    del d["arms"][1]["robot"]
    assert _error(d).field == "arms[1].robot"
    d = baxter_data()
    del d["robot"]
    e = _error(d)
    assert e.field == "robot" and "arms[k].robot" in e.message


def test_relative_urdf_paths_resolve_in_the_scenario_folder(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    folder = tmp_path / "set-up"
    (folder / "urdf").mkdir(parents=True)
    shutil.copy(resolve_urdf("panda"), folder / "urdf" / "my_panda.urdf")
    d = dual_panda()
    for arm in d["arms"]:
        arm["robot"]["urdf"] = "urdf/my_panda.urdf"
    (folder / "s.yaml").write_text(yaml.safe_dump(d))
    monkeypatch.chdir(tmp_path)  # not the scenario's folder
    sc = mpcc.load_any_scenario(folder / "s.yaml")
    assert isinstance(sc, SpatialScenario) and sc.arms[0].robot is not None
    assert Path(sc.arms[0].robot.urdf) == (folder / "urdf" / "my_panda.urdf").resolve()
    ref = mpcc.solve(mpcc.scenario_from_dict(dual_panda()), "exact")
    np.testing.assert_array_equal(mpcc.solve(sc, "exact").K_j, ref.K_j)
    (folder / "urdf" / "my_panda.urdf").unlink()
    with pytest.raises(mpcc.ScenarioError) as info:
        mpcc.load_any_scenario(folder / "s.yaml")
    assert info.value.field == "arms[0].robot.urdf"
    assert str((folder / "urdf" / "my_panda.urdf").resolve()) in info.value.message
    assert "built-ins are baxter, talos, panda" in info.value.message


@pytest.mark.parametrize("name", list(BUILTIN_ROBOTS))
def test_builtin_robots_suggest_chains_of_their_urdf(name: str) -> None:
    """Each suggested arm: one-coordinate joints, base to tip, and with its ``lock``
    joints exactly the joints between the URDF's root and the tip frame."""
    model = read_model(str(resolve_urdf(name)))
    for arm in BUILTIN_ROBOTS[name].arms:
        assert model.existFrame(arm.tip)
        parent = model.frames[model.getFrameId(arm.tip)].parentJoint
        path = [str(model.names[j]) for j in list(model.supports[parent])[1:]]
        assert path == [*arm.lock, *arm.joints]
        assert all(model.joints[model.getJointId(j)].nq == 1 for j in arm.joints)


def test_per_arm_baxter_controller_and_demo_run_like_the_top_level(
    both_forms: tuple[SpatialScenario, SpatialScenario], tmp_path: Path
) -> None:
    """The gravity-compensated SpatialController gives the same torque at a perturbed
    state, and ``run_spatial_demo`` runs on the per-arm form with the same numbers."""
    from mpcc.control.spatial import SpatialController
    from mpcc.demo_spatial import run_spatial_demo

    ca, cb = (SpatialController.from_scenario(s, "exact") for s in both_forms)
    rng = np.random.default_rng(3)
    q = mpcc.solve(both_forms[0], "exact").q + 0.01 * rng.standard_normal(14)
    dq = 0.1 * rng.standard_normal(14)
    ta, tb = ca.update(q, dq).copy(), cb.update(q, dq).copy()
    np.testing.assert_allclose(tb, ta, rtol=0, atol=1e-9 * float(np.abs(ta).max()))
    path = tmp_path / "per-arm.yaml"
    path.write_text(yaml.safe_dump({**per_arm(baxter_data()), "name": "baxter-wall"}))
    da = run_spatial_demo("baxter-wall", tmp_path / "a", duration=0.2, methods=["exact"])
    db = run_spatial_demo(str(path), tmp_path / "b", duration=0.2, methods=["exact"])
    assert (tmp_path / "b" / "report.md").is_file()
    assert _flat(db["runs"]) == pytest.approx(_flat(da["runs"]), rel=1e-6, abs=1e-12)


# -- more robots, both forms, against the classic formula -----------------------------


def _arm(name: str, robot: str, k: int, q: list[float], base: list[float] | None) -> dict[str, Any]:
    s = BUILTIN_ROBOTS[robot].arms[k]
    arm: dict[str, Any] = {"name": name, "joints": list(s.joints), "tip": {"frame": s.tip}, "q": q}
    if base is not None:
        arm["robot"] = {"urdf": robot, "base": base, "locked": dict.fromkeys(s.lock, 0.0)}
    return arm


def grasp_between_tips(data: dict[str, Any], contacts: tuple[str, str]) -> dict[str, Any]:
    """The scenario with a box between the two tips at its ``q`` (closed as given): its
    frame at their midpoint with world axes, each grasp normal towards the other tip."""
    from mpcc.models.urdf import build_spatial_robot

    probe = copy.deepcopy(data)
    probe["object"] = {"pose": [0.0] * 6, "mass": 1.0, "inertia": [0.01] * 3}
    probe["compliance"] = {"object": [1e-3] * 6}
    probe["grasps"] = [
        {"arm": a["name"], "point": [0, 0, 0], "normal": [1, 0, 0], "contact": "rigid"}
        for a in data["arms"]
    ]
    robot, _ = build_spatial_robot(mpcc.scenario_from_dict(probe))  # type: ignore[arg-type]
    q = np.concatenate([a["q"] for a in data["arms"]])
    tips = [robot.placement(q, a.tip).translation for a in robot.arms]
    mid = 0.5 * (tips[0] + tips[1])
    n = (tips[1] - tips[0]) / np.linalg.norm(tips[1] - tips[0])
    out = copy.deepcopy(probe)
    out["object"]["pose"] = [*mid.tolist(), 0.0, 0.0, 0.0]
    out["grasps"] = [
        {"arm": a["name"], "point": (t - mid).tolist(), "normal": (s * n).tolist(), "contact": c}
        for a, t, s, c in zip(data["arms"], tips, (1.0, -1.0), contacts, strict=True)
    ]
    return out


TALOS_Q = ([0.3, 0.4, 0.2, -1.2, 0.1, 0.2, 0.1], [-0.3, -0.4, -0.2, -1.2, -0.1, -0.2, -0.1])
UR_Q = [0.2, -1.2, 1.4, -0.6, 1.2, 0.3]
KINOVA_Q = [0.3, 2.6, 1.2, 0.4, 1.8, 0.5]
SET_UPS = {
    "talos (one URDF, torso locked)": {
        "kind": "spatial",
        "robot": {"urdf": "talos", "locked": {"torso_1_joint": 0.0, "torso_2_joint": 0.0}},
        "arms": [
            _arm("left", "talos", 0, TALOS_Q[0], None),
            _arm("right", "talos", 1, TALOS_Q[1], None),
        ],
    },
    "two ur5": {
        "kind": "spatial",
        "arms": [
            _arm("a", "ur5", 0, UR_Q, [0.0, 0.35, 0.0, 0.0, 0.0, 0.0]),
            _arm("b", "ur5", 0, UR_Q, [0.0, -0.35, 0.0, 0.0, 0.0, 0.4]),
        ],
    },
    "two kinova (continuous joints)": {
        "kind": "spatial",
        "arms": [
            _arm("a", "kinova", 0, KINOVA_Q, [0.0, 0.3, 0.0, 0.0, 0.0, 0.0]),
            _arm("b", "kinova", 0, KINOVA_Q, [0.1, -0.3, 0.0, 0.0, 0.0, -0.5]),
        ],
    },
}


@pytest.mark.parametrize("set_up", list(SET_UPS))
@pytest.mark.parametrize("contacts", [("rigid", "rigid"), ("soft_finger", "rigid")])
def test_other_robots_match_the_classic_grasp_stiffness(
    set_up: str, contacts: tuple[str, str]
) -> None:
    sc = mpcc.scenario_from_dict(grasp_between_tips(SET_UPS[set_up], contacts))
    assert isinstance(sc, SpatialScenario)
    closure = prepare(sc)[1]
    assert not closure.solved  # closed as given
    m = [len(a.joints) for a in sc.arms]
    rng = np.random.default_rng(5)
    K = []
    for n in m:
        A = rng.standard_normal((n, n))
        K.append(A @ A.T + 20.0 * np.eye(n))
    K_j = np.block([[K[0], np.zeros((m[0], m[1]))], [np.zeros((m[1], m[0])), K[1]]])
    sol = mpcc.analyze(sc, K_j)
    assert sol.true.C is not None and sol.joint_torques is not None
    expected = classic_object_compliance(sc, closure.q, K)
    np.testing.assert_allclose(sol.true.C, expected, rtol=0, atol=1e-9 * np.abs(expected).max())
