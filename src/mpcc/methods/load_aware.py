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
method (scipy ``root``) along a ramp of the load from zero, each step starting from the
previous equilibrium (a plain fixed-point iteration on K_j converged too slowly past a
few newtons). The tangent compliance at the final equilibrium then equals C*. If the geometric part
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
from mpcc.analysis.statics import Equilibrium, StaticsBase
from mpcc.errors import MethodError
from mpcc.linalg import RANK_RTOL, sym
from mpcc.methods.base import Method, Problem, Synthesis
from mpcc.methods.exact import ExactMethod
from mpcc.types import Matrix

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
        done, step, total = 0.0, 0.25, 0
        info: dict[str, Any] = {}
        while done < 1.0:
            target = min(1.0, done + step)
            result = self._solve_step(problem, K, target, z, lam)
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
            step = min(2 * step, 0.5)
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
        self, problem: Problem, K: Matrix, factor: float, z: Matrix, lam: Matrix | None
    ) -> tuple[Matrix, Equilibrium, dict[str, Any], int] | None:
        """K_j whose tangent compliance is C* under ``factor`` times the load.

        The unknowns are the loaded equilibrium (z, λ) alone: at a candidate (z, λ) the
        stiffness is explicit, K(z, λ) = lift(K_s*(z) − Tᵀ K_geo(z, λ) T), and the
        equilibrium conditions with that K form a square nonlinear system, solved by
        Powell's hybrid method (scipy ``root``) from the previous load step; None when it
        fails. Returns K, the equilibrium, the facts of the last update and the number of
        residual evaluations.
        """
        assert problem.system is not None and problem.q is not None and problem.load is not None
        system, q = problem.system, problem.q
        part = statics_for(system, q, K, problem.load).scaled(factor)
        m3 = len(z)
        if lam is None:
            first = part.newton(z)
            if first is None:
                return None
            lam = first.contact_forces
        cache: dict[str, Any] = {}

        def residual(x: np.ndarray) -> np.ndarray:
            zz, ll = x[:m3], x[m3:]
            K_x, info = self._step(problem, part, part.equilibrium(zz, ll, 0))
            st = part.with_stiffness(K_x)
            cache.update(K=K_x, info=info)
            return np.concatenate(
                [st.lagrangian_gradient(zz, ll) / self._scale(K), st.constraint(zz)]
            )

        sol = root(residual, np.concatenate([z, lam]), method="hybr", options={"xtol": 1e-13})
        if not sol.success or np.abs(residual(sol.x)).max() > 1e-9:
            return None
        K_new, info = cache["K"], cache["info"]
        eq = part.equilibrium(sol.x[:m3], sol.x[m3:], int(sol.nfev))
        if not part.with_stiffness(K_new).is_stable(eq):
            return None
        return K_new, eq, info, int(sol.nfev)

    @staticmethod
    def _scale(K: Matrix) -> float:
        return max(1.0, float(np.abs(K).max()))

    def _step(
        self, problem: Problem, statics: StaticsBase, eq: Equilibrium
    ) -> tuple[Matrix, dict[str, Any]]:
        """One fixed-point update of K_j at the equilibrium ``eq``."""
        N = statics.allowed_motions(eq.z, self.rtol)
        motions, T = motions_from_null_space(N, statics.point_map(eq.z), statics.m)
        X, V1, V2, info = self.exact.task_compliance(problem, motions)
        K_target, k_p, k_int = self.exact.generalized_stiffness(X, V1, V2)
        G_s = sym(T.T @ statics.geometric_hessian(eq.z, eq.contact_forces) @ T)
        lam = np.linalg.eigvalsh(K_target)
        ratio = float(np.abs(np.linalg.eigvalsh(G_s)).max() / lam.min())
        info.update(
            posture_stiffness=k_p, internal_stiffness=k_int, geometric_to_target_ratio=ratio
        )
        return motions.lift(K_target - G_s, k_int), info


def _pose_vector(eq: Equilibrium, l: int) -> list[float]:
    """The object's pose at ``eq``: planar [x, y, angle]; spatial [x, y, z] (m, world) and
    the rotation vector of its world rotation (rad)."""
    if l == 3:
        return [float(x) for x in eq.z[-3:]]
    T = eq.object_pose
    return [float(x) for x in np.r_[T.translation, pin.log3(T.rotation)]]
