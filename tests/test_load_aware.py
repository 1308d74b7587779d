"""Method `load-aware`: C* as the tangent compliance at the loaded equilibrium."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

import mpcc
from mpcc.analysis.statics import PlanarStatics
from mpcc.analysis.statics_base import PlanarLoad
from mpcc.models.task_space import rot2 as _rot
from mpcc.scenario.load import load_any_scenario
from mpcc.solve import declared_load
from tests.test_statics import _body_displacement

BUILTIN = "planar-collision-avoidance"


def _tangent_by_finite_differences(
    system: mpcc.DualArmSystem, q: np.ndarray, K: np.ndarray, load: PlanarLoad, h: float = 1e-3
) -> np.ndarray:
    """d(displacement)/d(load) of the nonlinear statics, each body's frame, central
    differences of fresh equilibrium solves (independent of the tangent formula)."""
    st = PlanarStatics(system, q, K, load)
    eq = st.solve()
    names = [v.name for v in system.virtual_objects] + ["object"]
    angles = {
        v.name: np.arctan2(*system.robot.placement(eq.q, v.frame).rotation[[1, 0], 0])
        for v in system.virtual_objects
    }
    angles["object"] = eq.z[-1]
    cols = []
    for name in names:
        for k in range(3):
            dF = np.zeros(3)
            dF[k] = h
            dw = np.r_[_rot(angles[name]) @ dF[:2], dF[2]]
            out = []
            for sign in (1.0, -1.0):
                obj = load.object + (sign * dw if name == "object" else 0.0)
                vos = {n: w.copy() for n, w in load.virtual_objects.items()}
                if name != "object":
                    vos[name] = vos.get(name, np.zeros(3)) + sign * dw
                z = PlanarStatics(system, q, K, PlanarLoad(obj, vos, load.squeeze)).solve(eq.z).z
                out.append(_body_displacement(st, eq.z, z))
            cols.append((out[0] - out[1]) / (2 * h))
    return np.column_stack(cols)


def test_paper_load_tangent_compliance_is_c_star() -> None:
    """Under f_ext = [-5, -50, 0] N the tangent compliance is C*, checked by finite
    differences of the nonlinear statics; K_j is positive definite."""
    sc = mpcc.load_scenario(BUILTIN)
    sol = mpcc.solve(sc, "load-aware")
    assert np.linalg.eigvalsh(sol.K_j).min() > 0
    assert sol.synthesis.details["tangent_relative_error"] < 1e-9
    system, closure, _ = mpcc.prepare(sc)
    C_fd = _tangent_by_finite_differences(system, closure.q, sol.K_j, declared_load(sc))
    np.testing.assert_allclose(C_fd, sol.C_star, rtol=1e-3, atol=1e-5 * np.abs(sol.C_star).max())


def _squeeze_scenario() -> mpcc.Scenario:
    """The built-in with loads on the object and the virtual object and a 5 N squeeze."""
    d = mpcc.load_scenario(BUILTIN).model_dump()
    d["simulation"] = {}
    d["load"] = {
        "object": [2.0, -10.0, 0.2],
        "virtual_objects": {"vo1": [0.0, 3.0, 0.0]},
        "squeeze": 5.0,
    }
    return mpcc.scenario_from_dict(d)


def test_with_loads_on_the_virtual_object_and_a_squeeze() -> None:
    sc = _squeeze_scenario()
    sol = mpcc.solve(sc, "load-aware")
    system, closure, _ = mpcc.prepare(sc)
    load = declared_load(sc)
    assert load.squeeze == 5.0
    C_fd = _tangent_by_finite_differences(system, closure.q, sol.K_j, load)
    np.testing.assert_allclose(C_fd, sol.C_star, rtol=1e-3, atol=1e-5 * np.abs(sol.C_star).max())


def test_the_unloaded_exact_stiffness_does_not_give_c_star_under_the_paper_load() -> None:
    """The reason for the method: with exact's K_j the paper's load moves the chain far
    from linear and the tangent compliance is far from C*; solve warns about it."""
    sc = mpcc.load_scenario(BUILTIN)
    exact = mpcc.solve(sc, "exact")
    assert any("geometric stiffness" in w for w in exact.warnings)
    system, closure, _ = mpcc.prepare(sc)
    load = declared_load(sc)
    small = PlanarLoad(load.object * 0.02)  # 1 N: exact holds this nearly linearly
    st = PlanarStatics(system, closure.q, exact.K_j, small)
    C_small = st.tangent_compliance(st.solve())
    assert np.linalg.norm(C_small - exact.C_star) / np.linalg.norm(exact.C_star) < 0.2
    full = PlanarStatics(system, closure.q, exact.K_j, load)
    with pytest.raises(mpcc.MethodError, match=r"ends at 8\.8\d % of it \(an object force of 4\.4"):
        full.solve()  # a limit point at 4.4 N: the chain snaps through long before 50 N


def test_load_aware_needs_a_load() -> None:
    d = mpcc.load_scenario(BUILTIN).model_dump()
    d["simulation"] = {}
    with pytest.raises(mpcc.MethodError, match="needs a declared load"):
        mpcc.solve(mpcc.scenario_from_dict(d), "load-aware")


def test_zero_load_statics_gives_exact() -> None:
    """At vanishing load, load-aware tends to exact."""
    d = mpcc.load_scenario(BUILTIN).model_dump()
    d["simulation"] = {}
    d["load"] = {"object": [0.0, -1e-6, 0.0]}
    sc = mpcc.scenario_from_dict(d)
    np.testing.assert_allclose(
        mpcc.solve(sc, "load-aware").K_j, mpcc.solve(sc, "exact").K_j, rtol=1e-4, atol=1e-6
    )


def test_contact_report_and_pull_warning() -> None:
    """Pushing the object towards arm 1 (-x) unloads arm 2's point contact: it would have
    to pull, which a point contact cannot, and the solve says so."""
    d = mpcc.load_scenario(BUILTIN).model_dump()
    d["simulation"] = {}
    d["load"] = {"object": [-10.0, 0.0, 0.0]}
    sol = mpcc.solve(mpcc.scenario_from_dict(d), "load-aware")
    contacts = sol.contacts.entries
    assert contacts is not None and "contacts" not in sol.synthesis.details
    assert [c["grasp"] for c in contacts] == ["grasps[0]", "grasps[1]"]
    assert contacts[0]["normal_force"] > 0 and contacts[1]["normal_force"] < 0
    assert contacts[1]["required_friction"] is None  # not pressing: no friction cone
    assert contacts[0]["required_friction"] == pytest.approx(
        contacts[0]["tangential_force"] / contacts[0]["normal_force"]
    )
    assert any("grasps[1] (point_with_friction) would have to pull" in w for w in sol.warnings)
    # The arms' contact forces balance the load: G_oᵀ λ = -w_o (object frame = world axes;
    # the constraint's object columns are -G_o).
    system, closure, _ = mpcc.prepare(mpcc.scenario_from_dict(d))
    st = PlanarStatics(system, closure.q, sol.K_j, declared_load(mpcc.scenario_from_dict(d)))
    eq = st.solve()
    C_o = st.constraint_jacobian(eq.z)[:, -3:]
    np.testing.assert_allclose(-C_o.T @ eq.contact_forces, [10.0, 0.0, 0.0], atol=1e-8)


def test_the_paper_load_drives_the_paper_stiffness_along_its_free_modes() -> None:
    from mpcc.analysis.load_diagnostics import destabilised_free_modes, load_warnings

    sc = mpcc.load_scenario(BUILTIN)
    system, closure, _ = mpcc.prepare(sc)
    paper = mpcc.solve(sc, "paper").K_j
    st = PlanarStatics(system, closure.q, paper, declared_load(sc))
    assert destabilised_free_modes(st) == 3
    assert any("runs away" in w for w in load_warnings(st))
    exact = PlanarStatics(system, closure.q, mpcc.solve(sc, "exact").K_j, declared_load(sc))
    assert destabilised_free_modes(exact) == 0  # no free modes at all


def _plain_step(
    problem: mpcc.Problem, part: Any, K: np.ndarray, z: np.ndarray, lam: np.ndarray
) -> tuple[np.ndarray, np.ndarray] | None:
    """One load step as first implemented: Powell's method with MINPACK's
    finite-difference Jacobian, the stiffness and the statics rebuilt at every residual.
    Returns (K, [z; λ]) or None."""
    from scipy.optimize import root

    from mpcc.analysis.motions import motions_from_null_space
    from mpcc.linalg import null_space, sym

    exact = mpcc.ExactMethod()
    scale = max(1.0, float(np.abs(K).max()))
    out: dict[str, np.ndarray] = {}

    def residual(x: np.ndarray) -> np.ndarray:
        zz, ll = x[: len(z)], x[len(z) :]
        N = null_space(part.constraint_jacobian(zz))
        motions, T = motions_from_null_space(N, part.point_map(zz), part.m)
        X, V1, V2, _ = exact.task_compliance(problem, motions)
        K_t, _, k_int = exact.generalized_stiffness(X, V1, V2)
        G_s = sym(T.T @ part.geometric_hessian(zz, ll) @ T)
        out["K"] = motions.lift(K_t - G_s, k_int)
        st = part.with_stiffness(out["K"])
        return np.concatenate([st.lagrangian_gradient(zz, ll) / scale, st.constraint(zz)])

    sol = root(residual, np.concatenate([z, lam]), method="hybr", options={"xtol": 1e-13})
    if not sol.success or np.abs(residual(sol.x)).max() > 1e-9:
        return None
    return out["K"], sol.x


def _plain_ramp(problem: mpcc.Problem) -> np.ndarray:
    """K_j by the method's first implementation: the load ramped from zero (first step
    0.25, doubled up to 0.5, halved on failure), each step by :func:`_plain_step` from the
    previous equilibrium, the first contact forces from a Newton solve with exact's K_j
    (independent of the faster path's Jacobian, caching and full first step)."""
    from mpcc.analysis.spatial_statics import statics_for

    assert problem.system is not None and problem.q is not None and problem.load is not None
    K = mpcc.ExactMethod().synthesize(problem).K_j
    z = statics_for(problem.system, problem.q, K, problem.load).z_ref.copy()
    lam = None
    done, step = 0.0, 0.25
    while done < 1.0:
        target = min(1.0, done + step)
        part = statics_for(problem.system, problem.q, K, problem.load).scaled(target)
        start = lam
        if start is None:  # the first step's forces: Newton with exact's K_j
            first = part.newton(z)
            start = None if first is None else first.contact_forces
        result = None if start is None else _plain_step(problem, part, K, z, start)
        if result is None:
            step /= 2
            assert step > 1e-3
            continue
        K, x = result
        z, lam, done = x[: len(z)], x[len(z) :], target
        step = min(2 * step, 0.5)
    return K


@pytest.mark.parametrize(
    "case", ["the paper's load", "the paper's load, object only", "squeeze", "baxter-wall"]
)
def test_the_fast_path_gives_the_stiffness_of_the_plain_ramp(case: str) -> None:
    """The Jacobian (KKT plus differences of K), the full first step from the reference
    forces and the cached evaluations change the cost, not the result: K_j equals the
    plain ramp's to 1e-9 of its largest entry (measured: <= 6e-13)."""
    if case == "baxter-wall":
        sc: Any = load_any_scenario("baxter-wall")
    elif case == "squeeze":
        sc = _squeeze_scenario()
    else:
        sc = mpcc.load_scenario(BUILTIN)
    system, closure, mats = mpcc.prepare(sc, case.endswith("object only"))
    weights = tuple(float(sc.weights.get(p, 1.0)) for p in mats.points)
    C_star = mpcc.desired_compliance(sc, mats.points)
    problem = mpcc.Problem(mats, C_star, weights, system, closure.q, declared_load(sc))
    fast = mpcc.get_method("load-aware").synthesize(problem).K_j
    plain = _plain_ramp(problem)
    np.testing.assert_allclose(fast, plain, rtol=0, atol=1e-9 * np.abs(plain).max())


def _seed_step(
    posture_stiffness: float | None = None,
) -> tuple[Any, Any, np.ndarray, np.ndarray]:
    """The paper's first load step (load-aware's `_StepSystem`) and its exact, unloaded
    start x0 = [z_ref; λ_ref] and a loaded point x1 (the step's first Newton iterate)."""
    from mpcc.analysis.spatial_statics import statics_for
    from mpcc.methods.load_aware import method as la

    sc = mpcc.load_scenario(BUILTIN)
    system, closure, mats = mpcc.prepare(sc)
    weights = tuple(float(sc.weights.get(p, 1.0)) for p in mats.points)
    problem = mpcc.Problem(
        mats,
        mpcc.desired_compliance(sc, mats.points),
        weights,
        system,
        closure.q,
        declared_load(sc),
    )
    method = la.LoadAwareMethod(posture_stiffness=posture_stiffness)
    K = mpcc.ExactMethod(posture_stiffness).synthesize(problem).K_j
    part = statics_for(system, closure.q, K, problem.load)
    step = la._StepSystem(
        method, problem, part, max(1.0, float(np.abs(K).max())), method._closed_form(problem)
    )
    x0 = np.concatenate([part.z_ref, part.reference_contact_forces()])
    x1 = x0 + np.linalg.solve(step.jacobian(x0), -step.residual(x0))
    return step, part, x0, x1


@pytest.mark.parametrize("posture_stiffness", [None, 30.0])
def test_the_closed_form_is_exacts_construction(posture_stiffness: float | None) -> None:
    """K(z, λ) in closed form (_ClosedForm) equals exact's bases and lift, at the unloaded
    reference and at a loaded point, and its details are exact's."""
    step, part, x0, x1 = _seed_step(posture_stiffness)
    n = part.z_ref.size
    for x in (x0, x1):
        z, lam = x[:n], x[n:]
        K, C, G, frame = step._stiffnesses(z[None], lam)
        K_exact, parts = step._exact_stiffness(z, C[0], G[0])
        np.testing.assert_allclose(K[0], K_exact, rtol=0, atol=1e-12 * np.abs(K_exact).max())
        details = step.closed.details(frame, G[0])
        ratio = np.abs(np.linalg.eigvalsh(parts["G_s"])).max()
        ratio /= np.linalg.eigvalsh(parts["K_target"]).min()
        expected = dict(
            parts["info"],
            posture_stiffness=parts["k_p"],
            internal_stiffness=parts["k_int"],
            geometric_to_target_ratio=ratio,
        )
        for key, value in expected.items():
            if isinstance(value, float):
                assert details[key] == pytest.approx(value, rel=1e-10), key
            else:
                assert details[key] == value, key
    if posture_stiffness is not None:
        assert details["posture_stiffness"] == posture_stiffness


def test_the_stacked_derivatives_are_those_of_k() -> None:
    """∂K/∂z from the stacked forward differences (rows following the base point's null
    space to first order) and ∂K/∂λ (exact) against central differences of K(z, λ)
    evaluated point by point."""
    step, part, _, x1 = _seed_step()
    n, m = part.z_ref.size, part.m
    step.residual(x1, differences=True)
    z, lam = x1[:n], x1[n:]

    def K_at(zz: np.ndarray, ll: np.ndarray) -> np.ndarray:
        return step._stiffnesses(zz[None], ll)[0][0]

    h = 1e-6
    dK_z = np.array([(K_at(z + h * e, lam) - K_at(z - h * e, lam)) / (2 * h) for e in np.eye(n)])
    dK_l = np.array([(K_at(z, lam + e) - K_at(z, lam - e)) / 2 for e in np.eye(lam.size)])
    np.testing.assert_allclose(step._dK, dK_z, rtol=0, atol=1e-5 * np.abs(dK_z).max())
    np.testing.assert_allclose(step._dKl, dK_l, rtol=0, atol=1e-9 * np.abs(dK_l).max())
    assert step._dK.shape == (n, m, m)


def test_newton_and_powells_method_give_the_same_stiffness(monkeypatch: pytest.MonkeyPatch) -> None:
    """The step's Newton iteration (Broyden's updates, one refresh of the derivatives) and
    Powell's hybrid method, its fallback, reach the same K_j (the paper's load)."""
    from mpcc.methods.load_aware import step_solver as la

    sc = mpcc.load_scenario(BUILTIN)
    newton = mpcc.solve(sc, "load-aware")
    monkeypatch.setattr(la, "_broyden", lambda system, x0: (None, 0))
    powell = mpcc.solve(sc, "load-aware")
    np.testing.assert_allclose(
        newton.K_j, powell.K_j, rtol=0, atol=1e-10 * np.abs(powell.K_j).max()
    )
