r"""Method ``load-aware``: K_j whose *tangent* compliance under the declared load is C*.

A load changes the stiffness the chain shows: at the loaded equilibrium the tangent
stiffness on the allowed motions is :math:`N^T(\mathrm{blkdiag}(K_j, 0) + K_{geo})N`, with
:math:`K_{geo}` the geometric stiffness of the loads and the contact forces
(:mod:`mpcc.analysis.statics`).

At a candidate equilibrium (z, λ) the wanted stiffness is explicit: build the ``exact``
target :math:`K_s^*` there (C* at the controlled points, posture and internal stiffness
as in ``exact``) in the allowed joint motions Q and subtract the geometric part,
:math:`Q^T K_j Q = K_s^* - T^T K_{geo}(z, \lambda) T`. The equilibrium conditions with
that K_j(z, λ) are a square nonlinear system in (z, λ) alone, solved by Powell's hybrid
method (scipy ``root``) with a Jacobian (the KKT matrix plus ∂K/∂z · (θ − θ_r) by forward
differences), first for the full load from the unloaded reference and the contact forces
that hold the load there, and, if that fails, along a ramp of the load from zero, each
step starting from the previous equilibrium (a plain fixed-point iteration on K_j
converged too slowly past a few newtons). The tangent compliance at the final
equilibrium then equals C*. If the geometric part
exceeds the target along some motion, K_j is not positive definite (the servo would have
to push back with negative stiffness) and a warning says so.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
import pinocchio as pin
from scipy.optimize import root

from mpcc.analysis.motions import motions_from_null_space
from mpcc.analysis.spatial_statics import SpatialLoad, load_acts, statics_for
from mpcc.analysis.statics_base import Equilibrium, StaticsBase
from mpcc.errors import MethodError
from mpcc.linalg import RANK_RTOL, null_space, sym
from mpcc.methods.base import Method, Problem, Synthesis
from mpcc.methods.exact import ExactMethod
from mpcc.types import Matrix, Tensor3

ACCEPT_RESIDUAL = 1e-9
"""A load step's solution is accepted when its largest (scaled) residual is at most this."""
ROUND_OFF_RESIDUAL = 1e-12
"""... also when MINPACK reports no progress, if the residual is at most this."""
FD_STEP = 1e-7
"""Relative step of the forward differences of K(z, λ) in the step Jacobian."""
TANGENT_WARNING = 1e-6
"""Warn when the tangent compliance misses C* by more than this (relative Frobenius)."""


