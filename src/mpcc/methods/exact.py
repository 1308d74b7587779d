r"""Method ``exact``: a positive-definite K_j whose true compliance is C*.

Work in the allowed joint motions (:mod:`mpcc.analysis.motions`): with the SVD
:math:`M = U \Sigma V^T`, :math:`V = [V_1\ V_2]`, the columns of :math:`V_1` are the
motions the controlled points see and those of :math:`V_2` the self-motions that no point
sees. Choose the generalized compliance

.. math::

   C_s = V_1 X V_1^T + k_p^{-1} V_2 V_2^T,\qquad
   X = \Sigma^{-1} U^T C^* U \Sigma^{-1},

so that :math:`M C_s M^T = C^*` exactly (when M has full row rank nl), give the
self-motions the posture stiffness :math:`k_p` (decoupled), and lift
:math:`K_s = C_s^{-1}` to :math:`K_j = Q K_s Q^T + k_{int} Q_\perp Q_\perp^T` with the
internal stiffness :math:`k_{int}` on the squeeze directions. K_j is symmetric positive
definite whenever C* is positive definite and k_p, k_int > 0.

When M does not have full row rank (more controlled coordinates than free motions, or
dependent points), C* cannot be realised: X is then the weighted least-squares optimum

.. math::

   \min_{X \succeq \epsilon I} \| D (U_r \Sigma_r X \Sigma_r U_r^T - C^*) D \|_F,

with :math:`\epsilon = 10^{-9}\|C^*\|_2/\sigma_{max}^2` and
:math:`D_{aa} = \sqrt{w_a/C^*_{aa}}` (block weight over desired compliance: relative
residuals, independent of units). Its optimum is unique and in closed form, an orthogonal
projection in the scaled coordinates onto a translated positive-semidefinite cone
(:mod:`mpcc.methods.psd_least_squares`, docs/derivations.md §16).

Defaults scaled to the task: :math:`k_p = k_{int} = (\prod_i \kappa_i)^{1/r}`, the
geometric mean of the eigenvalues :math:`\kappa_i` of the task stiffness :math:`X^{-1}`
(N·m/rad), i.e. the typical stiffness the task asks of the joints.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from mpcc.analysis.motions import JointMotions, joint_motions
from mpcc.errors import MethodError
from mpcc.linalg import RANK_RTOL, numerical_rank, sym
from mpcc.methods.base import Method, Problem, Synthesis
from mpcc.methods.psd_least_squares import default_epsilon, psd_least_squares
from mpcc.types import Matrix


def coordinate_scaling(problem: Problem) -> np.ndarray:
    r"""The diagonal of D, ``(nl,)``: :math:`D_a = \sqrt{w_a / C^*_{aa}}`.

    Residuals are weighted by their block's weight w and made relative to the desired
    compliance of their coordinate, so that m/N and rad/(N·m) entries count alike and the
    fit does not depend on the choice of units.
    """
    return residual_scaling(problem.C_star, problem.weights, problem.mats.task_dim)


def residual_scaling(C_star: Matrix, weights: tuple[float, ...], l: int) -> np.ndarray:
    r"""D ``(nl,)`` from C* ``(nl, nl)``, the per-block weights and the block size l."""
    w = np.repeat(np.asarray(weights, dtype=float), l)
    return np.asarray(np.sqrt(w / np.diag(C_star)), dtype=np.float64)


def least_squares_task_compliance(
    U: Matrix, s: np.ndarray, C_star: Matrix, D: np.ndarray
) -> Matrix:
    r"""The weighted least-squares X ⪰ εI of :math:`\|D(U\Sigma X\Sigma U^T - C^*)D\|_F`,
    in closed form (:func:`mpcc.methods.psd_least_squares.psd_least_squares`)."""
    eps = default_epsilon(C_star, float(s.max()))
    return psd_least_squares(U * s, C_star, D, eps).X


def task_scale(X: Matrix) -> float:
    """Geometric mean of the eigenvalues of the task stiffness X⁻¹, N·m/rad."""
    lam = np.linalg.eigvalsh(X)
    return float(np.exp(-np.mean(np.log(lam))))


class ExactMethod(Method):
    """Realise C* exactly in the true closed chain with a positive-definite K_j.

    Args:
        posture_stiffness: k_p, stiffness of the self-motions no controlled point sees,
            N·m/rad; ``None`` for the task scale.
        internal_stiffness: k_int, stiffness of the internal (squeeze) directions,
            N·m/rad; ``None`` for the task scale.
        rtol: Relative tolerance of the rank of M.
    """

    name: ClassVar[str] = "exact"
    summary: ClassVar[str] = "positive-definite K_j realising C* in the true closed chain"

    def __init__(
        self,
        posture_stiffness: float | None = None,
        internal_stiffness: float | None = None,
        rtol: float = RANK_RTOL,
    ) -> None:
        for field, value in (("posture", posture_stiffness), ("internal", internal_stiffness)):
            if value is not None and not (np.isfinite(value) and value > 0):
                raise MethodError(f"must be positive, got {value}", field=f"{field}_stiffness")
        self.posture_stiffness = posture_stiffness
        self.internal_stiffness = internal_stiffness
        self.rtol = rtol

    def synthesize(self, problem: Problem) -> Synthesis:
        motions = joint_motions(problem.mats, self.rtol)
        X, V1, V2, info = self.task_compliance(problem, motions)
        K_s, k_p, k_int = self.generalized_stiffness(X, V1, V2)
        K_j = motions.lift(K_s, k_int)
        info.update(posture_stiffness=k_p, internal_stiffness=k_int)
        warnings = [info["reason"]] if "reason" in info else []
        return Synthesis(self.name, K_j, None, info, warnings)

    def task_compliance(
        self, problem: Problem, motions: JointMotions
    ) -> tuple[Matrix, Matrix, Matrix, dict[str, Any]]:
        """X (the compliance of the seen motions), V1, V2 and what was decided."""
        C_star = problem.C_star
        if np.linalg.eigvalsh(C_star).min() <= 0:
            raise MethodError(
                "exact needs a positive-definite C*: a zero compliance asks for infinite stiffness",
                field="compliance",
            )
        U, s, Vt = np.linalg.svd(motions.M, full_matrices=True)
        r = numerical_rank(s, self.rtol)
        nl = C_star.shape[0]
        info: dict[str, Any] = {
            "free_motions": motions.dim,
            "controlled_coordinates": nl,
            "rank_PN": r,
            "realisable": r == nl,
            "rank_rtol": self.rtol,
        }
        V1, V2 = Vt[:r].T, Vt[r:].T
        if r == nl:
            Ui = U[:, :r] / s[:r]  # U Σ⁻¹
            X = sym(Ui.T @ C_star @ Ui)
            info["solver"] = "closed form"
        else:
            X = least_squares_task_compliance(U[:, :r], s[:r], C_star, coordinate_scaling(problem))
            info["solver"] = "weighted least squares (closed form)"
            why = (
                f"the closed chain has {motions.dim} free motions for {nl} controlled coordinates"
                if motions.dim < nl
                else f"the controlled coordinates are dependent (rank P N = {r} < {nl})"
            )
            info["reason"] = f"C* cannot be realised exactly: {why}"
        return X, V1, V2, info

    def generalized_stiffness(
        self, X: Matrix, V1: Matrix, V2: Matrix
    ) -> tuple[Matrix, float, float]:
        """K_s = V1 X⁻¹ V1ᵀ + k_p V2 V2ᵀ and the two stiffnesses used."""
        scale = task_scale(X)
        k_p = self.posture_stiffness if self.posture_stiffness is not None else scale
        k_int = self.internal_stiffness if self.internal_stiffness is not None else scale
        K_s = V1 @ np.linalg.solve(X, V1.T) + k_p * (V2 @ V2.T)
        return sym(K_s), float(k_p), float(k_int)
