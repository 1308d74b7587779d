r"""Damping at the controlled points: the damping-ratio formula and the realised damping.

**Desired damping from a ratio.** A point of apparent inertia Λ ``(l, l)`` and desired
stiffness K* ``(l, l)`` is given the damping ratio ζ in every one of its own modes
(:math:`K^*\phi = \omega^2\Lambda\phi`) by

.. math:: D^* = 2\zeta\,\Lambda^{1/2}\big(\Lambda^{-1/2}K^*\Lambda^{-1/2}\big)^{1/2}\Lambda^{1/2}

(symmetric square roots): in Λ-normalised coordinates :math:`y = \Lambda^{1/2}x` the
stiffness is :math:`\tilde K = \Lambda^{-1/2}K^*\Lambda^{-1/2}` with modes ω_i, and the
damping :math:`2\zeta\tilde K^{1/2}` gives each the ratio ζ. When Λ and K* commute it is
:math:`2\zeta(\Lambda K^*)^{1/2}`.

**Realised damping.** A joint damping B_j ``(m, m)`` acts on the closed chain as the
generalised damping :math:`N^T B N` with B = blkdiag(B_j, 0) (the object has no damper
of its own), so a force at the points meets the point mobility

.. math:: Y = P N (N^T B N)^{-1} N^T P^T\quad (nl, nl),

the structure of the true compliance (:mod:`mpcc.analysis.compliance`) with K_j → B_j,
and the realised point damping is :math:`Y^{-1}` when Y is invertible (nl ≤ d and the
points independent).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from mpcc.analysis.compliance import true_compliance
from mpcc.linalg import sym
from mpcc.models.system import ChainMatrices
from mpcc.types import Matrix


def inverse(A: Matrix) -> Matrix:
    """A⁻¹ of a square invertible matrix, as float64."""
    return np.asarray(np.linalg.inv(A), dtype=np.float64)


def spd_sqrt(A: Matrix) -> Matrix:
    """The symmetric positive square root of a symmetric positive-semidefinite matrix."""
    w, U = np.linalg.eigh(sym(A))
    return sym((U * np.sqrt(np.clip(w, 0.0, None))) @ U.T)


def ratio_damping(Lambda: Matrix, K_star: Matrix, zeta: float) -> Matrix:
    r""":math:`D^* = 2\zeta\Lambda^{1/2}(\Lambda^{-1/2}K^*\Lambda^{-1/2})^{1/2}\Lambda^{1/2}`.

    Args:
        Lambda: Apparent inertia ``(l, l)``, kg and kg·m², positive definite.
        K_star: Desired stiffness ``(l, l)``, N/m and N·m/rad.
        zeta: Damping ratio ζ > 0.

    Returns:
        D* ``(l, l)``, N·s/m and N·m·s/rad.
    """
    S = spd_sqrt(Lambda)
    S_inv = inverse(S)
    return sym(2.0 * zeta * S @ spd_sqrt(S_inv @ K_star @ S_inv) @ S)


class PointDamping(NamedTuple):
    """The damping B_j realises at the controlled points.

    Attributes:
        mobility: Y = P N (NᵀBN)⁻¹ NᵀPᵀ ``(nl, nl)``, m/(N·s) and rad/(N·m·s); ``None``
            when a motion of the chain is undamped.
        damping: Y⁻¹ ``(nl, nl)`` when Y is invertible, else ``None``.
        undamped_modes: Motions of the closed chain that B_j does not damp.
    """

    mobility: Matrix | None
    damping: Matrix | None
    undamped_modes: int


def point_damping(mats: ChainMatrices, B_j: Matrix, rtol: float = 1e-9) -> PointDamping:
    """The mobility and damping that the joint damping ``B_j`` ``(m, m)`` realises at the
    controlled points of ``mats``."""
    t = true_compliance(mats, B_j)
    Y = t.C
    if Y is None:
        return PointDamping(None, None, t.zero_stiffness_modes)
    s = np.linalg.svd(Y, compute_uv=False)
    D = sym(inverse(Y)) if s.min() > rtol * s.max() else None
    return PointDamping(Y, D, 0)
