"""Spatial nonlinear statics (mpcc.analysis.spatial_statics) on ``baxter-wall``.

* the constraint Jacobian, the generalized forces (virtual work of world wrenches) and the
  tangent stiffness against finite differences; symmetry exactly when no moment acts;
* gravity off, no load: the tangent compliance is the true compliance of ``analyze``;
* gravity on, no extra load: the equilibrium is the reference (τ_o carries the box);
* the tangent compliance (non-symmetric with moments) against finite differences of
  solved equilibria under small extra loads;
* invariance under one rigid motion of the whole scene (gravity and loads rotated too);
* a planar chain written in 3-D against :class:`PlanarStatics`;
* ``load-aware`` on ``baxter-wall`` and the weight's geometric-stiffness warning.
"""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import mpcc
from mpcc.analysis.spatial_geometric import so3_jacobian_derivative
from mpcc.analysis.spatial_statics import (
    SpatialLoad,
    SpatialStatics,
    load_acts,
    statics_for,
)
from mpcc.analysis.statics import PlanarStatics
from mpcc.analysis.statics_base import PlanarLoad
from mpcc.models.build import build_system
from mpcc.models.gravity import gravity_compensation
from mpcc.models.system import DualArmSystem
from mpcc.scenario.load import load_any_scenario
from mpcc.scenario.spatial import SpatialScenario
from mpcc.solve import declared_load, prepare
from tests.test_spatial import _planar_as_spatial, baxter_data

BUILTIN = "baxter-wall"
PUSH = np.array([5.0, 0.0, 0.0, 0.0, 0.0, 0.0])  # 5 N along the box's x (= world x)
TWIST = np.array([5.0, -1.0, 2.0, 0.3, -0.2, 0.4])  # forces and moments


def fd(f: Any, x: np.ndarray, h: float = 1e-6) -> np.ndarray:
    return np.column_stack([(f(x + h * e) - f(x - h * e)) / (2 * h) for e in np.eye(x.size)])


def _scenario(**changes: Any) -> SpatialScenario:
    d = baxter_data()
    d.update(changes)
    sc = mpcc.scenario_from_dict(d)
    assert isinstance(sc, SpatialScenario)
    return sc


@pytest.fixture(scope="module")
def chain() -> tuple[SpatialScenario, DualArmSystem, np.ndarray, np.ndarray]:
    sc = _scenario()
    system, closure, _ = prepare(sc)
    return sc, system, closure.q, mpcc.solve(sc, "exact").K_j


def _load(sc: SpatialScenario, obj: np.ndarray | None = None, **vos: np.ndarray) -> SpatialLoad:
    base = declared_load(sc)
    assert isinstance(base, SpatialLoad)
    return SpatialLoad(
        object=np.zeros(6) if obj is None else obj,
        virtual_objects=dict(vos),
        object_mass=base.object_mass,
        gravity=base.gravity,
    )


# -- derivatives -------------------------------------------------------------------------


def test_constraint_jacobian_and_its_value_at_the_reference(chain) -> None:  # type: ignore[no-untyped-def]
    sc, system, q, K = chain
    s = SpatialStatics(system, q, K, _load(sc))
    rng = np.random.default_rng(1)
    for _ in range(3):
        z = s.z_ref + 0.05 * rng.standard_normal(s.z_ref.size)
        np.testing.assert_allclose(s.constraint_jacobian(z), fd(s.constraint, z), atol=1e-8)
    np.testing.assert_allclose(s.constraint(s.z_ref), 0.0, atol=1e-12)
    mats = system.matrices(q)
    C = s.constraint_jacobian(s.z_ref)
    T_wo = np.eye(6)
    T_wo[:3, :3] = s.R_ref.T
    np.testing.assert_allclose(C[:, : s.m], mats.beta_o, atol=1e-11)
    np.testing.assert_allclose(C[:, s.m :], -mats.G_o @ T_wo, atol=1e-11)


