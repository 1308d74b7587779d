"""MuJoCo simulation of spatial scenarios (mpcc.simulation.spatial) on baxter-wall.

The model is checked against Pinocchio (kinematics, mass matrix, gravity), the grasps
against the analysis' allowed motions per contact type, and the runs against the physics:
the compensated chain holds still under gravity (and sags without compensation), small
loads give C_true·F without gravity and the tangent compliance under the box's weight
with it.
"""

from __future__ import annotations

import json
from typing import Any

import mujoco
import numpy as np
import pinocchio as pin
import pytest

import mpcc
from mpcc.analysis.compliance import allowed_motions
from mpcc.linalg import null_space
from mpcc.models.gravity import arm_gravity
from mpcc.simulation.config import SimulationError
from mpcc.simulation.dynamics import constraint_jacobian, full_inertia
from mpcc.simulation.spatial import simulate_spatial
from mpcc.simulation.spatial.gravity import gravcomp_torque
from mpcc.simulation.spatial.layout import SpatialLayout, build_spatial_model
from mpcc.simulation.spatial.probe import SpatialProbe
from mpcc.simulation.spatial.wall import Hole, Wall, arm_clearance, parse_walls, wall_boxes
from mpcc.solve import prepare

BUILTIN = "baxter-wall"


@pytest.fixture(scope="module")
def baxter() -> Any:
    sc = mpcc.load_any_scenario(BUILTIN)
    system, closure, mats = prepare(sc)
    walls, _ = parse_walls(list(sc.obstacles))
    model, layout = build_spatial_model(
        sc, system, closure.q, gravity=np.array(sc.gravity), walls=walls
    )
    return sc, system, closure.q, mats, model, layout


@pytest.fixture(scope="module")
def exact() -> Any:
    return mpcc.solve(BUILTIN, "exact")


def _postures(q0: np.ndarray, n: int, seed: int) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    return [q0 + 0.5 * rng.standard_normal(len(q0)) for _ in range(n)]


def test_kinematics_match_pinocchio(baxter: Any) -> None:
    """Tip sites and virtual-object bodies sit where Pinocchio puts the frames."""
    sc, system, q0, _, model, layout = baxter
    robot, data = system.robot, mujoco.MjData(model)
    for q in _postures(q0, 5, seed=11):
        data.qpos[layout.arm_qpos] = q
        mujoco.mj_kinematics(model, data)
        for arm, site in zip(sc.arms, layout.tip_sites, strict=True):
            T = robot.placement(q, f"{arm.name}/tip")
            np.testing.assert_allclose(data.site_xpos[site], T.translation, rtol=0, atol=1e-9)
            R = data.site_xmat[site].reshape(3, 3)
            np.testing.assert_allclose(R, T.rotation, rtol=0, atol=1e-9)
        for name, body in layout.vo_bodies.items():
            T = robot.placement(q, f"vo/{name}")
            np.testing.assert_allclose(data.xpos[body], T.translation, rtol=0, atol=1e-9)
            np.testing.assert_allclose(data.xipos[body], T.translation, rtol=0, atol=1e-9)
            R = data.xmat[body].reshape(3, 3)
            np.testing.assert_allclose(R, T.rotation, rtol=0, atol=1e-9)


def test_qpos0_is_the_closed_posture(baxter: Any) -> None:
    """qpos of the arm joints is the scenario's q, and every grasp holds there."""
    _, _, q0, _, model, layout = baxter
    np.testing.assert_allclose(model.qpos0[layout.arm_qpos], q0, rtol=0, atol=1e-15)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    eq = data.efc_type[: data.nefc] == mujoco.mjtConstraint.mjCNSTR_EQUALITY
    np.testing.assert_allclose(data.efc_pos[: data.nefc][eq], 0.0, rtol=0, atol=1e-10)


