r"""Why a grasp cannot hold its load, and the friction that would do.

Feasibility is monotone in the friction: raising a contact's μ (and γ) widens its cone. So
each figure is a bisection on a factor λ of the SOCP's feasibility (:class:`.SocpGraspForce`
with the factors as parameters, compiled once):

* the common factor: the least λ with every contact's μ and γ scaled by λ;
* per contact k: the least λ_k with contact k's μ_k, γ_k scaled by λ_k and the others
  kept; the bracket's upper end is the usage, over u, of the forces found with
  λ_k = :data:`UNLIMITED` (those forces hold at that factor), the lower end 1;
* when even :data:`UNLIMITED` friction everywhere cannot hold the load, the normal forces
  themselves cannot all press: the linear program
  :math:`\max \tau` s.t. equilibrium and :math:`f_{n,k} \ge \tau` at every contact and
  load names the contacts whose constraint binds (non-zero dual) as those that would
  have to pull, with the best :math:`\tau`.
"""

from __future__ import annotations

from collections.abc import Callable

import cvxpy as cp
import numpy as np

from mpcc.analysis.grasp_force.errors import GraspInfeasibleError
from mpcc.analysis.grasp_force.loads import WrenchBox, load_vertices
from mpcc.analysis.grasp_force.problem import (
    GraspForceProblem,
    GraspForceSettings,
    contact_quantities,
    decompose,
    load_part,
)
from mpcc.analysis.grasp_force.socp import CLARABEL_OPTIONS, SocpGraspForce
from mpcc.types import Vector

UNLIMITED = 1e6
"""The friction factor that stands for "any friction"."""

REL_TOL = 1e-6
"""Relative width at which a bisection stops (the upper, feasible end is reported)."""


def _bisect(feasible: Callable[[float], bool], lo: float, hi: float) -> float:
    """The least factor in (lo, hi] that is feasible (lo infeasible, hi feasible)."""
    while hi - lo > REL_TOL * hi:
        mid = np.sqrt(lo * hi) if hi > 4.0 * lo else 0.5 * (lo + hi)
        if feasible(mid):
            hi = mid
        else:
            lo = mid
    return hi


def _needed(socp: SocpGraspForce, lam: Vector, which: list[int], u: float) -> float:
    """The usage over u, at the contacts ``which``, of the SOCP's forces under the
    friction factors ``lam`` (solved just before): those forces hold at that factor."""
    p, forces = socp.problem, socp.fj.value
    if forces is None:
        return UNLIMITED
    usage = np.max([contact_quantities(p, fj).usage[which] for fj in forces], axis=0)
    return float(max(np.max(usage) / u, 1.0) * (1.0 + 1e-9))


def _pulling(problem: GraspForceProblem, load: Vector | WrenchBox) -> tuple[float, tuple[str, ...]]:
    """The best least normal force with unlimited friction, and the contacts it binds."""
    w0, verts = load_vertices(load)
    dec = decompose(problem.G)
    parts = [load_part(problem, dec, w) for w in (w0, *verts)]
    f, tau = cp.Variable(problem.G.shape[1]), cp.Variable()
    rows = [(k, problem.offsets[k] + c.normal) for k, c in enumerate(problem.layouts) if c.has_cone]
    cons = [problem.G @ f == -w0]
    press = [f[i] + (p[i] - parts[0][i]) >= tau for p in parts[1:] for _, i in rows]
    prob = cp.Problem(cp.Maximize(tau), cons + press)
    prob.solve(solver=cp.CLARABEL, **CLARABEL_OPTIONS)
    if prob.status != cp.OPTIMAL:
        return np.inf, ()
    duals = np.array([float(c.dual_value) for c in press]).reshape(len(parts) - 1, len(rows))
    binding = np.max(np.abs(duals), axis=0) > 1e-6
    return float(np.asarray(tau.value)), tuple(
        problem.names[k] for (k, _), b in zip(rows, binding, strict=True) if b
    )


def infeasible_error(
    problem: GraspForceProblem, load: Vector | WrenchBox, settings: GraspForceSettings
) -> GraspInfeasibleError:
    """The :class:`GraspInfeasibleError` of a load the grasp cannot hold, with the
    common friction factor and each contact's required μ (see the module)."""
    socp = SocpGraspForce(problem, settings, load_vertices(load)[1].shape[0])
    socp.set_load(load)
    n, u = len(problem.layouts), settings.max_friction_usage
    fric = [k for k, c in enumerate(problem.layouts) if c.frictional]
    if not socp.feasible(np.full(n, UNLIMITED)):
        return _pulling_error(problem, load, settings)
    hi = _needed(socp, np.full(n, UNLIMITED), fric, u)
    common = _bisect(lambda lam: socp.feasible(np.full(n, lam)), 1.0, hi)
    required: dict[str, float | None] = {name: None for name in problem.names}
    for k in fric:
        lam = np.ones(n)
        lam[k] = UNLIMITED
        if not socp.feasible(lam):
            continue
        hi_k = _needed(socp, lam, [k], u)

        def ok(x: float, k: int = k) -> bool:
            lam_k = np.ones(n)
            lam_k[k] = x
            return socp.feasible(lam_k)

        required[problem.names[k]] = float(problem.friction[k] * _bisect(ok, 1.0, hi_k))
    parts = [
        f"{name} μ ≥ {mu:.4g}" if mu is not None else f"{name}: no μ alone"
        for name, mu in required.items()
        if problem.layouts[problem.names.index(name)].frictional
    ]
    msg = (
        f"no internal force holds the load within friction usage {u:g} and normal forces "
        f"≥ {settings.min_normal_force:g} N; it would hold with every μ (and γ) × "
        f"{common:.4g}, or with one contact's friction raised, the others kept: " + ", ".join(parts)
    )
    return GraspInfeasibleError(msg, common_factor=common, required_friction=required)


def _pulling_error(
    problem: GraspForceProblem, load: Vector | WrenchBox, settings: GraspForceSettings
) -> GraspInfeasibleError:
    best, who = _pulling(problem, load)
    kinds = {name: c.kind for name, c in zip(problem.names, problem.layouts, strict=True)}
    named = ", ".join(
        f"{name} ({'frictionless' if kinds[name] == 'frictionless' else kinds[name]})"
        for name in who
    )
    msg = (
        f"no friction holds the load: {named or 'the contacts'} would have to pull "
        f"(at best the least normal force is {best:.4g} N < min_normal_force "
        f"{settings.min_normal_force:g} N at any squeeze)"
    )
    return GraspInfeasibleError(
        msg,
        common_factor=None,
        required_friction={name: None for name in problem.names},
        pulling=who,
    )
