r"""Virtual objects: points on the links whose compliance is controlled (the paper's §2.2).

A virtual object i sits on link j of arm a. The paper sees it as a point object held by a
*virtual dual-arm robot* with rigid virtual grasps (:math:`S_{vi} = [I_l\ I_l]`,
:math:`H_{vi} = I_{2l}`, eqs. 13–14):

* virtual arm 1 is arm a's joints 1..j: :math:`J_{vi1} = J_{vo}`, the twist Jacobian of the
  point in its own frame;
* virtual arm 2 reaches the same point the long way: arm b, the object (a virtual link),
  the contact of arm a, then arm a's distal joints j+1..m_a backwards.

The paper's eq. 20 writes virtual arm 2 for a point on arm 1 only and leaves its motion at arm
1's fingertip. The corrected form, for a point on either arm, moves it to the point
(see ``docs/derivations.md``):

.. math::

   J_{vi2} = \mathrm{Ad}_{vo \leftarrow tr,a}\left[
     H_a^T H_a\, S_a^T (S_b^T)^{-1} H_b^T H_b\, J_{ob}
     \;-\; J_{oa}^{\mathrm{distal}} \right]

where :math:`J_{oa}^{\mathrm{distal}}` is arm a's tip Jacobian (transmission axes) with
only the columns of joints j+1..m_a kept. With rigid grasps and a closed chain both
virtual arms give the point the same motion, :math:`J_{vi1}\,d\theta = J_{vi2}\,d\theta`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from mpcc.models.grasp import Grasp
from mpcc.models.robot import Robot
from mpcc.types import Matrix, Vector


def virtual_object_frame(name: str) -> str:
    """Name of the Pinocchio frame of virtual object ``name``."""
    return f"vo/{name}"


@dataclass(frozen=True)
class VirtualObject:
    """A controlled point on a link.

    Attributes:
        name: The scenario's name for it.
        arm: Index of the arm it lies on.
        link: 1-based link index.
        frame: Pinocchio frame name (origin at the point; planar: x along the link).
    """

    name: str
    arm: int
    link: int
    frame: str

    def jacobian(self, robot: Robot, q: Vector) -> Matrix:
        r""":math:`J_{vo}`, ``(l, m)``: the point's twist through its own arm, own axes."""
        return robot.jacobian(q, self.frame, "local")

    def grasp_indices(self, grasps: list[Grasp]) -> tuple[int, int]:
        """Indices in ``grasps`` of the grasp of this point's own arm and of the other."""
        own = next(k for k, g in enumerate(grasps) if g.arm == self.arm)
        other = next(k for k, g in enumerate(grasps) if g.arm != self.arm)
        return own, other

    def distal_joints(self, robot: Robot) -> slice:
        """The own arm's joints beyond the point's link (they do not move the point)."""
        chain = robot.arms[self.arm]
        return slice(chain.joints.start + self.link, chain.joints.stop)

    def transfer(self, robot: Robot, grasps: list[Grasp]) -> Matrix:
        r"""``(l, l)``: the other arm's contact twist to the own arm's, through the object
        (:math:`P_{own} S^T_{own} (S^T_{other})^{-1} P_{other}`, P = HᵀH the transmitted
        directions); constant for a scenario."""
        own, other = self.grasp_indices(grasps)
        g_own, g_other = grasps[own], grasps[other]
        p_own = g_own.contact.H.T @ g_own.contact.H
        p_other = g_other.contact.H.T @ g_other.contact.H
        return np.asarray(p_own @ g_own.S_T(robot) @ np.linalg.solve(g_other.S_T(robot), p_other))

    def virtual_arm_jacobians(
        self, robot: Robot, q: Vector, object_pose: pin.SE3, grasps: list[Grasp]
    ) -> Matrix:
        r""":math:`J_{vi} = [J_{vi1};\,J_{vi2}]`, ``(2l, m)`` (corrected eq. 20)."""
        own, other = self.grasp_indices(grasps)
        g_own, g_other = grasps[own], grasps[other]
        j1 = self.jacobian(robot, q)
        j_own = g_own.tip_jacobian(robot, q, object_pose)
        distal = np.zeros_like(j_own)
        cols = self.distal_joints(robot)
        distal[:, cols] = j_own[:, cols]
        transfer = self.transfer(robot, grasps)
        at_contact = transfer @ g_other.tip_jacobian(robot, q, object_pose) - distal
        tr_to_vo = robot.placement(q, self.frame).inverse() * g_own.world_placement(object_pose)
        j2 = robot.task.adjoint(tr_to_vo) @ at_contact
        return np.vstack([j1, j2])
