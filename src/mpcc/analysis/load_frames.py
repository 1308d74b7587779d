r"""The frame a user's load is written in: world axes, or the body's axes at t = 0.

One rule for planar and spatial scenarios alike (docs/scenario.md, *Frames*): a load is a
wrench at its body's frame origin (the object's, or a virtual object's point), in **world
axes** unless its mapping says ``frame: body``. Then its components are in the body's axes
at t = 0 (the closed posture) and it is a *dead* load: with :math:`R_0` the body's world
rotation at t = 0,

.. math:: w_{world} = \begin{bmatrix} R_0 f \\ R_0 m \end{bmatrix}

(planar: the xy block of :math:`R_0` turns the force, the moment about z is unchanged),
and it keeps that world direction as the body turns; it is not a follower load.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from mpcc.analysis.prediction import body_rotations, wrench_to_world
from mpcc.models.system import DualArmSystem
from mpcc.types import Matrix, Vector

FRAMES = ("world", "body")
"""The values of a load's ``frame`` key."""


def rotations_at(system: DualArmSystem, q: Vector) -> dict[str, Matrix]:
    """World rotation ``(3, 3)`` of each controlled body's frame at ``q``: every virtual
    object of ``system``, and ``"object"``."""
    return body_rotations(system, q)


def loads_to_world(
    loads: Mapping[str, Sequence[float] | Vector], frame: str, rotations: Mapping[str, Matrix]
) -> dict[str, Vector]:
    """Point → wrench in world axes, from wrenches written in ``frame``.

    Args:
        loads: Point (``"object"`` or a virtual object) → wrench ``(l,)``, N and N·m.
        frame: ``"world"`` (returned as arrays, unchanged) or ``"body"``.
        rotations: Point → its world rotation at t = 0 ``(3, 3)`` (:func:`rotations_at`).
    """
    out = {p: np.asarray(w, dtype=float) for p, w in loads.items()}
    if frame == "world":
        return out
    return {p: wrench_to_world(w, rotations[p]) for p, w in out.items()}
