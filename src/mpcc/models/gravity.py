r"""Gravity on the closed chain and the controller's gravity compensation.

The servo of a spatial scenario is the paper's spring (eq. 51) plus gravity compensation:

.. math::

   \tau = K_j(\theta_r - \theta) - B_j\dot\theta + g(\theta) + \tau_o,
   \qquad \tau_o = \beta_o(\theta_r)^T \lambda_o,\quad
   \lambda_o = -(G_o^T)^{+}\, w_g ,

* :math:`g(\theta)` ``(m,)`` N·m: the joint torques that hold the arms' own links (locked
  joints' bodies included) still, Pinocchio's generalized gravity, evaluated at the
  *current* posture every tick, so the arms' weight does no work and adds no stiffness;
* :math:`\tau_o` ``(m,)`` N·m: a constant feed-forward computed once at the reference
  posture θ_r. It makes the arms push on the object with the contact forces
  :math:`\lambda_o` ``(L,)`` (transmission axes, arm on object) that carry the object's
  weight :math:`w_g = [m_o R_o^T g;\ 0]` (object frame, at its centre of mass = the object
  frame's origin), minimum-norm, i.e. without squeeze. With it, θ_r and the object at
  rest is an equilibrium of the loaded chain: :math:`G_o^T\lambda_o + w_g = 0` and each
  arm's joint torques balance :math:`\beta_o^T\lambda_o`.

Away from θ_r the object's weight and these forces are a load on the chain whose
geometric stiffness the load-aware synthesis accounts for (the arms' weight is cancelled
exactly by g(θ) and contributes none).

Gravity is a scenario's ``gravity`` vector (m/s², world axes) for spatial scenarios and
zero for planar ones (a horizontal plane, as in the paper).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from mpcc.models.robot import Robot
from mpcc.models.system import ChainMatrices, DualArmSystem
from mpcc.types import Matrix, Vector


def set_gravity(robot: Robot, g: Vector) -> None:
    """Set the robot model's gravitational acceleration ``g`` ``(3,)`` m/s², world axes."""
    robot.model.gravity = pin.Motion(np.asarray(g, dtype=float), np.zeros(3))


def gravity_vector(robot: Robot) -> Vector:
    """The robot model's gravitational acceleration ``(3,)``, m/s², world axes."""
    return np.asarray(robot.model.gravity.linear, dtype=float).copy()


def _robot_order(robot: Robot, v: np.ndarray) -> np.ndarray:
    """A model-order velocity-space array (first axis, or both for a matrix) in robot order."""
    if robot.order is None:
        return v
    if v.ndim == 1:
        return v[robot.order]
    return v[np.ix_(robot.order, robot.order)]


def arm_gravity(robot: Robot, q: Vector, data: pin.Data | None = None) -> Vector:
    """g(θ) ``(m,)``, N·m: the joint torques holding the arms' links still at ``q`` (rad).

    Args:
        data: A Pinocchio data object of ``robot.model`` to compute in (a controller's own,
            reused at every tick: creating one costs ~25 µs on Baxter); a fresh one if None.
    """
    data = robot.model.createData() if data is None else data
    tau = pin.computeGeneralizedGravity(robot.model, data, robot.model_q(np.asarray(q, float)))
    return np.asarray(_robot_order(robot, np.asarray(tau)), dtype=float).copy()


def arm_gravity_derivative(robot: Robot, q: Vector) -> Matrix:
    """∂g/∂θ ``(m, m)``, N·m/rad, at ``q`` (rad): minus the arms' gravity stiffness."""
    data = robot.model.createData()
    dg = pin.computeGeneralizedGravityDerivatives(
        robot.model, data, robot.model_q(np.asarray(q, float))
    )
    return np.asarray(_robot_order(robot, np.asarray(dg)), dtype=float).copy()


def object_weight(system: DualArmSystem, mass: float) -> Vector:
    """The object's gravity wrench ``(6,)`` [N; N·m] at its origin, object axes."""
    R = np.asarray(system.object_pose.rotation)
    return np.r_[R.T @ (mass * gravity_vector(system.robot)), np.zeros(3)]


@dataclass(frozen=True)
class GravityCompensation:
    """The controller's gravity terms at a reference posture.

    Attributes:
        q_ref: θ_r ``(m,)``, rad.
        tau_object: τ_o ``(m,)``, N·m, the constant feed-forward carrying the object.
        contact_forces: λ_o ``(L,)``, the forces (N) and moments (N·m) the arms exert on
            the object along the transmission axes at θ_r.
        weight: The object's weight wrench at its origin, object axes ``(6,)``.
    """

    q_ref: Vector
    tau_object: Vector
    contact_forces: Vector
    weight: Vector

    def torque(self, robot: Robot, q: Vector) -> Vector:
        """g(θ) + τ_o ``(m,)``, N·m, at the current posture ``q`` (rad)."""
        return arm_gravity(robot, q) + self.tau_object


def gravity_compensation(
    system: DualArmSystem, mats: ChainMatrices, q_ref: Vector, object_mass: float
) -> GravityCompensation:
    """The gravity compensation of a closed chain at θ_r = ``q_ref`` (rad).

    Args:
        system: The closed system (its robot's model carries the gravity vector).
        mats: The chain's matrices at ``q_ref``.
        object_mass: kg.
    """
    w = object_weight(system, object_mass)
    lam = -np.linalg.pinv(mats.G_o.T) @ w
    return GravityCompensation(
        q_ref=np.asarray(q_ref, dtype=float).copy(),
        tau_object=mats.beta_o.T @ lam,
        contact_forces=lam,
        weight=w,
    )
