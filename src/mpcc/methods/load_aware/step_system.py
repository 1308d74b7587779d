r"""The square system of one ``load-aware`` load step: :class:`_StepSystem`.

The unknowns are the loaded equilibrium x = [z; λ] ``(n + L,)`` alone: at a candidate
(z, λ) the stiffness is explicit, K(z, λ) = lift(K_s*(z) − Tᵀ K_geo(z, λ) T) (in closed
form, :class:`~mpcc.methods.load_aware.closed_form._ClosedForm`, where it applies, else
``exact``'s construction), and the equilibrium conditions with that K form

.. math:: F(z, \lambda) = [\nabla \mathcal L(z, \lambda; K(z, \lambda)) / s;\ c(z)] = 0,

s the stiffness scale. Its approximate Jacobian is the KKT matrix at K(x) plus
∂K/∂z · (θ − θ_r) (forward differences in one stacked evaluation) and ∂K/∂λ · (θ − θ_r)
(exact: K is affine in λ).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from mpcc.analysis.motions import motions_from_null_space
from mpcc.analysis.statics_base import StaticsBase
from mpcc.linalg import null_space, sym
from mpcc.methods.base import Problem
from mpcc.methods.load_aware.closed_form import _ClosedForm, _Frame
from mpcc.types import Matrix, Tensor3

if TYPE_CHECKING:
    from mpcc.methods.load_aware.method import LoadAwareMethod

FD_STEP = 1e-7
"""Relative step of the forward differences of K(z, λ) in the step Jacobian."""


class _StepSystem:
    """The square system of one load step, F(z, λ) = [∇L(z, λ; K(z, λ)) / s; c(z)], and an
    approximate Jacobian; every quantity of one point x = [z; λ] is computed once."""

    def __init__(
        self,
        method: LoadAwareMethod,
        problem: Problem,
        statics: StaticsBase,
        scale: float,
        closed: _ClosedForm | None,
    ) -> None:
        self.method, self.problem, self.statics, self.scale = method, problem, statics, scale
        self.closed = closed
        self.m, self.n = statics.m, statics.z_ref.size
        self._x: np.ndarray | None = None
        self._key = b""
        self._dK: np.ndarray | None = None
        self._dKl: np.ndarray | None = None
        self._frame: _Frame | None = None
        self.evaluations = 0
        """Evaluations of K(z, λ) (residuals and Jacobian differences)."""

    def forget_derivatives(self) -> None:
        """Drop K's derivatives: the next :meth:`jacobian` differences them afresh."""
        self._dK = self._dKl = None

    def _stiffnesses(
        self, Z: np.ndarray, lam: np.ndarray, near: bool = False
    ) -> tuple[Tensor3, Tensor3, Tensor3, _Frame | None]:
        """K(z, λ) ``(b, m, m)``, C_z ``(b, L, n)``, K_geo ``(b, n, n)`` and the closed
        form's :class:`_Frame` (else None) at each row of ``Z`` ``(b, n)``: one stacked
        evaluation (the statics' and the closed form's vectorised paths; ``near``: rows 1,
        2, ... are forward differences of row 0), ``exact``'s construction point by point
        where the closed form does not apply."""
        st = self.statics
        C, G = st.constraint_jacobians(Z), st.geometric_hessians(Z, lam)
        out = None if self.closed is None else self.closed.stiffness(C, st.point_maps(Z), G, near)
        self.evaluations += len(Z)
        if out is None:
            K = [self._exact_stiffness(z, c, g)[0] for z, c, g in zip(Z, C, G, strict=True)]
            return np.array(K), C, G, None
        return out[0], C, G, out[1]

    def _exact_stiffness(
        self, z: np.ndarray, C: Matrix, G: Matrix
    ) -> tuple[Matrix, dict[str, Any]]:
        """K(z, λ) built with ``exact``'s bases at z, and the parts of the update."""
        m, exact = self.m, self.method.exact
        N = null_space(C, self.method.rtol)
        motions, T = motions_from_null_space(N, self.statics.point_map(z), m)
        X, V1, V2, info = exact.task_compliance(self.problem, motions)
        K_target, k_p, k_int = exact.generalized_stiffness(X, V1, V2)
        G_s = sym(T.T @ G @ T)
        K = motions.lift(K_target - G_s, k_int)
        return K, dict(K_target=K_target, G_s=G_s, k_p=k_p, k_int=k_int, info=info)

    def _evaluate(self, x: np.ndarray, differences: bool = False, refresh: bool = False) -> None:
        """Everything at x = [z; λ], and (``differences``, when not yet taken or to
        ``refresh`` them, and θ ≠ θ_r) ∂K/∂z by forward differences in the same stacked
        evaluation and ∂K/∂λ (exact: K is affine in λ)."""
        key = x.tobytes()
        if key == self._key and (not differences or (self._dK is not None and not refresh)):
            return
        st, m, n = self.statics, self.m, self.n
        z, lam = x[:n], x[n:]
        d = z[:m] - st.q_ref
        take = differences and (self._dK is None or refresh) and bool(np.any(d))
        if key == self._key and not take:
            return
        Z, h = z[None], FD_STEP * np.maximum(1.0, np.abs(z))
        if take:
            Z = np.concatenate([Z, z + np.diag(h)])
        Ks, Cs, Gs, frame = self._stiffnesses(Z, lam, near=take)
        # c at z: from the geometry the stacked statics keeps for all of Z, else z alone
        c = st.constraints(Z if st.stacked else Z[:1])[:1]
        K, C, G = Ks[0], Cs[0], Gs[0]
        if take:
            self._dK = (Ks[1:] - K) / h[:, None, None]
            self._dKl = None
            if frame is not None:  # ∂K/∂λ_k = −sym(Eᵀ ∂K_geo/∂λ_k E), K_geo affine in λ
                E = frame.E
                L = lam.size
                Gl = st.geometric_hessians(z[None], np.concatenate([np.zeros((1, L)), np.eye(L)]))
                Gl = Gl[1:] - Gl[0]
                Gl = E[0].T @ (Gl + Gl.swapaxes(1, 2)) @ E[0]
                self._dKl = -0.5 * Gl
        g = st.energy_gradient(z) + C.T @ lam  # with the statics' own K_j ...
        g[:m] += (K - st.K_j) @ d  # ... corrected to K (linear in K_j)
        self._key, self._x = key, x.copy()
        self.K, self._C, self._G, self._frame = K, C, G, frame
        self._F = np.concatenate([g / self.scale, c[0]])

    def residual(
        self, x: np.ndarray, differences: bool = False, refresh: bool = False
    ) -> np.ndarray:
        """F(x) ``(n + L,)``; ``differences``: take K's derivatives at x now unless taken
        (``refresh``: anew), see :meth:`jacobian`."""
        self._evaluate(x, differences, refresh)
        return self._F

    def jacobian(self, x: np.ndarray) -> np.ndarray:
        """∂F/∂x: the KKT matrix of the equilibrium at K(x) plus ∂K/∂z · (θ − θ_r) and
        ∂K/∂λ · (θ − θ_r).

        ∂K/∂z comes from forward differences in z (one stacked evaluation of K at n
        points) at the first point with θ ≠ θ_r where a Jacobian is asked for (or where
        :meth:`residual` is told to take them, ``refresh``: anew) and is kept for the
        step's later requests, which refresh the KKT part and θ − θ_r only: K varies
        slowly with z, and the solvers' rank-one updates correct the rest. ∂K/∂λ is exact
        (K is affine in λ) where the closed form applies, else left to those updates too.
        """
        self._evaluate(x, differences=True)
        m, n, s = self.m, self.n, self.scale
        J = np.zeros((n + self._C.shape[0],) * 2)
        J[:n, :n] = self._G / s
        J[:m, :m] += self.K / s
        J[:n, n:] = self._C.T / s
        J[n:, :n] = self._C
        d = x[:m] - self.statics.q_ref
        if self._dK is not None:
            J[:m, :n] += (self._dK @ d).T / s
        if self._dKl is not None:
            J[:m, n:] += (self._dKl @ d).T / s
        return J

    def info(self) -> dict[str, Any]:
        """What the last evaluated update decided (``exact``'s facts of its construction
        there), with the geometric-to-target ratio."""
        assert self._x is not None
        z = self._x[: self.n]
        if self.closed is not None and self._frame is not None:
            return self.closed.details(self._frame, self._G)
        p = self._exact_stiffness(z, self._C, self._G)[1]
        lam = np.linalg.eigvalsh(p["K_target"])
        ratio = float(np.abs(np.linalg.eigvalsh(p["G_s"])).max() / lam.min())
        return dict(
            p["info"],
            posture_stiffness=p["k_p"],
            internal_stiffness=p["k_int"],
            geometric_to_target_ratio=ratio,
        )
