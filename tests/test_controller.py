"""The real-time controller: its fast paths against the library's reference pipeline.

Reference = Pinocchio kinematics (``DualArmSystem.matrices`` at the posture and the
estimated object pose) + ``ExactMethod`` / ``PaperMethod`` / ``true_compliance``.
"""

from __future__ import annotations

import inspect
import re
from pathlib import Path

import numpy as np
import pytest

import mpcc
from mpcc.batch import BatchAnalysis, closed_postures
from mpcc.control import Controller, kernels
from mpcc.control.linalg_nb import _self_test
from mpcc.control.planar import PlanarChain
from mpcc.methods import ExactMethod, PaperMethod, Problem
from mpcc.models.system import ChainMatrices, DualArmSystem
from mpcc.models.task_space import planar_placement
from tests.scenarios import random_scenario

BUILTIN = "planar-collision-avoidance"
FAST = ("numba", "lapack", "numpy")


def reference_mats(ctl: Controller, q: np.ndarray) -> ChainMatrices:
    """The library's matrices at q with the object pose the controller estimates."""
    system, _, _ = mpcc.prepare(ctl.scenario, object_only=ctl.chain.n_vo == 0)
    pose = ctl.chain.object_pose(q)
    posed = DualArmSystem(
        system.robot, planar_placement(*pose), system.grasps, system.virtual_objects
    )
    return posed.matrices(q)


def weights(ctl: Controller) -> tuple[float, ...]:
    return tuple(float(ctl.scenario.weights.get(p, 1.0)) for p in ctl.points)


def rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a - b).max() / np.abs(b).max())


@pytest.fixture(scope="module")
def builtin_postures() -> np.ndarray:
    """The closed posture and closed postures along a path of object poses."""
    ba = BatchAnalysis(BUILTIN)
    rng = np.random.default_rng(7)
    pose0 = ba.chain.object_pose(ba.q0)
    path = pose0 + np.cumsum(rng.normal(scale=[0.01, 0.01, 0.02], size=(4, 3)), axis=0)
    return np.vstack([ba.q0, closed_postures(ba, path)])


def test_small_linear_algebra_kernels() -> None:
    assert _self_test() < 1e-12


def test_kinematics_match_pinocchio_on_every_contact_type(rng: np.random.Generator) -> None:
    seen = set()
    for _ in range(12):
        d = random_scenario(rng)
        sc = mpcc.scenario_from_dict(d)
        try:
            system, closure, _ = mpcc.prepare(sc)
        except mpcc.MpccError:
            continue
        seen.update(g["contact"] for g in d["grasps"])
        ch = PlanarChain.from_system(sc, system, closure.q)
        np.testing.assert_allclose(ch.object_pose(closure.q), d["object"]["pose"], atol=1e-9)
        q = closure.q + rng.normal(scale=0.05, size=closure.q.size)  # not closed: still equal
        pose = ch.object_pose(q)
        posed = DualArmSystem(
            system.robot, planar_placement(*pose), system.grasps, system.virtual_objects
        )
        mats = posed.matrices(q)
        beta_o, J_vo, J_v = ch.matrices(q, pose)
        np.testing.assert_allclose(beta_o, mats.beta_o, atol=1e-12)
        for a, b in zip(J_vo + J_v, mats.J_vo + mats.J_v, strict=True):
            np.testing.assert_allclose(a, b, atol=1e-12)
        np.testing.assert_allclose(ch.G, mats.G, atol=1e-12)
        # the compiled kinematics write the same matrices into the workspace
        ctl = Controller.from_scenario(sc, "paper")
        pk = ctl._engine.pack  # type: ignore[attr-defined]
        pk.kinematics(q)
        np.testing.assert_allclose(pk.pose, pose, atol=1e-12)
        T = pk.T
        beta = pk.wview(kernels.W_BETA, (T, ch.n_joints))
        np.testing.assert_allclose(beta, mats.beta, atol=1e-12)
    assert seen == {"frictionless", "point_with_friction", "rigid"}