def test_mass_matrix_matches_crba(baxter: Any) -> None:
    """MuJoCo's inertia of the arm dofs is pin.crba of the reduced model (no coupling to
    the object: the arms and the box are separate trees)."""
    _, system, q0, _, model, layout = baxter
    robot, data = system.robot, mujoco.MjData(model)
    for q in _postures(q0, 4, seed=12):
        data.qpos[:] = model.qpos0
        data.qpos[layout.arm_qpos] = q
        mujoco.mj_forward(model, data)
        M = full_inertia(model, data)
        M_pin = pin.crba(robot.model, robot.model.createData(), robot.model_q(q))
        M_pin = np.triu(M_pin) + np.triu(M_pin, 1).T
        arm = layout.arm_dof
        np.testing.assert_allclose(M[np.ix_(arm, arm)], M_pin, rtol=0, atol=1e-10)
        np.testing.assert_allclose(M[np.ix_(arm, layout.object_dof)], 0.0, rtol=0, atol=0)


def test_gravcomp_equals_pinocchio_gravity(baxter: Any) -> None:
    """gravcomp="1" on the arm bodies gives exactly g(θ) of mpcc.models.gravity."""
    _, system, q0, _, model, layout = baxter
    for q in _postures(q0, 6, seed=13):
        g = arm_gravity(system.robot, q)
        assert np.abs(g).max() > 10.0  # Baxter's arms weigh: the check is not vacuous
        np.testing.assert_allclose(gravcomp_torque(model, layout, q), g, rtol=0, atol=1e-9)


@pytest.mark.parametrize(
    ("left", "right"),
    [
        ("frictionless", "rigid"),
        ("point_with_friction", "rigid"),
        ("soft_finger", "rigid"),
        ("rigid", "rigid"),
        ("point_with_friction", "soft_finger"),
    ],
)
def test_grasps_allow_the_motions_of_the_analysis(left: str, right: str) -> None:
    """Per contact type, MuJoCo's closed chain allows exactly the motions N of the
    analysis: same dimension m + 6 − L, same subspace of (θ, object twist)."""
    base = mpcc.load_any_scenario(BUILTIN)
    grasps = [
        base.grasps[0].model_copy(update={"contact": left}),
        base.grasps[1].model_copy(update={"contact": right}),
    ]
    sc = base.model_copy(update={"grasps": grasps})
    system, closure, mats = prepare(sc)
    model, layout = build_spatial_model(sc, system, closure.q, gravity=np.zeros(3))
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    N_mj = null_space(constraint_jacobian(model, data))
    N = allowed_motions(mats)
    assert N_mj.shape[1] == N.shape[1] == mats.n_joints + 6 - mats.G_o.shape[0]
    # object dofs: world linear velocity, local angular velocity = the object twist in
    # object axes here (the box is aligned with the world)
    rows = np.r_[layout.arm_dof, layout.object_dof]
    Q_mj = np.linalg.qr(N_mj[rows])[0]
    proj_mj, proj = Q_mj @ Q_mj.T, N @ N.T
    np.testing.assert_allclose(proj_mj, proj, rtol=0, atol=1e-8)


def test_probe_displacement_is_the_body_twist(baxter: Any) -> None:
    """A small joint motion moves a virtual object by J_vo dθ in its own frame (the
    convention of ChainMatrices.P), to second order."""
    _, _, q0, mats, model, layout = baxter
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    probe = SpatialProbe(model, data, layout)
    rng = np.random.default_rng(14)
    dq = rng.standard_normal(len(q0))
    eps = 1e-6
    data.qpos[layout.arm_qpos] = q0 + eps * dq
    mujoco.mj_kinematics(model, data)
    got = probe.displacement("left_wrist") / eps
    np.testing.assert_allclose(got, mats.J_vo[0] @ dq, rtol=0, atol=1e-5)


def _body_wrench(system: Any, q: np.ndarray, loads: dict[str, np.ndarray]) -> np.ndarray:
    """F (12,): the world wrenches in each body's frame at q, block order (vo, object)."""
    out = []
    for name, frame in (("left_wrist", "vo/left_wrist"), ("object", None)):
        R = (
            system.object_pose.rotation
            if frame is None
            else system.robot.placement(q, frame).rotation
        )
        w = loads.get(name, np.zeros(6))
        out.append(np.r_[R.T @ w[:3], R.T @ w[3:]])
    return np.concatenate(out)


def _final(res: Any) -> np.ndarray:
    return np.r_[res.virtual_object_displacements["left_wrist"], res.object_displacement]


