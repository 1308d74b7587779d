r"""The dual-arm system and its concatenated matrices (the paper's eqs. 23–31).

:class:`DualArmSystem` holds the robot, the object's pose, the two grasps and the virtual
objects. :meth:`DualArmSystem.matrices` evaluates, at joint angles q, everything the
analysis and the methods need, collected in :class:`ChainMatrices`:

* the paper's model: :math:`\beta = [J_{v1}; \dots; J_{v,n-1}; \beta_o]` (eq. 26) and
  :math:`G = \mathrm{blkdiag}(G_{v1}, \dots, G_{v,n-1}, G_o)` (eq. 27) with
  :math:`G_{vi} = [I_l; I_l]` (eq. 18);
* the true closed chain in coordinates :math:`z = [\theta; X_o]`: the constraint
  :math:`A = [\beta_o,\ -G_o]` (A z = 0 is eq. 1) and the map
  :math:`P` from dz to the controlled points' displacements (virtual objects first,
  object last).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from mpcc.errors import ModelError
from mpcc.linalg import RANK_RTOL, block_diag, rank
from mpcc.models.grasp import Grasp, grasp_jacobian, grasp_matrix
from mpcc.models.robot import Robot
from mpcc.models.task_space import TaskSpace
from mpcc.models.virtual_object import VirtualObject
from mpcc.types import Matrix, Vector


@dataclass(frozen=True)
class ChainMatrices:
    """The matrices of the closed chain at one configuration.

    Shapes use l (task dimension), m (joints), n (controlled bodies: virtual objects and
    the object), L = l_c1 + l_c2 (transmitted components of the grasp), T = 2(n-1)l + L.

    Attributes:
        beta_o: Grasp Jacobian, ``(L, m)`` (eq. 5).
        G_o: Grasp matrix, ``(L, l)`` (eq. 4).
        J_vo: Each virtual object's own-arm Jacobian, ``(l, m)``, in its frame.
        J_v: Each virtual object's virtual-arm Jacobian, ``(2l, m)`` (corrected eq. 20).
        beta: Concatenated Jacobian of the paper's model, ``(T, m)`` (eq. 26).
        G: Concatenated grasp matrix of the paper's model, ``(T, nl)`` (eq. 27).
        A: Constraint of the true closed chain on z = [θ; X_o], ``(L, m + l)``.
        P: Controlled-point displacements from dz, ``(nl, m + l)``.
        points: Block names: the virtual objects' names, then ``"object"``.
        transmission_sizes: Rows of each block of beta (2l per virtual object, then L).
    """

    beta_o: Matrix
    G_o: Matrix
    J_vo: list[Matrix]
    J_v: list[Matrix]
    beta: Matrix
    G: Matrix
    A: Matrix
    P: Matrix
    points: list[str]
    transmission_sizes: list[int]

    @property
    def n_joints(self) -> int:
        return int(self.beta.shape[1])

    @property
    def task_dim(self) -> int:
        return int(self.G_o.shape[1])


@dataclass
class DualArmSystem:
    """Two arms holding one object, with virtual objects on the links.

    Attributes:
        robot: Kinematics of both arms.
        object_pose: World placement of the object frame.
        grasps: One per arm, in arm order.
        virtual_objects: In scenario order.
        names: Field names used in error messages (``grasps``...), optional.
    """

    robot: Robot
    object_pose: pin.SE3
    grasps: list[Grasp]
    virtual_objects: list[VirtualObject] = field(default_factory=list)

    @property
    def task(self) -> TaskSpace:
        return self.robot.task

    @property
    def points(self) -> list[str]:
        """Controlled bodies in block order: virtual objects, then ``"object"``."""
        return [v.name for v in self.virtual_objects] + ["object"]

    def without_virtual_objects(self) -> DualArmSystem:
        """The same system controlling the object only (the paper's baseline)."""
        return DualArmSystem(self.robot, self.object_pose, self.grasps, [])

    def matrices(self, q: Vector) -> ChainMatrices:
        """All matrices of the closed chain at joint angles ``q`` (m,), rad."""
        robot, l = self.robot, self.task.dim
        m = robot.n_joints
        beta_o = grasp_jacobian(self.grasps, robot, q, self.object_pose)
        G_o = grasp_matrix(self.grasps, robot)
        J_vo = [v.jacobian(robot, q) for v in self.virtual_objects]
        J_v = [
            v.virtual_arm_jacobians(robot, q, self.object_pose, self.grasps)
            for v in self.virtual_objects
        ]
        G_v = np.vstack([np.eye(l), np.eye(l)])
        beta = np.vstack([*J_v, beta_o])
        G = block_diag(*([G_v] * len(J_v)), G_o)
        A = np.hstack([beta_o, -G_o])
        P = np.vstack(
            [np.hstack([j, np.zeros((l, l))]) for j in J_vo]
            + [np.hstack([np.zeros((l, m)), np.eye(l)])]
        )
        return ChainMatrices(
            beta_o=beta_o,
            G_o=G_o,
            J_vo=J_vo,
            J_v=J_v,
            beta=beta,
            G=G,
            A=A,
            P=P,
            points=self.points,
            transmission_sizes=[2 * l] * len(J_v) + [beta_o.shape[0]],
        )

    def check_grasp(self, q: Vector, rtol: float = RANK_RTOL) -> None:
        """Check the paper's assumptions on the grasp at ``q`` (after eq. 5).

        Raises:
            ModelError: rank G_o < l (the arms cannot control every object coordinate) or
                rank beta_o < l_c1 + l_c2 (an arm is singular towards its contact).
        """
        l = self.task.dim
        G_o = grasp_matrix(self.grasps, self.robot)
        r = rank(G_o, rtol)
        if r < l:
            names = [g.contact.name for g in self.grasps]
            kinds = f"two {names[0]}" if len(set(names)) == 1 else " and ".join(names)
            raise ModelError(
                f"{kinds} contacts cannot hold a {self.task.name} object: rank G_o = {r} < {l}",
                field="grasps",
            )
        for g in self.grasps:
            arm = self.robot.arms[g.arm]
            b = g.contact.H @ g.tip_jacobian(self.robot, q, self.object_pose)
            rb = rank(b[:, arm.joints], rtol)
            if rb < g.contact.n_transmitted:
                raise ModelError(
                    f"arm {arm.name!r} is singular towards its contact: rank H J = {rb} < "
                    f"l_c = {g.contact.n_transmitted}",
                    field=g.field,
                )
