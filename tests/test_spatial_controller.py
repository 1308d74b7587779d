"""The spatial servo (mpcc.control.spatial.SpatialController) on baxter-wall.

K_j(q) is checked against ``mpcc.solve`` at the closed posture and at a perturbed closed
posture, the torque law against its parts (Pinocchio's gravity, the feed-forward τ_o) and
its Jacobian against −K_j + ∂g/∂q, the settings against ``solve`` with the changed
scenario, and ``recompute_stiffness`` in the MuJoCo simulation against the fixed-K_j run
(a second-order difference). The fast tick (one Pinocchio pass, exact in closed form) is
checked block by block against ``DualArmSystem.matrices`` and its K_j and τ against the
library's pipeline (also on baxter-wall-two-wrists).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin
import pytest

import mpcc
from mpcc.control import SpatialController
from mpcc.models.closure import close_chain
from mpcc.models.gravity import arm_gravity, arm_gravity_derivative, gravity_compensation
from mpcc.simulation.spatial import simulate_spatial
from mpcc.solve import prepare, scenario_method_options

BUILTIN = "baxter-wall"
METHODS = ("exact", "paper")
# paper's K_j is the eigen pseudo-inverse of a C_j with condition ~1e8: round-off of the
# object pose (1e-16) moves it by ~1e-9 of its largest entry; exact's by ~1e-14.
RTOL_K = {"exact": 1e-11, "paper": 1e-6}


@pytest.fixture(scope="module")
def scenario() -> Any:
    return mpcc.load_any_scenario(BUILTIN)


@pytest.fixture(scope="module")
def controllers(scenario: Any) -> dict[str, SpatialController]:
    out = {}
    for method in METHODS:
        ctl = mpcc.Controller.from_scenario(scenario, method)
        assert isinstance(ctl, SpatialController)
        out[method] = ctl
    return out


def _with(scenario: Any, **changes: Any) -> Any:
    """The scenario with top-level keys replaced (a dict round trip, validated again)."""
    data = scenario.model_dump()
    data.update(changes)
    return mpcc.scenario_from_dict(data)


def _close_k(ctl: SpatialController, K: np.ndarray, method: str) -> float:
    return RTOL_K[method] * float(np.abs(K).max())


@pytest.mark.parametrize("method", METHODS)
def test_reference_stiffness_and_torque(controllers: Any, scenario: Any, method: str) -> None:
    """At q_ref: K_j = solve's, and τ(q_ref, 0) = g(q_ref) + τ_o, with τ_o carrying the
    box's weight (G_oᵀλ_o + w_g = 0), so the chain at rest is in equilibrium."""
    ctl = controllers[method]
    sol = mpcc.solve(scenario, method)
    q0 = sol.q
    K = ctl.stiffness(q0)
    np.testing.assert_allclose(K, sol.K_j, rtol=0, atol=_close_k(ctl, sol.K_j, method))
    assert ctl.points == sol.points and ctl.joints == sol.joints and ctl.method == method
    system, _, mats = prepare(scenario)
    comp = gravity_compensation(system, mats, q0, scenario.object.mass)
    tau = ctl.update(q0, np.zeros(14))
    expected = arm_gravity(system.robot, q0) + comp.tau_object
    np.testing.assert_allclose(tau, expected, rtol=0, atol=1e-12)
    assert float(np.abs(comp.tau_object).max()) > 1.0  # the 2 kg box weighs on the joints
    c = ctl.compensation
    assert c is not None
    np.testing.assert_allclose(mats.G_o.T @ c.contact_forces + c.weight, 0.0, atol=1e-12)
    np.testing.assert_allclose(
        ctl.object_pose_at(q0).homogeneous, system.object_pose.homogeneous, rtol=0, atol=1e-12
    )
    out = np.empty(14)
    assert ctl.update(q0, np.zeros(14), out=out) is out
    np.testing.assert_allclose(out, expected, rtol=0, atol=1e-12)


# -- the fast tick (control/spatial_chain.py, control/spatial_synthesis.py) against the library
TWO_WRISTS = "baxter-wall-two-wrists"
BLOCKS = ("beta_o", "G_o", "beta", "G", "A", "P")


def _postures(ctl: SpatialController, seed: int, n: int) -> list[np.ndarray]:
    """n seeded random postures within ~0.03 rad of q_ref (not closed: the servo's input)."""
    rng = np.random.default_rng(seed)
    return [ctl.q_ref + 0.03 * rng.standard_normal(14) for _ in range(n)]