class LoadAwareMethod(Method):
    """Realise C* as the tangent compliance at the equilibrium under the declared load.

    Args:
        posture_stiffness: As in ``exact``, N·m/rad.
        internal_stiffness: As in ``exact``, N·m/rad.
    """

    name: ClassVar[str] = "load-aware"
    summary: ClassVar[str] = "exact at the loaded equilibrium, geometric stiffness included"

    def __init__(
        self,
        posture_stiffness: float | None = None,
        internal_stiffness: float | None = None,
        rtol: float = RANK_RTOL,
    ) -> None:
        self.exact = ExactMethod(posture_stiffness, internal_stiffness, rtol)
        self.rtol = rtol

    def synthesize(self, problem: Problem) -> Synthesis:
        if problem.system is None or problem.q is None or problem.load is None:
            raise MethodError("needs the system, its posture and a declared load", field="method")
        if not load_acts(problem.load):
            what = (
                "a declared load or gravity (scenario keys 'load', 'gravity')"
                if isinstance(problem.load, SpatialLoad)
                else "a declared load (scenario key 'load')"
            )
            raise MethodError(f"load-aware synthesis needs {what}", field="load")
        system, q, load = problem.system, problem.q, problem.load
        K = self.exact.synthesize(problem).K_j
        unloaded = statics_for(system, q, K, load)
        z, lam = unloaded.z_ref.copy(), None
        done, step, total = 0.0, 1.0, 0
        info: dict[str, Any] = {}
        while done < 1.0:
            target = min(1.0, done + step)
            result = self._solve_step(problem, unloaded.with_stiffness(K), target, z, lam)
            if result is None:
                step /= 2
                if step < 1e-3:
                    raise MethodError(
                        f"no stiffness found that holds the declared load with the tangent "
                        f"compliance C* (the load ramp stops at {100 * done:.3g} % of it)",
                        field="load",
                    )
                continue
            K, eq, info, n = result
            total += n
            z, lam, done = eq.z, eq.contact_forces, target
            step = min(2 * step, 1.0)
        statics = unloaded.with_stiffness(K)
        eq = statics.solve(z)
        C_tan = statics.tangent_compliance(eq)
        err = float(np.linalg.norm(C_tan - problem.C_star) / np.linalg.norm(problem.C_star))
        warnings = statics.contact_warnings(eq)
        if err > TANGENT_WARNING:
            warnings.append(
                f"the tangent compliance at the loaded equilibrium misses C* by {100 * err:.3g} % "
                "(relative Frobenius error): declared moments are not conservative in 3-D, and "
                "a symmetric K_j cancels only the symmetric part of their geometric stiffness"
            )
        if np.linalg.eigvalsh(K).min() <= 0:
            warnings.append(
                "the load's geometric stiffness exceeds what C* asks along some motion: "
                "K_j is not positive definite (unstable without the load)"
            )
        info.update(
            residual_evaluations=total,
            contacts=statics.contact_report(eq),
            tangent_relative_error=err,
            equilibrium_q=eq.q.tolist(),
            equilibrium_object_pose=_pose_vector(eq, system.task.dim),
            max_joint_deflection_rad=float(np.abs(eq.q - q).max()),
        )
        return Synthesis(self.name, K, None, info, warnings)

    def _solve_step(
        self, problem: Problem, statics: StaticsBase, factor: float, z: Matrix, lam: Matrix | None
    ) -> tuple[Matrix, Equilibrium, dict[str, Any], int] | None:
        """K_j whose tangent compliance is C* under ``factor`` times the load, from the
        statics of the previous step's K_j under the full load.

        The unknowns are the loaded equilibrium (z, λ) alone: at a candidate (z, λ) the
        stiffness is explicit, K(z, λ) = lift(K_s*(z) − Tᵀ K_geo(z, λ) T), and the
        equilibrium conditions with that K form a square nonlinear system, solved by
        Powell's hybrid method (scipy ``root``, Jacobian :meth:`_StepSystem.jacobian`) from
        the previous load step (from the reference and
        :meth:`~StaticsBase.reference_contact_forces` when ``lam`` is None); None when it
        fails. Returns K, the equilibrium, the facts of the last update and the number of
        evaluations of K(z, λ).
        """
        part = statics.scaled(factor)
        m3 = len(z)
        if lam is None:  # from the unloaded reference: the forces that hold the load there
            lam = part.reference_contact_forces()
        system_ = _StepSystem(
            self, problem, part, self._scale(statics.K_j), self._closed_form(problem)
        )
        sol = root(
            system_.residual,
            np.concatenate([z, lam]),
            jac=system_.jacobian,
            method="hybr",
            options={"xtol": 1e-11},
        )
        res = float(np.abs(system_.residual(sol.x)).max())
        # MINPACK reports "no progress" when it starts at the root (an unloaded posture
        # under gravity compensation): accept a residual at round-off level too
        if not (sol.success or res <= ROUND_OFF_RESIDUAL) or res > ACCEPT_RESIDUAL:
            return None
        K_new = system_.K
        eq = part.equilibrium(sol.x[:m3], sol.x[m3:], int(sol.nfev))
        if not part.with_stiffness(K_new).is_stable(eq):
            return None
        return K_new, eq, system_.info(), system_.evaluations

    def _closed_form(self, problem: Problem) -> _ClosedForm:
        exact = self.exact
        return _ClosedForm(
            problem.C_star,
            problem.mats.n_joints,
            exact.posture_stiffness,
            exact.internal_stiffness,
            self.rtol,
        )

    @staticmethod
    def _scale(K: Matrix) -> float:
        return max(1.0, float(np.abs(K).max()))


