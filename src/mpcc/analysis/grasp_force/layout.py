r"""Which components of a contact's transmitted force are normal, tangential, torsional.

A contact force :math:`f_c \in \mathbb{R}^{l_c}` is given in the contact's transmission
frame, its components in the order of the rows of the contact's constraint matrix
:math:`H` (``mpcc.models.contacts``):

=====================  ==========================  ======  ========================
contact                 components                  l_c     cone
=====================  ==========================  ======  ========================
frictionless            :math:`f_n`                 1       :math:`f_n \ge 0`
point (planar)          :math:`f_t, f_n`            2       :math:`|f_t| \le \mu f_n`
point (spatial)         :math:`f_x, f_y, f_n`       3       :math:`\|f_t\| \le \mu f_n`
soft finger             :math:`f_x, f_y, f_n, m_n`  4       elliptic, see below
rigid                   every force and moment      3 / 6   none (bilateral weld)
=====================  ==========================  ======  ========================

The soft finger's cone is MuJoCo's elliptic cone of a ``condim 4`` contact:
:math:`\sqrt{\|f_t\|^2/\mu^2 + m_n^2/\gamma^2} \le f_n`, with :math:`\gamma` the
torsional coefficient, a length (m).
"""

from __future__ import annotations

from dataclasses import dataclass

from mpcc.errors import ModelError

KINDS = ("frictionless", "point_with_friction", "soft_finger", "rigid")
"""The contact kinds, named as the scenario's contact types."""


@dataclass(frozen=True)
class ContactLayout:
    """Where the normal, tangential and torsional components of one contact force stand.

    Attributes:
        kind: One of :data:`KINDS`.
        size: l_c, the number of transmitted components.
        normal: Index of the normal force (pressing positive), or -1 for a rigid contact.
        tangential: Indices of the tangential forces (0, 1 or 2 of them).
        torsion: Index of the moment about the normal (soft finger), or -1.
    """

    kind: str
    size: int
    normal: int
    tangential: tuple[int, ...] = ()
    torsion: int = -1

    @property
    def has_cone(self) -> bool:
        """Whether the contact is unilateral (every kind but rigid)."""
        return self.normal >= 0

    @property
    def frictional(self) -> bool:
        """Whether the contact transmits a friction force or moment."""
        return bool(self.tangential) or self.torsion >= 0


def layout(kind: str, planar: bool) -> ContactLayout:
    """The layout of contact ``kind`` in the planar (``(f_x, f_y, m_z)``) or spatial
    task space, the components ordered as ``mpcc.models.contacts`` orders the rows of H.

    Raises:
        ModelError: an unknown kind, or a soft finger in the plane; the message lists the
            valid kinds.
    """
    if kind == "frictionless":
        return ContactLayout(kind, 1, 0)
    if kind == "point_with_friction":
        return ContactLayout(kind, 2, 1, (0,)) if planar else ContactLayout(kind, 3, 2, (0, 1))
    if kind == "soft_finger" and not planar:
        return ContactLayout(kind, 4, 2, (0, 1), 3)
    if kind == "rigid":
        return ContactLayout(kind, 3 if planar else 6, -1)
    valid = [k for k in KINDS if not (planar and k == "soft_finger")]
    raise ModelError(
        f"unknown {'planar' if planar else 'spatial'} contact kind {kind!r}; "
        f"kinds are {', '.join(valid)}"
    )