@pytest.mark.parametrize("name", [BUILTIN, TWO_WRISTS])
def test_chain_matrices_are_the_librarys(name: str) -> None:
    """SpatialChain's one-pass matrices = DualArmSystem.matrices, every block, at 10
    seeded postures with the controller's object-pose estimate (same formulas, same order:
    measured equal to the bit; tolerance 1e-13 of each block's largest entry)."""
    ctl = SpatialController.from_scenario(name, "paper")
    system = ctl.system
    for q in _postures(ctl, seed=11, n=10):
        pose = ctl.object_pose_at(q)
        ctl.chain.update(q)
        fast = ctl.chain.matrices(pose)
        system.object_pose = pose
        ref = system.matrices(q)
        for block in BLOCKS:
            a, b = getattr(fast, block), getattr(ref, block)
            assert a.shape == b.shape, block
            np.testing.assert_allclose(a, b, rtol=0, atol=1e-13 * max(np.abs(b).max(), 1.0))
        for a, b in zip([*fast.J_vo, *fast.J_v], [*ref.J_vo, *ref.J_v], strict=True):
            np.testing.assert_allclose(a, b, rtol=0, atol=1e-13 * float(np.abs(b).max()))
        assert fast.points == ref.points
        assert fast.transmission_sizes == ref.transmission_sizes
        for k, g in enumerate(system.grasps):  # the tips of the same pass
            tip = system.robot.placement(q, system.robot.arms[g.arm].tip)
            np.testing.assert_allclose(
                ctl.chain.tips[k].homogeneous, tip.homogeneous, rtol=0, atol=1e-15
            )


