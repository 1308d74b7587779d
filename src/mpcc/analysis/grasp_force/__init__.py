r"""Grasp-force optimisation: the internal force that keeps every contact inside its
friction cone, with a margin, at the least squeeze (issue 13, parts 2 and 3).

Given per contact its :class:`ContactLayout` (which components are normal, tangential,
torsional), its friction μ and torsional coefficient γ (m), and the grasp map G
``(l, L)``, the contact forces that hold the load w are
:math:`f = G^+(-w) + E z` (:func:`decompose`), and the internal coordinates z are chosen by

* :func:`solve_socp`: the reference second-order cone program (cvxpy, Clarabel), for one
  load or a :class:`WrenchBox` of loads;
* :class:`FastGraspForce`: a compiled barrier method on z for the per-tick update, the
  same optimum to the SOCP's accuracy;

and a load no internal force holds raises :class:`GraspInfeasibleError` with the
friction that would do. The derivation is docs/derivations.md §17.
"""

from mpcc.analysis.grasp_force.errors import GraspForceError, GraspInfeasibleError
from mpcc.analysis.grasp_force.fast import FastGraspForce
from mpcc.analysis.grasp_force.geometry import grasp_map, normal_axes
from mpcc.analysis.grasp_force.layout import KINDS, ContactLayout, layout
from mpcc.analysis.grasp_force.loads import WrenchBox, load_vertices
from mpcc.analysis.grasp_force.problem import (
    OBJECTIVES,
    ContactQuantities,
    Decomposition,
    GraspForceProblem,
    GraspForceSettings,
    contact_quantities,
    decompose,
    grasp_problem,
)
from mpcc.analysis.grasp_force.result import GraspForces
from mpcc.analysis.grasp_force.socp import SocpGraspForce, solve_socp


def solve_fast(
    problem: GraspForceProblem,
    load: "object",
    settings: GraspForceSettings | None = None,
) -> GraspForces:
    """The optimal contact forces by the compiled solver (prepares it for one solve; keep
    a :class:`FastGraspForce` for many).

    Raises:
        GraspInfeasibleError: no internal force holds the load (diagnosed by the SOCP).
    """
    from mpcc.analysis.grasp_force.infeasible import infeasible_error

    settings = settings or GraspForceSettings()
    out = FastGraspForce(problem, settings).solve(load)  # type: ignore[arg-type]
    if out is None:
        raise infeasible_error(problem, load, settings)  # type: ignore[arg-type]
    return out


__all__ = [
    "KINDS",
    "OBJECTIVES",
    "ContactLayout",
    "ContactQuantities",
    "Decomposition",
    "FastGraspForce",
    "GraspForceError",
    "GraspForceProblem",
    "GraspForceSettings",
    "GraspForces",
    "GraspInfeasibleError",
    "SocpGraspForce",
    "WrenchBox",
    "contact_quantities",
    "decompose",
    "grasp_map",
    "grasp_problem",
    "layout",
    "load_vertices",
    "normal_axes",
    "solve_fast",
    "solve_socp",
]
