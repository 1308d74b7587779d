"""The compiled spatial tick (mpcc.control.spatial_tick) against the library.

The kinematics kernel against Pinocchio (frame placements, LOCAL frame Jacobians,
generalized gravity); the compiled ``update``'s K_j and τ against the library's
(``SpatialController.stiffness``: DualArmSystem.matrices' blocks and the method, and
Pinocchio's gravity) at seeded postures near q_ref, with the object's pose from a rigid
tip (baxter-wall) and from the Kabsch fit (no rigid grasp), and on
baxter-wall-two-wrists; the settings reach the compiled tick.
"""

from __future__ import annotations

from types import SimpleNamespace
from typing import Any

import numpy as np
import pinocchio as pin
import pytest

import mpcc
from mpcc.control import SpatialController
from mpcc.control import spatial_slots as sl
from mpcc.control.kernel_slots import I_METHOD
from mpcc.control.kernel_spatial_kinematics import kinematics
from mpcc.control.spatial_kernels import spatial_tick
from mpcc.control.spatial_pack import PoseFit, SpatialPack
from mpcc.models.gravity import arm_gravity
from mpcc.scenario.robots import BUILTIN_ROBOTS, read_model, resolve_urdf
from tests.test_urdf_arms import dual_panda

BUILTIN, TWO_WRISTS = "baxter-wall", "baxter-wall-two-wrists"
# exact: closed forms on both sides (round-off ~1e-14); paper: the eigen pseudo-inverse
# of a C_j of condition ~1e8, so round-off of the inputs moves K_j by ~1e-9 of its max
RTOL = {"exact": 1e-10, "paper": 1e-7}


def _no_rigid_grasp() -> Any:
    """baxter-wall with a point contact with friction and a soft finger: the pose is the
    Kabsch fit of the tips."""
    data = mpcc.load_any_scenario(BUILTIN).model_dump()
    data["grasps"][0]["contact"], data["grasps"][1]["contact"] = (
        "point_with_friction",
        "soft_finger",
    )
    return mpcc.scenario_from_dict(data)


def _panda_soft_fingers() -> Any:
    """Two Pandas holding a box with soft fingers: no virtual object, no rigid grasp
    (Kabsch), β with fewer rows (8) than joints (14)."""
    return mpcc.scenario_from_dict(dual_panda(("soft_finger", "soft_finger")))


def _postures(ctl: SpatialController, seed: int, n: int) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    return [ctl.q_ref + 0.03 * rng.standard_normal(ctl.n_joints) for _ in range(n)]


def _library(ctl: SpatialController, q: np.ndarray, dq: np.ndarray) -> tuple[Any, Any]:
    """K_j and τ by the library (the reference path)."""
    K = ctl.stiffness(q)
    return K, K @ (ctl.q_ref - q) - ctl.B_j @ dq + ctl.gravity_torque(q)


def _assert_ticks_equal(ctl: SpatialController, method: str, seed: int, n: int) -> None:
    ctl.set_safety(effort_limits=np.inf)  # compare the law itself, not the clipping
    rng = np.random.default_rng(seed + 1)
    for q in _postures(ctl, seed, n):
        dq = 0.1 * rng.standard_normal(ctl.n_joints)
        before = ctl.synthesis
        tau = ctl.update(q, dq)
        K = ctl.K_j
        assert ctl.synthesis is before  # the compiled path: the library was not asked
        K_ref, tau_ref = _library(ctl, q, dq)
        tol = RTOL[method]
        np.testing.assert_allclose(K, K_ref, rtol=0, atol=tol * float(np.abs(K_ref).max()))
        np.testing.assert_allclose(tau, tau_ref, rtol=0, atol=tol * float(np.abs(tau_ref).max()))


@pytest.mark.parametrize("name", [BUILTIN, TWO_WRISTS])
def test_kinematics_is_pinocchios(name: str) -> None:
    """Frame placements, LOCAL frame Jacobians and g(q) of the kernel = Pinocchio's at 5
    seeded postures (1e-13 of each's largest entry)."""
    ctl = SpatialController.from_scenario(name, "paper")
    assert ctl._tick is not None
    pk, ch = ctl._tick.pack, ctl.chain
    frames = [*ch.tip_ids, *ch.vo_ids]
    for q in _postures(ctl, seed=2, n=5):
        kinematics(pk.ip, pk.fp, pk.fp, q)
        ch.update(q)
        omf = pk.wview(sl.W_OMF, (len(frames), 12))
        jl = pk.wview(sl.W_JL, (len(frames), 6, ctl.n_joints))
        for k, fid in enumerate(frames):
            T = ch.data.oMf[fid]
            np.testing.assert_allclose(omf[k, :9], T.rotation.ravel(), rtol=0, atol=1e-14)
            np.testing.assert_allclose(omf[k, 9:], T.translation, rtol=0, atol=1e-14)
            J = pin.getFrameJacobian(ch.model, ch.data, fid, pin.LOCAL)
            np.testing.assert_allclose(jl[k], J, rtol=0, atol=1e-13 * np.abs(J).max())
        g = arm_gravity(ctl.robot, q)
        np.testing.assert_allclose(pk.gravity, g, rtol=0, atol=1e-13 * np.abs(g).max())


