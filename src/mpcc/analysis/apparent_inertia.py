r"""The inertia of the closed chain, and the apparent inertia it presents at each point.

With z = [θ; X_o] and N an orthonormal basis of the motions the grasp allows
(:func:`mpcc.analysis.compliance.allowed_motions`), the chain's small motions are z = N s,
and its kinetic energy is :math:`\tfrac12\dot s^T M_r \dot s` with

.. math:: M_r = N^T M_z N,\qquad
          M_z = \mathrm{blkdiag}\big(M_{arms}(\theta),\ M_o\big),

where :math:`M_{arms}(\theta)` ``(m, m)`` is the arms' joint-space mass matrix at the
posture (Pinocchio's CRBA on the robot model: the links' masses and inertias, plus the
model's joint armature, which is zero unless the robot file declares one; locked joints
are not coordinates and their links move with their parent) and :math:`M_o` the grasped
object's mass and inertia about its frame origin (its centre of mass) in object axes:
diag(m_o, m_o, I_o) planar, blkdiag(m_o I₃, I_o) spatial. The grasp (rigid, no slip) ties
the object to the tips, so restricting M_z to the allowed motions adds the object's
inertia to the arms' through the grasp. Virtual objects are points on the links: they
carry no mass of their own.

The apparent inertia of point i alone — the inertia a force applied at that point feels,
every other point free — is

.. math:: \Lambda_i = \big(P_i N M_r^{-1} N^T P_i^T\big)^{-1}\quad (l, l),

kg on translations, kg·m² on rotations (mixed units off the diagonal). It does not
depend on the basis N. The stacked inverse over all points is singular whenever there
are more controlled coordinates than free motions, so each point is taken alone.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pinocchio as pin

from mpcc.analysis.compliance import allowed_motions
from mpcc.linalg import block_diag, sym
from mpcc.models.system import ChainMatrices, DualArmSystem
from mpcc.scenario.schema import Scenario
from mpcc.scenario.spatial import SpatialScenario
from mpcc.types import Matrix, Vector

IMMOBILE_RTOL = 1e-9
"""A point counts as immobile in some direction when the smallest eigenvalue of its
Λ_i⁻¹ is at most this times the largest over all points."""


class ApparentInertia(NamedTuple):
    """The chain's inertia on the allowed motions and at each point.

    Attributes:
        N: Orthonormal basis of the allowed motions of z, ``(m + l, d)``.
        M_r: :math:`N^T M_z N` ``(d, d)``.
        points: Point names (``mats.points`` order).
        Lambda: Per point its apparent inertia Λ_i ``(l, l)``; ``None`` when the chain
            cannot move the point in some direction (infinite inertia there).
        inverse: Per point Λ_i⁻¹ ``(l, l)``, 1/kg and 1/(kg·m²), always finite.
    """

    N: Matrix
    M_r: Matrix
    points: list[str]
    Lambda: dict[str, Matrix | None]
    inverse: dict[str, Matrix]


def chain_inertia(scenario: Scenario | SpatialScenario, system: DualArmSystem, q: Vector) -> Matrix:
    """:math:`M_z` ``(m + l, m + l)``: the arms' joint-space inertia at ``q`` (Pinocchio's
    CRBA, kg·m², in the robot's joint order) and the object's, about its origin (= its
    centre of mass), object axes: diag(m_o, m_o, I_o) for a planar scenario (l = 3),
    blkdiag(m_o I₃, I_o) for a spatial one (l = 6)."""
    robot = system.robot
    data = robot.model.createData()
    M_arms = np.asarray(pin.crba(robot.model, data, robot.model_q(np.asarray(q, dtype=float))))
    if robot.order is not None:
        M_arms = M_arms[np.ix_(robot.order, robot.order)]
    mass, inertia = scenario.object.mass, np.asarray(scenario.object.inertia, dtype=float)
    if system.task.dim == 3:
        M_o = np.diag([mass, mass, float(inertia)])
    else:
        M_o = block_diag(mass * np.eye(3), inertia)
    return block_diag(sym(M_arms), M_o)


def point_mobilities(P: Matrix, N: Matrix, M_r: Matrix, l: int) -> list[Matrix]:
    r""":math:`\Lambda_i^{-1} = P_i N M_r^{-1} N^T P_i^T` ``(l, l)`` of each l-row block of
    P ``(nl, m + l)``, from N ``(m + l, d)`` and M_r ``(d, d)``."""
    PN = P @ N
    mobility = PN @ np.linalg.solve(M_r, PN.T)
    return [sym(mobility[i * l : (i + 1) * l, i * l : (i + 1) * l]) for i in range(P.shape[0] // l)]


def point_inertias(P: Matrix, N: Matrix, M_r: Matrix, l: int) -> list[Matrix | None]:
    """Λ_i ``(l, l)`` of each point (:func:`point_mobilities` inverted); ``None`` for a
    point that some direction cannot move (a singular Λ_i⁻¹: infinite inertia there)."""
    inv = point_mobilities(P, N, M_r, l)
    top = max(float(np.linalg.norm(Y, 2)) for Y in inv)
    out: list[Matrix | None] = []
    for Y in inv:
        low = float(np.linalg.eigvalsh(Y).min())
        out.append(
            sym(np.asarray(np.linalg.inv(Y), dtype=np.float64))
            if low > IMMOBILE_RTOL * top
            else None
        )
    return out


def apparent_inertia(mats: ChainMatrices, M_z: Matrix) -> ApparentInertia:
    """The apparent inertia of every controlled point at the posture of ``mats``.

    Args:
        mats: The chain's matrices at the posture.
        M_z: :func:`chain_inertia` at the same posture ``(m + l, m + l)``.
    """
    N = allowed_motions(mats)
    M_r = sym(N.T @ M_z @ N)
    lam = point_inertias(mats.P, N, M_r, mats.task_dim)
    inv = point_mobilities(mats.P, N, M_r, mats.task_dim)
    pts = list(mats.points)
    return ApparentInertia(
        N, M_r, pts, dict(zip(pts, lam, strict=True)), dict(zip(pts, inv, strict=True))
    )
