"""The energy that stiffness changes inject and the energy tank (mpcc.control.tank), for
both controllers: closed forms at a fixed deflection, the passivity bound on an exactly
integrated sampled servo, and outputs unchanged to the bit without the tank."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
import scipy.linalg
from hypothesis import given, settings
from hypothesis import strategies as st

import mpcc
from mpcc.control import SpatialController
from mpcc.control.tank import EnergyTank, make_tank
from mpcc.errors import MethodError

PLANAR = "planar-collision-avoidance"
SPATIAL = "baxter-wall"


def _planar(backend: str = "numba", method: str = "exact") -> mpcc.Controller:
    ctl = mpcc.Controller.from_scenario(PLANAR, method, backend=backend)
    assert isinstance(ctl, mpcc.Controller)
    return ctl


def _make(kind: str) -> Any:
    if kind.startswith("spatial"):
        return SpatialController.from_scenario(SPATIAL, "exact", compiled=kind == "spatial")
    method, backend = kind.split("-")
    ctl = _planar(backend, method)
    ctl.set_safety(effort_limits=2.0)  # N·m: some joints clip at these postures
    return ctl


def _ticks(ctl: Any, n: int = 25, seed: int = 3) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    m = ctl.n_joints
    taus, Ks = [], []
    for k in range(n):
        q = ctl.q_ref + 0.03 * rng.standard_normal(m)
        dq = 0.5 * rng.standard_normal(m)
        if k == n // 2:  # a change of C* mid-run
            ctl.set_compliance(ctl.C_star * 0.7)
        taus.append(ctl.update(q, dq).copy())
        Ks.append(ctl.K_servo)
    return np.array(taus), np.array(Ks)


@pytest.mark.parametrize(
    "kind", ["exact-numba", "paper-numba", "exact-numpy", "spatial", "spatial-library"]
)
def test_account_and_an_ample_tank_leave_tau_bit_identical(kind: str) -> None:
    """τ, K_j, K_servo and the safety counters at seeded postures (some joints clipped):
    the same to the bit with the account off (the default), ``account`` and a tank that
    never runs dry (every change applied whole)."""
    ref = _make(kind)
    tau0, K0 = _ticks(ref)
    if kind != "spatial-library":
        assert ref.status.saturated.sum() > 0  # the clip path is exercised
    for mode in ("account", "on"):
        ctl = _make(kind)
        ctl.set_tank(mode, initial_energy=1e9, max_energy=1e9)
        tau, K = _ticks(ctl)
        assert np.array_equal(tau, tau0) and np.array_equal(K, K0)
        assert np.array_equal(ctl.K_j, ref.K_j)
        a, b = ctl.status, ref.status
        assert np.array_equal(a.saturated, b.saturated)
        assert np.array_equal(a.saturated_last, b.saturated_last)
        assert (a.feedforward_cuts, a.stiffness_jumps) == (b.feedforward_cuts, b.stiffness_jumps)
        assert ctl.energy.ticks == 25 and ctl.energy.limited_ticks == 0
    assert np.isnan(ref.tank_energy) and ref.energy.mode == "off"


def test_filtered_tick_bit_identical_with_the_account() -> None:
    ref, ctl = _planar(), _planar()
    for c in (ref, ctl):
        c.set_safety(filter_time_constant=0.01, tick_period=1e-3)
    ctl.set_tank("account")
    tau0, K0 = _ticks(ref)
    tau, K = _ticks(ctl)
    assert np.array_equal(tau, tau0) and np.array_equal(K, K0)


@pytest.mark.parametrize("kind", ["numba", "numpy", "spatial"])
def test_a_change_at_a_fixed_deflection_costs_half_eT_dK_e(kind: str) -> None:
    """At rest (dq = 0) at a fixed q ≠ q_ref: a C* change costs ½ eᵀ(K₂ − K₁)e; with a
    tank holding a third of it, K_a = K₁ + (T/ΔE)(K₂ − K₁) and the tank is empty; the
    change back releases energy into the tank."""
    ctl = SpatialController.from_scenario(SPATIAL) if kind == "spatial" else _planar(kind)
    rng = np.random.default_rng(0)
    q = ctl.q_ref + 0.02 * rng.standard_normal(ctl.n_joints)
    dq = np.zeros(ctl.n_joints)
    e = ctl.q_ref - q
    ctl.update(q, dq)
    K1, C1 = ctl.K_j, ctl.C_star
    other = SpatialController.from_scenario(SPATIAL) if kind == "spatial" else _planar(kind)
    other.set_compliance(C1 * 0.5)  # twice as stiff
    other.update(q, dq)
    K2 = other.K_j
    dE = 0.5 * e @ (K2 - K1) @ e
    assert dE > 0
    ctl.set_tank("on", initial_energy=dE / 3, max_energy=dE)  # from K_servo = K₁
    ctl.set_compliance(C1 * 0.5)
    ctl.update(q, dq)
    np.testing.assert_allclose(
        ctl.K_servo, K1 + (K2 - K1) / 3, rtol=1e-12, atol=1e-12 * np.abs(K2).max()
    )
    assert ctl.tank_energy == pytest.approx(0.0, abs=1e-15)
    assert ctl.energy.limited_ticks == 1
    np.testing.assert_allclose(ctl.energy.injected, dE / 3, rtol=1e-12)
    assert ctl.energy.dissipated == 0.0  # no motion
    ctl.set_compliance(C1)
    ctl.update(q, dq)  # back to K₁: releases what was paid
    np.testing.assert_allclose(ctl.K_servo, K1, rtol=1e-12, atol=1e-12 * np.abs(K2).max())
    np.testing.assert_allclose(ctl.tank_energy, dE / 3, rtol=1e-9)
    np.testing.assert_allclose(ctl.energy.injected, 0.0, atol=1e-12 * dE)


@pytest.mark.parametrize("kind", ["numba", "spatial"])
def test_tank_torque_is_the_servo_law_with_its_stiffness(kind: str) -> None:
    """With the tank gating, τ = K_a e − B_j dq (+ g(q) + τ_o): the plain τ plus
    (K_a − K_j) e."""
    plain = SpatialController.from_scenario(SPATIAL) if kind == "spatial" else _planar(kind)
    ctl = SpatialController.from_scenario(SPATIAL) if kind == "spatial" else _planar(kind)
    for c in (plain, ctl):
        c.set_safety(effort_limits=np.inf)
    ctl.set_tank("on", initial_energy=0.0, max_energy=1.0)
    rng = np.random.default_rng(5)
    for _ in range(5):
        q = ctl.q_ref + 0.02 * rng.standard_normal(ctl.n_joints)
        dq = 0.1 * rng.standard_normal(ctl.n_joints)
        tau = ctl.update(q, dq)
        tau_plain = plain.update(q, dq)
        np.testing.assert_array_equal(ctl.K_j, plain.K_j)
        expected = tau_plain + (ctl.K_servo - plain.K_j) @ (ctl.q_ref - q)
        np.testing.assert_allclose(tau, expected, rtol=1e-12, atol=1e-9 * np.abs(tau).max())
    assert ctl.energy.limited_ticks > 0


def _spd(rng: np.random.Generator, n: int, scale: float) -> np.ndarray:
    A = rng.standard_normal((n, n))
    return scale * (A @ A.T / n + 0.1 * np.eye(n))


@settings(max_examples=40, deadline=None, derandomize=True)
@given(
    n=st.integers(1, 4),
    seed=st.integers(0, 10**6),
    depth=st.floats(0.0, 0.9),
    zeta=st.floats(0.0, 0.3),
    limit=st.sampled_from([np.inf, 0.5]),
    fraction=st.sampled_from([1.0, 0.5, 0.0]),
)
def test_tank_bounds_the_energy_of_an_exactly_integrated_sampled_servo(
    n: int, seed: int, depth: float, zeta: float, limit: float, fraction: float
) -> None:
    """Free masses M under the zero-order-held servo τ_k = clip(K_a e_k − B v_k),
    integrated exactly (constant force over a period: ΔE_kin = τᵀΔx): with ``account``,
    H = E_kin + ½eᵀK_a e obeys H_k − H_0 = injected − dissipated to rounding; with the
    tank on (any fraction of the fill fed back, the tank capped), H + T never exceeds
    H_0 + T(0)."""
    rng = np.random.default_rng(seed)
    M = np.diag(rng.uniform(0.5, 2.0, n))
    K0 = _spd(rng, n, 100.0)
    w = float(np.sqrt(scipy.linalg.eigh(K0, M, eigvals_only=True).min()))
    B = 2 * zeta * w * M
    dt = 1e-3
    x0, v0 = 0.05 * rng.standard_normal(n), rng.standard_normal(n)
    for mode in ("account", "on"):
        tank = make_tank(K0, mode, 0.01, 0.01, fraction)
        assert isinstance(tank, EnergyTank)
        x, v = x0.copy(), v0.copy()
        H0 = 0.5 * v @ M @ v + 0.5 * x @ K0 @ x
        scale = H0 + 0.01
        for k in range(600):
            e = -x
            K_target = K0 * (1 + depth * np.sin(2 * w * k * dt))
            K_a = tank.step(K_target, x, e)
            tau = np.clip(K_a @ e - B @ v, -limit, limit)
            tank.delivered(tau)
            H = 0.5 * v @ M @ v + 0.5 * e @ K_a @ e
            if mode == "account":
                assert abs(H - H0 - (tank.injected - tank.dissipated)) <= 1e-9 * scale
            else:
                assert H + tank.level <= H0 + 0.01 + 1e-9 * scale
                assert tank.level <= 0.01
            a = np.linalg.solve(M, tau)
            x, v = x + v * dt + 0.5 * a * dt**2, v + a * dt


def test_bad_tank_settings_are_refused() -> None:
    ctl = _planar()
    cases = [
        ({"mode": "maybe"}, "mode"),
        ({"max_energy": 0.0}, "max_energy"),
        ({"initial_energy": 2.0, "max_energy": 1.0}, "initial_energy"),
        ({"initial_energy": -1.0}, "initial_energy"),
        ({"max_energy": np.inf}, "initial_energy"),
        ({"dissipation_fraction": 1.5}, "dissipation_fraction"),
    ]
    for kwargs, field in cases:
        with pytest.raises(MethodError, match=f"^{field}: ") as info:
            ctl.set_tank(**kwargs)
        assert info.value.field == field and "\n" not in str(info.value)
    assert ctl.energy.mode == "off"  # a refused setting starts nothing


def test_held_tick_is_outside_the_account() -> None:
    ctl = _planar()
    ctl.set_safety(on_bad_measurement="hold")
    ctl.set_tank("on")
    q, dq = ctl.q_ref + 0.01, np.zeros(ctl.n_joints)
    ctl.update(q, dq)
    level = ctl.tank_energy
    bad = q.copy()
    bad[0] = np.nan
    ctl.update(bad, dq)
    assert ctl.holding and ctl.tank_energy == level and ctl.energy.ticks == 1
    ctl.update(q + 0.05, dq)  # no fill from the held period's jump
    assert ctl.energy.dissipated == 0.0