LOADS = {
    "object": 2e-4 * np.array([1.0, -0.6, 0.8, 0.3, -0.5, 0.4]),
    "left_wrist": 2e-4 * np.array([-0.7, 0.9, 0.5, -0.2, 0.6, 0.8]),
}
LOAD_SETTING = {
    "load": {
        "object": LOADS["object"].tolist(),
        "virtual_objects": {"left_wrist": LOADS["left_wrist"].tolist()},
    },
    "steady_tolerance": 1e-5,
}


def test_small_load_without_gravity_gives_C_true_F(baxter: Any, exact: Any) -> None:
    """The key physics check: no gravity, a small wrench on the box and on the wrist; the
    steady displacements (own frames at t = 0) are C_true·F (F in the same frames)."""
    sc, system, q0, _, _, _ = baxter
    res = simulate_spatial(sc, "exact", settings={**LOAD_SETTING, "gravity": [0, 0, 0]})
    assert not res.diverged
    expected = exact.true.C @ _body_wrench(system, q0, LOADS)
    scale = float(np.abs(expected).max())
    assert scale > 1e-7
    np.testing.assert_allclose(_final(res), expected, rtol=0, atol=1e-3 * scale)
    assert res.prediction is not None and res.prediction.basis == "C_true"
    pred = np.r_[res.prediction.virtual_objects["left_wrist"], res.prediction.object]
    np.testing.assert_allclose(pred, expected, rtol=0, atol=1e-12 * scale)
    errors = res.relative_error()
    assert errors is not None and max(errors.values()) < 1e-3
    json.dumps(res.to_dict(), allow_nan=False)


def test_small_load_with_gravity_gives_the_tangent_compliance(baxter: Any, exact: Any) -> None:
    """With gravity, the load's response (minus the unloaded run's: the grasp
    constraints' sag under the box's weight, ~1e-7) is the tangent compliance of the
    spatial statics under the weight, and differs from C_true·F by the weight's
    geometric stiffness."""
    statics = pytest.importorskip("mpcc.analysis.spatial_statics")
    sc, system, q0, _, _, _ = baxter
    rest = simulate_spatial(sc, "exact", settings={"steady_tolerance": 1e-5})
    res = simulate_spatial(sc, "exact", settings=LOAD_SETTING)
    load = statics.SpatialLoad(
        object=np.zeros(6), object_mass=sc.object.mass, gravity=np.array(sc.gravity)
    )
    st = statics.SpatialStatics(system, q0, exact.K_j, load)
    C_tan = st.tangent_compliance(st.solve(st.z_ref.copy()))
    F = _body_wrench(system, q0, LOADS)
    expected = C_tan @ F
    scale = float(np.abs(expected).max())
    got = _final(res) - _final(rest)
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-3 * scale)
    linear = exact.true.C @ F  # the box's block moves ~20 % more: the weight softens it
    box = slice(6, 12)
    assert float(np.abs(got[box] - linear[box]).max()) > 0.1 * float(np.abs(linear[box]).max())
    assert res.prediction is not None and res.prediction.basis == "tangent (weight)"


def test_gravity_compensation_holds_the_chain_still(baxter: Any) -> None:
    """Gravity on, no load: the compensated chain started at θ_r stays there; without
    the compensation the arms sag."""
    sc = baxter[0]
    held = simulate_spatial(sc, "exact", settings={"duration": 1.0, "stop_when_steady": False})
    assert not held.diverged
    assert held.duration == pytest.approx(1.0, abs=2e-3)
    np.testing.assert_allclose(held.history.array("joints"), 0.0, rtol=0, atol=1e-6)
    gc = held.info["gravity_compensation"]
    assert gc["max_error_vs_pinocchio"] < 1e-9
    free = simulate_spatial(sc, "exact", settings={"duration": 1.0, "gravity_compensation": False})
    assert float(np.abs(free.history.array("joints")).max()) > 0.05
    assert free.prediction is None
    # histories are complete and JSON-ready
    h = held.history
    k = len(h.t)
    assert h.array("joints").shape == (k, 14)
    assert h.array("object").shape == (k, 6)
    assert h.vo("left_wrist").shape == (k, 6)
    assert h.array("clearance").shape == (k, 2)
    assert len(h.positions[0]) == 2 and h.positions[0][0].shape == (8, 3)
    out = held.to_dict()
    json.dumps(out, allow_nan=False)
    assert out["kind"] == "spatial" and out["units"]["displacement"][2] == "m"
    assert set(out["link_clearances"]) == {"left", "right"}
    assert 0.0 < out["min_clearance"] < 0.07


