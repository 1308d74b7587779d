r"""The constants of a planar dual-arm scenario, and its kinematics in closed form.

A planar arm's joints are revolute about z, so every Jacobian the methods need is a
short closed form of the absolute link angles :math:`\varphi_i = a_0 + q_1 + \dots + q_i`
and the joint positions :math:`p_{i+1} = p_i + L_i(\cos\varphi_i, \sin\varphi_i)`: the
twist at a point :math:`p_F` of a frame F (angle :math:`\theta_F`) carried by joint i is

.. math:: J_F[:, i] = \begin{bmatrix} R(\theta_F)^T\,(-(p_{F,y} - p_{i,y}),\ p_{F,x} - p_{i,x})
          \\ 1 \end{bmatrix}

for the joints i between the arm's base and F, and zero elsewhere (the ``local``
convention of :mod:`mpcc.models.robot`: the twist at the frame's origin, in its axes).
:class:`PlanarChain` holds what does not change with the posture (bases, link lengths,
grasp placements and contact rows, the virtual objects, the grasp matrix :math:`G_o`, its
pseudo-inverse and the internal-force basis, the virtual-arm transfer maps, the paper's
:math:`G`) and evaluates, in NumPy, the same :math:`\beta_o`, :math:`J_{vo}` and
:math:`J_v` as :meth:`mpcc.models.DualArmSystem.matrices` does on Pinocchio. It is the
readable twin of the compiled kernels in :mod:`mpcc.control.kernels`, and both are tested
against Pinocchio.

Object pose from the joint angles (:meth:`PlanarChain.object_pose`). A controller
measures q only, so the object's pose comes from the arms' forward kinematics through the
grasps:

* if a grasp is ``rigid``, the object is rigidly attached to that arm's tip: its pose is
  the tip's pose composed with the tip-to-object offset at the reference posture (the
  first rigid grasp in arm order);
* otherwise (two point contacts, with or without friction) the pose that best fits the
  two grasp points to the two tips in least squares (2-D Procrustes), in closed form: the
  angle turns the grasp-point chord :math:`c_2 - c_1` onto the tip chord
  :math:`t_2 - t_1`, and the midpoints coincide. On a closed chain the tips are on the
  grasp points and the fit is exact; a frictionless contact's sliding along its tangent
  is ignored, as in the linearised model whose contact points are fixed on the object.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

import numpy as np

from mpcc.errors import ModelError
from mpcc.linalg import block_diag, null_space, pinv
from mpcc.models.grasp import grasp_matrix
from mpcc.models.system import DualArmSystem
from mpcc.models.task_space import planar_angle, rot2
from mpcc.scenario.schema import Scenario
from mpcc.types import Matrix, Vector


class PoseMode(IntEnum):
    """How the object's pose is estimated (the compiled tick's slot ``I_POSE``)."""

    FIT = 0
    """Best fit of the two tips (point grasps)."""
    RIGID = 1
    """Carried by the tip of the rigidly grasping arm."""


POSE_FIT, POSE_RIGID = PoseMode.FIT, PoseMode.RIGID


def compose(a: Vector, b: Vector) -> Vector:
    """Planar pose ``a ∘ b`` (``[x, y, angle]``: b expressed in a), ``(3,)``."""
    return np.array([*(a[:2] + rot2(a[2]) @ b[:2]), a[2] + b[2]])


def inverse(a: Vector) -> Vector:
    """Planar pose inverse, ``(3,)``."""
    return np.array([*(-(rot2(a[2]).T @ a[:2])), -a[2]])


def adjoint(pose: Vector) -> Matrix:
    r"""Planar twist transform of ``pose`` = (R, p): ``[[R, (p_y, -p_x)ᵀ], [0, 0, 1]]``,
    ``(3, 3)``; maps a twist written in the pose's frame to its parent."""
    c, s = np.cos(pose[2]), np.sin(pose[2])
    return np.array([[c, -s, pose[1]], [s, c, -pose[0]], [0.0, 0.0, 1.0]])


