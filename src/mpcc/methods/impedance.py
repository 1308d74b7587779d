"""The impedance of a solution at its controlled points: apparent inertia and damping.

:func:`point_impedance` gathers, for a scenario at its posture, the apparent inertia of
every point (:mod:`mpcc.analysis.apparent_inertia`) and, when the scenario gives the
``damping`` key, the joint damping synthesised for it
(:mod:`mpcc.methods.damping_synthesis`).
"""

from __future__ import annotations

from typing import NamedTuple

from mpcc.analysis.apparent_inertia import ApparentInertia, apparent_inertia, chain_inertia
from mpcc.methods.damping_synthesis import (
    DampingSynthesis,
    desired_damping,
    synthesize_damping,
)
from mpcc.models.system import ChainMatrices, DualArmSystem
from mpcc.scenario.schema import Scenario
from mpcc.scenario.spatial import SpatialScenario
from mpcc.types import Matrix, Vector


class PointImpedance(NamedTuple):
    """Inertia and damping at the controlled points.

    Attributes:
        inertia: The natural apparent inertia of every point (not shaped by control).
        damping: The synthesised joint damping, or ``None`` without a ``damping`` key.
    """

    inertia: ApparentInertia
    damping: DampingSynthesis | None


def point_impedance(
    scenario: Scenario | SpatialScenario,
    system: DualArmSystem,
    q: Vector,
    mats: ChainMatrices,
    C_star: Matrix,
    weights: tuple[float, ...],
) -> PointImpedance:
    """The points' apparent inertia at ``q`` ``(m,)`` and, with ``scenario.damping``, B_j."""
    inertia = apparent_inertia(mats, chain_inertia(scenario, system, q))
    if scenario.damping is None:
        return PointImpedance(inertia, None)
    D_star = desired_damping(scenario.damping, C_star, inertia, mats.task_dim)
    return PointImpedance(inertia, synthesize_damping(mats, D_star, weights))
