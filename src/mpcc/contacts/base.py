r"""What a contact type declares: :class:`ContactType` and its parts.

A contact between an arm's tip and the object is described in its *transmission frame*
:math:`\Sigma_{tr}` at the contact point on the object (:mod:`mpcc.models.contacts`):

* planar axes ``[fx, fy, m]``: y along the inward normal, x tangential;
* spatial axes ``[fx, fy, fz, mx, my, mz]``: z along the inward normal, x and y tangential.

A type declares, per task space, the axes it transmits (the rows of its constraint matrix
:math:`H_{ok}`) and the structure of its friction cone over them, and once for both
simulators how MuJoCo's bilateral model realises it. Every layer reads these records
(through the registry :mod:`mpcc.contacts`), none branches on a type's name.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

PLANAR_DIM = 3
"""Dimension l of the planar task space (``[x, y, angle]``)."""
SPATIAL_DIM = 6
"""Dimension l of the spatial task space (``[x, y, z, rx, ry, rz]``)."""


@dataclass(frozen=True)
class FrictionCone:
    r"""Which transmitted components a unilateral contact's friction cone bounds.

    Indices are axes of the transmission frame. The cone is
    :math:`\|f_t\| \le \mu f_n` (and :math:`|m_n| \le \mu_\tau f_n` with a torsional
    component), :math:`f_n \ge 0`.

    Attributes:
        normal: Axis of the normal force f_n (1 planar, 2 spatial).
        tangential: Axes of the tangential force f_t (empty: frictionless).
        torsional: Axis of the torsional moment m_n about the normal, or None.
    """

    normal: int
    tangential: tuple[int, ...] = ()
    torsional: int | None = None

    @property
    def axes(self) -> tuple[int, ...]:
        """Every axis the cone bounds, ascending."""
        extra = () if self.torsional is None else (self.torsional,)
        return tuple(sorted((self.normal, *self.tangential, *extra)))


@dataclass(frozen=True)
class Transmission:
    """What a contact type transmits in one task space.

    Attributes:
        rows: Transmitted axes of the transmission frame, ascending: the rows of the
            identity that form H, ``(l_c,)`` indices.
        cone: The friction cone over them; None for a bilateral contact (a weld, which
            also pulls).
    """

    rows: tuple[int, ...]
    cone: FrictionCone | None


@dataclass(frozen=True)
class MujocoGrasp:
    """How MuJoCo's bilateral model (both simulators) realises a contact type.

    The tip and the object are joined by one equality constraint, directly or through a
    light passive body at the contact point whose joints move along (``slide``) or about
    (``hinge``) each tangent axis of the transmission frame (x planar; x and y spatial):
    the motions the contact leaves free.

    Attributes:
        equality: ``weld`` (the passive body or object to the tip, every relative motion
            fixed) or ``connect`` (the tip point on the passive body or object, rotations
            free).
        passive: The passive body's joint type, or None to join the tip to the object.
    """

    equality: Literal["weld", "connect"]
    passive: Literal["slide", "hinge"] | None = None


@dataclass(frozen=True)
class ContactType:
    """One contact type, declared in one place.

    Attributes:
        name: Its name in scenario files (``grasps[k].contact``).
        summary: One line on what it transmits.
        planar: What it transmits in the plane, or None where it does not exist there.
        spatial: What it transmits in space, or None.
        mujoco: Its realisation in the bilateral MuJoCo models.
        holds_orientation: It transmits every moment, so the tip's orientation fixes the
            object's (a rigid grasp).
        condim: MuJoCo's contact dimension for a unilateral frictional contact of this type
            (1 frictionless, 3 point with friction, 4 soft finger), None for a weld.
        friction: Default friction coefficient μ (dimensionless), None without friction.
        torsional_friction: Default torsional coefficient, m (MuJoCo's: the largest
            torsional moment per newton of normal force), None without torsion.
    """

    name: str
    summary: str
    planar: Transmission | None
    spatial: Transmission | None
    mujoco: MujocoGrasp
    holds_orientation: bool
    condim: int | None
    friction: float | None = None
    torsional_friction: float | None = None

    def transmission(self, dim: int) -> Transmission | None:
        """What it transmits in the task space of dimension ``dim`` (3 or 6)."""
        return self.planar if dim == PLANAR_DIM else self.spatial