def _library_tick(
    ctl: SpatialController, solver: Any, q: np.ndarray, dq: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """K_j and τ at (q, dq) by the library's pipeline: DualArmSystem.matrices, the
    method's synthesize, Pinocchio's gravity."""
    system = ctl.system
    system.object_pose = ctl.object_pose_at(q)
    problem = mpcc.methods.Problem(system.matrices(q), ctl._C, ctl._weights, system, q, ctl._load)
    K = solver.synthesize(problem).K_j
    tau = K @ (ctl.q_ref - q) - ctl.B_j @ dq + arm_gravity(system.robot, q) + ctl.tau_object
    return K, tau


@pytest.mark.parametrize(
    ("name", "method", "options", "n"),
    [
        (BUILTIN, "exact", {}, 10),
        (BUILTIN, "exact", {"posture_stiffness": 40.0, "internal_stiffness": 900.0}, 3),
        (BUILTIN, "paper", {}, 10),
        (TWO_WRISTS, "exact", {}, 2),  # not realisable: the library's SDP (0.3-0.4 s a tick)
        (TWO_WRISTS, "paper", {}, 10),
    ],
)
def test_tick_equals_the_library_pipeline(
    name: str, method: str, options: dict[str, Any], n: int
) -> None:
    """update's K_j and τ = the library pipeline's at seeded postures near q_ref, to 1e-10
    of their largest entry for exact (measured: the closed forms 1e-14, the SDP bit for
    bit) and 1e-7 for paper (the compiled tick's SVD-free form: 3e-8, C_j's condition is
    ~1e8)."""
    ctl = SpatialController.from_scenario(name, method, **options)
    ctl.set_safety(effort_limits=np.inf)  # the law itself (its clipping: tests/test_safety.py)
    solver = mpcc.methods.get_method(
        method, **{**scenario_method_options(mpcc.load_any_scenario(name), method), **options}
    )
    rng = np.random.default_rng(5)
    for q in _postures(ctl, seed=7, n=n):
        dq = 0.1 * rng.standard_normal(14)
        tau = ctl.update(q, dq)
        K = ctl.K_j
        K_ref, tau_ref = _library_tick(ctl, solver, q, dq)
        tol = 1e-10 if method == "exact" else 1e-7
        np.testing.assert_allclose(K, K_ref, rtol=0, atol=tol * float(np.abs(K_ref).max()))
        np.testing.assert_allclose(tau, tau_ref, rtol=0, atol=tol * float(np.abs(tau_ref).max()))
    assert ctl.synthesis is not None
    closed = ctl.synthesis.details.get("solver", "").startswith("closed form (mpcc.control")
    assert closed == (method == "exact" and name == BUILTIN)
    if options:
        assert ctl.synthesis.details["posture_stiffness"] == options["posture_stiffness"]


def _perturbed_closed_posture(scenario: Any, seed: int) -> tuple[np.ndarray, pin.SE3]:
    """A closed posture near q0: both arms moved at random, the box following the rigidly
    grasping right hand, the left fingertip brought back onto its contact point."""
    system, closure, _ = prepare(scenario)
    robot, q0 = system.robot, closure.q
    rng = np.random.default_rng(seed)
    q1 = q0 + 0.03 * rng.standard_normal(len(q0))
    right = robot.arms[1].tip
    pose = robot.placement(q1, right) * (robot.placement(q0, right).inverse() * system.object_pose)
    return close_chain(robot, q1, pose, system.grasps).q, pose


@pytest.mark.parametrize("method", METHODS)
def test_stiffness_at_a_perturbed_closed_posture(
    controllers: Any, scenario: Any, method: str
) -> None:
    """K_j(q) at another closed posture = solve on the scenario posed there."""
    q, pose = _perturbed_closed_posture(scenario, seed=3)
    arms = [
        {**a.model_dump(), "q": q[7 * k : 7 * (k + 1)].tolist()}
        for k, a in enumerate(scenario.arms)
    ]
    obj = {**scenario.object.model_dump(), "pose": [*pose.translation, *pin.log3(pose.rotation)]}
    sol = mpcc.solve(_with(scenario, arms=arms, object=obj), method)
    assert not sol.closure.solved  # the posture is closed: solve used it as it is
    ctl = controllers[method]
    np.testing.assert_allclose(
        ctl.object_pose_at(q).homogeneous, pose.homogeneous, rtol=0, atol=1e-12
    )
    K = ctl.stiffness(q)
    np.testing.assert_allclose(K, sol.K_j, rtol=0, atol=_close_k(ctl, sol.K_j, method))
    K0 = ctl.stiffness(ctl.q_ref)
    assert float(np.abs(K - K0).max()) > 1e-3 * float(np.abs(K0).max())  # it did change


@pytest.mark.parametrize("method", METHODS)
def test_torque_jacobian_is_the_servo_stiffness(controllers: Any, method: str) -> None:
    """∂τ/∂q at q_ref, dq = 0, by central differences (h = 1e-6 rad) = −K_j + ∂g/∂q.

    The K_j(q) variation term (∂K_j/∂q)(q_ref − q) vanishes at q_ref; in the central
    difference it enters as h²/2·∂²K_j, below the tolerance (1e-8 of max |K_j|; measured
    1e-10 for exact, 2e-9 for paper)."""
    ctl = controllers[method]
    q0, dq, h = ctl.q_ref, np.zeros(14), 1e-6
    J = np.column_stack(
        [(ctl.update(q0 + h * e, dq) - ctl.update(q0 - h * e, dq)) / (2 * h) for e in np.eye(14)]
    )
    K = ctl.stiffness(q0)
    expected = -K + arm_gravity_derivative(ctl.robot, q0)
    np.testing.assert_allclose(J, expected, rtol=0, atol=1e-8 * float(np.abs(K).max()))
    B = ctl.B_j  # and the velocity part is −B_j (1 mrad/s: within the effort limits)
    np.testing.assert_allclose(
        (ctl.update(q0, dq + 1e-3) - ctl.update(q0, dq)) / 1e-3,
        -B.sum(axis=1),
        rtol=0,
        atol=1e-9 * float(np.abs(B).max()),
    )


def test_object_pose_without_a_rigid_grasp_fits_the_tips(
    scenario: Any, monkeypatch: pytest.MonkeyPatch
) -> None:
    """No rigid grasp (point with friction + soft finger): at q0 the estimate is the
    scenario's pose, and when both tips' frames move by one rigid motion D the least-squares
    fit returns D·X_o(q0) exactly."""
    grasps = [g.model_dump() for g in scenario.grasps]
    grasps[0]["contact"], grasps[1]["contact"] = "point_with_friction", "soft_finger"
    ctl = SpatialController.from_scenario(_with(scenario, grasps=grasps), "paper")
    q0 = ctl.q_ref
    pose0 = ctl.system.object_pose.copy()
    np.testing.assert_allclose(
        ctl.object_pose_at(q0).homogeneous, pose0.homogeneous, rtol=0, atol=1e-12
    )
    D = pin.exp6(pin.Motion(np.array([0.01, -0.02, 0.015, 0.05, -0.03, 0.08])))
    chain, real = ctl.chain, ctl.chain.update

    def moved(q: np.ndarray) -> None:  # the tips' frames at q0, moved by D
        real(q0)
        chain.tips = [D * T for T in chain.tips]

    monkeypatch.setattr(chain, "update", moved)
    np.testing.assert_allclose(
        ctl.object_pose_at(q0 + 0.1).homogeneous, (D * pose0).homogeneous, rtol=0, atol=1e-12
    )


def test_gravity_torque_is_pinocchios(controllers: Any) -> None:
    """gravity_torque(q) = arm_gravity(q) + τ_o at random postures (seeded)."""
    ctl = controllers["exact"]
    rng = np.random.default_rng(5)
    for _ in range(5):
        q = ctl.q_ref + 0.5 * rng.standard_normal(14)
        np.testing.assert_allclose(
            ctl.gravity_torque(q), arm_gravity(ctl.robot, q) + ctl.tau_object, rtol=0, atol=1e-12
        )


def test_set_compliance_is_solve_with_the_new_C_star(scenario: Any) -> None:
    """set_compliance (by block name or the full matrix) gives solve's K_j for the new C*."""
    ctl = SpatialController.from_scenario(scenario, "exact")
    box = [0.002, 0.0005, 0.0003, 0.004, 0.001, 0.003]
    wrist = [0.0002, 0.0001, 0.004, 0.002, 0.001, 0.02]
    comp = {"object": box, "virtual_objects": {"left_wrist": wrist}}
    sol = mpcc.solve(_with(scenario, compliance=comp), "exact")
    K_old = ctl.stiffness(sol.q)
    ctl.set_compliance(object=box, virtual_objects={"left_wrist": wrist})
    np.testing.assert_allclose(ctl.C_star, sol.C_star, rtol=0, atol=0)
    K = ctl.stiffness(sol.q)
    np.testing.assert_allclose(K, sol.K_j, rtol=0, atol=1e-11 * float(np.abs(K).max()))
    assert float(np.abs(K - K_old).max()) > 0.1 * float(np.abs(K_old).max())
    ctl2 = SpatialController.from_scenario(scenario, "exact")
    ctl2.set_compliance(sol.C_star)
    np.testing.assert_allclose(
        ctl2.stiffness(sol.q), K, rtol=0, atol=1e-11 * float(np.abs(K).max())
    )


def test_settings(controllers: Any) -> None:
    """set_damping takes b, m numbers or an m×m matrix; set_reference moves q_ref and
    recomputes τ_o there."""
    ctl = SpatialController.from_scenario(BUILTIN, "paper", damping=2.0)
    np.testing.assert_allclose(ctl.B_j, 2.0 * np.eye(14), rtol=0, atol=0)
    ctl.set_damping(np.arange(1.0, 15.0))
    np.testing.assert_allclose(ctl.B_j, np.diag(np.arange(1.0, 15.0)), rtol=0, atol=0)
    modal = controllers["paper"].B_j
    assert np.linalg.eigvalsh(modal).min() > 0  # modal: positive definite
    q0 = ctl.q_ref
    q1 = q0 + 0.01
    ctl.set_reference(q1)
    np.testing.assert_allclose(ctl.q_ref, q1, rtol=0, atol=0)
    np.testing.assert_allclose(
        ctl.update(q1, np.zeros(14)), ctl.gravity_torque(q1), rtol=0, atol=1e-12
    )
    assert float(np.abs(ctl.tau_object - controllers["paper"].tau_object).max()) > 1e-4


@pytest.mark.parametrize(
    ("call", "field"),
    [
        (lambda c: c.update(np.zeros(13), np.zeros(14)), "q"),
        (lambda c: c.update(np.zeros(14), np.zeros(3)), "dq"),
        (lambda c: c.stiffness([0.0] * 15), "q"),
        (lambda c: c.update(np.zeros(14), np.zeros(14), out=np.zeros(2)), "out"),
        (lambda c: c.set_damping(np.ones((3, 3))), "damping"),
        (lambda c: c.set_damping("critical"), "damping"),
        (lambda c: c.set_reference(np.zeros(2)), "q_ref"),
        (lambda c: c.set_compliance(object=[1.0] * 5), "compliance"),
        (lambda c: c.set_compliance(virtual_objects={"nope": [1.0] * 6}), "compliance"),
        (lambda c: c.set_compliance(object=[-1.0] * 6), "compliance"),
    ],
)
def test_bad_calls_raise_one_line_errors(controllers: Any, call: Any, field: str) -> None:
    with pytest.raises(mpcc.MpccError) as err:
        call(controllers["exact"])
    assert err.value.field == field
    assert "\n" not in str(err.value)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"method": "nope"}, "method"),
        ({"damping": np.ones(5)}, "damping"),
        ({"q_ref": np.zeros(3)}, "q_ref"),
        ({"backend": "numba"}, "backend"),
        ({"bogus_option": 1.0}, "options"),
    ],
)
def test_bad_construction_raises_one_line_errors(kwargs: dict[str, Any], field: str) -> None:
    with pytest.raises(mpcc.MpccError) as err:
        mpcc.Controller.from_scenario(BUILTIN, **kwargs)
    assert err.value.field == field
    assert "\n" not in str(err.value)