def _world_motion(s: SpatialStatics, z: np.ndarray, dz: np.ndarray, frame: str | None) -> Any:
    """[dp; ω] (world) of a frame (None: the object) along dz, by central differences."""
    h = 1e-6

    def pose(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if frame is None:
            return x[-6:-3], s.object_rotation(x)
        T = s.robot.placement(x[: s.m], frame)
        return np.asarray(T.translation), np.asarray(T.rotation)

    (p1, R1), (p0, R0) = pose(z + h * dz), pose(z - h * dz)
    return np.r_[(p1 - p0) / (2 * h), pin.log3(R1 @ R0.T) / (2 * h)]


def test_generalized_forces_are_the_virtual_work_of_the_world_wrenches(chain) -> None:  # type: ignore[no-untyped-def]
    """Q(z)·dz = Σ w·[dp; ω] along any dz (moments included): independent of the chart."""
    sc, system, q, K = chain
    vo = system.virtual_objects[0]
    w_vo = np.array([1.0, -2.0, 0.5, 0.2, 0.1, -0.3])
    s = SpatialStatics(system, q, K, _load(sc, TWIST, **{vo.name: w_vo}))
    rng = np.random.default_rng(2)
    z = s.z_ref + 0.1 * rng.standard_normal(s.z_ref.size)
    for _ in range(4):
        dz = rng.standard_normal(z.size)
        work = (TWIST + np.r_[s.load.weight, 0, 0, 0]) @ _world_motion(s, z, dz, None)
        work += w_vo @ _world_motion(s, z, dz, vo.frame)
        np.testing.assert_allclose(s.applied_forces(z) @ dz, work, rtol=1e-7)


def test_tangent_stiffness_is_the_residual_jacobian_and_symmetric_without_moments(chain) -> None:  # type: ignore[no-untyped-def]
    sc, system, q, K = chain
    rng = np.random.default_rng(3)
    forces = np.r_[TWIST[:3], 0, 0, 0]
    vo = system.virtual_objects[0].name
    for obj, vo_w, symmetric in (
        (forces, np.r_[1.0, 2.0, -1.0, 0, 0, 0], True),
        (TWIST, TWIST, False),
    ):
        s = SpatialStatics(system, q, K, _load(sc, obj, **{vo: vo_w}))
        z = s.z_ref + 0.05 * rng.standard_normal(s.z_ref.size)
        lam = 10 * rng.standard_normal(s.constraint(z).size)
        H = s.lagrangian_hessian(z, lam)
        np.testing.assert_allclose(
            H, fd(lambda x, s=s, lam=lam: s.lagrangian_gradient(x, lam), z, 1e-4), atol=1e-5
        )
        asym = np.abs(H - H.T).max()
        if symmetric:
            assert asym < 1e-7
        else:
            assert asym > 1e-3  # world-fixed moments are not conservative


@pytest.mark.parametrize("name", ["baxter-wall", "baxter-wall-two-wrists"])
def test_analytic_geometric_hessian_matches_finite_differences(name: str) -> None:
    """The closed-form K_geo equals the central differences of C_zᵀλ − Q (the reference,
    truncation ~1e-10 relative) at random postures far from the reference (|φ| up to
    ~0.5 rad, the SO(3) Jacobians' closed forms and series both used), random contact
    forces, and loads with moments on the object and wrenches on every virtual object."""
    sc = load_any_scenario(name)
    system, closure, _ = prepare(sc)
    base = declared_load(sc)
    assert isinstance(base, SpatialLoad)
    rng = np.random.default_rng(11)
    vos = {v.name: rng.standard_normal(6) for v in system.virtual_objects}
    K = mpcc.solve(sc, "exact").K_j
    for obj, vo_load in ((TWIST, vos), (np.zeros(6), {})):
        load = SpatialLoad(
            object=obj, virtual_objects=vo_load, object_mass=base.object_mass, gravity=base.gravity
        )
        s = SpatialStatics(system, closure.q, K, load)
        L, m = s.constraint(s.z_ref).size, s.m
        for scale in (0.0, 1e-3, 0.1, 0.3):
            z = s.z_ref.copy()
            z[:m] += scale * rng.standard_normal(m)
            z[m : m + 3] += 0.1 * scale * rng.standard_normal(3)
            z[-3:] += scale * rng.standard_normal(3)
            lam = 10 * rng.standard_normal(L)
            G = s.geometric_hessian(z, lam)
            G_fd = s._geometric_hessian_fd(z, lam)
            # a few mrad from the reference pin.Jlog3 is off by ~1e-10 (its closed form's
            # cancellation), which the differences amplify by 1/HESSIAN_STEP
            tol = 3e-5 if scale == 1e-3 else 1e-8
            np.testing.assert_allclose(G, G_fd, rtol=0, atol=tol * np.abs(G_fd).max())


def test_so3_jacobian_derivatives_match_finite_differences() -> None:
    """∂(A(w)μ)/∂w for J_r, J_r⁻¹ and their transposes, across the series thresholds."""
    rng = np.random.default_rng(5)
    h = 1e-6
    for t in (0.0, 1e-4, 9e-3, 1.1e-2, 0.09, 0.11, 1.0, 2.5):
        u = rng.standard_normal(3)
        w, mu = t * u / np.linalg.norm(u), rng.standard_normal(3)
        for inverse in (False, True):
            for transpose in (False, True):

                def A(
                    x: np.ndarray,
                    inverse: bool = inverse,
                    transpose: bool = transpose,
                    mu: np.ndarray = mu,
                ) -> Any:
                    M = np.asarray(pin.Jlog3(pin.exp3(x)) if inverse else pin.Jexp3(x))
                    return (M.T if transpose else M) @ mu

                D = so3_jacobian_derivative(w, mu, inverse=inverse, transpose=transpose)
                np.testing.assert_allclose(D, fd(A, w, h), rtol=0, atol=1e-8)


# -- the linear limit and the reference ---------------------------------------------------


def test_gravity_off_tangent_compliance_is_the_true_compliance(chain) -> None:  # type: ignore[no-untyped-def]
    _, _, _, K = chain
    sc = _scenario(gravity=[0.0, 0.0, 0.0])
    system, closure, _ = prepare(sc)
    load = declared_load(sc)
    assert isinstance(load, SpatialLoad) and not load_acts(load)
    s = statics_for(system, closure.q, K, load)
    eq = s.solve()
    np.testing.assert_array_equal(eq.z, s.z_ref)
    C_true = mpcc.analyze(sc, K).true.C
    assert C_true is not None
    np.testing.assert_allclose(
        s.tangent_compliance(eq), C_true, rtol=1e-8, atol=1e-8 * np.abs(C_true).max()
    )


@settings(max_examples=5)
@given(seed=st.integers(0, 2**31))
def test_gravity_off_any_stiffness(seed: int) -> None:
    """Any SPD K_j: the zero-load tangent compliance equals C_true (analyze)."""
    sc = _scenario(gravity=[0.0, 0.0, 0.0])
    system, closure, _ = prepare(sc)
    rng = np.random.default_rng(seed)
    A = rng.standard_normal((14, 14))
    K = A @ A.T + 5.0 * np.eye(14)
    s = statics_for(system, closure.q, K, declared_load(sc))
    C_true = mpcc.analyze(sc, K).true.C
    assert C_true is not None
    np.testing.assert_allclose(
        s.tangent_compliance(s.solve()), C_true, rtol=1e-8, atol=1e-8 * np.abs(C_true).max()
    )


def test_gravity_alone_keeps_the_reference(chain) -> None:  # type: ignore[no-untyped-def]
    """τ_o carries the box at θ_r: under gravity alone the equilibrium is the reference and
    the contact forces are the compensation's λ_o."""
    sc, system, q, K = chain
    load = declared_load(sc)
    assert isinstance(load, SpatialLoad) and load.is_zero and load_acts(load)
    np.testing.assert_allclose(load.weight, [0.0, 0.0, -2.0 * 9.81], rtol=1e-15)
    s = statics_for(system, q, K, load)
    assert isinstance(s, SpatialStatics)
    gc = gravity_compensation(system, system.matrices(q), q, sc.object.mass)
    np.testing.assert_allclose(s.tau_o, gc.tau_object, rtol=0, atol=1e-12)
    eq = s.solve()
    np.testing.assert_allclose(eq.z, s.z_ref, rtol=0, atol=1e-12)
    np.testing.assert_allclose(eq.contact_forces, gc.contact_forces, rtol=0, atol=1e-9)
    np.testing.assert_allclose(s.reference_contact_forces(), gc.contact_forces, atol=1e-9)


# -- the tangent compliance against solved equilibria ----------------------------------


def _body_displacement(s: SpatialStatics, z0: np.ndarray, z1: np.ndarray) -> np.ndarray:
    """Each controlled body's displacement from z0 to z1 in its own frame at z0."""
    out = []
    for v in s.system.virtual_objects:
        T0 = s.robot.placement(z0[: s.m], v.frame)
        T1 = s.robot.placement(z1[: s.m], v.frame)
        R0 = np.asarray(T0.rotation)
        out.append(np.r_[R0.T @ (T1.translation - T0.translation), pin.log3(R0.T @ T1.rotation)])
    R0, R1 = s.object_rotation(z0), s.object_rotation(z1)
    out.append(np.r_[R0.T @ (z1[-6:-3] - z0[-6:-3]), pin.log3(R0.T @ R1)])
    return np.concatenate(out)


def _tangent_by_finite_differences(s: SpatialStatics, h: float = 1e-3) -> np.ndarray:
    """d(displacement)/d(load), each body's frame at the equilibrium, by central
    differences of fresh Newton solves under body-frame load increments."""
    eq = s.solve()
    names = [v.name for v in s.system.virtual_objects] + ["object"]
    rot = {v.name: s.robot.placement(eq.q, v.frame).rotation for v in s.system.virtual_objects}
    rot["object"] = s.object_rotation(eq.z)
    cols = []
    for name in names:
        R = np.asarray(rot[name])
        for k in range(6):
            dF = h * np.eye(6)[k]
            dw = np.r_[R @ dF[:3], R @ dF[3:]]  # world axes
            out = []
            for sign in (1.0, -1.0):
                obj = s.load.object + (sign * dw if name == "object" else 0.0)
                vos = {n: w.copy() for n, w in s.load.virtual_objects.items()}
                if name != "object":
                    vos[name] = vos.get(name, np.zeros(6)) + sign * dw
                load = SpatialLoad(obj, vos, 0.0, s.load.object_mass, s.load.gravity)
                moved = SpatialStatics(s.system, s.q_ref, s.K_j, load).newton(
                    eq.z, eq.contact_forces
                )
                assert moved is not None
                out.append(_body_displacement(s, eq.z, moved.z))
            cols.append((out[0] - out[1]) / (2 * h))
    return np.column_stack(cols)


@pytest.mark.parametrize("obj", [PUSH, TWIST], ids=["push", "forces-and-moments"])
def test_tangent_compliance_matches_solved_equilibria(chain, obj: np.ndarray) -> None:  # type: ignore[no-untyped-def]
    sc, system, q, K = chain
    s = SpatialStatics(system, q, K, _load(sc, obj))
    C_tan = s.tangent_compliance(s.solve())
    C_fd = _tangent_by_finite_differences(s)
    np.testing.assert_allclose(C_tan, C_fd, rtol=1e-4, atol=1e-5 * np.abs(C_tan).max())
    asym = np.linalg.norm(C_tan - C_tan.T) / np.linalg.norm(C_tan)
    assert asym > 1e-6 if obj[3:].any() else asym < 1e-9


# -- invariance --------------------------------------------------------------------------


def _moved(system: DualArmSystem, M: pin.SE3) -> DualArmSystem:
    """The same system with the robot's base and the object moved by M (world frame)."""
    robot = copy.deepcopy(system.robot)
    model = robot.model
    for j in range(1, model.njoints):
        if model.parents[j] == 0:
            model.jointPlacements[j] = M * model.jointPlacements[j]
    for f in model.frames:
        if f.parentJoint == 0:
            f.placement = M * f.placement
    robot.data = model.createData()
    robot._q = None
    robot._hessians_at = None
    return DualArmSystem(robot, M * system.object_pose, system.grasps, system.virtual_objects)


def test_invariant_under_a_rigid_motion_of_the_scene(chain) -> None:  # type: ignore[no-untyped-def]
    sc, system, q, K = chain
    M = pin.SE3(np.asarray(pin.exp3(np.array([0.3, -0.5, 0.8]))), np.array([0.4, -1.0, 0.7]))
    R = np.asarray(M.rotation)
    load = _load(sc, TWIST)
    moved_load = SpatialLoad(
        np.r_[R @ TWIST[:3], R @ TWIST[3:]], {}, 0.0, load.object_mass, R @ load.gravity
    )
    a = SpatialStatics(system, q, K, load)
    b = SpatialStatics(_moved(system, M), q, K, moved_load)
    np.testing.assert_allclose(b.constraint(b.z_ref), 0.0, atol=1e-12)
    ea, eb = a.solve(), b.solve()
    np.testing.assert_allclose(eb.q, ea.q, atol=1e-9)
    Ca, Cb = a.tangent_compliance(ea), b.tangent_compliance(eb)
    np.testing.assert_allclose(Cb, Ca, rtol=1e-7, atol=1e-7 * np.abs(Ca).max())


# -- a planar chain in 3-D -------------------------------------------------------------


def test_planar_chain_in_3d_matches_planar_statics(tmp_path: Path) -> None:
    """The planar built-in with rigid grasps, its arms as a URDF: at PlanarStatics'
    loaded equilibrium the spatial tangent compliance, restricted to the plane, is the
    planar one (the geometric stiffness of the 3-D model against the planar closed form)."""
    d = mpcc.load_scenario("planar-collision-avoidance").model_dump()
    d["simulation"] = {}
    for g in d["grasps"]:
        g["contact"] = "rigid"
    planar = mpcc.scenario_from_dict(d)
    data = _planar_as_spatial(planar, tmp_path)
    data["object"].update(mass=1.0, inertia=[1.0, 1.0, 1.0])
    data["gravity"] = [0.0, 0.0, 0.0]
    spatial = mpcc.scenario_from_dict(data)
    sys_p, closure, _ = prepare(planar)
    sys_s = build_system(spatial)  # out of the plane the arms are singular: no grasp check
    q = closure.q
    rng = np.random.default_rng(5)
    A = rng.standard_normal((q.size, q.size))
    K = A @ A.T + 20.0 * np.eye(q.size)
    w_o, w_v = np.array([1.5, -2.0, 0.2]), np.array([0.5, 1.0, -0.1])
    vo = sys_p.virtual_objects[0].name
    p = PlanarStatics(sys_p, q, K, PlanarLoad(w_o, {vo: w_v}))
    eq_p = p.solve()
    assert np.abs(eq_p.z - p.z_ref).max() > 1e-3  # a visibly loaded posture
    lift = lambda w: np.r_[w[:2], 0.0, 0.0, 0.0, w[2]]  # noqa: E731
    s = SpatialStatics(sys_s, q, K, SpatialLoad(lift(w_o), {vo: lift(w_v)}))
    z = s.z_ref.copy()
    z[: s.m] = eq_p.q
    z[s.m : s.m + 2] = eq_p.z[-3:-1]
    z[-1] = eq_p.z[-1] - p.z_ref[-1]  # about the reference z axis
    lam = np.linalg.lstsq(s.constraint_jacobian(z).T, -s.energy_gradient(z), rcond=None)[0]
    np.testing.assert_allclose(s.lagrangian_gradient(z, lam), 0.0, atol=1e-9)  # in equilibrium
    np.testing.assert_allclose(s.constraint(z), 0.0, atol=1e-10)
    plane = np.concatenate([[6 * b, 6 * b + 1, 6 * b + 5] for b in range(2)])
    C_s = s.tangent_compliance(s.equilibrium(z, lam, 0))
    C_p = p.tangent_compliance(eq_p)
    np.testing.assert_allclose(
        C_s[np.ix_(plane, plane)], C_p, rtol=1e-7, atol=1e-8 * np.abs(C_p).max()
    )


# -- load-aware and the warnings on baxter-wall ------------------------------------------


def test_load_aware_under_gravity_and_a_push() -> None:
    """The tangent compliance at the loaded equilibrium, re-solved from scratch, is C*;
    exact's K_j misses it by 23 % under the same load."""
    sc = _scenario(load={"object": PUSH.tolist()})
    sol = mpcc.solve(sc, "load-aware")
    assert np.linalg.eigvalsh(sol.K_j).min() > 0
    assert sol.synthesis.details["tangent_relative_error"] < 1e-9
    system, closure, _ = prepare(sc)
    load = declared_load(sc)
    s = statics_for(system, closure.q, sol.K_j, load)
    C_tan = s.tangent_compliance(s.solve())
    np.testing.assert_allclose(C_tan, sol.C_star, rtol=1e-8, atol=1e-9 * np.abs(sol.C_star).max())
    e = statics_for(system, closure.q, mpcc.solve(sc, "exact").K_j, load)
    err = np.linalg.norm(e.tangent_compliance(e.solve()) - sol.C_star) / np.linalg.norm(sol.C_star)
    np.testing.assert_allclose(err, 0.235, atol=0.005)


def test_exact_warns_about_the_weight() -> None:
    sol = mpcc.solve(_scenario(), "exact")
    assert any(
        w.startswith("the geometric stiffness of the object's weight reaches 50.2 %")
        for w in sol.warnings
    )


def test_load_aware_needs_gravity_or_a_load() -> None:
    with pytest.raises(mpcc.MethodError, match="needs a declared load or gravity"):
        mpcc.solve(_scenario(gravity=[0.0, 0.0, 0.0]), "load-aware")