@pytest.mark.parametrize("backend", FAST)
def test_exact_on_the_builtin_equals_the_library_and_realises_c_star(
    backend: str, builtin_postures: np.ndarray
) -> None:
    ctl = Controller.from_scenario(BUILTIN, "exact", backend=backend)
    C_star = ctl.C_star
    for q in builtin_postures:
        K = ctl.stiffness(q)
        mats = reference_mats(ctl, q)
        ref = ExactMethod().synthesize(Problem(mats, C_star, weights(ctl)))
        np.testing.assert_allclose(K, ref.K_j, rtol=0, atol=1e-10 * np.abs(ref.K_j).max())
        assert ctl.facts()["posture_stiffness"] == pytest.approx(
            ref.details["posture_stiffness"], rel=1e-12
        )
        C = mpcc.true_compliance(mats, K).C
        assert C is not None
        np.testing.assert_allclose(C, C_star, rtol=1e-6, atol=1e-9 * np.abs(C_star).max())
    assert ctl.lsq_ticks == 0


def test_exact_on_random_scenarios_and_postures(rng: np.random.Generator) -> None:
    tested = 0
    while tested < 6:
        n = (int(rng.integers(5, 9)), int(rng.integers(5, 9)))
        d = random_scenario(rng, n_links=n, n_vos=int(rng.integers(0, 2)))
        sc = mpcc.scenario_from_dict(d)
        try:
            _, _, mats0 = mpcc.prepare(sc)
        except mpcc.MpccError:
            continue
        C_star = mpcc.desired_compliance(sc, mats0.points)
        if (
            not ExactMethod()
            .synthesize(Problem(mats0, C_star, (1.0,) * len(mats0.points)))
            .details["realisable"]
        ):
            continue
        ctl = Controller.from_scenario(sc, "exact", backend="numba")
        ba = BatchAnalysis(sc)
        path = ba.chain.object_pose(ba.q0) + rng.normal(scale=[0.005, 0.005, 0.01], size=(2, 3))
        for q in [
            ba.q0,
            *closed_postures(ba, path),
            ba.q0 + rng.normal(scale=0.02, size=ba.q0.size),
        ]:
            K = ctl.stiffness(q)
            mats = reference_mats(ctl, q)
            ref = ExactMethod().synthesize(Problem(mats, C_star, weights(ctl)))
            assert ref.details["realisable"]
            np.testing.assert_allclose(K, ref.K_j, rtol=0, atol=1e-8 * np.abs(ref.K_j).max())
            C = mpcc.true_compliance(mats, K).C
            assert C is not None
            np.testing.assert_allclose(C, C_star, rtol=1e-6, atol=1e-9 * np.abs(C_star).max())
        tested += 1


def test_exact_options_match_the_library(builtin_postures: np.ndarray) -> None:
    ctl = Controller.from_scenario(BUILTIN, posture_stiffness=5.0, internal_stiffness=80.0)
    assert ctl.backend == "numba"
    q = builtin_postures[2]
    K = ctl.stiffness(q)
    ref = ExactMethod(5.0, 80.0).synthesize(Problem(reference_mats(ctl, q), ctl.C_star, (1, 1)))
    np.testing.assert_allclose(K, ref.K_j, atol=1e-10 * np.abs(ref.K_j).max())
    assert ctl.facts()["internal_stiffness"] == 80.0


@pytest.mark.parametrize("backend", FAST)
def test_paper_equals_the_library(backend: str, rng: np.random.Generator) -> None:
    scenarios = [mpcc.load_scenario(BUILTIN)]
    while len(scenarios) < 5:
        sc = mpcc.scenario_from_dict(random_scenario(rng))
        try:
            mpcc.prepare(sc)
        except mpcc.MpccError:
            continue
        scenarios.append(sc)
    for sc in scenarios:
        ctl = Controller.from_scenario(sc, "paper", backend=backend)
        for q in (ctl.q_ref, ctl.q_ref + rng.normal(scale=0.02, size=ctl.n_joints)):
            K = ctl.stiffness(q)
            ref = PaperMethod().synthesize(
                Problem(reference_mats(ctl, q), ctl.C_star, weights(ctl))
            )
            np.testing.assert_allclose(K, ref.K_j, rtol=0, atol=1e-7 * np.abs(ref.K_j).max())
            facts = ctl.facts()
            assert facts["rank"] == ref.details["beta_rank"]
            assert (
                facts["zero_stiffness_eigenvalues"]
                == ref.details["zero_joint_stiffness_eigenvalues"]
            )