def test_planar_scenario_is_refused() -> None:
    with pytest.raises(mpcc.MpccError) as err:
        SpatialController.from_scenario("planar-collision-avoidance")
    assert err.value.field == "kind"


def _push(force: float, recompute: float | None, controller: str = "tendon") -> Any:
    settings: dict[str, Any] = {
        "duration": 1.0,
        "stop_when_steady": False,
        "controller": controller,
        "load": {"object": [force, 0.0, 0.0, 0.0, 0.0, 0.0]},
    }
    if recompute is not None:
        settings["recompute_stiffness"] = recompute
    return simulate_spatial(BUILTIN, "exact", settings=settings)


def test_recompute_stiffness_changes_the_push_to_second_order() -> None:
    """baxter-wall under gravity, 1 s, the box pushed along x by 1 N and 2 N: with K_j
    re-solved every 0.02 s the run stays stable and the box's displacement history differs
    from the fixed-K_j run by a few % of it, 4× as much for twice the push (second order)."""
    diffs, sizes = [], []
    for force in (1.0, 2.0):
        fixed, moving = _push(force, None), _push(force, 0.02)
        for r in (fixed, moving):
            assert not r.diverged and r.failure is None
        assert moving.info["stiffness_updates"] == 49
        assert moving.info["stiffness_recomputed"] == 0.02
        h0, h1 = fixed.history.array("object"), moving.history.array("object")
        assert h0.shape == h1.shape and np.all(np.isfinite(h1))
        diffs.append(float(np.abs(h1 - h0).max()))
        sizes.append(float(np.abs(h0).max()))
    assert diffs[0] < 0.05 * sizes[0]
    assert 3.0 < diffs[1] / diffs[0] < 5.0


