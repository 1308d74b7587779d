r"""The motions the closed chain allows, parametrised by joint angles.

The grasp constraint :math:`A z = 0` (z = [θ; X_o]) leaves a d-dimensional space of
motions, d = m + l − (l_c1 + l_c2). Because rank G_o = l, an allowed motion is fixed by
its joint part, so the allowed joint motions :math:`\mathcal S = \mathrm{range}\,N_\theta`
are a d-dimensional subspace of joint space, and every quantity can be written in an
orthonormal basis Q of it (radians: one unit for every coordinate):

* generalized stiffness :math:`K_s = Q^T K_j Q` ``(d, d)``, N·m/rad;
* controlled-point map :math:`M` ``(nl, d)``: the points' displacement per unit motion
  along each column of Q (via dX_o = N_x N_θ⁺ dθ for the object);
* true compliance :math:`C_{true} = M K_s^{-1} M^T` (the null-space formula of
  :mod:`mpcc.analysis.compliance` in these coordinates; the formula does not depend on
  the basis);
* the joint motions outside :math:`\mathcal S` (dimension l_c1 + l_c2 − l) are the
  internal, squeezing directions: the closed chain cannot move along them, so their
  stiffness changes internal forces but no compliance.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mpcc.analysis.compliance import allowed_motions
from mpcc.linalg import RANK_RTOL, sym
from mpcc.models.system import ChainMatrices
from mpcc.types import Matrix


@dataclass(frozen=True)
class JointMotions:
    """Allowed joint motions of the closed chain.

    Attributes:
        Q: Orthonormal basis of the allowed joint motions, ``(m, d)``.
        M: Controlled-point displacements per motion along Q's columns, ``(nl, d)``.
        Q_internal: Orthonormal basis of the internal (squeeze) directions,
            ``(m, l_c1 + l_c2 − l)``.
    """

    Q: Matrix
    M: Matrix
    Q_internal: Matrix

    @property
    def dim(self) -> int:
        """d, the number of independent motions of the closed chain."""
        return int(self.Q.shape[1])

    def generalized_stiffness(self, K_j: Matrix) -> Matrix:
        """:math:`K_s = Q^T K_j Q` ``(d, d)``."""
        return self.Q.T @ K_j @ self.Q

    def lift(self, K_s: Matrix, k_internal: float) -> Matrix:
        r"""The joint stiffness :math:`K_j = Q K_s Q^T + k_{int} Q_\perp Q_\perp^T` ``(m, m)``.

        Its restriction to the allowed motions is ``K_s``; the internal directions get
        ``k_internal`` (N·m/rad) and no coupling.
        """
        K = self.Q @ K_s @ self.Q.T + k_internal * (self.Q_internal @ self.Q_internal.T)
        return sym(K)


def joint_motions(mats: ChainMatrices, rtol: float = RANK_RTOL) -> JointMotions:
    """The allowed joint motions of the chain described by ``mats``."""
    return motions_from_null_space(allowed_motions(mats, rtol), mats.P, mats.n_joints)[0]


def motions_from_null_space(N: Matrix, P: Matrix, m: int) -> tuple[JointMotions, Matrix]:
    """:class:`JointMotions` from a basis N ``(m + k, d)`` of allowed motions of
    z = [θ; object coordinates] and the point map P ``(nl, m + k)``.

    Also returns T ``(m + k, d)``: the motion of z along each column of Q.
    """
    u, s, vt = np.linalg.svd(N[:m], full_matrices=True)
    d = N.shape[1]
    # N_θ = u_d s vtᵀ has full column rank (rank G_o = l): Q = u_d, and a motion Q e_k is
    # z = N vtᵀ s⁻¹ e_k.
    T = N @ (vt.T / s)
    return JointMotions(Q=u[:, :d], M=P @ T, Q_internal=u[:, d:]), T
