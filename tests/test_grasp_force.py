"""Grasp-force optimisation: the SOCP against closed forms, the fast solver against the
SOCP, invariance under rotation, and infeasible grasps refused with the right numbers."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from mpcc.analysis.grasp_force import (
    FastGraspForce,
    GraspForceError,
    GraspForceSettings,
    GraspInfeasibleError,
    SocpGraspForce,
    WrenchBox,
    decompose,
    grasp_map,
    grasp_problem,
    layout,
    load_vertices,
    normal_axes,
    solve_fast,
    solve_socp,
)
from mpcc.analysis.grasp_force.cases import box_grasp, random_grasp, random_load
from mpcc.errors import MpccError

G_ACC = 9.81


def test_decomposition_balances_the_load_and_E_is_internal() -> None:
    rng = np.random.default_rng(1)
    p, _, _ = random_grasp(rng, ["soft_finger", "point_with_friction", "soft_finger"])
    dec = decompose(p.G)
    w = random_load(rng, p)
    z = rng.normal(size=dec.E.shape[1])
    f = dec.G_pinv @ (-w) + dec.E @ z
    np.testing.assert_allclose(p.G @ f, -w, atol=1e-9)
    np.testing.assert_allclose(p.G @ dec.E, 0.0, atol=1e-12)
    np.testing.assert_allclose(dec.E.T @ dec.E, np.eye(dec.E.shape[1]), atol=1e-12)
    assert dec.E.shape[1] == p.G.shape[1] - 6


@pytest.mark.parametrize("mu", [0.3, 0.5, 1.2])
def test_two_point_contacts_squeeze_mg_over_2_mu_u(mu: float) -> None:
    """Opposed point contacts on a box of weight mg: each presses mg / (2 μ u)."""
    m, u = 2.0, 0.8
    p = box_grasp("point_with_friction", mu=mu)
    w = np.array([0.0, 0.0, -m * G_ACC, 0.0, 0.0, 0.0])
    out = solve_socp(p, w, GraspForceSettings(max_friction_usage=u))
    np.testing.assert_allclose(out.contacts.normal, m * G_ACC / (2 * mu * u), rtol=1e-7)
    np.testing.assert_allclose(out.contacts.tangential, m * G_ACC / 2, rtol=1e-7)
    np.testing.assert_allclose(out.contacts.usage, u, rtol=1e-7)
    np.testing.assert_allclose(out.objective, m * G_ACC / (mu * u), rtol=1e-7)


def test_min_normal_force_binds_when_friction_is_ample() -> None:
    p = box_grasp("point_with_friction", mu=1.0)
    w = np.array([0.0, 0.0, -0.1 * G_ACC, 0.0, 0.0, 0.0])  # 0.1 kg: 0.61 N would do
    out = solve_socp(p, w, GraspForceSettings(min_normal_force=2.0))
    np.testing.assert_allclose(out.contacts.normal, 2.0, rtol=1e-7)


def test_soft_fingers_with_weight_and_twist() -> None:
    """Soft fingers share weight and a twist T about the grasp axis:
    f_n = ‖(mg/(2μ), T/(2γ))‖ / u each."""
    m, T, mu, gam, u = 1.5, 0.08, 0.6, 0.012, 0.8
    p = box_grasp("soft_finger", mu=mu, gamma=gam)
    w = np.array([0.0, 0.0, -m * G_ACC, T, 0.0, 0.0])
    out = solve_socp(p, w, GraspForceSettings(max_friction_usage=u))
    expect = np.hypot(m * G_ACC / (2 * mu), T / (2 * gam)) / u
    np.testing.assert_allclose(out.contacts.normal, expect, rtol=1e-7)
    np.testing.assert_allclose(np.abs(out.contacts.torsion), T / 2, rtol=1e-6)


def test_planar_pinch_of_a_weight() -> None:
    """The plane: two point contacts at x = ∓a, weight mg along -y."""
    m, mu, u = 3.0, 0.4, 0.8
    lays = [layout("point_with_friction", True)] * 2
    pts = [np.array([-0.2, 0.0]), np.array([0.2, 0.0])]
    axes = [normal_axes([1.0, 0.0]), normal_axes([-1.0, 0.0])]
    p = grasp_problem(lays, grasp_map(lays, pts, axes), [mu, mu])
    out = solve_socp(p, np.array([0.0, -m * G_ACC, 0.0]), GraspForceSettings(u))
    np.testing.assert_allclose(out.contacts.normal, m * G_ACC / (2 * mu * u), rtol=1e-7)
    np.testing.assert_allclose(out.forces @ np.zeros(4) + out.objective, m * G_ACC / (mu * u),
                               rtol=1e-7)  # fmt: skip


def _cases(seed: int, n: int) -> list[tuple[object, np.ndarray]]:
    rng = np.random.default_rng(seed)
    kinds = [
        ["soft_finger", "soft_finger"],
        ["point_with_friction", "point_with_friction"],
        ["point_with_friction", "soft_finger", "point_with_friction"],
        ["point_with_friction"] * 4,
        ["frictionless", "point_with_friction", "point_with_friction"],
    ]
    out = []
    for i in range(n):
        p, _, _ = random_grasp(rng, kinds[i % len(kinds)])
        out.append((p, random_load(rng, p)))
    return out


def test_fast_solver_matches_the_socp_on_random_grasps() -> None:
    settings = GraspForceSettings()
    agree, active = 0, 0
    for p, w in _cases(7, 100):
        ref = SocpGraspForce(p, settings).solve(w)
        if ref is None:
            assert FastGraspForce(p, settings).solve(w) is None
            continue
        fast = FastGraspForce(p, settings).solve(w)
        assert fast is not None
        np.testing.assert_allclose(fast.objective, ref.objective, rtol=1e-6)
        np.testing.assert_allclose(p.G @ fast.forces, -w, atol=1e-8)
        cones = fast.worst_usage[np.isfinite(fast.worst_usage)]
        assert np.all(cones <= settings.max_friction_usage * (1 + 1e-6))
        agree += 1
        active += bool(np.max(cones) > settings.max_friction_usage * (1 - 1e-4))
    assert agree >= 35
    assert active >= 0.8 * agree  # the cones bind: the test is about friction


def test_fast_solver_matches_the_socp_for_a_box_of_loads_and_least_squares() -> None:
    """A box of 64 loads: the fast solver agrees with the SOCP or says it did not
    converge (its phase I is slow where the box needs a squeeze far above the loads);
    it never returns a wrong optimum nor calls a feasible box infeasible."""
    agree, unconverged = 0, 0
    for i, (p, w) in enumerate(_cases(11, 10)):
        if decompose(p.G).rank < 6:
            continue  # a box around w leaves the range of G
        box = WrenchBox(w, np.abs(w) * 0.2 + 0.1)
        for objective in ("normal_sum", "internal_norm"):
            s = GraspForceSettings(objective=objective)
            ref = SocpGraspForce(p, s, n_loads=load_vertices(box)[1].shape[0]).solve(box)
            try:
                fast = FastGraspForce(p, s).solve(box)
            except GraspForceError as exc:
                assert "did not converge" in str(exc)
                unconverged += 1
                continue
            if ref is None:
                assert fast is None, i
                continue
            assert fast is not None, i
            np.testing.assert_allclose(fast.objective, ref.objective, rtol=1e-6, atol=1e-8)
            agree += 1
    assert agree >= 4 and unconverged <= agree


def test_a_box_holds_every_load_inside_it() -> None:
    rng = np.random.default_rng(3)
    p = box_grasp("soft_finger", mu=0.7, gamma=0.02)
    w0 = np.array([0.0, 0.0, -10.0, 0.0, 0.0, 0.0])
    box = WrenchBox(w0, np.array([2.0, 2.0, 2.0, 0.0, 0.2, 0.0]))
    out = solve_socp(p, box)
    dec = decompose(p.G)
    for _ in range(200):
        w = w0 + rng.uniform(-1, 1, 6) * box.half_width
        f = dec.G_pinv @ (-w) + out.internal
        from mpcc.analysis.grasp_force import contact_quantities

        q = contact_quantities(p, f)
        assert np.all(q.usage <= 0.8 + 1e-7) and np.all(q.normal >= 1.0 - 1e-7)


def test_rotating_the_grasp_and_the_load_keeps_the_normal_forces() -> None:
    rng = np.random.default_rng(5)
    for kinds in (["soft_finger", "soft_finger"], ["point_with_friction"] * 3):
        p, pts, axes = random_grasp(rng, kinds)
        w = random_load(rng, p)
        try:
            ref = solve_fast(p, w)
        except GraspInfeasibleError:
            continue
        R = Rotation.random(random_state=rng).as_matrix()
        lays = list(p.layouts)
        G_rot = grasp_map(lays, [R @ x for x in pts], [R @ a for a in axes])
        p_rot = grasp_problem(lays, G_rot, p.friction, p.torsion)
        w_rot = np.concatenate([R @ w[:3], R @ w[3:]])
        out = solve_fast(p_rot, w_rot)
        np.testing.assert_allclose(out.contacts.normal, ref.contacts.normal, rtol=1e-6)
        np.testing.assert_allclose(out.objective, ref.objective, rtol=1e-7)


def test_a_load_outside_the_range_of_G_is_refused() -> None:
    """A twist about the line through two point contacts: no contact force resists it."""
    p = box_grasp("point_with_friction", mu=0.5)
    with pytest.raises(MpccError, match="cannot balance this load"):
        solve_socp(p, np.array([0.0, 0.0, 0.0, 0.1, 0.0, 0.0]))


def _lever(mu: float):  # type: ignore[no-untyped-def]
    """Planar: a point contact at (-a, 0) (normal +x) carries a weight by friction; a
    frictionless contact at (a, b) (normal -x) balances its moment: f_n = a m g / b at
    both, so the point contact needs μ u ≥ b / a. No internal force (L = l = 3)."""
    a, b = 0.2, 0.1
    lays = [layout("point_with_friction", True), layout("frictionless", True)]
    pts = [np.array([-a, 0.0]), np.array([a, b])]
    axes = [normal_axes([1.0, 0.0]), normal_axes([-1.0, 0.0])]
    names = ["grasps[0]", "grasps[1]"]
    return grasp_problem(lays, grasp_map(lays, pts, axes), [mu, 0.0], names=names), a, b


def test_the_friction_that_would_do_is_b_over_a_u() -> None:
    u = 0.8
    p, a, b = _lever(mu=0.3)  # needs b / (a u) = 0.625
    w = np.array([0.0, -20.0, 0.0])
    with pytest.raises(GraspInfeasibleError) as exc:
        solve_socp(p, w, GraspForceSettings(max_friction_usage=u))
    err = exc.value
    assert err.common_factor is not None
    np.testing.assert_allclose(err.common_factor * 0.3, b / (a * u), rtol=1e-5)
    got = err.required_friction["grasps[0]"]
    assert got is not None
    np.testing.assert_allclose(got, b / (a * u), rtol=1e-5)
    assert err.required_friction["grasps[1]"] is None
    assert "grasps[0] μ ≥ 0.625" in str(err) and "\n" not in str(err)
    assert str(err).startswith("grasp_force:")
    ok = solve_socp(_lever(mu=0.63)[0], w, GraspForceSettings(max_friction_usage=u))
    np.testing.assert_allclose(ok.contacts.normal, a * 20.0 / b, rtol=1e-7)


def test_a_pulling_frictionless_contact_is_named() -> None:
    """A frictionless floor contact under a box that is lifted: it would have to pull."""
    lays = [layout("frictionless", True), layout("point_with_friction", True)]
    pts = [np.array([0.0, -0.1]), np.array([-0.1, 0.0])]
    axes = [normal_axes([0.0, 1.0]), normal_axes([1.0, 0.0])]
    p = grasp_problem(lays, grasp_map(lays, pts, axes), [0.0, 0.7], names=["floor", "hand"])
    with pytest.raises(GraspInfeasibleError) as exc:
        solve_socp(p, np.array([0.0, 5.0, 0.0]))
    err = exc.value
    assert err.pulling == ("floor",) and err.common_factor is None
    assert "floor (frictionless) would have to pull" in str(err)
    assert "-5 N" in str(err)


def test_the_reported_factors_are_the_least_that_hold() -> None:
    """On random grasps made infeasible by small μ: the common factor holds and 0.999 of
    it does not; likewise each contact's μ with the others kept."""
    rng = np.random.default_rng(21)
    checked = 0
    for _ in range(12):
        p, _, _ = random_grasp(rng, ["point_with_friction", "soft_finger", "point_with_friction"])
        p = grasp_problem(p.layouts, p.G, p.friction * 0.05, p.torsion * 0.05, p.names)
        w = random_load(rng, p) * 3
        try:
            solve_socp(p, w)
            continue
        except GraspInfeasibleError as exc:
            err = exc
        if err.common_factor is None:
            continue
        for factor, ok in ((err.common_factor, True), (err.common_factor * 0.999, False)):
            q = grasp_problem(p.layouts, p.G, p.friction * factor, p.torsion * factor, p.names)
            assert _holds(q, w) == ok
        for k, name in enumerate(p.names):
            mu_k = err.required_friction[name]
            if mu_k is None:
                continue
            for scale, ok in ((1.0, True), (0.999, False)):
                lam = np.ones(3)
                lam[k] = mu_k * scale / p.friction[k]
                q = grasp_problem(p.layouts, p.G, p.friction * lam, p.torsion * lam, p.names)
                assert _holds(q, w) == ok, (name, scale)
        checked += 1
    assert checked >= 5


def _holds(p, w) -> bool:  # type: ignore[no-untyped-def]
    return SocpGraspForce(p, GraspForceSettings()).solve(w) is not None


def test_quick_gfo_bench_reports_agreement() -> None:
    from mpcc.bench import run

    res = run(quick=True, parts=("gfo",))
    assert res["gfo_us"] > 0 and res["gfo_socp_us"] > 0
    for case in res["gfo"].values():
        assert case["max_rel_diff"] < 1e-6
    assert res["gfo"]["two_soft_fingers"]["internal_dims"] == 2
    assert res["targets"]["gfo_us"]["target"] == 25.0
