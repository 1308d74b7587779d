"""The joint damping of a scenario's ``damping`` key, for a simulation run.

When a scenario gives the desired damping D* at its points, the run's servo uses the B_j
synthesised for it (:mod:`mpcc.methods.damping_synthesis`) at θ(0) instead of the
joint-level ``simulation.damping``; B_j stays fixed over the run, also when K_j is
recomputed.
"""

from __future__ import annotations

from mpcc.methods.impedance import point_impedance
from mpcc.models.build import build_system
from mpcc.scenario.spatial import AnyScenario
from mpcc.solve import desired_compliance, priority_weights
from mpcc.types import Matrix, Vector


def joint_damping_at_points(sc: AnyScenario, q0: Vector, object_only: bool) -> Matrix | None:
    """B_j ``(m, m)``, N·m·s/rad, realising ``sc.damping`` at the closed posture ``q0``
    ``(m,)`` (for the object alone with ``object_only``); None without the key."""
    if sc.damping is None:
        return None
    system = build_system(sc)
    if object_only:
        system = system.without_virtual_objects()
    mats = system.matrices(q0)
    C_star = desired_compliance(sc, mats.points)
    imp = point_impedance(sc, system, q0, mats, C_star, priority_weights(sc, mats.points))
    return None if imp.damping is None else imp.damping.B_j
