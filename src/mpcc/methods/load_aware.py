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
from mpcc.types import Matrix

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
        system_ = _StepSystem(self, problem, part, self._scale(statics.K_j))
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

    @staticmethod
    def _scale(K: Matrix) -> float:
        return max(1.0, float(np.abs(K).max()))


class _StepSystem:
    """The square system of one load step, F(z, λ) = [∇L(z, λ; K(z, λ)) / s; c(z)], and an
    approximate Jacobian; every quantity of one point x = [z; λ] is computed once."""

    def __init__(
        self, method: LoadAwareMethod, problem: Problem, statics: StaticsBase, scale: float
    ) -> None:
        self.method, self.problem, self.statics, self.scale = method, problem, statics, scale
        self.m, self.n = statics.m, statics.z_ref.size
        self._x: np.ndarray | None = None
        self._dK: np.ndarray | None = None
        self.evaluations = 0
        """Evaluations of K(z, λ) (residuals and Jacobian differences)."""

    def _stiffness(
        self, z: np.ndarray, lam: np.ndarray, C: np.ndarray | None = None
    ) -> tuple[Matrix, Matrix, dict[str, Any]]:
        """K(z, λ) ``(m, m)``, the constraint Jacobian at z and the parts of the update."""
        st, m = self.statics, self.m
        self.evaluations += 1
        if C is None:
            C = st.constraint_jacobian(z)
        N = null_space(C, self.method.rtol)
        motions, T = motions_from_null_space(N, st.point_map(z), m)
        X, V1, V2, info = self.method.exact.task_compliance(self.problem, motions)
        K_target, k_p, k_int = self.method.exact.generalized_stiffness(X, V1, V2)
        G = st.geometric_hessian(z, lam)
        G_s = sym(T.T @ G @ T)
        K = motions.lift(K_target - G_s, k_int)
        parts = dict(G=G, K_target=K_target, G_s=G_s, k_p=k_p, k_int=k_int, info=info)
        return K, C, parts

    def _evaluate(self, x: np.ndarray) -> None:
        if self._x is not None and np.array_equal(x, self._x):
            return
        st, m, n = self.statics, self.m, self.n
        z, lam = x[:n], x[n:]
        K, C, parts = self._stiffness(z, lam)
        g = st.energy_gradient(z) + C.T @ lam  # with the statics' own K_j ...
        g[:m] += (K - st.K_j) @ (z[:m] - st.q_ref)  # ... corrected to K (linear in K_j)
        self._x = x.copy()
        self.K, self._C, self._parts = K, C, parts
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
        J[:n, :n] = self._parts["G"] / self.scale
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
        """What the last evaluated update decided, with the geometric-to-target ratio."""
        p = self._parts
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
