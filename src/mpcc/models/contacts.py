r"""Contact models: which relative motions (and forces) a grasp transmits (the paper's §2.1).

A contact between an arm's tip and the object is described in its *transmission frame*
:math:`\Sigma_{tr}`, located at the contact point on the object. Its constraint matrix
:math:`H_{ok} \in \mathbb{R}^{l_{ck}\times l}` selects the transmitted components: the
fingertip and the object move alike along them, and forces pass only along them.

Transmission frame axes:

* spatial: z along the inward normal, x and y tangential (the paper's convention);
* planar: y along the inward normal, x tangential with x × y = z (the planar analogue:
  the normal is the last translational axis).

=====================  ======  ==========================================
contact                 l_c    transmitted (planar: [fx, fy, m])
=====================  ======  ==========================================
frictionless            1      normal force
point_with_friction     2 / 3  normal and tangential forces
soft_finger             – / 4  forces and the torsion about the normal
rigid                   3 / 6  every force and moment
=====================  ======  ==========================================
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from mpcc.errors import ModelError
from mpcc.models.task_space import TaskSpace
from mpcc.types import Matrix, Vector


@dataclass(frozen=True)
class ContactModel:
    """A contact type in a task space.

    Attributes:
        name: The contract's name (``point_with_friction``, ...).
        H: Constraint (filter) matrix in the transmission frame, ``(l_c, l)``, orthonormal
            rows.
    """

    name: str
    H: Matrix

    @property
    def n_transmitted(self) -> int:
        """l_c, the number of transmitted force components."""
        return int(self.H.shape[0])


def _rows(l: int, idx: list[int]) -> Matrix:
    return np.eye(l)[idx]


_PLANAR = {"frictionless": [1], "point_with_friction": [0, 1], "rigid": [0, 1, 2]}
_SPATIAL = {
    "frictionless": [2],
    "point_with_friction": [0, 1, 2],
    "soft_finger": [0, 1, 2, 5],
    "rigid": [0, 1, 2, 3, 4, 5],
}


def contact_types(task: TaskSpace) -> tuple[str, ...]:
    """The contact types available in a task space."""
    return tuple(_PLANAR if task.dim == 3 else _SPATIAL)


def contact_model(task: TaskSpace, name: str) -> ContactModel:
    """The contact model called ``name`` in ``task``; the error lists the valid names."""
    table = _PLANAR if task.dim == 3 else _SPATIAL
    if name not in table:
        raise ModelError(f"unknown {task.name} contact type {name!r}; types are {', '.join(table)}")
    return ContactModel(name, _rows(task.dim, table[name]))


def transmission_placement(task: TaskSpace, point: Vector, normal: Vector) -> pin.SE3:
    """Placement of the transmission frame in the object frame.

    Args:
        point: Contact point in the object frame, ``(2,)`` or ``(3,)``, m.
        normal: Inward unit normal in the object frame, same shape.
    """
    p = np.zeros(3)
    p[: len(point)] = point
    n = np.zeros(3)
    n[: len(normal)] = normal
    n /= np.linalg.norm(n)
    if task.dim == 3:
        x = np.array([n[1], -n[0], 0.0])
        rot = np.column_stack([x, n, [0.0, 0.0, 1.0]])
    else:
        helper = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        x = np.cross(helper, n)
        x /= np.linalg.norm(x)
        rot = np.column_stack([x, np.cross(n, x), n])
    return pin.SE3(rot, p)