def _arms_model(name: str) -> tuple[pin.Model, list[int]]:
    """A catalogue robot's URDF with every joint but its arms' locked, and the arms' tips."""
    model = read_model(str(resolve_urdf(name)))
    arms = BUILTIN_ROBOTS[name].arms
    keep = {j for a in arms for j in a.joints}
    lock = [i for i in range(1, model.njoints) if model.names[i] not in keep]
    model = pin.buildReducedModel(model, lock, pin.neutral(model))
    tips = [model.getFrameId(a.tip) for a in arms]
    return model, (tips * 2)[:2]


@pytest.mark.parametrize("name", ["ur5", "talos", "tiago_pro"])
def test_kinematics_of_any_revolute_axis_is_pinocchios(name: str) -> None:
    """Joints about x, y, z and unaligned axes (UR5: RZ, RY; TALOS's arms: RX, RY, RZ;
    TIAGo Pro's: RZ and RevoluteUnaligned): placements, LOCAL Jacobians and g(q) of the
    kernel = Pinocchio's at 5 seeded random postures (1 rad)."""
    model, tips = _arms_model(name)
    kinds = {model.joints[i].shortname() for i in range(1, model.njoints)}
    assert kinds - {"JointModelRZ"}  # some joint turns about another axis
    m = model.nv
    G_o = np.vstack([np.eye(6), np.eye(6)])
    chain = SimpleNamespace(
        tip_ids=tips, vo_ids=[], H=[np.eye(6)] * 2, placements=[pin.SE3.Identity()] * 2,
        G_o=G_o, G=G_o, vo_own=[], vo_other=[], vo_distal=[], vo_transfer=[],
    )  # fmt: skip
    robot = SimpleNamespace(model=model, order=None, n_joints=m)
    fit = PoseFit(0, pin.SE3.Identity(), np.zeros((8, 3)), pin.SE3.Identity(), 0.1)
    pk = SpatialPack(chain, robot, fit, np.eye(6), (1.0,), np.zeros((m, m)), np.zeros(m))  # type: ignore[arg-type]
    data = model.createData()
    rng = np.random.default_rng(4)
    for _ in range(5):
        q = rng.uniform(-1.0, 1.0, m)
        kinematics(pk.ip, pk.fp, pk.fp, q)
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        omf = pk.wview(sl.W_OMF, (2, 12))
        jl = pk.wview(sl.W_JL, (2, 6, m))
        for k, fid in enumerate(tips):
            T = data.oMf[fid]
            np.testing.assert_allclose(omf[k, :9], T.rotation.ravel(), rtol=0, atol=1e-14)
            np.testing.assert_allclose(omf[k, 9:], T.translation, rtol=0, atol=1e-14)
            J = pin.getFrameJacobian(model, data, fid, pin.LOCAL)
            np.testing.assert_allclose(jl[k], J, rtol=0, atol=1e-13 * np.abs(J).max())
        g = pin.computeGeneralizedGravity(model, data, q)
        np.testing.assert_allclose(pk.gravity, g, rtol=0, atol=1e-12 * np.abs(g).max())


@pytest.mark.parametrize(
    ("name", "method", "options"),
    [
        (BUILTIN, "exact", {}),
        (BUILTIN, "exact", {"posture_stiffness": 40.0, "internal_stiffness": 900.0}),
        (BUILTIN, "paper", {}),
        (TWO_WRISTS, "paper", {}),
        (TWO_WRISTS, "exact", {}),
        (TWO_WRISTS, "exact", {"posture_stiffness": 40.0, "internal_stiffness": 900.0}),
    ],
)
def test_compiled_tick_equals_the_library(name: str, method: str, options: dict[str, Any]) -> None:
    """update's K_j and τ = the library's at 10 seeded postures 0.03 rad around q_ref (the
    object's pose from the rigidly grasping right hand); on baxter-wall-two-wrists exact
    runs its least squares at every tick (13 free motions for 18 coordinates)."""
    ctl = SpatialController.from_scenario(name, method, **options)
    assert ctl._tick is not None
    _assert_ticks_equal(ctl, method, seed=7, n=10)
    assert ctl.lsq_ticks == (10 if (name, method) == (TWO_WRISTS, "exact") else 0)