def test_paper_eigen_cut_path_equals_the_library() -> None:
    """With a coarse rtol the eq. 49 cut bites: the Jacobi path must apply it as eigh does."""
    ctl = Controller.from_scenario(BUILTIN, "paper", rtol=1e-3)
    q = ctl.q_ref
    K = ctl.stiffness(q)
    ref = PaperMethod(rtol=1e-3).synthesize(Problem(reference_mats(ctl, q), ctl.C_star, (1, 1)))
    assert ref.details["zero_joint_stiffness_eigenvalues"] > 10 - 6  # more than the exact zeros
    np.testing.assert_allclose(K, ref.K_j, atol=1e-9 * np.abs(ref.K_j).max())
    assert (
        ctl.facts()["zero_stiffness_eigenvalues"] == ref.details["zero_joint_stiffness_eigenvalues"]
    )


def test_torque_is_the_servo_law_at_the_current_stiffness(builtin_postures: np.ndarray) -> None:
    ctl = Controller.from_scenario(BUILTIN, damping=[0.5] * 10)
    q, dq = builtin_postures[3], np.linspace(-1, 1, 10)
    tau = ctl.update(q, dq)
    K = ctl.K_j
    np.testing.assert_allclose(tau, K @ (ctl.q_ref - q) - 0.5 * dq, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(K, ctl.stiffness(q), atol=0)
    out = np.empty(10)
    assert ctl.update(q, dq, out=out) is out
    np.testing.assert_allclose(out, tau, atol=0)
    np.testing.assert_allclose(ctl.update(list(q), list(dq)), tau, atol=1e-12)  # lists work


@pytest.mark.parametrize("backend", [*FAST, "reference"])
def test_backends_agree_on_the_torque(backend: str, builtin_postures: np.ndarray) -> None:
    ref = Controller.from_scenario(BUILTIN, backend="numba")
    ctl = Controller.from_scenario(BUILTIN, backend=backend)
    np.testing.assert_allclose(ctl.B_j, ref.B_j, rtol=1e-9, atol=1e-12)
    q, dq = builtin_postures[1], np.full(10, 0.1)
    np.testing.assert_allclose(ctl.update(q, dq), ref.update(q, dq), rtol=1e-8, atol=1e-9)
    np.testing.assert_allclose(ctl.object_pose, ref.object_pose, atol=1e-12)


def test_modal_damping_is_positive_definite() -> None:
    ctl = Controller.from_scenario(BUILTIN)
    B = ctl.B_j
    np.testing.assert_allclose(B, B.T, atol=0)
    assert np.linalg.eigvalsh(B).min() > 0


def test_compliance_can_change_between_ticks(builtin_postures: np.ndarray) -> None:
    ctl = Controller.from_scenario(BUILTIN)
    q = builtin_postures[4]
    ctl.set_compliance(object=[0.02, 0.002, 0.05])
    C_new = ctl.C_star
    np.testing.assert_allclose(np.diag(C_new)[3:], [0.02, 0.002, 0.05])
    np.testing.assert_allclose(np.diag(C_new)[:3], [0.01, 0.0005, 0.005])
    ctl.update(q, np.zeros(10))
    mats = reference_mats(ctl, q)
    C = mpcc.true_compliance(mats, ctl.K_j).C
    assert C is not None
    np.testing.assert_allclose(C, C_new, rtol=1e-6, atol=1e-9 * np.abs(C_new).max())
    full = np.diag([0.01, 0.001, 0.01, 0.01, 0.001, 0.1])
    full[0, 1] = full[1, 0] = 0.002  # a coupled block
    ctl.set_compliance(full)
    ctl.update(q, np.zeros(10))
    C = mpcc.true_compliance(mats, ctl.K_j).C
    np.testing.assert_allclose(C, full, rtol=1e-6, atol=1e-9)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"object": [0.01, -0.001, 0.1]}, "positive definite"),
        ({"virtual_objects": {"nope": [1, 1, 1]}}, "no point named"),
        ({"C_star": np.eye(5)}, "6×6"),
    ],
)
def test_bad_compliance_is_refused(kwargs: dict, match: str) -> None:
    ctl = Controller.from_scenario(BUILTIN)
    with pytest.raises(mpcc.MethodError, match=match):
        ctl.set_compliance(**kwargs)


