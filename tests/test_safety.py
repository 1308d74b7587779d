"""A controller that fails safe (mpcc.control.safety), for the planar Controller (compiled
and NumPy ticks) and the SpatialController: non-finite measurements, the hold torque,
effort limits, K_j jumps and rank drops, finite bounded torques at singular postures."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import mpcc
from mpcc.control import SpatialController
from mpcc.control import kernels as kn
from mpcc.control.safety import (
    hold_torque,
    model_effort_limits,
    relative_jump,
    saturate,
)
from mpcc.errors import MeasurementError, MethodError
from mpcc.models.gravity import arm_gravity

PLANAR = "planar-collision-avoidance"
SPATIAL = "baxter-wall"


@pytest.fixture(scope="module")
def planar() -> dict[str, mpcc.Controller]:
    out = {}
    for method, backend in (("exact", "numba"), ("paper", "numba"), ("exact", "numpy")):
        ctl = mpcc.Controller.from_scenario(PLANAR, method, backend=backend)
        assert isinstance(ctl, mpcc.Controller)
        out[f"{method}-{backend}"] = ctl
    return out


@pytest.fixture(scope="module")
def spatial() -> dict[str, SpatialController]:
    return {m: SpatialController.from_scenario(SPATIAL, m) for m in ("exact", "paper")}


def _fresh(ctl: Any) -> Any:
    """The controller with default safety settings and zeroed counters."""
    ctl.set_safety(
        on_bad_measurement="raise",
        effort_limits=model_effort_limits(ctl.robot.model.effortLimit, ctl.n_joints),
        jump_threshold=0.25,
    )
    ctl.update(ctl.q_ref, np.zeros(ctl.n_joints))
    ctl.reset_status()
    return ctl


ALL = ["exact-numba", "paper-numba", "exact-numpy", "spatial-exact", "spatial-paper"]


def _get(planar: Any, spatial: Any, name: str) -> Any:
    return _fresh(spatial[name[8:]] if name.startswith("spatial-") else planar[name])


# -- the shared functions ---------------------------------------------------------------
@given(
    st.lists(st.floats(-1e3, 1e3), min_size=6, max_size=6),
    st.lists(st.floats(-1e2, 1e2), min_size=6, max_size=6),
    st.lists(st.floats(0.5, 80.0), min_size=6, max_size=6),
)
def test_saturate_cuts_the_servo_part_first(tau: list[float], ff: list[float], lim: list[float]):
    """Within ± the limits; unchanged where it fits; where the feed-forward fits, the
    clipped τ lies between it and the unclipped τ (only the servo part was cut); where it
    does not, τ is the limit on τ's side and the cut is reported."""
    t, f, L = np.array(tau), np.array(ff), np.array(lim)
    s = saturate(t, L, f)
    assert np.all(np.abs(s.tau) <= L)
    np.testing.assert_array_equal(s.tau[~s.mask], t[~s.mask])
    np.testing.assert_array_equal(s.mask, np.abs(t) > L)
    fits = np.abs(f) <= L
    lo, hi = np.minimum(f, t), np.maximum(f, t)
    sel = s.mask & fits
    assert np.all((s.tau[sel] >= lo[sel] - 1e-12) & (s.tau[sel] <= hi[sel] + 1e-12))
    np.testing.assert_array_equal(s.tau[s.mask], np.sign(t[s.mask]) * L[s.mask])
    assert s.feedforward_cut == bool(np.any(~fits & s.mask))


def test_hold_torque_and_jump_in_closed_form() -> None:
    B = np.array([[2.0, 0.5], [0.5, 3.0]])
    dq = np.array([np.nan, 0.4])
    np.testing.assert_allclose(hold_torque(B, dq), [-0.2, -1.2], rtol=0, atol=1e-15)
    np.testing.assert_allclose(hold_torque(B, dq, np.array([1.0, 2.0])), [0.8, 0.8], atol=1e-15)
    K0, K1 = np.diag([3.0, 4.0]), np.diag([3.0, 9.0])
    assert relative_jump(K0, K1) == pytest.approx(1.0, abs=1e-15)  # |diag(0, 5)| / |diag(3, 4)|
    np.testing.assert_array_equal(
        model_effort_limits([1.79769313e308, 0.0, 12.5, np.inf], 4), [np.inf, np.inf, 12.5, np.inf]
    )


# -- non-finite measurements -----------------------------------------------------------
@pytest.mark.parametrize("name", ALL)
@pytest.mark.parametrize(("which", "bad"), [("q", np.nan), ("dq", np.inf), ("q", -np.inf)])
def test_non_finite_measurement_raises_naming_the_joint(
    planar: Any, spatial: Any, name: str, which: str, bad: float
) -> None:
    ctl = _get(planar, spatial, name)
    q, dq = ctl.q_ref.copy(), np.zeros(ctl.n_joints)
    j = ctl.n_joints - 2
    (q if which == "q" else dq)[j] = bad
    with pytest.raises(MeasurementError) as err:
        ctl.update(q, dq)
    assert err.value.field == which and ctl.joints[j] in str(err.value)
    assert isinstance(err.value, MethodError) and "\n" not in str(err.value)
    if which == "q":
        with pytest.raises(MeasurementError, match=ctl.joints[j]):
            ctl.stiffness(q)


