"""Method ``load-aware``: :class:`LoadAwareMethod`, the load ramp and each load step's
K_j, equilibrium and tangent compliance (the method as a whole: the package docstring,
:mod:`mpcc.methods.load_aware`).
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
import pinocchio as pin

from mpcc.analysis.spatial_statics import SpatialLoad, load_acts, statics_for
from mpcc.analysis.statics_base import Equilibrium, StaticsBase
from mpcc.errors import MethodError
from mpcc.linalg import RANK_RTOL
from mpcc.methods.base import Method, Problem, Synthesis
from mpcc.methods.exact import ExactMethod
from mpcc.methods.load_aware.closed_form import _ClosedForm
from mpcc.methods.load_aware.step_solver import solve_step_system
from mpcc.methods.load_aware.step_system import _StepSystem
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
        closed = self._closed_form(problem)
        unloaded = statics_for(system, q, np.zeros((q.size, q.size)), load)
        z, lam = unloaded.z_ref.copy(), None
        K: Matrix | None = None  # exact's K_j: the closed form without load at the reference,
        if closed is not None:  # else exact's way
            n = z.size
            C, P = unloaded.constraint_jacobians(z[None]), unloaded.point_maps(z[None])
            out = closed.stiffness(C, P, np.zeros((1, n, n)))
            K = None if out is None else out[0][0]
        K = self.exact.synthesize(problem).K_j if K is None else K
        unloaded = unloaded.with_stiffness(K)
        done, step, total = 0.0, 1.0, 0
        info: dict[str, Any] = {}
        while done < 1.0:
            target = min(1.0, done + step)
            result = self._solve_step(problem, unloaded.with_stiffness(K), target, z, lam, closed)
            if result is None:
                step /= 2
                if step < 1e-3:
                    raise MethodError(
                        f"no stiffness found that holds the declared load with the tangent "
                        f"compliance C* (the load ramp stops at {100 * done:.3g} % of it)",
                        field="load",
                    )
                continue
            K, eq, info, n, C_tan = result
            total += n
            z, lam, done = eq.z, eq.contact_forces, target
            step = min(2 * step, 1.0)
        # the last step's (z, λ) is the equilibrium of K under the full load (its residual is
        # at round-off, and the step checked its stability): no statics solve again
        statics = unloaded.with_stiffness(K)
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
            tangent_relative_error=err,
            equilibrium_q=eq.q.tolist(),
            equilibrium_object_pose=_pose_vector(eq, system.task.dim),
            max_joint_deflection_rad=float(np.abs(eq.q - q).max()),
        )
        return Synthesis(self.name, K, None, info, warnings)

    def _solve_step(
        self,
        problem: Problem,
        statics: StaticsBase,
        factor: float,
        z: Matrix,
        lam: Matrix | None,
        closed: _ClosedForm | None,
    ) -> tuple[Matrix, Equilibrium, dict[str, Any], int, Matrix] | None:
        """K_j whose tangent compliance is C* under ``factor`` times the load, from the
        statics of the previous step's K_j under the full load.

        The unknowns are the loaded equilibrium (z, λ) alone: at a candidate (z, λ) the
        stiffness is explicit, K(z, λ) = lift(K_s*(z) − Tᵀ K_geo(z, λ) T), and the
        equilibrium conditions with that K form a square nonlinear system, solved from the
        previous load step (from the reference and
        :meth:`~StaticsBase.reference_contact_forces` when ``lam`` is None) by Newton's
        method with Broyden's updates, and where that diverges by Powell's hybrid method
        from the same start (:func:`~mpcc.methods.load_aware.step_solver.solve_step_system`),
        both with the Jacobian :meth:`_StepSystem.jacobian`; None when both fail or the
        equilibrium is unstable.
        Returns K, the equilibrium, the facts of the last update, the number of evaluations
        of K(z, λ) and the tangent compliance there. ``closed``: K in closed form, where it
        applies (:class:`_ClosedForm`).
        """
        part = statics.scaled(factor)
        m3 = len(z)
        if lam is None:  # from the unloaded reference: the forces that hold the load there
            lam = part.reference_contact_forces()
        system_ = _StepSystem(self, problem, part, self._scale(statics.K_j), closed)
        x0 = np.concatenate([z, lam])
        solved = solve_step_system(system_, x0)
        if solved is None:
            return None
        x, iterations = solved
        system_.residual(x)
        K_new = system_.K
        eq = part.equilibrium(x[:m3], x[m3:], iterations)
        try:  # raises where the equilibrium is unstable (as is_stable)
            C_tan = part.with_stiffness(K_new).tangent_compliance(eq)
        except MethodError:
            return None
        return K_new, eq, system_.info(), system_.evaluations, C_tan

    def _closed_form(self, problem: Problem) -> _ClosedForm | None:
        """K(z, λ) in closed form for ``problem``, None unless C* is positive definite
        (``exact`` then says why it cannot)."""
        exact = self.exact
        if np.linalg.eigvalsh(problem.C_star).min() <= 0:
            return None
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


def _pose_vector(eq: Equilibrium, l: int) -> list[float]:
    """The object's pose at ``eq``: planar [x, y, angle]; spatial [x, y, z] (m, world) and
    the rotation vector of its world rotation (rad)."""
    if l == 3:
        return [float(x) for x in eq.z[-3:]]
    T = eq.object_pose
    return [float(x) for x in np.r_[T.translation, pin.log3(T.rotation)]]