@dataclass(frozen=True)
class PlanarChain:
    """What a planar scenario's kinematics keep fixed, and its closed-form Jacobians.

    Shapes: m = m1 + m2 joints, L = l_c1 + l_c2 transmitted grasp components, n_vo
    virtual objects, nl = 3 (n_vo + 1) controlled coordinates, T = 6 n_vo + L rows of the
    the paper's model, n_int = L − 3 internal (squeeze) directions.

    Attributes:
        bases: Per arm, its base pose ``[x, y, angle]`` (m, m, rad), ``(2, 3)``.
        lengths: Link lengths of both arms, arm 1 first, ``(m,)`` m.
        arm_joints: Number of joints of each arm, ``(m1, m2)``.
        grasp_rows: Per arm, the transmitted rows of ``[x, y, phi]`` (the rows of H).
        grasp_placements: Per arm, its transmission frame in the object frame
            ``[x, y, angle]``, ``(2, 3)``.
        vo_arm: Arm index of each virtual object, ``(n_vo,)``.
        vo_link: 1-based link of each virtual object, ``(n_vo,)``.
        vo_offset: Distance of each virtual object from its link's joint, ``(n_vo,)`` m.
        G_o: Grasp matrix (eq. 4), ``(L, 3)``.
        G_o_pinv: Its pseudo-inverse, ``(3, L)``.
        V_int: Orthonormal basis of the null space of G_oᵀ (internal forces), ``(L, n_int)``.
        transfer: Per virtual object, :math:`H_a^T H_a S_a^T (S_b^T)^{-1} H_b^T H_b`,
            ``(n_vo, 3, 3)`` (the fixed part of the corrected eq. 20).
        G: The paper's concatenated grasp matrix (eq. 27), ``(T, nl)``.
        pose_mode: :class:`PoseMode`.
        rigid_arm: The arm whose tip carries the object (POSE_RIGID), else -1.
        rigid_offset: Object pose in that tip's frame, ``(3,)`` (POSE_RIGID).
        points: Block names: the virtual objects, then ``"object"``.
        joints: Joint names ``arm.qi`` in joint order.
    """

    bases: Matrix
    lengths: Vector
    arm_joints: tuple[int, int]
    grasp_rows: tuple[tuple[int, ...], tuple[int, ...]]
    grasp_placements: Matrix
    vo_arm: np.ndarray
    vo_link: np.ndarray
    vo_offset: Vector
    G_o: Matrix
    G_o_pinv: Matrix
    V_int: Matrix
    transfer: np.ndarray
    G: Matrix
    pose_mode: PoseMode
    rigid_arm: int
    rigid_offset: Vector
    points: list[str]
    joints: list[str]

    # -- sizes ---------------------------------------------------------------------------
    @property
    def n_joints(self) -> int:
        """m."""
        return int(sum(self.arm_joints))

    @property
    def n_vo(self) -> int:
        return int(self.vo_arm.size)

    @property
    def n_transmitted(self) -> int:
        """L = l_c1 + l_c2."""
        return int(self.G_o.shape[0])

    @property
    def n_points(self) -> int:
        """nl, the number of controlled coordinates."""
        return 3 * (self.n_vo + 1)

    def arm_slice(self, a: int) -> slice:
        start = 0 if a == 0 else self.arm_joints[0]
        return slice(start, start + self.arm_joints[a])

    # -- construction ----------------------------------------------------------------------
    @classmethod
    def from_system(cls, scenario: Scenario, system: DualArmSystem, q_ref: Vector) -> PlanarChain:
        """The constants of ``system`` (built from ``scenario``), closed at ``q_ref`` ``(m,)``.

        Raises:
            ModelError: The scenario is not planar, or two point grasps share one point
                (the object pose would not follow from the tips).
        """
        if system.task.dim != 3:
            raise ModelError("the fast controller path is planar only", field="kind")
        robot = system.robot
        bases = np.array([a.base for a in scenario.arms], dtype=float)
        lengths = np.array([lk.length for a in scenario.arms for lk in a.links], dtype=float)
        arm_joints = (len(scenario.arms[0].links), len(scenario.arms[1].links))
        grasps = sorted(system.grasps, key=lambda g: g.arm)
        rows = tuple(tuple(int(np.argmax(h)) for h in g.contact.H) for g in grasps)
        placements = np.array(
            [
                [*np.asarray(g.placement.translation)[:2], planar_angle(g.placement.rotation)]
                for g in grasps
            ]
        )
        specs = {v.name: v for v in scenario.virtual_objects}
        vos = system.virtual_objects
        vo_offset = np.array([specs[v.name].offset for v in vos], dtype=float)
        G_o = grasp_matrix(grasps, robot)
        transfer = [v.transfer(robot, grasps) for v in vos]
        G_v = np.vstack([np.eye(3), np.eye(3)])
        G = block_diag(*([G_v] * len(vos)), G_o)
        pose_mode, rigid_arm, rigid_offset = POSE_FIT, -1, np.zeros(3)
        rigid = [g.arm for g in grasps if g.contact.kind.holds_orientation]
        pose0 = np.array(
            [
                *np.asarray(system.object_pose.translation)[:2],
                planar_angle(system.object_pose.rotation),
            ]
        )
        chain = cls(
            bases=bases,
            lengths=lengths,
            arm_joints=arm_joints,
            grasp_rows=(rows[0], rows[1]),
            grasp_placements=placements,
            vo_arm=np.array([v.arm for v in vos], dtype=np.int64),
            vo_link=np.array([v.link for v in vos], dtype=np.int64),
            vo_offset=vo_offset,
            G_o=G_o,
            G_o_pinv=pinv(G_o),
            V_int=null_space(G_o.T),
            transfer=np.array(transfer, dtype=float).reshape(len(vos), 3, 3),
            G=G,
            pose_mode=POSE_FIT,
            rigid_arm=-1,
            rigid_offset=np.zeros(3),
            points=system.points,
            joints=[f"{a.name}.q{i + 1}" for a in robot.arms for i in range(a.n_joints)],
        )
        if rigid:
            rigid_arm = rigid[0]
            tip = chain.tip_pose(np.asarray(q_ref, dtype=float), rigid_arm)
            pose_mode, rigid_offset = POSE_RIGID, compose(inverse(tip), pose0)
        elif np.linalg.norm(placements[1, :2] - placements[0, :2]) < 1e-9:
            raise ModelError(
                "two point grasps at one point: the object's pose does not follow from the tips",
                field="grasps",
            )
        return cls(
            **{
                **chain.__dict__,
                "pose_mode": pose_mode,
                "rigid_arm": rigid_arm,
                "rigid_offset": rigid_offset,
            }
        )

    # -- kinematics --------------------------------------------------------------------------
    def arm_frames(self, q: Vector, a: int) -> tuple[Matrix, Vector]:
        """Arm ``a``'s joint positions and the tip, ``(m_a + 1, 2)`` m, and its absolute link
        angles, ``(m_a,)`` rad, at joint angles ``q`` ``(m,)``."""
        sl = self.arm_slice(a)
        phi = self.bases[a, 2] + np.cumsum(q[sl])
        steps = self.lengths[sl, None] * np.column_stack([np.cos(phi), np.sin(phi)])
        p = np.vstack([self.bases[a, :2], self.bases[a, :2] + np.cumsum(steps, axis=0)])
        return p, phi

    def tip_pose(self, q: Vector, a: int) -> Vector:
        """Arm ``a``'s tip pose ``[x, y, angle]``."""
        p, phi = self.arm_frames(q, a)
        return np.array([p[-1, 0], p[-1, 1], phi[-1]])

    def object_pose(self, q: Vector) -> Vector:
        """The object pose ``[x, y, angle]`` the joint angles ``q`` imply (module docstring)."""
        if self.pose_mode == POSE_RIGID:
            return compose(self.tip_pose(q, self.rigid_arm), self.rigid_offset)
        t = [self.arm_frames(q, a)[0][-1] for a in (0, 1)]
        c = self.grasp_placements[:, :2]
        dc, dt = c[1] - c[0], t[1] - t[0]
        angle = np.arctan2(dc[0] * dt[1] - dc[1] * dt[0], dc @ dt)
        centre = 0.5 * (t[0] + t[1]) - rot2(angle) @ (0.5 * (c[0] + c[1]))
        return np.array([centre[0], centre[1], angle])

    def frame_jacobian(self, q: Vector, a: int, upto: int, point: Vector, angle: float) -> Matrix:
        """Twist Jacobian ``(3, m)`` of a frame at ``point`` (angle ``angle``) moved by arm
        ``a``'s joints 1..``upto``, in the frame's axes (zero columns elsewhere)."""
        p, _ = self.arm_frames(q, a)
        sl = self.arm_slice(a)
        d = point - p[:upto]
        R = rot2(angle)
        J = np.zeros((3, self.n_joints))
        J[:2, sl.start : sl.start + upto] = R.T @ np.vstack([-d[:, 1], d[:, 0]])
        J[2, sl.start : sl.start + upto] = 1.0
        return J

    def transmission_pose(self, pose: Vector, a: int) -> Vector:
        """World pose of arm ``a``'s transmission frame for object pose ``pose``."""
        return compose(pose, self.grasp_placements[a])

    def tip_jacobian(self, q: Vector, pose: Vector, a: int) -> Matrix:
        r""":math:`J_{oa}` ``(3, m)``: arm a's tip twist at its contact, transmission axes."""
        tr = self.transmission_pose(pose, a)
        return self.frame_jacobian(q, a, self.arm_joints[a], tr[:2], float(tr[2]))

    def vo_pose(self, q: Vector, i: int) -> Vector:
        """World pose of virtual object i's frame."""
        a, link = int(self.vo_arm[i]), int(self.vo_link[i])
        p, phi = self.arm_frames(q, a)
        ang = phi[link - 1]
        pt = p[link - 1] + self.vo_offset[i] * np.array([np.cos(ang), np.sin(ang)])
        return np.array([pt[0], pt[1], ang])

    def matrices(self, q: Vector, pose: Vector) -> tuple[Matrix, list[Matrix], list[Matrix]]:
        r"""β_o ``(L, m)``, the J_vo ``(3, m)`` and the J_v ``(6, m)`` (corrected eq. 20) at
        joint angles ``q`` ``(m,)`` and object pose ``pose`` ``(3,)``, as
        :meth:`mpcc.models.DualArmSystem.matrices` computes them."""
        q = np.asarray(q, dtype=float)
        J_o = [self.tip_jacobian(q, pose, a) for a in (0, 1)]
        beta_o = np.vstack([J_o[a][list(self.grasp_rows[a])] for a in (0, 1)])
        J_vo, J_v = [], []
        for i in range(self.n_vo):
            a, link = int(self.vo_arm[i]), int(self.vo_link[i])
            vo = self.vo_pose(q, i)
            j1 = self.frame_jacobian(q, a, link, vo[:2], float(vo[2]))
            sl = self.arm_slice(a)
            distal = np.zeros_like(J_o[a])
            distal[:, sl.start + link : sl.stop] = J_o[a][:, sl.start + link : sl.stop]
            at_contact = self.transfer[i] @ J_o[1 - a] - distal
            tr_to_vo = compose(inverse(vo), self.transmission_pose(pose, a))
            J_vo.append(j1)
            J_v.append(np.vstack([j1, adjoint(tr_to_vo) @ at_contact]))
        return beta_o, J_vo, J_v

    def point_map(self, beta_o: Matrix, J_vo: list[Matrix]) -> Matrix:
        r""":math:`M_\theta` ``(nl, m)``: the controlled points' displacements per joint
        motion that the grasp allows (the object's through :math:`G_o^+\beta_o`)."""
        return np.vstack([*J_vo, self.G_o_pinv @ beta_o])

    def beta(self, beta_o: Matrix, J_v: list[Matrix]) -> Matrix:
        """The paper's β (eq. 26), ``(T, m)``."""
        return np.vstack([*J_v, beta_o])

    def transmission_weights(self, weights: tuple[float, ...]) -> Vector:
        """The diagonal of the paper's W ``(T,)`` for per-block weights (points order)."""
        sizes = [6] * self.n_vo + [self.n_transmitted]
        return np.concatenate([np.full(n, w) for n, w in zip(sizes, weights, strict=True)])
