"""The consistency of a :class:`~mpcc.contacts.base.ContactType` declaration."""

from __future__ import annotations

from mpcc.contacts.base import PLANAR_DIM, SPATIAL_DIM, ContactType, Transmission
from mpcc.errors import ModelError

_NORMAL = {PLANAR_DIM: 1, SPATIAL_DIM: 2}
"""The normal's axis in the transmission frame."""
_ROTATIONS = {PLANAR_DIM: (2,), SPATIAL_DIM: (3, 4, 5)}
"""The moment axes of the transmission frame."""


def check_contact_type(kind: ContactType) -> None:
    """Check that ``kind`` is complete and consistent.

    Each available transmission has ascending rows within the task space, including the
    normal; a friction cone bounds exactly those rows (normal on the normal axis) and is
    absent exactly when the type holds the orientation (every moment axis transmitted);
    ``condim`` is MuJoCo's count for the cone (1 + tangential + torsional), None for a weld.

    Raises:
        ModelError: the first inconsistency, naming the type.
    """
    name = kind.name
    if not name or not name.isidentifier():
        raise ModelError(f"contact type name {name!r} must be a non-empty identifier")
    available = [(d, t) for d, t in ((PLANAR_DIM, kind.planar), (SPATIAL_DIM, kind.spatial)) if t]
    if not available:
        raise ModelError(f"contact type {name!r} is available in no task space")
    for dim, t in available:
        _check_transmission(kind, dim, t)
    if kind.mujoco.equality not in ("weld", "connect") or kind.mujoco.passive not in (
        None,
        "slide",
        "hinge",
    ):
        raise ModelError(f"contact type {name!r}: unknown MuJoCo realisation {kind.mujoco}")
    cone = available[-1][1].cone  # the spatial cone where the type exists in space
    want = None if cone is None else 1 + len(cone.tangential) + (cone.torsional is not None)
    if kind.spatial is not None and kind.condim != want:
        raise ModelError(f"contact type {name!r}: condim {kind.condim}, its cone needs {want}")
    frictional = cone is not None and bool(cone.tangential)
    if frictional != (kind.friction is not None and kind.friction > 0):
        raise ModelError(f"contact type {name!r}: a default friction > 0 iff it has friction")
    torsion = cone is not None and cone.torsional is not None
    if torsion != (kind.torsional_friction is not None and kind.torsional_friction > 0):
        raise ModelError(
            f"contact type {name!r}: a default torsional friction > 0 iff it has torsion"
        )


def _check_transmission(kind: ContactType, dim: int, t: Transmission) -> None:
    where = f"contact type {kind.name!r} ({'planar' if dim == PLANAR_DIM else 'spatial'})"
    rows = t.rows
    if not rows or list(rows) != sorted(set(rows)) or rows[0] < 0 or rows[-1] >= dim:
        raise ModelError(f"{where}: rows {rows} must ascend within 0..{dim - 1}")
    if _NORMAL[dim] not in rows:
        raise ModelError(f"{where}: rows {rows} must include the normal axis {_NORMAL[dim]}")
    holds = set(_ROTATIONS[dim]) <= set(rows)
    if holds != kind.holds_orientation:
        raise ModelError(f"{where}: holds_orientation must say whether every moment passes")
    if (t.cone is None) != holds:
        raise ModelError(f"{where}: a friction cone exactly when it does not hold orientation")
    if t.cone is not None and (t.cone.normal != _NORMAL[dim] or t.cone.axes != rows):
        raise ModelError(
            f"{where}: the cone must bound exactly its rows, the normal on axis {_NORMAL[dim]}"
        )
