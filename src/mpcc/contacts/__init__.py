"""The contact types, one file each, and their registry.

Every layer that depends on a contact type (the scenario schema, the contact models, both
MuJoCo simulators, both controllers, the contact-force report, the sweep) reads its
:class:`ContactType` from here. A new type is one file declaring a :class:`ContactType`
and one line in :data:`_BUILTIN` (docs/extending.md).
"""

from __future__ import annotations

from typing import Literal

from mpcc.contacts.base import (
    PLANAR_DIM,
    SPATIAL_DIM,
    ContactType,
    FrictionCone,
    MujocoGrasp,
    Transmission,
)
from mpcc.contacts.check import check_contact_type
from mpcc.contacts.frictionless import FRICTIONLESS
from mpcc.contacts.point_with_friction import POINT_WITH_FRICTION
from mpcc.contacts.rigid import RIGID
from mpcc.contacts.soft_finger import SOFT_FINGER
from mpcc.errors import ModelError

__all__ = [
    "PLANAR_DIM",
    "SPATIAL_DIM",
    "ContactType",
    "FrictionCone",
    "MujocoGrasp",
    "Transmission",
    "contact_names",
    "contact_type",
    "register",
]

_BUILTIN = (FRICTIONLESS, POINT_WITH_FRICTION, SOFT_FINGER, RIGID)
"""The built-in types, in the order names are listed (by what they transmit)."""

_REGISTRY: dict[str, ContactType] = {}


def register(kind: ContactType) -> ContactType:
    """Add a contact type to the registry (after checking it is complete).

    Raises:
        ModelError: its name is taken, or its declaration is inconsistent.
    """
    if kind.name in _REGISTRY:
        raise ModelError(f"contact type {kind.name!r} is already registered")
    check_contact_type(kind)
    _REGISTRY[kind.name] = kind
    return kind


for _kind in _BUILTIN:
    register(_kind)


def contact_names(space: Literal["planar", "spatial"] | None = None) -> tuple[str, ...]:
    """Names of the registered types (available in ``space``; every type without it)."""
    if space is None:
        return tuple(_REGISTRY)
    dim = PLANAR_DIM if space == "planar" else SPATIAL_DIM
    return tuple(n for n, k in _REGISTRY.items() if k.transmission(dim) is not None)


def contact_type(name: str) -> ContactType:
    """The registered type called ``name``; the error lists the valid names."""
    if name not in _REGISTRY:
        raise ModelError(f"unknown contact type {name!r}; types are {', '.join(_REGISTRY)}")
    return _REGISTRY[name]
