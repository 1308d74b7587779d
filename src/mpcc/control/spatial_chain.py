r"""The closed chain's matrices of a spatial scenario in one Pinocchio pass per tick.

:class:`SpatialChain` evaluates what :meth:`mpcc.models.system.DualArmSystem.matrices`
does (β_o, G_o, J_vo, J_v, β, G, A, P: the paper's eqs. 5, 20, 26–27 and the closed chain's
A and P), with the same formulas and in the same order of operations, so the results are
equal to the last bit, but:

* one ``computeJointJacobians`` + ``updateFramePlacements`` per call, in the chain's own
  Pinocchio data (the robot's cached data is left alone), then one
  ``getFrameJacobian(LOCAL)`` per tip and per virtual-object frame;
* everything that does not depend on q is computed once: the frame ids, the contacts' H,
  :math:`S_{ok}^T`, G_o, the paper's G, P and, per virtual object, the transfer
  :math:`H_a^T H_a S_a^T (S_b^T)^{-1} H_b^T H_b` of corrected eq. 20;
* the tips' world placements of the same pass are handed out (:attr:`SpatialChain.tips`)
  for the controller's object-pose estimate.

Conventions are the library's (:mod:`mpcc.models.grasp`,
:mod:`mpcc.models.virtual_object`): Jacobians are twists at a frame's origin, ``[v; ω]``,
in the frame's own axes (``LOCAL``), moved to transmission axes by the adjoint of the
placement tip → transmission frame.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from mpcc.errors import ModelError
from mpcc.linalg import block_diag
from mpcc.models.grasp import grasp_matrix
from mpcc.models.system import ChainMatrices, DualArmSystem
from mpcc.models.task_space import SPATIAL
from mpcc.types import Matrix, Vector


class SpatialChain:
    """The matrices of one spatial dual-arm system, fast (module docstring).

    Args:
        system: The system (spatial task, l = 6); its grasps and virtual objects are
            read once, its ``object_pose`` is not used (each call takes the pose).

    Attributes:
        G_o: Grasp matrix ``(L, 6)``, constant (eq. 4).
        G: The paper's concatenated grasp matrix ``(T, nl)``, constant (eq. 27).
        P: Controlled-point map on z = [θ; X_o] ``(nl, m + 6)``, constant in q.
        tips: World placements of the two tips at the last call, arm order of the grasps.
        tip_ids, vo_ids: Frame ids of the tips (grasp order) and the virtual objects.
        H: Per grasp, its contact's selection H ``(rows, 6)``.
        placements: Per grasp, its transmission frame in the object frame.
        vo_own, vo_other, vo_distal, vo_transfer: Per virtual object, its own and the
            other grasp's index, its distal joints (a slice, robot order) and the virtual
            arm's transfer map ``(6, 6)`` (:meth:`VirtualObject.transfer`).

    Raises:
        ModelError: Not a spatial system.
    """

    def __init__(self, system: DualArmSystem) -> None:
        robot = system.robot
        if robot.task.dim != 6:
            raise ModelError("SpatialChain needs a spatial task (l = 6)", field="kind")
        self.model = robot.model
        self.data = robot.model.createData()
        self._robot = robot
        self._order = robot.order
        self._m = m = robot.n_joints
        grasps = list(system.grasps)
        self.tip_ids = [robot.frame_id(robot.arms[g.arm].tip) for g in grasps]
        self.H = [np.asarray(g.contact.H) for g in grasps]
        self.placements = [g.placement for g in grasps]
        self.G_o = grasp_matrix(grasps, robot)
        self._minus_G_o = -self.G_o
        self._L = int(self.G_o.shape[0])
        vos = list(system.virtual_objects)
        self.vo_ids = [robot.frame_id(v.frame) for v in vos]
        self.vo_own: list[int] = []
        self.vo_other: list[int] = []
        self.vo_distal: list[slice] = []
        self.vo_transfer: list[Matrix] = []
        for v in vos:
            own, other = v.grasp_indices(grasps)
            self.vo_own.append(own)
            self.vo_other.append(other)
            self.vo_distal.append(v.distal_joints(robot))
            self.vo_transfer.append(v.transfer(robot, grasps))
        n_vo = len(vos)
        G_v = np.vstack([np.eye(6), np.eye(6)])
        self.G = block_diag(*([G_v] * n_vo), self.G_o)
        self.P = np.vstack(
            [np.hstack([np.zeros((6, m)), np.zeros((6, 6))]) for _ in vos]
            + [np.hstack([np.zeros((6, m)), np.eye(6)])]
        )
        self._points = list(system.points)
        self._sizes = [12] * n_vo + [int(self.G_o.shape[0])]
        self.tips: list[pin.SE3] = []

    def update(self, q: Vector) -> None:
        """The Pinocchio pass at ``q`` ``(m,)`` rad: placements, joint Jacobians, tips."""
        pin.computeJointJacobians(self.model, self.data, self._robot.model_q(q))
        pin.updateFramePlacements(self.model, self.data)
        self.tips = [self.data.oMf[i].copy() for i in self.tip_ids]

    def _local_jacobian(self, frame_id: int) -> Matrix:
        j6 = np.asarray(pin.getFrameJacobian(self.model, self.data, frame_id, pin.LOCAL))
        return j6[:, self._order] if self._order is not None else j6

    def matrices(self, object_pose: pin.SE3) -> ChainMatrices:
        """The chain's matrices at the posture of the last :meth:`update`, with the
        object at ``object_pose`` (world); equal to ``DualArmSystem.matrices``."""
        m, n_vo = self._m, len(self.vo_ids)
        tr = [object_pose * p for p in self.placements]  # transmission frames, world
        tip_j = [
            SPATIAL.adjoint(t.inverse() * tip) @ self._local_jacobian(i)
            for t, tip, i in zip(tr, self.tips, self.tip_ids, strict=True)
        ]  # J_ok (6, m), transmission axes
        beta = np.empty((12 * n_vo + self._L, m))  # [J_v1; ...; beta_o], filled in place
        row = 12 * n_vo
        for H, j in zip(self.H, tip_j, strict=True):
            np.matmul(H, j, out=beta[row : row + H.shape[0]])
            row += H.shape[0]
        P = self.P.copy()
        for k, fid in enumerate(self.vo_ids):
            own, other, cols = self.vo_own[k], self.vo_other[k], self.vo_distal[k]
            j1 = self._local_jacobian(fid)
            at_contact = self.vo_transfer[k] @ tip_j[other]
            at_contact[:, cols] -= tip_j[own][:, cols]  # minus arm a's distal joints
            tr_to_vo = self.data.oMf[fid].inverse() * tr[own]
            beta[12 * k : 12 * k + 6] = j1
            np.matmul(SPATIAL.adjoint(tr_to_vo), at_contact, out=beta[12 * k + 6 : 12 * k + 12])
            P[6 * k : 6 * k + 6, :m] = j1
        beta_o = beta[12 * n_vo :].copy()
        A = np.empty((self._L, m + 6))
        A[:, :m] = beta_o
        A[:, m:] = self._minus_G_o
        return ChainMatrices(
            beta_o=beta_o,
            G_o=self.G_o.copy(),
            J_vo=[beta[12 * k : 12 * k + 6].copy() for k in range(n_vo)],
            J_v=[beta[12 * k : 12 * k + 12].copy() for k in range(n_vo)],
            beta=beta,
            G=self.G.copy(),
            A=A,
            P=P,
            points=self._points,
            transmission_sizes=self._sizes,
        )


__all__ = ["SpatialChain"]
