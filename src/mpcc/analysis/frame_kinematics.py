"""The robot's frame kinematics, each frame quantity computed once per posture:
:class:`FrameKinematics` (one Pinocchio pass per posture, or per posture of a stack), how
:class:`mpcc.analysis.statics.PlanarStatics` reads the robot.
"""

from __future__ import annotations

import weakref
from typing import ClassVar

import numpy as np
import pinocchio as pin

from mpcc.models.robot import Reference, Robot, kinematic_hessian_reader, pin_reference
from mpcc.types import Matrix, Tensor3, Vector


class FrameKinematics:
    """The robot's frame placements, Jacobians and kinematic Hessians at one posture at a
    time, each computed once per posture.

    The same quantities as :class:`~mpcc.models.robot.Robot`'s ``placement``,
    ``jacobian`` and ``jacobian_derivative`` (the same Pinocchio calls, so the same
    numbers), for several frames at once and without their per-call costs (the posture
    check, the frame look-up, the row selection: ~5–10 µs a call against ~1 µs in
    Pinocchio). It works on a Pinocchio data object of its own, so the robot's own cache
    is left alone. Returned arrays are shared with the cache: do not modify them.

    Args:
        robot: The robot.
    """

    _shared: ClassVar[weakref.WeakKeyDictionary[Robot, FrameKinematics]] = (
        weakref.WeakKeyDictionary()
    )

    @classmethod
    def of(cls, robot: Robot) -> FrameKinematics:
        """The robot's shared instance (its Pinocchio data object is made once per robot;
        the statics of one robot take turns, each posture recomputed when it changes)."""
        out = cls._shared.get(robot)
        if out is None:
            out = cls._shared[robot] = cls(robot)
        return out

    def __init__(self, robot: Robot) -> None:
        self.robot = robot
        self._data = robot.model.createData()
        self._key: bytes | None = None
        self._q = np.zeros(robot.n_joints)
        self._hessians = False
        self._memo: dict[tuple[tuple[str, ...], str], np.ndarray] = {}
        self._ids: dict[tuple[str, ...], list[int]] = {}
        self._rows = np.asarray(robot.task.rows)

    def _at(self, q: Vector) -> None:
        """Forward kinematics and joint Jacobians at ``q`` ``(m,)`` (rad), unless done."""
        q = np.asarray(q, dtype=float)
        key = q.tobytes()
        if key == self._key:
            return
        model, robot = self.robot.model, self.robot
        self._follow_model()
        self._q = robot.model_q(q).copy()
        pin.computeJointJacobians(model, self._data, self._q)
        pin.updateFramePlacements(model, self._data)
        self._key, self._hessians, self._memo = key, False, {}

    def _follow_model(self) -> None:
        """A new data object (and frame ids) when frames were added to the model since."""
        if len(self._data.oMf) != self.robot.model.nframes:
            self._data, self._ids = self.robot.model.createData(), {}

    def _frame_ids(self, frames: tuple[str, ...]) -> list[int]:
        ids = self._ids.get(frames)
        if ids is None:
            ids = self._ids[frames] = [self.robot.frame_id(f) for f in frames]
        return ids

    def postures(
        self, Q: Matrix, frames: tuple[str, ...], local: tuple[str, ...]
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Everything of each posture (row) of ``Q`` ``(b, m)`` at once, one kinematics pass
        per posture: the placements ``(b, k, 4, 4)``, world-axis Jacobians ``(b, k, l, m)``
        and kinematic Hessians ``(b, k, l, m, m)`` of ``frames`` and the own-axis
        Jacobians ``(b, v, l, m)`` of ``local`` (as :meth:`placements`, :meth:`jacobians`
        and :meth:`jacobian_derivatives`, not kept)."""
        robot = self.robot
        model, nv, order, rows = robot.model, robot.n_joints, robot.order, self._rows
        self._follow_model()
        data, ids, lids = self._data, self._frame_ids(frames), self._frame_ids(local)
        b, k, v = len(Q), len(ids), len(lids)
        T, J = np.empty((b, k, 4, 4)), np.empty((b, k, 6, nv))
        H, J_local = np.empty((b, k, 6, nv, nv)), np.empty((b, v, 6, nv))
        lwa, own, read = (
            pin.ReferenceFrame.LOCAL_WORLD_ALIGNED,
            pin.ReferenceFrame.LOCAL,
            kinematic_hessian_reader(),
        )
        for i in range(b):
            q = robot.model_q(np.asarray(Q[i], dtype=float)).copy()
            pin.computeJointJacobians(model, data, q)
            pin.updateFramePlacements(model, data)
            pin.computeJointKinematicHessians(model, data, q)
            for f, fid in enumerate(ids):
                T[i, f] = data.oMf[fid].homogeneous
                J[i, f] = pin.getFrameJacobian(model, data, fid, lwa)
                H[i, f] = read(np.asarray(pin.getFrameKinematicHessian(model, data, fid, lwa)), nv)
            for f, fid in enumerate(lids):
                J_local[i, f] = pin.getFrameJacobian(model, data, fid, own)
        if b:  # the data now holds the last posture: the single-posture cache starts from it
            self._key, self._q, self._hessians, self._memo = Q[-1].tobytes(), q, True, {}
        if order is not None:
            J, J_local, H = J[..., order], J_local[..., order], H[..., order, :][..., order]
        return T, J[:, :, rows], H[:, :, rows], J_local[:, :, rows]

    def placements(self, q: Vector, frames: tuple[str, ...]) -> Tensor3:
        """World placements of ``frames`` at ``q`` as homogeneous matrices ``(k, 4, 4)``
        (rotation ``[:, :3, :3]``, position ``[:, :3, 3]`` in m)."""
        self._at(q)
        out = self._memo.get((frames, "placement"))
        if out is None:
            oMf = self._data.oMf
            out = np.array([oMf[i].homogeneous for i in self._frame_ids(frames)])
            self._memo[(frames, "placement")] = out
        return out

    def jacobians(self, q: Vector, frames: tuple[str, ...], reference: Reference) -> Tensor3:
        """:meth:`Robot.jacobian <mpcc.models.robot.Robot.jacobian>` of each frame
        ``(k, l, m)``."""
        self._at(q)
        out = self._memo.get((frames, reference))
        if out is None:
            model, ref, order = self.robot.model, pin_reference(reference), self.robot.order
            nv = self.robot.n_joints
            j6 = np.array(
                [pin.getFrameJacobian(model, self._data, i, ref) for i in self._frame_ids(frames)]
            ).reshape(len(frames), 6, nv)
            if order is not None:
                j6 = j6[:, :, order]
            out = self._memo[(frames, reference)] = j6[:, self._rows]
        return out

    def jacobian_derivatives(
        self, q: Vector, frames: tuple[str, ...], reference: Reference
    ) -> np.ndarray:
        """:meth:`Robot.jacobian_derivative <mpcc.models.robot.Robot.jacobian_derivative>`
        of each frame ``(k, l, m, m)``, ``[f, :, :, i]`` = ∂J_f/∂q_i."""
        self._at(q)
        key = (frames, "d" + reference)
        out = self._memo.get(key)
        if out is None:
            robot, ref = self.robot, pin_reference(reference)
            if not self._hessians:
                pin.computeJointKinematicHessians(robot.model, self._data, self._q)
                self._hessians = True
            read, nv = kinematic_hessian_reader(), robot.n_joints
            h6 = np.array(
                [
                    read(
                        np.asarray(pin.getFrameKinematicHessian(robot.model, self._data, i, ref)),
                        nv,
                    )
                    for i in self._frame_ids(frames)
                ]
            ).reshape(len(frames), 6, nv, nv)
            if robot.order is not None:
                h6 = h6[:, :, robot.order][:, :, :, robot.order]
            out = self._memo[key] = h6[:, self._rows]
        return out
