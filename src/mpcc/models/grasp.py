r"""The grasp of the object (the paper's §2.1, eqs. 1–5).

For contact k, with :math:`{}^oT_{tr,k}` the placement of its transmission frame in the
object frame:

* :math:`S_{ok}^T = \mathrm{Ad}({}^oT_{tr,k}^{-1})`, ``(l, l)``: the object's twist (at
  its origin, object axes) seen at the contact point in transmission axes;
* :math:`J_{ok}`, ``(l, m)``: the fingertip's twist at the contact point in transmission
  axes (zero columns for the other arm's joints);
* :math:`G_o = H S^T` (eq. 4) and :math:`\beta_o = H J_o` (eq. 5), stacked over the
  contacts, so that the grasp constraint (eq. 1) reads
  :math:`\beta_o\,d\theta = G_o\,dX_o`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from mpcc.models.contacts import ContactModel
from mpcc.models.robot import Robot
from mpcc.types import Matrix, Vector


@dataclass(frozen=True)
class Grasp:
    """One arm's contact with the object.

    Attributes:
        arm: Index of the arm (0 or 1).
        contact: Its contact model (H and l_c).
        placement: Transmission frame in the object frame.
        field: Where the grasp stands in the scenario (``"grasps[0]"``), for messages.
        friction: Friction coefficient μ (dimensionless), None for a contact without
            tangential friction.
        torsional_friction: Torsional coefficient μ_τ, m, None without torsion.
    """

    arm: int
    contact: ContactModel
    placement: pin.SE3
    field: str = "grasps"
    friction: float | None = None
    torsional_friction: float | None = None

    @property
    def point(self) -> Vector:
        """Contact point in the object frame, m."""
        return np.asarray(self.placement.translation).copy()

    def S_T(self, robot: Robot) -> Matrix:
        r""":math:`S_{ok}^T`, ``(l, l)``: object twist → contact twist (transmission axes)."""
        return robot.task.adjoint(self.placement.inverse())

    def world_placement(self, object_pose: pin.SE3) -> pin.SE3:
        """World placement of the transmission frame."""
        return object_pose * self.placement

    def tip_jacobian(self, robot: Robot, q: Vector, object_pose: pin.SE3) -> Matrix:
        r""":math:`J_{ok}`, ``(l, m)``: the tip's twist at the contact, transmission axes."""
        arm = robot.arms[self.arm]
        j_local = robot.jacobian(q, arm.tip, "local")
        tip_to_tr = self.world_placement(object_pose).inverse() * robot.placement(q, arm.tip)
        return robot.task.adjoint(tip_to_tr) @ j_local


def grasp_matrix(grasps: list[Grasp], robot: Robot) -> Matrix:
    """:math:`G_o = H S^T` (eq. 4), ``(l_c1 + l_c2, l)``."""
    return np.vstack([g.contact.H @ g.S_T(robot) for g in grasps])


def grasp_jacobian(grasps: list[Grasp], robot: Robot, q: Vector, object_pose: pin.SE3) -> Matrix:
    r""":math:`\beta_o = H J_o` (eq. 5), ``(l_c1 + l_c2, m)``."""
    return np.vstack([g.contact.H @ g.tip_jacobian(robot, q, object_pose) for g in grasps])