def test_recompute_stiffness_at_rest_holds_still() -> None:
    """No load, gravity on: with K_j re-solved (tendon and Python servo) the chain stays at
    θ_r, so g(θ) (MuJoCo's gravity compensation) and τ_o hold it as with a fixed K_j."""
    for controller in ("tendon", "callback"):
        r = _push(0.0, 0.05, controller)
        assert not r.diverged
        np.testing.assert_allclose(r.history.array("joints"), 0.0, rtol=0, atol=1e-6)


def test_recompute_needs_a_method() -> None:
    with pytest.raises(mpcc.MpccError) as err:
        simulate_spatial(BUILTIN, K_j=100.0 * np.eye(14), settings={"recompute_stiffness": True})
    assert err.value.field == "simulation.recompute_stiffness"


def test_an_unrealisable_c_star_is_reported() -> None:
    """baxter-wall-two-wrists: 13 free motions for 18 controlled coordinates, so every tick
    runs exact's least squares, and the controller says that C* cannot be realised (the
    compiled tick runs the least squares in closed form: real-time, no such warning);
    baxter-wall says neither."""
    lsq = mpcc.Controller.from_scenario("baxter-wall-two-wrists")
    assert any("cannot be realised" in w for w in lsq.warnings)
    assert not any("not real-time" in w for w in lsq.warnings)
    fast = mpcc.Controller.from_scenario("baxter-wall")
    assert not any("not real-time" in w or "cannot be realised" in w for w in fast.warnings)
