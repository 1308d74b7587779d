"""Nonlinear statics under load: every derivative against finite differences."""

from __future__ import annotations

import numpy as np
import pytest

import mpcc
from mpcc.analysis import true_compliance
from mpcc.analysis.statics import PlanarStatics
from mpcc.analysis.statics_base import PlanarLoad
from mpcc.models.geometric import geometric_stiffness
from mpcc.models.task_space import rot2 as _rot
from tests.scenarios import random_scenario

H = 1e-6


def fd(f, x: np.ndarray, h: float = H) -> np.ndarray:
    return np.column_stack([(f(x + h * e) - f(x - h * e)) / (2 * h) for e in np.eye(x.size)])


def _setup(seed: int, contacts=None, load_scale: float = 1.0):
    rng = np.random.default_rng(seed)
    d = random_scenario(rng, n_vos=1, contacts=contacts)
    sc = mpcc.scenario_from_dict(d)
    system, closure, mats = mpcc.prepare(sc)
    K = (
        mpcc.ExactMethod()
        .synthesize(mpcc.Problem(mats, mpcc.desired_compliance(sc, mats.points), (1.0, 1.0)))
        .K_j
    )
    load = PlanarLoad(
        object=load_scale * rng.normal(size=3) * [1.0, 1.0, 0.1],
        virtual_objects={"vo1": load_scale * rng.normal(size=3) * [1.0, 1.0, 0.1]},
    )
    return system, closure.q, K, load, rng


@pytest.mark.parametrize("seed", range(3))
def test_geometric_stiffness_is_the_derivative_of_jacobian_transpose_times_force(seed: int) -> None:
    system, q, _, _, rng = _setup(seed)
    robot = system.robot
    w = rng.normal(size=3)
    for frame in [robot.arms[0].tip, robot.arms[1].tip, system.virtual_objects[0].frame]:
        K = geometric_stiffness(robot, q, frame, w)
        num = fd(lambda x, f=frame: robot.jacobian(x, f, "local_world_aligned").T @ w, q)
        np.testing.assert_allclose(K, num, atol=1e-7)
        np.testing.assert_allclose(K, K.T, atol=1e-12)  # planar: conservative


@pytest.mark.parametrize(
    "contacts", [None, ("rigid", "frictionless"), ("point_with_friction",) * 2]
)
@pytest.mark.parametrize("seed", range(3))
def test_constraint_and_lagrangian_derivatives(seed: int, contacts) -> None:
    system, q, K, load, rng = _setup(seed, contacts)
    st = PlanarStatics(system, q, K, load)
    z = st.z_ref + rng.normal(scale=0.05, size=st.z_ref.size)
    np.testing.assert_allclose(st.constraint_jacobian(z), fd(st.constraint, z), atol=1e-7)
    lam = rng.normal(size=st.constraint(z).size) * 10
    hess = st.lagrangian_hessian(z, lam)
    np.testing.assert_allclose(hess, fd(lambda x: st.lagrangian_gradient(x, lam), z), atol=1e-5)
    np.testing.assert_allclose(hess, hess.T, atol=1e-9)


def test_constraint_jacobian_at_the_reference_is_the_grasp_model() -> None:
    """At the unloaded reference, ∂c/∂z = [β_o, −G_o T] with T the world→body object map."""
    system, q, K, load, _ = _setup(0)
    st = PlanarStatics(system, q, K, load)
    mats = system.matrices(q)
    C = st.constraint_jacobian(st.z_ref)
    T = np.eye(3)
    T[:2, :2] = _rot(st.z_ref[-1]).T
    np.testing.assert_allclose(C[:, : st.m], mats.beta_o, atol=1e-12)
    np.testing.assert_allclose(C[:, st.m :], -mats.G_o @ T, atol=1e-12)


def test_zero_load_equilibrium_is_the_reference_and_its_compliance_the_linear_one() -> None:
    system, q, K, _, _ = _setup(1)
    st = PlanarStatics(system, q, K, PlanarLoad())
    eq = st.solve()
    np.testing.assert_allclose(eq.z, st.z_ref, atol=1e-12)
    C_lin = true_compliance(system.matrices(q), K).C
    assert C_lin is not None
    np.testing.assert_allclose(st.tangent_compliance(eq), C_lin, rtol=1e-9, atol=1e-14)


def _body_displacement(st: PlanarStatics, z_ref: np.ndarray, z: np.ndarray) -> np.ndarray:
    """Each controlled body's displacement from z_ref to z in its frame at z_ref."""
    out = []
    for v in st.system.virtual_objects:
        T0, T1 = st.robot.placement(z_ref[: st.m], v.frame), st.robot.placement(z[: st.m], v.frame)
        a0 = np.arctan2(T0.rotation[1, 0], T0.rotation[0, 0])
        a1 = np.arctan2(T1.rotation[1, 0], T1.rotation[0, 0])
        out.append(np.r_[_rot(a0).T @ (T1.translation[:2] - T0.translation[:2]), a1 - a0])
    out.append(np.r_[_rot(z_ref[-1]).T @ (z[-3:-1] - z_ref[-3:-1]), z[-1] - z_ref[-1]])
    return np.concatenate(out)