@pytest.mark.parametrize("name", ALL)
def test_hold_mode_damps_and_compensates_gravity_only(planar: Any, spatial: Any, name: str) -> None:
    """Hold: τ = g(q̃) + τ_o − B_j dq̃ (q̃: the last finite q where q is not finite; dq̃:
    dq with non-finite entries 0), computed independently here; never the last torque;
    flagged until the next finite tick."""
    ctl = _get(planar, spatial, name)
    ctl.set_safety(on_bad_measurement="hold", effort_limits=np.inf)
    m = ctl.n_joints
    rng = np.random.default_rng(3)
    q_good = ctl.q_ref + 0.01 * rng.standard_normal(m)
    last = ctl.update(q_good, np.zeros(m)).copy()
    q, dq = q_good + 0.02, 0.05 * rng.standard_normal(m)
    q[1], dq[2] = np.nan, np.inf
    tau = ctl.update(q, dq)
    dq_t = dq.copy()
    dq_t[2] = 0.0
    expected = -ctl.B_j @ dq_t
    if isinstance(ctl, SpatialController):
        q_t = q.copy()
        q_t[1] = q_good[1]
        expected += arm_gravity(ctl.robot, q_t) + ctl.tau_object
    np.testing.assert_allclose(tau, expected, rtol=0, atol=1e-12 * (1 + np.abs(expected).max()))
    assert np.all(np.isfinite(tau)) and not np.allclose(tau, last)
    assert ctl.holding and ctl.status.hold_ticks == 1 and ctl.last_status == kn.BAD_INPUT
    ctl.update(q_good, np.zeros(m))
    assert not ctl.holding and ctl.last_status == kn.OK


# -- effort limits ---------------------------------------------------------------------
@pytest.mark.parametrize("name", ALL)
def test_effort_limits_clip_and_count(planar: Any, spatial: Any, name: str) -> None:
    """τ with limits = clip(τ without, ±L) where the feed-forward fits (everywhere here);
    the per-joint counts add the last tick's mask."""
    ctl = _get(planar, spatial, name)
    m = ctl.n_joints
    rng = np.random.default_rng(11)
    qs = [ctl.q_ref + 0.02 * rng.standard_normal(m) for _ in range(3)]
    dqs = [0.2 * rng.standard_normal(m) for _ in range(3)]
    ctl.set_safety(effort_limits=np.inf)
    free = [ctl.update(q, dq).copy() for q, dq in zip(qs, dqs, strict=True)]
    ff = np.abs(ctl.gravity_torque(ctl.q_ref)).max()
    L = np.full(m, max(ff * 1.5, 0.3 * float(np.median(np.abs(free)))))
    L[0] = 1e9  # one joint without saturation
    ctl.set_safety(effort_limits=L)
    ctl.reset_status()
    counts = np.zeros(m, dtype=int)
    for q, dq, t_free in zip(qs, dqs, free, strict=True):
        tau = ctl.update(q, dq)
        np.testing.assert_allclose(tau, np.clip(t_free, -L, L), rtol=0, atol=1e-9)
        mask = np.abs(t_free) > L
        np.testing.assert_array_equal(ctl.status.saturated_last, mask)
        counts += mask
    np.testing.assert_array_equal(ctl.saturated, counts)
    assert counts.sum() > 0 and counts[0] == 0
    np.testing.assert_array_equal(ctl.effort_limits, L)


def test_spatial_default_limits_are_the_urdfs(spatial: Any) -> None:
    ctl = _fresh(spatial["exact"])
    np.testing.assert_array_equal(ctl.effort_limits, ctl.robot.model.effortLimit)
    tau = ctl.update(ctl.q_ref + 0.05, np.ones(ctl.n_joints))
    assert np.all(np.abs(tau) <= ctl.robot.model.effortLimit) and ctl.saturated.sum() > 0