def test_reference_and_damping_settings() -> None:
    ctl = Controller.from_scenario(BUILTIN, "paper", damping=2.0)
    np.testing.assert_allclose(ctl.B_j, 2.0 * np.eye(10))
    q = ctl.q_ref
    ctl.set_reference(q + 0.01)
    tau = ctl.update(q, np.zeros(10))
    np.testing.assert_allclose(tau, ctl.K_j @ np.full(10, 0.01), rtol=1e-12, atol=1e-12)
    ctl.set_damping("modal")
    assert np.linalg.eigvalsh(ctl.B_j).min() > 0
    with pytest.raises(mpcc.MethodError, match="damping"):
        ctl.set_damping(np.ones(3))


def test_bad_inputs() -> None:
    ctl = Controller.from_scenario(BUILTIN)
    with pytest.raises(mpcc.MethodError, match="10 entries"):
        ctl.update(np.zeros(9), np.zeros(9))
    with pytest.raises(mpcc.MethodError, match="backend"):
        Controller.from_scenario(BUILTIN, backend="gpu")
    with pytest.raises(mpcc.MethodError, match="reference"):
        Controller.from_scenario(BUILTIN, "diagonal", backend="numba")


def _unrealisable_builtin() -> mpcc.Scenario:
    d = mpcc.load_scenario(BUILTIN).model_dump()
    d["virtual_objects"].append({"name": "vo2", "arm": "arm2", "link": 2, "offset": 0.1})
    d["compliance"]["virtual_objects"]["vo2"] = [0.01, 0.01, 0.1]
    return mpcc.scenario_from_dict(d)  # 9 controlled coordinates, 9 free motions, dependent


@pytest.mark.parametrize("backend", ["numba", "lapack", "numpy"])
def test_unrealisable_c_star_ticks_with_the_least_squares(backend: str) -> None:
    """Where C* cannot be realised every fast backend gives the library's least-squares
    K_j (closed form), at the reference posture and at perturbed ones, and counts it."""
    sc = _unrealisable_builtin()
    _, _, mats = mpcc.prepare(sc)
    C_star = mpcc.desired_compliance(sc, mats.points)
    assert not ExactMethod().synthesize(Problem(mats, C_star, (1.0,) * 3)).details["realisable"]
    ctl = Controller.from_scenario(sc, backend=backend)
    assert ctl.backend == backend
    assert any("least squares" in w for w in ctl.warnings)
    ref = Controller.from_scenario(sc, backend="reference")
    sol = mpcc.solve(sc, "exact")
    np.testing.assert_allclose(ctl.K_j, sol.K_j, rtol=0, atol=1e-9 * np.abs(sol.K_j).max())
    rng = np.random.default_rng(3)
    for _ in range(3):
        q = ctl.q_ref + rng.uniform(-0.02, 0.02, ctl.n_joints)
        tau = ctl.update(q, np.zeros(ctl.n_joints))
        assert ctl.last_status == kernels.NOT_REALISABLE
        K_ref = ref.stiffness(q)
        np.testing.assert_allclose(ctl.K_j, K_ref, rtol=0, atol=1e-9 * np.abs(K_ref).max())
        np.testing.assert_allclose(tau, ctl.K_j @ (ctl.q_ref - q), rtol=1e-12, atol=1e-12)
    assert ctl.lsq_ticks == 3


@pytest.mark.parametrize("method", ["diagonal", "load-aware"])
def test_other_methods_run_on_the_reference_backend(method: str) -> None:
    ctl = Controller.from_scenario(BUILTIN, method)
    assert ctl.backend == "reference"
    sol = mpcc.solve(BUILTIN, method)
    np.testing.assert_allclose(ctl.K_j, sol.K_j, rtol=1e-6, atol=1e-8 * np.abs(sol.K_j).max())


def test_paper_when_beta_has_lower_rank_than_the_points(rng: np.random.Generator) -> None:
    """rank β = s < nl: the closed form on the s×s side."""
    done = 0
    while done < 3:
        sc = mpcc.scenario_from_dict(random_scenario(rng, n_links=(3, 3), n_vos=2))
        try:
            ctl = Controller.from_scenario(sc, "paper")
        except mpcc.MpccError:
            continue
        if ctl.facts()["rank"] >= len(ctl.points) * 3:
            continue
        ref = PaperMethod().synthesize(
            Problem(reference_mats(ctl, ctl.q_ref), ctl.C_star, weights(ctl))
        )
        np.testing.assert_allclose(ctl.K_j, ref.K_j, rtol=0, atol=1e-7 * np.abs(ref.K_j).max())
        assert (
            ctl.facts()["zero_stiffness_eigenvalues"]
            == ref.details["zero_joint_stiffness_eigenvalues"]
        )
        done += 1


