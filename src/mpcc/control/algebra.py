r"""The ``exact`` and ``paper`` stiffness without SVDs: closed forms for a control loop.

**exact** (:class:`mpcc.methods.ExactMethod`). Let :math:`M_\theta` ``(nl, m)`` map joint
motions to the controlled points' displacements (:meth:`PlanarChain.point_map`) and
:math:`U = \beta_o^T V_{int}` ``(m, n_int)`` span the internal (squeeze) directions, the
joint motions the grasp forbids; :math:`\Pi_{int} = U (U^TU)^{-1} U^T` projects on them
and :math:`A = M_\theta (I - \Pi_{int})` is the point map on the allowed motions. When
A has full row rank (C* realisable), the method's answer is, in closed form,

.. math::

   K_j = A^T\big(C^{*-1} - k_p (AA^T)^{-1}\big)A + k_p I + (k_{int} - k_p)\,\Pi_{int},
   \qquad k = \big(\det(AA^T) / \det C^*\big)^{1/nl}.

Derivation: with the SVD :math:`M = U_M\Sigma V_1^T` of the method's point map on an
orthonormal basis Q of the allowed motions, :math:`A = MQ^T`,
:math:`V_1X^{-1}V_1^T = M^TC^{*-1}M` and :math:`V_2V_2^T = I - M^+M`, so
:math:`QK_sQ^T = A^TC^{*-1}A + k_p(I - \Pi_{int} - A^+A)` with
:math:`A^+A = A^T(AA^T)^{-1}A`; the default posture and internal stiffness, the geometric
mean of the eigenvalues of :math:`X^{-1} = \Sigma U_M^TC^{*-1}U_M\Sigma`, is
:math:`\det(\Sigma^2)^{1/nl}\det(C^*)^{-1/nl}` = k above. One thin QR of :math:`A^T`
(:math:`AA^T = R^TR`: its determinant and inverse) and one of the tiny U
(:math:`\Pi_{int} = Q_{int}Q_{int}^T`) replace the library's two SVDs, and the basis Q is
never formed.

Rank: the library calls C* realisable when the smallest singular value of M exceeds
1e-9 (``rtol``) times the largest. Here R must be invertible and
:math:`\|R\|_F\,\|R^{-1}\|_F \le 1/\mathrm{rtol}`, i.e.
:math:`\mathrm{tr}(AA^T)\,\mathrm{tr}((AA^T)^{-1}) \le \mathrm{rtol}^{-2}`; the Frobenius
product bounds :math:`\sigma_{max}/\sigma_{min}` from above within a factor nl, so a
posture is refused at most for singular-value ratios between 1e-9 and nl·1e-9, where the
library would still answer (with a K_j that large).

**paper** (:class:`mpcc.methods.PaperMethod`, Z = 0). Its joint compliance does not
depend on the maximum-rank decomposition (``docs/derivations.md`` §5), so any
rank-revealing one serves: a column-pivoted QR :math:`\beta\Pi = Q_1R_1` (rank s where
:math:`|R_{ii}| > \mathrm{rtol}|R_{11}|`, the pivoted-QR stand-in for the SVD's rank)
gives :math:`\beta_a = Q_1`, :math:`\beta_b = R_1\Pi^T`. With the thin QR
:math:`R_1^T = Z T` ``(m, s)``, :math:`\beta_b^+ = \Pi Z T^{-T}`, so
:math:`C_j = (\Pi Z) S (\Pi Z)^T` with

.. math:: S = E C^* E^T,\quad E = T^{-T} X,\quad X = (W\beta_a)^*\,W G

``(s, s)``. C_j's non-zero eigenvalues are S's, so the paper's eigen pseudo-inverse (eqs.
45–49) is :math:`K_j = (\Pi Z V) \Gamma (\Pi Z V)^T` from the eigen-decomposition
:math:`S = V\Lambda V^T` with the same cut (:math:`\gamma_i = 1/\lambda_i` where
:math:`|\lambda_i| > \mathrm{rtol}\max|\lambda|`, else 0). One pivoted QR, one thin QR and
one s×s eigen-decomposition replace an m×m SVD, an m×m eigen-decomposition and a
pseudo-inverse.

This module holds the NumPy and the direct-LAPACK (``scipy.linalg.lapack``) versions;
:mod:`mpcc.control.kernels` holds the compiled (numba) one. All three are tested against
the library's methods.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
import scipy.linalg
from scipy.linalg import lapack

from mpcc.linalg import RANK_RTOL
from mpcc.types import Matrix, Vector

Flavor = Literal["numpy", "lapack"]


class NotRealisableError(ArithmeticError):
    """The point map has not full row rank at this posture: C* cannot be realised."""


def _qr_r(a: Matrix, flavor: Flavor) -> tuple[Matrix, Matrix]:
    """Thin QR of a tall ``a`` ``(m, n)``: Q ``(m, n)`` and upper-triangular R ``(n, n)``."""
    if flavor == "lapack":
        qr, tau, _work, _info = lapack.dgeqrf(a)
        n = a.shape[1]
        R = np.triu(qr[:n])
        q, _work, _info = lapack.dorgqr(qr, tau)
        return np.asarray(q), R
    q, r = np.linalg.qr(a)
    return q, r


def _tri_inverse(R: Matrix, flavor: Flavor) -> Matrix:
    """Inverse of an upper-triangular R; raises :class:`NotRealisableError` when singular."""
    if np.any(np.diag(R) == 0.0):
        raise NotRealisableError
    if flavor == "lapack":
        inv, info = lapack.dtrtri(R, lower=0)
        if info != 0:
            raise NotRealisableError
        return np.asarray(inv)
    return np.asarray(scipy.linalg.solve_triangular(R, np.eye(R.shape[0])))


def internal_basis(beta_o: Matrix, V_int: Matrix, flavor: Flavor = "numpy") -> Matrix:
    r"""Orthonormal basis ``(m, n_int)`` of the joint motions the grasp forbids, the range
    of :math:`\beta_o^T V_{int}`."""
    U = beta_o.T @ V_int
    if U.shape[1] == 0:
        return U
    return _qr_r(U, flavor)[0]


def exact_stiffness(
    M_theta: Matrix,
    beta_o: Matrix,
    V_int: Matrix,
    C_inv: Matrix,
    logdet_C: float,
    posture: float | None = None,
    internal: float | None = None,
    rtol: float = RANK_RTOL,
    flavor: Flavor = "numpy",
) -> tuple[Matrix, float, float]:
    r"""The ``exact`` K_j ``(m, m)`` N·m/rad, k_p and k_int (module docstring).

    Args:
        M_theta: Point map ``(nl, m)``.
        beta_o: Grasp Jacobian ``(L, m)``.
        V_int: Internal-force basis ``(L, n_int)``.
        C_inv: :math:`C^{*-1}` ``(nl, nl)``.
        logdet_C: :math:`\log\det C^*`.
        posture, internal: k_p and k_int, N·m/rad; ``None`` for the task scale k.
        rtol: Rank tolerance (relative, on singular values).
        flavor: ``"numpy"`` (np.linalg) or ``"lapack"`` (scipy.linalg.lapack directly).

    Raises:
        NotRealisableError: A has not full row rank (to ``rtol``).
    """
    m, nl = M_theta.shape[1], M_theta.shape[0]
    if nl > m - V_int.shape[1]:
        raise NotRealisableError  # more controlled coordinates than free motions
    Qi = internal_basis(beta_o, V_int, flavor)
    A = M_theta - (M_theta @ Qi) @ Qi.T
    Q, R = _qr_r(A.T, flavor)
    Ri = _tri_inverse(R, flavor)
    if np.linalg.norm(R) * np.linalg.norm(Ri) > 1.0 / rtol:
        raise NotRealisableError
    k = float(np.exp((2.0 * np.log(np.abs(np.diag(R))).sum() - logdet_C) / nl))
    kp = k if posture is None else posture
    ki = k if internal is None else internal
    middle = R @ C_inv @ R.T
    middle[np.diag_indices(nl)] -= kp
    K = Q @ middle @ Q.T + (ki - kp) * (Qi @ Qi.T)
    K[np.diag_indices(m)] += kp
    return 0.5 * (K + K.T), kp, ki


def pivoted_qr_rank(beta: Matrix, rtol: float, flavor: Flavor) -> tuple[Matrix, Matrix, Vector]:
    """Column-pivoted QR of β ``(T, m)``: Q_1 ``(T, s)``, R_1 ``(s, m)`` (columns in pivot
    order) and the pivots ``(m,)``, with s the numerical rank."""
    if flavor == "lapack":
        qr, jpvt, tau, _work, _info = lapack.dgeqp3(beta)
        piv = np.asarray(jpvt) - 1
        r_diag = np.abs(np.diag(qr))
        s = int(np.count_nonzero(r_diag > rtol * r_diag[0])) if r_diag[0] > 0 else 0
        R1 = np.triu(qr[:s])
        q, _w, _info = lapack.dorgqr(qr[:, :s], tau[:s])
        return np.asarray(q), R1, piv
    Q, R, piv = scipy.linalg.qr(beta, mode="economic", pivoting=True)
    r_diag = np.abs(np.diag(R))
    s = int(np.count_nonzero(r_diag > rtol * r_diag[0])) if r_diag[0] > 0 else 0
    return Q[:, :s], R[:s], piv


def paper_stiffness(
    beta: Matrix,
    G: Matrix,
    C_star: Matrix,
    w: Vector,
    rtol: float = RANK_RTOL,
    flavor: Flavor = "numpy",
) -> tuple[Matrix, int, int]:
    r"""The ``paper`` K_j ``(m, m)`` (Z = 0), rank s of β and the number of zero stiffness
    eigenvalues (module docstring).

    Args:
        beta: The paper's β ``(T, m)``.
        G: The paper's G ``(T, nl)``.
        C_star: C* ``(nl, nl)``.
        w: Diagonal of the priority weights W ``(T,)``.
        rtol: Rank tolerance of β and of "λ = 0" in eq. 49.
        flavor: ``"numpy"`` (scipy's pivoted QR, NumPy eigh) or ``"lapack"``
            (dgeqp3, dorgqr, dgeqrf, dsyevd directly).
    """
    m = beta.shape[1]
    Q1, R1, piv = pivoted_qr_rank(beta, rtol, flavor)
    s = Q1.shape[1]
    if s == 0:
        return np.zeros((m, m)), 0, m
    WQ = w[:, None] * Q1
    X = np.linalg.solve(WQ.T @ WQ, WQ.T @ (w[:, None] * G))
    if flavor == "lapack":
        zt, tau, _w, _info = lapack.dgeqrf(R1.T)
        T = np.triu(zt[:s])
        Z, _w, _info = lapack.dorgqr(zt, tau)
        E, _info = lapack.dtrtrs(T, X, lower=0, trans=1)
        S = E @ C_star @ E.T
        lam, V, _info = lapack.dsyevd(0.5 * (S + S.T), compute_v=1, lower=1)
    else:
        Z, T = np.linalg.qr(R1.T)
        E = scipy.linalg.solve_triangular(T, X, trans="T")
        S = E @ C_star @ E.T
        lam, V = np.linalg.eigh(0.5 * (S + S.T))
    top = float(np.abs(lam).max(initial=0.0))
    keep = np.abs(lam) > rtol * top if top > 0 else np.zeros(s, dtype=bool)
    B = np.empty((m, int(keep.sum())))
    B[piv] = Z @ V[:, keep]
    K = (B / lam[keep]) @ B.T
    return 0.5 * (K + K.T), s, m - int(keep.sum())
