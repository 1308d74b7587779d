r"""The reference: the optimal contact forces as a second-order cone program (cvxpy,
Clarabel).

Variables: the stacked contact forces :math:`f` at the nominal load :math:`w_0`. With
:math:`\Delta_j = G^+(w_0 - w_j)` the change of the load part from the nominal load to
load :math:`w_j` (a box vertex), the forces under :math:`w_j` are :math:`f + \Delta_j`:
the internal force is the same for every load. The program

.. math::

    \min_f \; \sum_k f_{n,k} \quad\text{s.t.}\quad G f = -w_0,\;
    \|v_k(f + \Delta_j)\| \le \lambda_k u\, (f + \Delta_j)_{n,k},\;
    (f + \Delta_j)_{n,k} \ge f_{min}\;\; \forall k, j,

with :math:`v_k = (f_t/\mu, m_n/\gamma)` the contact's friction vector, u the maximum
friction usage and :math:`\lambda_k` a factor on contact k's friction (1 unless the
infeasibility diagnosis raises it). It does not use the null-space basis E, which the fast
solver works in: the two routes share only :math:`G^+`.
"""

from __future__ import annotations

import warnings

import cvxpy as cp
import numpy as np

from mpcc.analysis.grasp_force.errors import GraspForceError
from mpcc.analysis.grasp_force.loads import WrenchBox, load_vertices
from mpcc.analysis.grasp_force.problem import (
    GraspForceProblem,
    GraspForceSettings,
    decompose,
    friction_rows,
    load_part,
)
from mpcc.analysis.grasp_force.result import GraspForces, assemble, normal_selector
from mpcc.types import Matrix, Vector

CLARABEL_OPTIONS = {"tol_gap_abs": 1e-10, "tol_gap_rel": 1e-10, "tol_feas": 1e-10}
"""Clarabel's tolerances for the reference (its defaults are 1e-8)."""


class SocpGraspForce:
    """The parametrised SOCP of one grasp, compiled once and solved for many loads.

    Args:
        problem: The grasp.
        settings: Usage margin, least normal force, objective.
        n_loads: How many loads each solve must hold (1, or a box's vertex count).
    """

    def __init__(
        self, problem: GraspForceProblem, settings: GraspForceSettings, n_loads: int = 1
    ) -> None:
        self.problem, self.settings, self.dec = problem, settings, decompose(problem.G)
        L, n = problem.G.shape[1], len(problem.layouts)
        self.f = cp.Variable(L)
        self.w0 = cp.Parameter(problem.G.shape[0])
        self.delta = cp.Parameter((n_loads, L))
        self.lam = cp.Parameter(n, nonneg=True, value=np.ones(n))
        self.part0 = cp.Parameter(L)
        cons = [problem.G @ self.f == -self.w0]
        self.fj = cp.Variable((n_loads, L))  # the forces under each load (DPP: λ × variable)
        for j in range(n_loads):
            cons += [self.fj[j] == self.f + self.delta[j], *self._cones(self.fj[j])]
        if settings.objective == "normal_sum":
            goal = cp.Minimize(normal_selector(problem) @ self.f)
        else:
            goal = cp.Minimize(cp.sum_squares(self.f - self.part0))
        self.cp_problem = cp.Problem(goal, cons)

    def _cones(self, fj: cp.Expression) -> list[cp.Constraint]:
        p, u, out = self.problem, self.settings.max_friction_usage, []
        for k, c in enumerate(p.layouts):
            if not c.has_cone:
                continue
            fn = fj[p.offsets[k] + c.normal]
            out.append(fn >= self.settings.min_normal_force)
            idx, scale = friction_rows(p, k)
            if idx:
                v = cp.hstack([fj[p.offsets[k] + i] / s for i, s in zip(idx, scale, strict=True)])
                out.append(cp.SOC(u * cp.multiply(self.lam[k], fn), v))
        return out

    def set_load(self, load: Vector | WrenchBox) -> Matrix:
        """Set the parameters for ``load``; returns the load parts ``(n_v + 1, L)``."""
        w0, verts = load_vertices(load)
        parts = np.array([load_part(self.problem, self.dec, w) for w in (w0, *verts)])
        if parts.shape[0] - 1 != self.delta.shape[0]:
            raise GraspForceError(
                f"this SOCP holds {self.delta.shape[0]} loads, got {parts.shape[0] - 1}"
            )
        self.w0.value, self.part0.value = w0, parts[0]
        self.delta.value = parts[1:] - parts[0]
        return parts

    def feasible(self, lam: Vector) -> bool:
        """Whether the loads set last can be held with friction factors ``lam`` ``(n,)``
        (False where Clarabel fails: at the boundary of feasibility, without interior)."""
        self.lam.value = np.asarray(lam, dtype=float)
        try:
            self._solve()
        except GraspForceError:  # at the feasibility boundary Clarabel can fail: not proven
            return False
        return self.cp_problem.status in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE)

    def _solve(self) -> None:
        """Clarabel with the tight tolerances, else (near the feasibility boundary, where
        they can fail) with its defaults. cvxpy's "may be inaccurate" warning is silenced:
        the status says it (OPTIMAL_INACCURATE)."""
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)
            try:
                self.cp_problem.solve(solver=cp.CLARABEL, **CLARABEL_OPTIONS)
                return
            except cp.SolverError:
                pass
            self._solve_default()

    def _solve_default(self) -> None:
        try:
            self.cp_problem.solve(solver=cp.CLARABEL)
        except cp.SolverError as exc:
            raise GraspForceError(f"Clarabel failed on the grasp-force SOCP ({exc})") from exc

    def solve(self, load: Vector | WrenchBox) -> GraspForces | None:
        """The optimal forces for ``load`` with the declared friction, or None when the
        program is infeasible."""
        parts = self.set_load(load)
        if not self.feasible(np.ones(len(self.problem.layouts))):
            return None
        if self.f.value is None:
            raise GraspForceError("Clarabel reported an optimum without a solution")
        z = self.dec.E.T @ (self.f.value - parts[0])
        return assemble(self.problem, self.dec, parts, z, self.settings.objective, "socp")


def solve_socp(
    problem: GraspForceProblem,
    load: Vector | WrenchBox,
    settings: GraspForceSettings | None = None,
) -> GraspForces:
    """The optimal contact forces by the reference SOCP.

    Args:
        problem: The grasp.
        load: The load wrench w ``(l,)`` (gravity included), or a :class:`WrenchBox`.
        settings: Defaults to :class:`GraspForceSettings` ().

    Raises:
        GraspInfeasibleError: no internal force holds the load; the message names the
            contacts and the friction that would do.
    """
    from mpcc.analysis.grasp_force.infeasible import infeasible_error

    settings = settings or GraspForceSettings()
    n_loads = load_vertices(load)[1].shape[0]
    socp = SocpGraspForce(problem, settings, n_loads)
    out = socp.solve(load)
    if out is None:
        raise infeasible_error(problem, load, settings)
    return out