def test_spatial_keeps_the_feedforward_when_the_servo_is_cut(spatial: Any) -> None:
    """A limit below |g + τ_o| at one joint (near q_ref, where the servo part is small):
    that joint gives the limit on the feed-forward's side, the cut is counted; the other
    joints are untouched."""
    ctl = _fresh(spatial["exact"])
    m = ctl.n_joints
    q = ctl.q_ref + 0.002
    dq = np.zeros(m)
    ctl.set_safety(effort_limits=np.inf)
    free = ctl.update(q, dq).copy()
    ff = ctl.gravity_torque(q)
    j = int(np.argmax(np.abs(ff)))
    L = np.full(m, np.inf)
    L[j] = 0.5 * abs(ff[j])
    ctl.set_safety(effort_limits=L)
    tau = ctl.update(q, dq)
    assert tau[j] == pytest.approx(np.sign(ff[j]) * L[j], abs=1e-12)
    np.testing.assert_allclose(np.delete(tau, j), np.delete(free, j), rtol=0, atol=1e-12)
    assert ctl.status.feedforward_cuts == 1 and ctl.saturated[j] == 1


def test_bad_safety_settings_are_refused(planar: Any) -> None:
    ctl = planar["exact-numba"]
    for kw, fld in (
        ({"on_bad_measurement": "ignore"}, "on_bad_measurement"),
        ({"effort_limits": [1.0, 2.0]}, "effort_limits"),
        ({"effort_limits": -1.0}, "effort_limits"),
        ({"jump_threshold": -0.1}, "jump_threshold"),
    ):
        with pytest.raises(MethodError) as err:
            ctl.set_safety(**kw)
        assert err.value.field == fld


# -- K_j jumps and rank drops ----------------------------------------------------------
@pytest.mark.parametrize("name", ALL)
def test_stiffness_jump_is_reported(planar: Any, spatial: Any, name: str) -> None:
    """C* ten times stiffer between two ticks at one posture: K_j's relative change,
    computed here from the two K_j, is reported and counted above the threshold."""
    ctl = _get(planar, spatial, name)
    q, dq = ctl.q_ref + 0.001, np.zeros(ctl.n_joints)
    C0 = ctl.C_star
    ctl.update(q, dq)
    K0 = ctl.K_j
    ctl.set_compliance(0.1 * C0)
    try:
        ctl.update(q, dq)
        K1 = ctl.K_j
        jump = relative_jump(K0, K1)
        assert jump > 1.0
        assert ctl.status.stiffness_jump == pytest.approx(jump, rel=1e-9)
        assert ctl.status.stiffness_jumps == 1
        ctl.update(q, dq)  # the same K_j again: no jump
        assert ctl.status.stiffness_jump < 1e-9 and ctl.status.stiffness_jumps == 1
    finally:
        ctl.set_compliance(C0)


@pytest.mark.parametrize("name", ["exact-numba", "paper-numba", "exact-numpy"])
def test_planar_rank_drop_at_straight_arms(planar: Any, name: str) -> None:
    """Both arms straight (every joint but the first at 0): β loses rank; exact answers
    by its least squares (a positive-definite K_j of the point map's lower rank), paper's
    rank of β falls; both report the drop and keep finite torques."""
    ctl = _get(planar, {}, name)
    q = ctl.q_ref.copy()
    q[1:5], q[6:10] = 0.0, 0.0
    tau = ctl.update(q, np.zeros(ctl.n_joints))
    s = ctl.status
    assert np.all(np.isfinite(tau)) and s.rank_drops == 1
    assert s.rank < s.reference_rank
    if name.startswith("exact"):
        assert ctl.last_status == kn.NOT_REALISABLE and ctl.lsq_ticks == 1
        assert np.all(np.isfinite(ctl.K_j)) and np.linalg.eigvalsh(ctl.K_j).min() > 0


# -- finite, bounded output at random and singular postures ----------------------------
def _singular(kind: int, m1: int, m: int, base: np.ndarray) -> np.ndarray:
    """Deliberately singular postures: 0 straight arms, 1 one arm folded back (joint at π),
    2 every joint 0 (aligned axes), else the random posture itself."""
    q = base.copy()
    if kind == 0:
        q[1:m1], q[m1 + 1 :] = 0.0, 0.0
    elif kind == 1:
        q[1:m1] = 0.0
        q[2] = np.pi
    elif kind == 2:
        q[:] = 0.0
    return q


@settings(max_examples=40)
@given(
    st.sampled_from(["exact-numba", "paper-numba"]),
    st.integers(0, 3),
    st.lists(st.floats(-np.pi, np.pi), min_size=10, max_size=10),
    st.lists(st.floats(-5.0, 5.0), min_size=10, max_size=10),
)
def test_planar_output_is_finite_and_bounded(
    planar_ctls: Any, name: str, kind: int, qs: list[float], dqs: list[float]
) -> None:
    ctl = planar_ctls[name]
    q = _singular(kind, 5, 10, np.array(qs))
    tau = ctl.update(q, np.array(dqs))
    assert np.all(np.isfinite(tau)) and np.all(np.abs(tau) <= 50.0)
    assert np.all(np.isfinite(ctl.K_j))


