"""Gravity on the spatial closed chain and its compensation (mpcc.models.gravity)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import mpcc
from mpcc.linalg import null_space
from mpcc.models.gravity import (
    arm_gravity,
    arm_gravity_derivative,
    gravity_compensation,
    gravity_vector,
)
from mpcc.solve import prepare

BUILTIN = "baxter-wall"


@pytest.fixture(scope="module")
def baxter():  # type: ignore[no-untyped-def]
    sc = mpcc.load_any_scenario(BUILTIN)
    system, closure, mats = prepare(sc)
    return sc, system, closure.q, mats


def test_gravity_vector_from_scenario(baxter) -> None:  # type: ignore[no-untyped-def]
    sc, system, _, _ = baxter
    np.testing.assert_allclose(gravity_vector(system.robot), sc.gravity, rtol=0, atol=0)


def test_arm_gravity_is_the_potential_gradient(baxter) -> None:  # type: ignore[no-untyped-def]
    """g(θ) = ∂U/∂θ with U Pinocchio's potential energy, by central differences."""
    _, system, q, _ = baxter
    robot = system.robot
    data = robot.model.createData()

    def U(x: np.ndarray) -> float:
        return float(pin.computePotentialEnergy(robot.model, data, robot.model_q(x)))

    h = 1e-6
    fd = np.array([(U(q + h * e) - U(q - h * e)) / (2 * h) for e in np.eye(len(q))])
    np.testing.assert_allclose(arm_gravity(robot, q), fd, rtol=0, atol=1e-6)


def test_arm_gravity_derivative_fd(baxter) -> None:  # type: ignore[no-untyped-def]
    _, system, q, _ = baxter
    robot = system.robot
    rng = np.random.default_rng(3)
    x = q + 0.1 * rng.standard_normal(len(q))
    h = 1e-6
    fd = np.column_stack(
        [
            (arm_gravity(robot, x + h * e) - arm_gravity(robot, x - h * e)) / (2 * h)
            for e in np.eye(len(q))
        ]
    )
    np.testing.assert_allclose(arm_gravity_derivative(robot, x), fd, rtol=0, atol=1e-6)


def test_compensation_balances_the_object(baxter) -> None:  # type: ignore[no-untyped-def]
    """G_oᵀ λ_o + w_g = 0, λ_o minimum-norm (no squeeze), τ_o = β_oᵀ λ_o."""
    sc, system, q, mats = baxter
    gc = gravity_compensation(system, mats, q, sc.object.mass)
    np.testing.assert_allclose(mats.G_o.T @ gc.contact_forces, -gc.weight, rtol=0, atol=1e-10)
    np.testing.assert_allclose(
        np.linalg.norm(gc.weight[:3]), sc.object.mass * 9.81, rtol=1e-12, atol=0
    )
    internal = null_space(mats.G_o.T)  # squeeze directions: λ_o has no part along them
    np.testing.assert_allclose(internal.T @ gc.contact_forces, 0.0, rtol=0, atol=1e-10)
    np.testing.assert_allclose(gc.tau_object, mats.beta_o.T @ gc.contact_forces, atol=1e-12)
    np.testing.assert_allclose(
        gc.torque(system.robot, q), arm_gravity(system.robot, q) + gc.tau_object, atol=0
    )


def test_arm_gravity_follows_the_scenario_joint_order() -> None:
    """Swapping the arms in the scenario permutes g(θ) accordingly."""
    sc = mpcc.load_any_scenario(BUILTIN)
    data = sc.model_dump()
    data["arms"] = data["arms"][::-1]
    data["grasps"] = data["grasps"][::-1]
    swapped = type(sc).model_validate(data)
    s1, c1, _ = prepare(sc)
    s2, c2, _ = prepare(swapped)
    g1, g2 = arm_gravity(s1.robot, c1.q), arm_gravity(s2.robot, c2.q)
    np.testing.assert_allclose(g2, np.r_[g1[7:], g1[:7]], rtol=0, atol=1e-9)
    assert np.abs(g1).max() > 1.0


def test_planar_robots_have_no_gravity() -> None:
    sc = mpcc.load_scenario("planar-collision-avoidance")
    system, closure, _ = prepare(sc)
    np.testing.assert_allclose(arm_gravity(system.robot, closure.q), 0.0, atol=0)
