r"""A dual-arm robot on top of one Pinocchio model.

Both arms live in a single :class:`pinocchio.Model` (two chains hanging from the universe
for planar arms; the reduced model of a URDF for spatial ones), so one forward-kinematics
pass serves every Jacobian. The robot's joint vector is the scenario's order: arm 1's
joints, then arm 2's; when the model orders its joints otherwise (a URDF whose arms are
listed the other way round), :class:`Robot` permutes q and the Jacobian columns. Frames of
interest (tips, virtual-object points) are Pinocchio frames, added by name.

Jacobians are returned restricted to the task space (``(l, m)``), with the convention of
the scenario contract: the twist of a frame at its origin, expressed in a chosen frame.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache
from typing import Literal, NamedTuple

import numpy as np
import pinocchio as pin

from mpcc.errors import ModelError
from mpcc.models.task_space import TaskSpace
from mpcc.types import Matrix, Tensor3, Vector

Reference = Literal["local", "world", "local_world_aligned"]
_PIN_REFERENCE = {
    "local": pin.ReferenceFrame.LOCAL,
    "world": pin.ReferenceFrame.WORLD,
    "local_world_aligned": pin.ReferenceFrame.LOCAL_WORLD_ALIGNED,
}


def pin_reference(reference: Reference) -> pin.ReferenceFrame:
    """Pinocchio's reference frame for ``reference`` (the coordinates of a Jacobian, see
    :meth:`Robot.jacobian`): ``LOCAL``, ``WORLD`` or ``LOCAL_WORLD_ALIGNED``.

    For code that calls Pinocchio on the robot's model itself (e.g.
    :class:`mpcc.analysis.frame_kinematics.FrameKinematics`) with the same convention.
    """
    return _PIN_REFERENCE[reference]


_NO_LIMIT = 1e300
"""Pinocchio marks a missing limit with ±DBL_MAX; magnitudes above this read as infinite."""


class PositionLimits(NamedTuple):
    """Joint position limits in the robot's joint order.

    Attributes:
        lower: ``(m,)`` lower limits, rad (m for a prismatic joint); ``-inf`` when none.
        upper: ``(m,)`` upper limits; ``+inf`` when none (a continuous joint).
    """

    lower: Vector
    upper: Vector


def _unlimited(v: np.ndarray) -> np.ndarray:
    out = np.asarray(v, dtype=float).copy()
    out[np.abs(out) >= _NO_LIMIT] = np.copysign(np.inf, out[np.abs(out) >= _NO_LIMIT])
    return out


@dataclass(frozen=True)
class ArmChain:
    """One arm of the robot.

    Attributes:
        name: The arm's name in the scenario.
        joints: Slice of the arm's joints in the robot's joint vector.
        tip: Name of the tip frame (end of the last link).
        link_joints: Pinocchio joint id of each link's joint, base to tip (link i follows
            joint i).
    """

    name: str
    joints: slice
    tip: str
    link_joints: tuple[int, ...]

    @property
    def n_joints(self) -> int:
        return int(self.joints.stop - self.joints.start)


class Robot:
    """Kinematics of a dual-arm robot (m = m1 + m2 joints).

    Args:
        model: A Pinocchio model whose velocity vector holds exactly the m joints, each of
            one degree of freedom.
        arms: The two arms, in scenario order.
        task: The task space (planar or spatial).
        order: ``(m,)`` indices into the model's velocity vector: joint k of the robot's
            joint vector (arm 1's joints, then arm 2's) is the model's joint ``order[k]``.
            ``None`` when the two orders agree. Every ``q`` this class takes and every
            Jacobian column it returns is in the robot's order.
    """

    def __init__(
        self,
        model: pin.Model,
        arms: list[ArmChain],
        task: TaskSpace,
        order: list[int] | None = None,
    ) -> None:
        self.model = model
        self.arms = arms
        self.task = task
        m = int(model.nv)
        self.order: np.ndarray | None = None
        if order is not None and list(order) != list(range(m)):
            if sorted(order) != list(range(m)) or model.nq != m:
                raise ModelError(
                    f"order must permute the model's {m} one-degree-of-freedom joints, got {order}"
                )
            self.order = np.asarray(order, dtype=int)
        self.data = model.createData()
        self._q: Vector | None = None
        self._hessians_at: Vector | None = None
        self.locked: dict[str, float] = {}
        """The source model's joints locked out of the robot and their values (rad or m),
        by name (a URDF robot's; empty for planar arms)."""
        self.limit_notes: list[str] = []
        """Locked joints held outside their position limits (``allow_outside_limits``)."""

    @property
    def n_joints(self) -> int:
        """m, the number of joints of both arms."""
        return int(self.model.nv)

    def position_limits(self) -> PositionLimits:
        """The joints' position limits from the model (the URDF's ``<limit lower upper>``),
        in the robot's joint order (arm 1's joints, then arm 2's); ±inf where the model has
        none (planar arms, continuous joints)."""
        idx = self._model_columns()
        lo = _unlimited(np.asarray(self.model.lowerPositionLimit)[idx])
        hi = _unlimited(np.asarray(self.model.upperPositionLimit)[idx])
        return PositionLimits(lo, hi)

    def effort_limits(self) -> Vector:
        """The joints' effort limits ``(m,)`` (the URDF's ``<limit effort>``), N·m (N for a
        prismatic joint), in the robot's joint order; ``inf`` where the model declares none
        (planar arms) and where a URDF writes 0 (its placeholder for "not given": a joint
        that could exert no torque would not be in a chain)."""
        e = np.abs(_unlimited(np.asarray(self.model.effortLimit)[self._model_columns()]))
        e[e == 0.0] = np.inf
        return e

    def _model_columns(self) -> np.ndarray:
        """Model velocity index of each robot joint (q and v coincide: 1-DoF joints)."""
        m = self.n_joints
        return np.arange(m) if self.order is None else self.order

    def arm(self, name: str) -> ArmChain:
        """The arm called ``name``."""
        for a in self.arms:
            if a.name == name:
                return a
        raise ModelError(f"unknown arm {name!r}; arms are {', '.join(a.name for a in self.arms)}")

    def add_frame(self, name: str, arm: str, link: int, placement: pin.SE3) -> None:
        """Attach a frame to link ``link`` (1-based) of ``arm``.

        Args:
            placement: The frame's placement relative to the link's joint frame (the
                joint sits at the origin; planar links point along x).
        """
        chain = self.arm(arm)
        joint = chain.link_joints[link - 1]
        self.model.addFrame(pin.Frame(name, joint, 0, placement, pin.FrameType.OP_FRAME))
        self.data = self.model.createData()
        self._q = None
        self._hessians_at = None

    def frame_id(self, name: str) -> int:
        if not self.model.existFrame(name):
            raise ModelError(f"robot has no frame {name!r}")
        return int(self.model.getFrameId(name))

    # -- kinematics ---------------------------------------------------------------------
    def update(self, q: Vector) -> None:
        """Forward kinematics and joint Jacobians at ``q`` (m,), rad. Cached by value."""
        q = np.asarray(q, dtype=float)
        if q.shape != (self.n_joints,):
            raise ModelError(f"q must have {self.n_joints} joint angles, got shape {q.shape}")
        if self._q is not None and np.array_equal(q, self._q):
            return
        pin.computeJointJacobians(self.model, self.data, self.model_q(q))
        pin.updateFramePlacements(self.model, self.data)
        self._q = q.copy()
        self._hessians_at = None

    def model_q(self, q: Vector) -> Vector:
        """Joint values ``q`` (m,) in the Pinocchio model's order (for calls into Pinocchio)."""
        if self.order is None:
            return q
        out = np.empty_like(q)
        out[self.order] = q
        return out

    def placement(self, q: Vector, frame: str) -> pin.SE3:
        """World placement of ``frame`` at ``q``."""
        self.update(q)
        return self.data.oMf[self.frame_id(frame)].copy()

    def chain_points(self, q: Vector) -> list[Matrix]:
        """Per arm, its joint origins base to tip and then its tip frame's origin,
        ``(n + 1, 3)`` m, world axes (planar arms: z = 0)."""
        self.update(q)
        return [
            np.array(
                [np.asarray(self.data.oMi[j].translation) for j in arm.link_joints]
                + [np.asarray(self.data.oMf[self.frame_id(arm.tip)].translation)]
            )
            for arm in self.arms
        ]

    def jacobian(self, q: Vector, frame: str, reference: Reference = "local") -> Matrix:
        r"""Twist Jacobian of ``frame``'s origin, shape ``(l, m)``.

        ``reference`` picks the coordinates: ``"local"`` (the frame's own axes, the
        contract's convention), ``"local_world_aligned"`` (world axes, at the frame's
        origin) or ``"world"`` (Pinocchio's spatial twist, at the world origin).
        """
        self.update(q)
        j6 = np.asarray(
            pin.getFrameJacobian(
                self.model, self.data, self.frame_id(frame), _PIN_REFERENCE[reference]
            )
        )
        if self.order is not None:
            j6 = j6[:, self.order]
        return self.task.select(j6)

    def jacobian_derivative(self, q: Vector, frame: str, reference: Reference = "local") -> Tensor3:
        r"""Partial derivatives of :meth:`jacobian` with respect to the joint angles.

        Returns ``dJ`` of shape ``(l, m, m)`` with ``dJ[:, :, i]`` =
        :math:`\partial J / \partial q_i`. Computed from Pinocchio's kinematic Hessian.
        """
        self.update(q)
        if self._hessians_at is None:
            assert self._q is not None  # set by update
            pin.computeJointKinematicHessians(self.model, self.data, self.model_q(self._q))
            self._hessians_at = self._q
        h = pin.getFrameKinematicHessian(
            self.model, self.data, self.frame_id(frame), _PIN_REFERENCE[reference]
        )
        h6 = kinematic_hessian_reader()(np.asarray(h), self.n_joints)
        if self.order is not None:
            h6 = h6[:, self.order][:, :, self.order]
        return h6[list(self.task.rows)]


def _read_c(h: np.ndarray, nv: int) -> np.ndarray:
    return np.ascontiguousarray(h).reshape((6, nv, nv))


def _read_f(h: np.ndarray, nv: int) -> np.ndarray:
    return np.ascontiguousarray(h).ravel().reshape((6, nv, nv), order="F")


@lru_cache(maxsize=1)
def kinematic_hessian_reader() -> Callable[[np.ndarray, int], np.ndarray]:
    """How to read Pinocchio's kinematic Hessian as ``h[a, j, i] = ∂J[a, j]/∂q_i``.

    Returns a function of the array ``pin.getFrameKinematicHessian`` returns and the
    number of joints nv, giving ``h`` ``(6, nv, nv)`` in the model's joint order (the
    robot's :meth:`Robot.jacobian_derivative` and code that calls Pinocchio on the model
    itself read it the same way).

    pin 4.1's Python binding hands out the column-major Eigen tensor with row-major
    strides, so its memory must be read back in column-major order; a future binding may
    fix that. Decided once per process on a two-joint chain against central differences.
    """
    model = pin.Model()
    j1 = model.addJoint(0, pin.JointModelRZ(), pin.SE3.Identity(), "j1")
    j2 = model.addJoint(j1, pin.JointModelRY(), pin.SE3(np.eye(3), np.array([0.3, 0, 0])), "j2")
    fid = model.addFrame(
        pin.Frame("f", j2, 0, pin.SE3(np.eye(3), np.array([0.2, 0.1, 0])), pin.FrameType.OP_FRAME)
    )
    data = model.createData()
    q, eps = np.array([0.4, -0.7]), 1e-6

    def jac(x: np.ndarray) -> np.ndarray:
        pin.computeJointJacobians(model, data, x)
        pin.updateFramePlacements(model, data)
        return np.asarray(pin.getFrameJacobian(model, data, fid, pin.LOCAL))

    fd = np.stack([(jac(q + eps * e) - jac(q - eps * e)) / (2 * eps) for e in np.eye(2)], axis=2)
    pin.computeJointJacobians(model, data, q)
    pin.computeJointKinematicHessians(model, data, q)
    h = np.asarray(pin.getFrameKinematicHessian(model, data, fid, pin.LOCAL))
    for reader in (_read_f, _read_c):
        if np.allclose(reader(h, 2), fd, atol=1e-7):
            return reader
    raise ModelError("cannot read Pinocchio's kinematic Hessian: unknown tensor layout")
