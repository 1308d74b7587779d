r"""Weighted least squares over a positive-definite cone, in closed form.

``exact``'s fallback, when C* cannot be realised, is

.. math::

   \min_{X \succeq \epsilon I}\ \big\| D\,(B X B^T - C^*)\,D \big\|_F ,

with :math:`B = U_r\Sigma_r` ``(nl, r)`` of full column rank and D a positive diagonal
scaling. The optimum is unique and has a closed form (proof in docs/derivations.md §16):
with the thin SVD :math:`DB = \tilde U \tilde S \tilde V^T` and
:math:`\hat A = \tilde U^T D C^* D\,\tilde U` ``(r, r)``,

.. math::

   X^\star = \epsilon I + \tilde V \tilde S^{-1}\,
             \Pi_+\!\big(\hat A - \epsilon \tilde S^2\big)\,\tilde S^{-1}\tilde V^T ,

where :math:`\Pi_+` projects a symmetric matrix on the positive-semidefinite cone
(negative eigenvalues set to zero). The bound :math:`X \succeq \epsilon I` binds exactly
when :math:`\hat A - \epsilon\tilde S^2` has a negative eigenvalue: the optimum is then the
projection onto the translated cone :math:`\{Y \succeq \epsilon\tilde S^2\}` in the scaled
coordinates :math:`Y = \tilde S\tilde V^T X \tilde V\tilde S`, not an eigenvalue clipping
of the unbounded optimum afterwards.

The compiled twin for the controllers' ticks is :func:`mpcc.control.kernel_lsq.lsq_task_compliance`
(the same formula; ``tests/test_psd_least_squares.py`` holds both equal and checks them
against a convex program).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from mpcc.types import Matrix, Vector


class PsdLeastSquares(NamedTuple):
    r"""The optimum of the weighted least squares.

    Attributes:
        X: The optimal task compliance ``(r, r)``, rad/(N·m) in joint terms.
        objective: :math:`\|D(BX^\star B^T - C^*)D\|_F^2` (dimensionless).
        bound_active: Number of directions where :math:`X \succeq \epsilon I` binds.
    """

    X: Matrix
    objective: float
    bound_active: int


def default_epsilon(C_star: Matrix, sigma_max: float) -> float:
    r"""The bound :math:`\epsilon = 10^{-9}\|C^*\|_2/\sigma_{max}^2` of ``exact``'s fallback.

    Args:
        C_star: Desired compliance ``(nl, nl)``.
        sigma_max: Largest singular value of the point map M (its units over rad).
    """
    return 1e-9 * float(np.linalg.norm(C_star, 2)) / float(sigma_max) ** 2


def psd_least_squares(B: Matrix, C_star: Matrix, D: Vector, eps: float) -> PsdLeastSquares:
    r"""The closed-form optimum of :math:`\min_{X\succeq\epsilon I}\|D(BXB^T - C^*)D\|_F`.

    Args:
        B: ``(nl, r)`` of full column rank r.
        C_star: Symmetric target ``(nl, nl)``.
        D: Positive diagonal of the scaling ``(nl,)``.
        eps: Lower bound ε > 0 of X's eigenvalues.

    Returns:
        The optimum, its objective and how many directions the bound holds.
    """
    Ut, St, Vt = np.linalg.svd(D[:, None] * B, full_matrices=False)
    Ct = D[:, None] * C_star * D[None, :]
    A_hat = Ut.T @ Ct @ Ut
    shifted = A_hat - eps * np.diag(St**2)
    lam, W = np.linalg.eigh(0.5 * (shifted + shifted.T))
    Z = (W * np.maximum(lam, 0.0)) @ W.T
    F = Vt.T / St  # Ṽ S̃⁻¹
    X = eps * np.eye(B.shape[1]) + F @ Z @ F.T
    X = 0.5 * (X + X.T)
    DB = D[:, None] * B
    residual = DB @ X @ DB.T - Ct
    return PsdLeastSquares(X, float(np.sum(residual**2)), int(np.count_nonzero(lam < 0.0)))


__all__ = ["PsdLeastSquares", "default_epsilon", "psd_least_squares"]
