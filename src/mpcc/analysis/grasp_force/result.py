"""The optimal contact forces, with their decomposition and per-contact figures."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from mpcc.analysis.grasp_force.problem import (
    ContactQuantities,
    Decomposition,
    GraspForceProblem,
    contact_quantities,
)
from mpcc.types import Matrix, Vector


class GraspForces(NamedTuple):
    """The contact forces that hold the nominal load at the least squeeze.

    Attributes:
        forces: The stacked contact forces f ``(L,)``, transmission axes, N and N m.
        load_part: :math:`G^+(-w)` ``(L,)``, the least-norm forces that balance the load.
        internal: :math:`E z` ``(L,)``, the internal (squeeze) forces; ``G @ internal = 0``.
        z: The internal force's coordinates in the basis E ``(d,)``.
        objective: The optimised objective at the nominal load: the sum of the normal
            forces (N) or :math:`\\|f_{int}\\|^2` (N²).
        contacts: The per-contact normal, tangential, torsion and friction usage at the
            nominal load.
        worst_usage: Per contact ``(n,)``, the largest friction usage over the loads held
            (the box's vertices; the nominal load alone without a box).
        solver: ``"socp"`` or ``"fast"``.
    """

    forces: Vector
    load_part: Vector
    internal: Vector
    z: Vector
    objective: float
    contacts: ContactQuantities
    worst_usage: Vector
    solver: str


def normal_selector(problem: GraspForceProblem) -> Vector:
    """``(L,)``: 1 at every normal-force component, 0 elsewhere (Σ f_n = selector · f)."""
    c = np.zeros(problem.G.shape[1])
    for k, lay in enumerate(problem.layouts):
        if lay.has_cone:
            c[problem.offsets[k] + lay.normal] = 1.0
    return c


def assemble(
    problem: GraspForceProblem,
    dec: Decomposition,
    load_parts: Matrix,
    z: Vector,
    objective: str,
    solver: str,
) -> GraspForces:
    """A :class:`GraspForces` from the internal coordinates ``z`` ``(d,)`` and the load
    parts ``(n_v + 1, L)`` (the nominal load's first, then each load held)."""
    internal = dec.E @ z
    f = load_parts[0] + internal
    value = (
        float(normal_selector(problem) @ f)
        if objective == "normal_sum"
        else float(internal @ internal)
    )
    worst = np.max([contact_quantities(problem, p + internal).usage for p in load_parts], axis=0)
    return GraspForces(
        f, load_parts[0].copy(), internal, z, value, contact_quantities(problem, f), worst, solver
    )
