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

The types are declared in :mod:`mpcc.contacts` (one file each); this module builds their
matrices in a task space.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from mpcc.contacts import ContactType, FrictionCone, contact_names, contact_type
from mpcc.errors import ModelError
from mpcc.models.task_space import TaskSpace
from mpcc.types import Matrix, Vector


@dataclass(frozen=True)
class ContactModel:
    """A contact type in a task space.

    Attributes:
        kind: Its declaration (:mod:`mpcc.contacts`).
        H: Constraint (filter) matrix in the transmission frame, ``(l_c, l)``, orthonormal
            rows.
    """

    kind: ContactType
    H: Matrix

    @property
    def name(self) -> str:
        """The contract's name (``point_with_friction``, ...)."""
        return self.kind.name

    @property
    def n_transmitted(self) -> int:
        """l_c, the number of transmitted force components."""
        return int(self.H.shape[0])

    @property
    def cone(self) -> FrictionCone | None:
        """Its friction cone in this task space (None: bilateral)."""
        t = self.kind.transmission(int(self.H.shape[1]))
        return None if t is None else t.cone


def contact_types(task: TaskSpace) -> tuple[str, ...]:
    """The contact types available in a task space."""
    return contact_names("planar" if task.dim == 3 else "spatial")


def contact_model(task: TaskSpace, name: str) -> ContactModel:
    """The contact model called ``name`` in ``task``; the error lists the valid names."""
    kind = contact_type(name) if name in contact_names() else None
    t = None if kind is None else kind.transmission(task.dim)
    if kind is None or t is None:
        valid = ", ".join(contact_types(task))
        raise ModelError(f"unknown {task.name} contact type {name!r}; types are {valid}")
    return ContactModel(kind, np.eye(task.dim)[list(t.rows)])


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
