"""The contact forces of the loaded closed chain: the squeeze that presses the object
(:func:`squeeze_contact_forces`), and per grasp the normal, tangential and internal force
at an equilibrium with the friction it needs and uses (:func:`contact_report`, at the
loaded equilibrium :func:`equilibrium_contacts`) and the warnings for contacts that would
have to pull (:func:`contact_warnings`).

Functions of a :class:`~mpcc.analysis.statics_base.StaticsBase`, which calls them as
its methods of the same names.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from mpcc.errors import MethodError
from mpcc.linalg import null_space
from mpcc.models.grasp import grasp_matrix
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


ContactEntry = dict[str, float | str | list[float] | None]
"""One contact's entry of :func:`contact_report` (JSON-ready)."""


def internal_forces(G_o: Matrix, lam: Vector) -> Vector:
    r"""The internal part of the contact forces, :math:`f - (G_o^T)^+ G_o^T f` ``(L,)``:
    the projection of ``lam`` onto :math:`\mathrm{null}(G_o^T)`, the forces that load
    no wrench on the object (``G_o`` ``(L, l)`` maps the object's twist to the contacts',
    so :math:`G_o^T` maps their forces to its wrench)."""
    return np.asarray(lam - np.linalg.pinv(G_o.T) @ (G_o.T @ lam))


def contact_report(statics: StaticsBase, eq: Equilibrium) -> list[ContactEntry]:
    """Per grasp, the arms' force on the object at ``eq``: normal (N, positive when
    pressing), tangential (N, the norm of the tangential components), the friction
    coefficient it needs and the share of the declared one it uses (None where the
    contact has no friction or does not press), the torsion about the normal (N·m) and
    its share of the torsional friction (soft fingers), and the internal force (the
    transmitted components in transmission axes, N and N·m)."""
    system = statics.system
    lam = np.asarray(eq.contact_forces, dtype=float)
    internal = internal_forces(grasp_matrix(system.grasps, system.robot), lam)
    out: list[ContactEntry] = []
    start = 0
    for g in system.grasps:
        n = g.contact.n_transmitted
        f = g.contact.H.T @ lam[start : start + n]  # transmission axes
        f_int = internal[start : start + n]
        start += n
        k = statics.normal_axis  # [ft, fn, m] planar, [fx, fy, fn, mx, my, mz] spatial
        normal, tangential = float(f[k]), float(np.linalg.norm(f[:k]))
        cone = g.contact.cone
        pressing = normal > 0
        needs = tangential / normal if pressing and cone is not None and cone.tangential else None
        torsion = None if cone is None or cone.torsional is None else float(f[cone.torsional])
        out.append(
            {
                "grasp": g.field,
                "arm": system.robot.arms[g.arm].name,
                "contact": g.contact.name,
                "normal_force": normal,
                "tangential_force": tangential,
                "friction": g.friction,
                "required_friction": needs,
                "friction_usage": _usage(needs, g.friction),
                "torsional_moment": torsion,
                "torsional_usage": _usage(
                    None if torsion is None or not pressing else abs(torsion) / normal,
                    g.torsional_friction,
                ),
                "internal_force": [float(x) for x in f_int],
            }
        )
    return out


class ContactReport(NamedTuple):
    """The contacts at the loaded equilibrium.

    Attributes:
        entries: One :func:`contact_report` entry per grasp, or None.
        warning: Why there are none (no equilibrium under the load), or None.
    """

    entries: list[ContactEntry] | None
    warning: str | None


def equilibrium_contacts(statics: StaticsBase, loaded: bool) -> ContactReport:
    """:func:`contact_report` at the equilibrium under the statics' load (at the unloaded
    reference when nothing loads the chain); no entries and a warning when the statics
    find no equilibrium under the full load (the chain buckles, or the load exceeds what
    its stiffness holds)."""
    if not loaded:
        lam = np.zeros(sum(g.contact.n_transmitted for g in statics.system.grasps))
        return ContactReport(
            statics.contact_report(statics.equilibrium(statics.z_ref, lam, 0)), None
        )
    try:
        eq = statics.solve()
    except MethodError as e:
        return ContactReport(
            None, f"no contact forces: no equilibrium under the load ({e.message})"
        )
    return ContactReport(statics.contact_report(eq), None)


def _usage(needed: float | None, available: float | None) -> float | None:
    return None if needed is None or not available else needed / available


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
