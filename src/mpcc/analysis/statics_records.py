"""The records of the nonlinear statics: the planar load it is given
(:class:`PlanarLoad`) and the equilibrium it finds (:class:`Equilibrium`); the spatial
load is :class:`mpcc.analysis.spatial_statics.SpatialLoad`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from mpcc.models.task_space import planar_placement
from mpcc.types import Vector


@dataclass(frozen=True)
class PlanarLoad:
    """World-axis wrenches [fx, fy, m] (N, N, N·m) and a squeeze force (N).

    Attributes:
        object: On the object, at its origin.
        virtual_objects: Name → wrench at that virtual object's point.
        squeeze: Largest normal force with which the contacts press the object, produced
            by a feed-forward torque along the internal directions.
    """

    object: Vector = field(default_factory=lambda: np.zeros(3))
    virtual_objects: dict[str, Vector] = field(default_factory=dict)
    squeeze: float = 0.0

    @property
    def is_zero(self) -> bool:
        return (
            not np.any(self.object)
            and not any(np.any(w) for w in self.virtual_objects.values())
            and self.squeeze == 0.0
        )


@dataclass(frozen=True)
class Equilibrium:
    """A static equilibrium of the loaded closed chain.

    Attributes:
        z: [θ; p_o; φ_o] ``(m + 3,)`` (rad, m, rad).
        contact_forces: λ, the arms' forces on the object in transmission axes ``(L,)``.
        iterations: Newton iterations used.
    """

    z: Vector
    contact_forces: Vector
    iterations: int

    @property
    def q(self) -> Vector:
        return self.z[:-3]

    @property
    def object_pose(self) -> pin.SE3:
        return planar_placement(*self.z[-3:])