class _ClosedForm:
    r"""K(z, λ) of :meth:`_StepSystem._stiffness` without the bases of ``exact``, for the
    realisable case, on stacks of points.

    With E = N N_θ⁺ ``(n, m)`` (the z-motion of each allowed joint motion, zero on the
    internal directions), Π = N_θ N_θ⁺ (the allowed joint motions' projector), B = P E
    ``(nl, m)`` (= M Qᵀ) and R = B⁺B, ``exact``'s target and the lift are

    .. math:: K = B^T C^{*-1} B - E^T K_{geo} E + k_p(\Pi - R) + k_{int}(I - \Pi),

    since :math:`Q V_1 X^{-1} V_1^T Q^T = B^T C^{*-1} B`, :math:`Q V_2 V_2^T Q^T = \Pi - R`,
    :math:`Q T^T K_{geo} T Q^T = E^T K_{geo} E` and the task scale
    :math:`(\prod_i\kappa_i)^{1/nl} = (\prod_i s_i(B)^2/\det C^*)^{1/nl}`. Two SVDs and
    one solve instead of ``exact``'s three SVDs, two eigenvalue problems and bases (the
    same K to round-off: tested). The same rank decisions as ``null_space`` and ``exact``
    (relative tolerance ``rtol``); :meth:`stiffness` returns None where they differ from
    the realisable case with a full-rank constraint, and the caller takes ``exact``'s way.

    Args:
        C_star: C* ``(nl, nl)``, positive definite.
        m: Number of joints.
        posture_stiffness: k_p (N·m/rad), None for the task scale.
        internal_stiffness: k_int (N·m/rad), None for the task scale.
        rtol: The rank tolerance.
    """

    def __init__(
        self,
        C_star: Matrix,
        m: int,
        posture_stiffness: float | None,
        internal_stiffness: float | None,
        rtol: float,
    ) -> None:
        self.W = sym(np.asarray(np.linalg.inv(C_star), dtype=float))
        self.log_det = float(np.linalg.slogdet(C_star)[1])
        self.nl, self.m = C_star.shape[0], m
        self.k_p, self.k_int, self.rtol = posture_stiffness, internal_stiffness, rtol

    def stiffness(self, C: Tensor3, P: Tensor3, G: Tensor3) -> Tensor3 | None:
        """K ``(b, m, m)`` from stacked C_z ``(b, L, n)``, P ``(b, nl, n)`` and K_geo
        ``(b, n, n)``; None if a point is not realisable or the constraint rank-deficient."""
        m, nl = self.m, self.nl
        _, s, vt = np.linalg.svd(C, full_matrices=True)
        r = np.count_nonzero(s > self.rtol * s[:, :1], axis=1)
        if np.any(r != C.shape[1]):
            return None
        N = vt[:, C.shape[1] :].transpose(0, 2, 1)  # null(C_z) (b, n, d)
        Nt = N[:, :m]
        try:
            E = N @ np.linalg.solve(Nt.transpose(0, 2, 1) @ Nt, Nt.transpose(0, 2, 1))
        except np.linalg.LinAlgError:
            return None
        B = P @ E
        _, sb, vbt = np.linalg.svd(B, full_matrices=False)
        if sb.shape[1] < nl or np.any(sb[:, -1] <= self.rtol * sb[:, 0]):
            return None
        scale = np.exp(2.0 * np.log(sb).mean(axis=1) - self.log_det / nl)  # task scale
        k_p = np.full_like(scale, self.k_p) if self.k_p is not None else scale
        k_int = np.full_like(scale, self.k_int) if self.k_int is not None else scale
        Pi = E[:, :m]
        Et = E.transpose(0, 2, 1)
        K = B.transpose(0, 2, 1) @ self.W @ B - Et @ G @ E
        K += k_p[:, None, None] * (Pi - vbt.transpose(0, 2, 1) @ vbt)
        K += k_int[:, None, None] * (np.eye(m) - Pi)
        return np.asarray(0.5 * (K + K.transpose(0, 2, 1)))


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
        self._dK: np.ndarray | None = None
        self.evaluations = 0
        """Evaluations of K(z, λ) (residuals and Jacobian differences)."""

    def _stiffness(self, z: np.ndarray, lam: np.ndarray) -> tuple[Matrix, Matrix, Matrix]:
        """K(z, λ) ``(m, m)``, the constraint Jacobian and the geometric stiffness at z."""
        st = self.statics
        self.evaluations += 1
        C, G = st.constraint_jacobian(z), st.geometric_hessian(z, lam)
        K = None
        if self.closed is not None:
            K = self.closed.stiffness(C[None], st.point_map(z)[None], G[None])
        if K is None:
            return self._exact_stiffness(z, C, G)[0], C, G
        return K[0], C, G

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

    def _evaluate(self, x: np.ndarray) -> None:
        if self._x is not None and np.array_equal(x, self._x):
            return
        st, m, n = self.statics, self.m, self.n
        z, lam = x[:n], x[n:]
        K, C, G = self._stiffness(z, lam)
        g = st.energy_gradient(z) + C.T @ lam  # with the statics' own K_j ...
        g[:m] += (K - st.K_j) @ (z[:m] - st.q_ref)  # ... corrected to K (linear in K_j)
        self._x = x.copy()
        self.K, self._C, self._G = K, C, G
        self._F = np.concatenate([g / self.scale, st.constraint(z)])

    def residual(self, x: np.ndarray) -> np.ndarray:
        self._evaluate(x)
        return self._F

    def jacobian(self, x: np.ndarray) -> np.ndarray:
        """∂F/∂x: the KKT matrix of the equilibrium at K(x) plus ∂K/∂z · (θ − θ_r).

        ∂K/∂z comes from forward differences in z at the first point Powell's method asks
        for a Jacobian (m evaluations of K) and is kept for the step's later requests,
        which refresh the KKT part and θ − θ_r only: K varies slowly with z, and MINPACK
        keeps correcting the Jacobian by its rank-one updates (measured on the seed's load:
        34 instead of 53 evaluations of K with xtol 1e-11, the same K_j to 1e-14). K's
        dependence on λ, small, is left to those updates too.
        """
        self._evaluate(x)
        m, n, L = self.m, self.n, self._C.shape[0]
        z, lam = x[:n], x[n:]
        J = np.zeros((n + L, n + L))
        J[:n, :n] = self._G / self.scale
        J[:m, :m] += self.K / self.scale
        J[:n, n:] = self._C.T / self.scale
        J[n:, :n] = self._C
        d = z[:m] - self.statics.q_ref
        if not np.any(d):
            return J
        if self._dK is None:
            dK = np.empty((n, m, m))
            for j in range(n):
                h = FD_STEP * max(1.0, abs(z[j]))
                zj = z.copy()
                zj[j] += h
                dK[j] = (self._stiffness(zj, lam)[0] - self.K) / h
            self._dK = dK
        J[:m, :n] += np.einsum("jab,b->aj", self._dK, d) / self.scale
        return J

    def info(self) -> dict[str, Any]:
        """What the last evaluated update decided (from ``exact``'s construction there),
        with the geometric-to-target ratio."""
        assert self._x is not None
        p = self._exact_stiffness(self._x[: self.n], self._C, self._G)[1]
        lam = np.linalg.eigvalsh(p["K_target"])
        ratio = float(np.abs(np.linalg.eigvalsh(p["G_s"])).max() / lam.min())
        return dict(
            p["info"],
            posture_stiffness=p["k_p"],
            internal_stiffness=p["k_int"],
            geometric_to_target_ratio=ratio,
        )


def _pose_vector(eq: Equilibrium, l: int) -> list[float]:
    """The object's pose at ``eq``: planar [x, y, angle]; spatial [x, y, z] (m, world) and
    the rotation vector of its world rotation (rad)."""
    if l == 3:
        return [float(x) for x in eq.z[-3:]]
    T = eq.object_pose
    return [float(x) for x in np.r_[T.translation, pin.log3(T.rotation)]]