@pytest.mark.parametrize("seed", range(3))
def test_tangent_compliance_is_the_derivative_of_the_nonlinear_statics(seed: int) -> None:
    """Load increments in each body's frame at the loaded equilibrium, central differences."""
    system, q, K, load, _ = _setup(seed, load_scale=0.5)
    st = PlanarStatics(system, q, K, load)
    eq = st.solve()
    C_tan = st.tangent_compliance(eq)
    C_lin = true_compliance(system.matrices(q), K).C
    assert C_lin is not None  # the load matters: the tangent is not the unloaded compliance
    assert np.linalg.norm(C_tan - C_lin) > 0.03 * np.linalg.norm(C_lin)
    angles = {}
    for v in system.virtual_objects:
        R = system.robot.placement(eq.q, v.frame).rotation
        angles[v.name] = np.arctan2(R[1, 0], R[0, 0])
    angles["object"] = eq.z[-1]
    names = [v.name for v in system.virtual_objects] + ["object"]
    h = 1e-4
    cols = []

    def loaded(name: str, dw: np.ndarray) -> np.ndarray:
        obj = load.object + (dw if name == "object" else 0.0)
        vos = dict(load.virtual_objects)
        if name != "object":
            vos[name] = vos[name] + dw
        z = PlanarStatics(system, q, K, PlanarLoad(obj, vos)).solve(eq.z).z
        return _body_displacement(st, eq.z, z)

    for name in names:
        for k in range(3):
            dF = np.zeros(3)
            dF[k] = h
            dw = np.r_[_rot(angles[name]) @ dF[:2], dF[2]]  # the same increment, world axes
            cols.append((loaded(name, dw) - loaded(name, -dw)) / (2 * h))
    np.testing.assert_allclose(
        np.column_stack(cols), C_tan, rtol=1e-5, atol=1e-7 * np.abs(C_tan).max()
    )


def test_limit_factor_matches_the_independent_reference() -> None:
    """StaticsBase.limit_factor (path following) against the NumPy reference's bisection
    (tests/planar_statics_reference.py, no Pinocchio): exact's K_j buckles at ~4.44 N of
    the paper's load with MPCC, ~42.4 N object only; load-aware's holds the full load."""
    from mpcc.analysis.spatial_statics import statics_for
    from mpcc.analysis.statics_base import PlanarLoad
    from tests.planar_statics_reference import limit_load_factor

    sc = mpcc.load_scenario("planar-collision-avoidance")
    f = np.asarray(sc.declared_load.object, dtype=float)
    system, closure, _ = mpcc.prepare(sc)
    for method, oo in (("exact", False), ("exact", True), ("load-aware", False)):
        K = mpcc.solve(sc, method, object_only=oo).K_j
        ours = statics_for(system, closure.q, K, PlanarLoad(object=f)).limit_factor()
        ref = limit_load_factor(sc, closure.q, K, {"object": tuple(f)}, s_max=1.0)
        if method == "load-aware":
            assert ours is None and ref is None
            continue
        assert ours is not None and ref is not None
        np.testing.assert_allclose(ours, ref, rtol=3e-3, atol=0)


@pytest.mark.parametrize("seed", range(3))
def test_stacked_evaluations_equal_the_pointwise_ones(seed: int) -> None:
    """constraint_jacobians / point_maps / geometric_hessians of a stack of points (one
    contact forces for all, or one per point) equal the single-point methods, loads on a
    virtual object included; FrameKinematics equals Robot's own methods."""
    system, q, K, load, rng = _setup(seed)
    st = PlanarStatics(system, q, K, load)
    Z = st.z_ref + rng.normal(scale=0.05, size=(4, st.z_ref.size))
    Z[3, : st.m] = Z[2, : st.m]  # two points of the same posture
    L = st.constraint(st.z_ref).size
    lam, lams = rng.normal(size=L) * 10, rng.normal(size=(4, L)) * 10
    C, P = st.constraint_jacobians(Z), st.point_maps(Z)
    G, Gs = st.geometric_hessians(Z, lam), st.geometric_hessians(Z, lams)
    G1 = st.geometric_hessians(Z[:1], lams)  # one point, several contact forces
    for i, z in enumerate(Z):
        np.testing.assert_allclose(C[i], st.constraint_jacobian(z), rtol=0, atol=1e-14)
        np.testing.assert_allclose(P[i], st.point_map(z), rtol=0, atol=1e-14)
        np.testing.assert_allclose(G[i], st.geometric_hessian(z, lam), rtol=0, atol=1e-12)
        np.testing.assert_allclose(Gs[i], st.geometric_hessian(z, lams[i]), rtol=0, atol=1e-12)
        np.testing.assert_allclose(G1[i], st.geometric_hessian(Z[0], lams[i]), atol=1e-12)
    robot, kin = system.robot, st.kinematics
    frames = (robot.arms[0].tip, system.virtual_objects[0].frame)
    T, J, H, J_local = kin.postures(Z[:, : st.m], frames, frames[1:])
    for i, z in enumerate(Z):
        for f, frame in enumerate(frames):
            q_i = z[: st.m]
            np.testing.assert_allclose(T[i, f], robot.placement(q_i, frame).homogeneous)
            np.testing.assert_allclose(J[i, f], robot.jacobian(q_i, frame, "local_world_aligned"))
            dJ = robot.jacobian_derivative(q_i, frame, "local_world_aligned")
            np.testing.assert_allclose(H[i, f], dJ)
        np.testing.assert_allclose(J_local[i, 0], robot.jacobian(z[: st.m], frames[1], "local"))