@pytest.mark.parametrize("method", ["exact", "paper"])
def test_compiled_tick_with_the_kabsch_pose(method: str) -> None:
    """No rigid grasp: the compiled pose (Kabsch fit of the tips' points) = object_pose_at(q),
    and K_j and τ = the library's (exact: rank P N = 10 < 12, its least squares)."""
    ctl = SpatialController.from_scenario(_no_rigid_grasp(), method)
    assert ctl._tick is not None and ctl._tick.pack.ip[sl.I_SRIGID] == -1
    for q in _postures(ctl, seed=3, n=4):
        ctl.update(q, np.zeros(14))
        fast = ctl.object_pose  # the last tick's estimate: the compiled one
        pose = ctl.object_pose_at(q)
        np.testing.assert_allclose(fast.homogeneous, pose.homogeneous, rtol=0, atol=1e-13)
    _assert_ticks_equal(ctl, method, seed=4, n=6)


@pytest.mark.parametrize("name", [BUILTIN, TWO_WRISTS])
def test_settings_reach_the_compiled_tick(name: str) -> None:
    """After set_compliance, set_damping and set_reference the compiled tick still equals
    the library's (which reads the controller's settings); on two wrists C*'s change
    also reaches the least squares' scaling D."""
    ctl = SpatialController.from_scenario(name, "exact")
    ctl.set_compliance(object=[0.004, 0.003, 0.002, 0.02, 0.03, 0.01])
    ctl.set_damping(np.linspace(1.0, 3.0, 14))
    ctl.set_reference(ctl.q_ref + 0.01)
    _assert_ticks_equal(ctl, "exact", seed=9, n=3)
    q = ctl.q_ref
    np.testing.assert_allclose(
        ctl.update(q, np.zeros(14)), ctl.gravity_torque(q), rtol=0, atol=1e-12
    )


@pytest.mark.parametrize(
    "make",
    [
        lambda: SpatialController.from_scenario(BUILTIN, "paper", Z=np.zeros((14, 14))),
        lambda: SpatialController.from_scenario(BUILTIN, "exact", compiled=False),
        lambda: mpcc.Controller.from_scenario(BUILTIN, "exact", backend="reference"),
    ],
)
def test_the_library_path_where_asked_or_needed(make: Any) -> None:
    """paper with a Z, compiled=False or backend='reference': no compiled tick; update is
    the library's (bit for bit)."""
    ctl = make()
    assert isinstance(ctl, SpatialController) and ctl._tick is None
    ctl.set_safety(effort_limits=np.inf)
    q = _postures(ctl, seed=1, n=1)[0]
    _K, tau_ref = _library(ctl, q, np.zeros(14))
    np.testing.assert_array_equal(ctl.update(q, np.zeros(14)), tau_ref)


SHAPES = {
    BUILTIN: lambda: BUILTIN,
    TWO_WRISTS: lambda: TWO_WRISTS,
    "dual-panda-soft": _panda_soft_fingers,
}


@pytest.mark.parametrize("name", list(SHAPES))
@pytest.mark.parametrize("method", ["exact", "paper"])
def test_the_tick_writes_only_inside_its_arrays(name: str, method: str) -> None:
    """The kernels do not check bounds: run the tick on views of the pack's arrays followed
    by sentinels, which must survive (and K_j and τ equal the library's)."""
    ctl = SpatialController.from_scenario(SHAPES[name](), method)
    assert ctl._tick is not None
    pk = ctl._tick.pack
    ni, nf = len(pk.ip), len(pk.fp)
    ip_pad = np.full(ni + 64, -7, dtype=np.int64)
    fp_pad = np.full(nf + 1024, 1234.5)
    ip_pad[:ni], fp_pad[:nf] = pk.ip, pk.fp
    ip, fp = ip_pad[:ni], fp_pad[:nf]
    ip[I_METHOD] = ctl._tick.code
    m = ctl.n_joints
    for q in _postures(ctl, seed=5, n=3):
        tau = np.zeros(m)
        spatial_tick(ip, fp, q, np.zeros(m), tau)
        assert np.all(ip_pad[ni:] == -7) and np.all(fp_pad[nf:] == 1234.5)
        assert np.all(np.isfinite(tau))
    _assert_ticks_equal(ctl, method, seed=6, n=3)