def test_arm_clearance_geometry() -> None:
    """Clearance = radius − largest radial offset within the slab − link radius."""
    wall = Wall("w", np.zeros(3), np.array([1.0, 0.0, 0.0]), 0.02, [], {})
    hole = Hole(np.zeros(3), 0.07, "a")
    straight = np.array([[-0.5, 0.01, 0.0], [0.5, 0.01, 0.0]])
    assert arm_clearance(straight, wall, hole) == pytest.approx(0.06, abs=1e-15)
    assert arm_clearance(straight, wall, hole, 0.005) == pytest.approx(0.055, abs=1e-15)
    # tilted: radial offset 0.01 + 0.1·x, largest at the slab face x = 0.01
    tilted = np.array([[-0.5, -0.04, 0.0], [0.5, 0.06, 0.0]])
    assert arm_clearance(tilted, wall, hole) == pytest.approx(0.07 - 0.011, abs=1e-12)
    # a polyline with a joint inside the slab: the joint's offset counts
    bent = np.array([[-0.5, 0.0, 0.0], [0.0, 0.0, 0.03], [0.5, 0.0, 0.0]])
    assert arm_clearance(bent, wall, hole) == pytest.approx(0.04, abs=1e-12)
    away = np.array([[0.2, 0.0, 0.0], [0.5, 0.0, 0.0]])
    assert arm_clearance(away, wall, hole) == np.inf


def test_wall_parse_and_boxes() -> None:
    """The wall of baxter-wall is parsed; its boxes cover the extent minus the holes."""
    sc = mpcc.load_any_scenario(BUILTIN)
    walls, warnings = parse_walls(list(sc.obstacles))
    assert not warnings and len(walls) == 1
    w = walls[0]
    assert [h.arm for h in w.holes] == ["left", "right"]
    boxes = wall_boxes(w)
    area = sum(4 * half[1] * half[2] for _, half in boxes)
    full = (0.9 + 0.9) * (0.8 + 0.5) - sum((2 * h.radius) ** 2 for h in w.holes)
    assert area == pytest.approx(full, rel=1e-12)
    for h in w.holes:
        for c, half in boxes:
            inside = np.all(np.abs(h.center[1:] - c[1:]) < half[1:])
            assert not inside
    _, bad = parse_walls([{"type": "cylinder"}])
    assert bad and "ignored" in bad[0]


@pytest.mark.parametrize(
    ("settings", "field"),
    [
        ({"gravty": [0, 0, 0]}, "simulation.gravty"),
        ({"gravity": [0, 0]}, "simulation.gravity"),
        ({"load": {"object": [1, 2, 3]}}, "simulation.load.object"),
        ({"load": {"virtual_objects": {"nope": [0] * 6}}}, "simulation.load.virtual_objects"),
        ({"recompute_stiffness": -1}, "simulation.recompute_stiffness"),
        ({"gravity_compensation": "yes"}, "simulation.gravity_compensation"),
        ({"duration": -1}, "simulation.duration"),
    ],
)
def test_bad_settings_are_refused(settings: dict[str, Any], field: str) -> None:
    with pytest.raises(SimulationError) as err:
        simulate_spatial(BUILTIN, "exact", settings=settings)
    assert err.value.field == field


def test_planar_scenario_is_refused() -> None:
    with pytest.raises(SimulationError) as err:
        simulate_spatial(mpcc.load_any_scenario("planar-collision-avoidance"), "exact")
    assert err.value.field == "kind"


def test_layout_is_a_planar_layout(baxter: Any) -> None:
    """The shared modal analysis and servo tendons take the spatial layout."""
    layout = baxter[5]
    assert isinstance(layout, SpatialLayout)
    assert len(layout.arm_dof) == 14 and len(layout.object_qpos) == 7
    assert len(layout.passive_dofs) == 2  # the frictionless contact's two slides
