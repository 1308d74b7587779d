"""The contact forces of the loaded closed chain: the squeeze that presses the object
(:func:`squeeze_contact_forces`), and per grasp the normal and tangential force at an
equilibrium with the friction it needs (:func:`contact_report`) and the warnings for
contacts that would have to pull (:func:`contact_warnings`).

Functions of a :class:`~mpcc.analysis.statics_base.StaticsBase`, which calls them as
its methods of the same names.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from mpcc.errors import MethodError
from mpcc.linalg import null_space
from mpcc.types import Matrix, Vector

if TYPE_CHECKING:
    from mpcc.analysis.statics_base import StaticsBase
    from mpcc.analysis.statics_records import Equilibrium


def squeeze_contact_forces(statics: StaticsBase, G_o: Matrix) -> Vector:
    """f_sq ∈ null(G_oᵀ) ``(L,)`` closest to "every normal pressing", largest normal
    component ``statics.load.squeeze`` (N); zero without squeeze.

    Args:
        statics: The statics whose grasps and load squeeze.
        G_o: The grasp matrix at the reference ``(L, l)``.

    Raises:
        MethodError: the grasp has no internal force, or none that presses.
    """
    grasps = statics.system.grasps
    if statics.load.squeeze == 0.0:
        return np.zeros(sum(g.contact.n_transmitted for g in grasps))
    internal = null_space(G_o.T)
    if internal.shape[1] == 0:
        raise MethodError("this grasp has no internal force to squeeze with", field="load.squeeze")
    normal = np.eye(G_o.shape[1])[statics.normal_axis]
    normals = np.concatenate([g.contact.H @ normal for g in grasps])
    u = internal @ np.linalg.lstsq(internal, normals, rcond=None)[0]  # closest to "press"
    if np.max(normals * u) <= 1e-12:
        raise MethodError("the internal forces of this grasp cannot press", field="load.squeeze")
    return np.asarray(statics.load.squeeze * u / np.max(normals * u))


def contact_report(statics: StaticsBase, eq: Equilibrium) -> list[dict[str, float | str | None]]:
    """Per grasp, the arms' force on the object at ``eq``: normal (N, positive when
    pressing), tangential (N) and the friction coefficient it needs (None where the
    contact transmits no tangential force or does not press)."""
    out: list[dict[str, float | str | None]] = []
    start = 0
    for g in statics.system.grasps:
        n = g.contact.n_transmitted
        f = g.contact.H.T @ eq.contact_forces[start : start + n]  # transmission axes
        start += n
        k = statics.normal_axis  # [ft, fn, m] planar, [fx, fy, fn, mx, my, mz] spatial
        normal, tangential = float(f[k]), float(np.linalg.norm(f[:k]))
        frictional = g.contact.cone is not None and bool(g.contact.cone.tangential)
        needs = tangential / normal if normal > 0 and frictional else None
        out.append(
            {
                "grasp": g.field,
                "contact": g.contact.name,
                "normal_force": normal,
                "tangential_force": tangential,
                "required_friction": needs,
            }
        )
    return out


def contact_warnings(statics: StaticsBase, eq: Equilibrium) -> list[str]:
    """Warnings for contacts that would have to pull (a contact with a friction cone
    cannot; a weld can); a normal force within round-off of zero (1e-9 of the largest
    contact force component, at least 1 N) is not a pull."""
    out = []
    tol = 1e-9 * max(1.0, float(np.abs(eq.contact_forces).max(initial=0.0)))
    for g, c in zip(statics.system.grasps, statics.contact_report(eq), strict=True):
        normal = c["normal_force"]
        unilateral = g.contact.cone is not None
        if unilateral and isinstance(normal, float) and normal < -tol:
            out.append(
                f"{c['grasp']} ({c['contact']}) would have to pull the object with "
                f"{-normal:.3g} N under the load: a point contact "
                "separates; declare a squeeze (load.squeeze)"
            )
    return out
