r"""The paper's inverse method, faithfully (the paper's §3, eqs. 32–49).

1. Transmission compliance: :math:`C_{tr}^* = G C^* G^T` (eq. 28).
2. Maximum-rank decomposition :math:`\beta = \beta_a \beta_b` with
   :math:`s = \mathrm{rank}\,\beta` (eqs. 32–33), from the SVD
   :math:`\beta = U \Sigma V^T`: :math:`\beta_a = U_s \Sigma_s`, :math:`\beta_b = V_s^T`.
   The final C_j does not depend on which decomposition is taken.
3. Weighted least squares (eqs. 34–37):
   :math:`C_{jb} = (W\beta_a)^* W C_{tr}^* W^T \{(W\beta_a)^*\}^T`,
   :math:`(W\beta_a)^* = \{(W\beta_a)^T W\beta_a\}^{-1}(W\beta_a)^T`.
4. Joint compliance (eqs. 38–39): :math:`C_j = \beta_b^+ C_{jb} (\beta_b^+)^T
   + [Z - \beta_b^+\beta_b Z (\beta_b^+\beta_b)^T]`, Z = 0 by default (minimum norm).
   (Eq. 39's OCR reads :math:`(\beta_b^+)^+`; the transpose is meant, as eq. 42 shows.)
   When β has full row rank the exact case (eq. 41) :math:`C_j = \beta^+ C_{tr}^* (\beta^T)^+`
   is used; it coincides with steps 2–4.
5. Joint stiffness by the eigen pseudo-inverse (eqs. 45–49): :math:`C_j = U \Lambda U^T`,
   :math:`K_j = U \Lambda^+ U^T` with :math:`\gamma_i = 1/\lambda_i` where
   :math:`\lambda_i > \mathrm{rtol}\,\lambda_{\max}` and 0 elsewhere.

Tolerances: :data:`mpcc.linalg.RANK_RTOL` (1e-9, relative to the largest singular value or
eigenvalue) for rank s and for "λ_i = 0" in eq. 49; both are settable.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from mpcc.linalg import RANK_RTOL, numerical_rank, pinv, sym
from mpcc.methods.base import Method, Problem, Synthesis
from mpcc.types import Matrix


def max_rank_decomposition(beta: Matrix, rtol: float = RANK_RTOL) -> tuple[Matrix, Matrix]:
    r""":math:`\beta = \beta_a\beta_b`, :math:`\beta_a` ``(T, s)`` full column rank,
    :math:`\beta_b` ``(s, m)`` with orthonormal rows (eqs. 32–33)."""
    u, sv, vt = np.linalg.svd(beta, full_matrices=False)
    s = numerical_rank(sv, rtol)
    return u[:, :s] * sv[:s], vt[:s]


def eigen_pseudo_inverse(C_j: Matrix, rtol: float = RANK_RTOL) -> tuple[Matrix, int]:
    r"""The paper's eqs. 45–49: :math:`K_j = U\Lambda^+U^T`. Returns K_j and the number of
    eigenvalues of C_j treated as zero (they become zero stiffness)."""
    lam, u = np.linalg.eigh(sym(C_j))
    top = float(np.abs(lam).max(initial=0.0))
    keep = np.abs(lam) > rtol * top if top > 0 else np.zeros_like(lam, dtype=bool)
    gamma = np.zeros_like(lam)
    gamma[keep] = 1.0 / lam[keep]
    return sym((u * gamma) @ u.T), int(np.count_nonzero(~keep))


def paper_joint_compliance(
    beta: Matrix,
    G: Matrix,
    C_star: Matrix,
    W: Matrix,
    Z: Matrix | None = None,
    rtol: float = RANK_RTOL,
) -> tuple[Matrix, dict[str, object]]:
    """The paper's eqs. 28 and 32–41: the joint compliance C_j ``(m, m)`` and what was decided."""
    C_tr = G @ C_star @ G.T
    beta_a, beta_b = max_rank_decomposition(beta, rtol)
    s = beta_b.shape[0]
    full_row_rank = s == beta.shape[0]
    if full_row_rank:
        beta_pinv = pinv(beta, rtol)
        C_j = beta_pinv @ C_tr @ beta_pinv.T
    else:
        wa = W @ beta_a
        wa_star = np.linalg.solve(wa.T @ wa, wa.T)
        C_jb = wa_star @ W @ C_tr @ W.T @ wa_star.T
        bb_pinv = beta_b.T  # orthonormal rows: the pseudo-inverse is the transpose
        C_j = bb_pinv @ C_jb @ bb_pinv.T
    if Z is not None:
        proj = beta_b.T @ beta_b
        C_j = C_j + Z - proj @ Z @ proj.T
    info: dict[str, object] = {
        "beta_shape": list(beta.shape),
        "beta_rank": int(s),
        "case": "exact (eq. 41)" if full_row_rank else "least squares (eqs. 32-39)",
        "rank_rtol": rtol,
    }
    return sym(C_j), info


class PaperMethod(Method):
    """The paper's algorithm: weighted least squares on the virtual-robot model.

    Args:
        Z: The arbitrary matrix of eq. 38 ``(m, m)``; ``None`` for the minimum-norm
            solution (eq. 39), as the paper does.
        rtol: Relative tolerance of the rank of β and of "λ_i = 0" in eq. 49.
    """

    name: ClassVar[str] = "paper"
    summary: ClassVar[str] = (
        "the paper's weighted least squares + eigen pseudo-inverse (eqs. 32-49)"
    )

    def __init__(self, Z: Matrix | None = None, rtol: float = RANK_RTOL) -> None:
        self.Z = Z
        self.rtol = rtol

    def synthesize(self, problem: Problem) -> Synthesis:
        mats = problem.mats
        C_j, info = paper_joint_compliance(
            mats.beta, mats.G, problem.C_star, problem.transmission_weights(), self.Z, self.rtol
        )
        K_j, n_zero = eigen_pseudo_inverse(C_j, self.rtol)
        info["zero_joint_stiffness_eigenvalues"] = n_zero
        return Synthesis(self.name, K_j, C_j, info)