@settings(max_examples=8)
@given(
    st.sampled_from(["exact", "paper"]),
    st.integers(0, 3),
    st.lists(st.floats(-0.6, 0.6), min_size=14, max_size=14),
)
def test_spatial_output_is_finite_and_bounded(
    spatial_ctls: Any, method: str, kind: int, dqs: list[float]
) -> None:
    """Baxter: straight arms (every joint 0 but the shoulders), an elbow folded, all
    joints 0 (the shoulder, elbow and wrist roll axes aligned), or near q_ref."""
    ctl = spatial_ctls[method]
    rng = np.random.default_rng(kind)
    base = ctl.q_ref + 0.05 * rng.standard_normal(14)
    q = base.copy()
    if kind == 0:
        q[2:7], q[9:14] = 0.0, 0.0
    elif kind == 1:
        q[3] = 2.5  # left elbow folded
    elif kind == 2:
        q[:] = 0.0
    tau = ctl.update(q, np.array(dqs))
    L = ctl.robot.model.effortLimit
    assert np.all(np.isfinite(tau)) and np.all(np.abs(tau) <= L)
    assert np.all(np.isfinite(ctl.K_j))


@pytest.fixture(scope="module")
def planar_ctls(planar: Any) -> Any:
    for name in ("exact-numba", "paper-numba"):
        _fresh(planar[name]).set_safety(effort_limits=50.0)
    return planar


@pytest.fixture(scope="module")
def spatial_ctls(spatial: Any) -> Any:
    for ctl in spatial.values():
        _fresh(ctl)
    return spatial


def test_planar_effort_limits_from_the_scenario() -> None:
    """``arms[k].links[i].effort_limit`` (N·m, optional) sets joint i's limit; a bad one
    is refused naming the field."""
    data = mpcc.load_scenario(PLANAR).model_dump()
    data["arms"][1]["links"][2]["effort_limit"] = 3.5
    ctl = mpcc.Controller.from_scenario(mpcc.scenario_from_dict(data))
    expected = np.full(ctl.n_joints, np.inf)
    expected[5 + 2] = 3.5
    np.testing.assert_array_equal(ctl.effort_limits, expected)
    tau = ctl.update(ctl.q_ref + 0.05, np.zeros(ctl.n_joints))
    assert abs(tau[7]) == pytest.approx(3.5) and ctl.saturated[7] == 1
    data["arms"][1]["links"][2]["effort_limit"] = -1.0
    with pytest.raises(mpcc.ScenarioError, match=r"arms\[1\]\.links\[2\]\.effort_limit"):
        mpcc.scenario_from_dict(data)


@pytest.mark.parametrize("name", ALL)
def test_stiffness_filter_is_first_order(planar: Any, spatial: Any, name: str) -> None:
    """A step in C* at a fixed posture: after n ticks τ uses
    K_f = K_1 + (K_0 − K_1)(1 − α)^n, α = 1 − exp(−Δt/T) (the closed form of the filter),
    while K_j is the method's K_1 at once and the jump is reported on it."""
    ctl = _get(planar, spatial, name)
    m = ctl.n_joints
    q, dq = ctl.q_ref + 0.001, 0.01 * np.ones(m)
    ctl.set_safety(effort_limits=np.inf)
    ctl.update(q, dq)
    K0 = ctl.K_j
    T, dt = 0.02, 0.004
    ctl.set_safety(filter_time_constant=T, tick_period=dt)
    C0 = ctl.C_star
    ctl.set_compliance(0.25 * C0)
    try:
        alpha = 1.0 - np.exp(-dt / T)
        for n in range(1, 6):
            tau = ctl.update(q, dq)
            K1 = ctl.K_j
            Kf = K1 + (K0 - K1) * (1.0 - alpha) ** n
            np.testing.assert_allclose(ctl.K_servo, Kf, rtol=0, atol=1e-9 * np.abs(K1).max())
            expected = Kf @ (ctl.q_ref - q) - ctl.B_j @ dq + ctl.gravity_torque(q)
            np.testing.assert_allclose(tau, expected, rtol=0, atol=1e-9 * np.abs(expected).max())
        assert ctl.status.stiffness_jumps == 1
        ctl.stiffness(q)  # a query does not advance the filter
        np.testing.assert_allclose(ctl.K_servo, Kf, rtol=0, atol=1e-9 * np.abs(K1).max())
    finally:
        ctl.set_compliance(C0)
        ctl.set_safety(filter_time_constant=0.0)
    np.testing.assert_array_equal(ctl.K_servo, ctl.K_j)


def test_bad_filter_settings_are_refused(planar: Any) -> None:
    ctl = planar["exact-numba"]
    for kw, fld in (
        ({"filter_time_constant": -1.0}, "filter_time_constant"),
        ({"filter_time_constant": np.inf}, "filter_time_constant"),
        ({"tick_period": 0.0}, "tick_period"),
    ):
        with pytest.raises(MethodError) as err:
            ctl.set_safety(**kw)
        assert err.value.field == fld