def test_paper_on_a_large_chain_uses_the_eigen_path() -> None:
    """14 + 14 joints, 8 virtual objects: rank C_j < nl, so the eq. 49 cut bites and the
    28×28 eigen-decomposition runs (LAPACK beyond Jacobi's size)."""
    from mpcc.bench.scenarios import chain_scenario

    sc = chain_scenario(14, 8)
    ctl = Controller.from_scenario(sc, "paper")
    ref = PaperMethod().synthesize(
        Problem(reference_mats(ctl, ctl.q_ref), ctl.C_star, weights(ctl))
    )
    assert ref.details["beta_rank"] > kernels.JACOBI_MAX
    np.testing.assert_allclose(ctl.K_j, ref.K_j, rtol=0, atol=1e-7 * np.abs(ref.K_j).max())
    assert (
        ctl.facts()["zero_stiffness_eigenvalues"] == ref.details["zero_joint_stiffness_eigenvalues"]
    )


def test_read_only_and_strided_inputs_are_converted() -> None:
    ctl = Controller.from_scenario(BUILTIN)
    q = ctl.q_ref + 0.01
    ref = ctl.update(q, np.zeros(10))
    ro = q.copy()
    ro.setflags(write=False)
    np.testing.assert_allclose(ctl.update(ro, np.zeros(10)), ref, atol=0)
    strided = np.repeat(q, 2)[::2]
    np.testing.assert_allclose(ctl.update(strided, np.zeros(20)[::2]), ref, atol=0)
    assert ctl.last_status == kernels.OK
    with pytest.raises(mpcc.MethodError, match="out"):
        ctl.update(q, np.zeros(10), out=np.zeros(10, dtype=np.float32))


@pytest.mark.parametrize("object_only", [False, True])
def test_a_prepared_scenario_gives_the_same_controller(
    object_only: bool, builtin_postures: np.ndarray
) -> None:
    """from_scenario(prepared=mpcc.prepare(...)) skips closing the chain, nothing else:
    the same K_j and torque at several postures."""
    sc = mpcc.load_scenario(BUILTIN)
    fresh = Controller.from_scenario(sc, object_only=object_only)
    reused = Controller.from_scenario(
        sc, object_only=object_only, prepared=mpcc.prepare(sc, object_only)
    )
    for q in builtin_postures[:4]:
        dq = 0.1 * np.ones(q.size)
        np.testing.assert_array_equal(reused.update(q, dq), fresh.update(q, dq))
        np.testing.assert_array_equal(reused.K_j, fresh.K_j)


def _members(cls: type, obj: object) -> dict[str, str]:
    """Public members → kind: ``method`` (called) or ``value`` (read: a property or an
    attribute of the class or the instance)."""
    out = {}
    for name in sorted({*dir(cls), *vars(obj)}):
        if name.startswith("_"):
            continue
        attr = inspect.getattr_static(obj, name)
        method = isinstance(attr, classmethod | staticmethod) or inspect.isfunction(attr)
        out[name] = "method" if method else "value"
    return out


def test_planar_and_spatial_controllers_share_one_interface() -> None:
    """Every public member of either controller exists on the other with the same kind
    (docs/controller.md lists them in one table), and the documented table is this list."""
    from mpcc.control import SpatialController

    planar = Controller.from_scenario("planar-collision-avoidance")
    spatial = SpatialController.from_scenario("baxter-wall")
    a, b = _members(Controller, planar), _members(SpatialController, spatial)
    assert a == b
    doc = (Path(__file__).parents[1] / "docs" / "controller.md").read_text()
    table = doc.split("## One interface")[1].split("\n## ")[0]
    documented = set(re.findall(r"^\| `(\w+)", table, flags=re.M))
    assert documented == set(a)
    assert isinstance(planar.object_pose, np.ndarray) and planar.object_pose.shape == (3,)
    assert spatial.object_pose.homogeneous.shape == (4, 4)
