r"""The grasp map of contacts given by their points and frames on the object.

Contact k sits at :math:`p_k` with transmission axes :math:`R_k` (columns: the axes in
the object frame; the inward normal is the last translational axis, z in space, y in the
plane). Its full wrench :math:`(f, m)` in those axes acts on the object, at its origin and
in its axes, as :math:`(R_k f,\; p_k \times R_k f + R_k m)`; the grasp map keeps the
columns of the components the contact transmits, in the order of
``mpcc.models.contacts`` (and of :mod:`.layout`).
"""

from __future__ import annotations

import numpy as np

from mpcc.analysis.grasp_force.layout import ContactLayout
from mpcc.types import Matrix, Vector

_SPATIAL_ROWS = {
    "frictionless": [2],
    "point_with_friction": [0, 1, 2],
    "soft_finger": [0, 1, 2, 5],
    "rigid": [0, 1, 2, 3, 4, 5],
}
_PLANAR_ROWS = {"frictionless": [1], "point_with_friction": [0, 1], "rigid": [0, 1, 2]}


def contact_wrench_map(point: Vector, axes: Matrix) -> Matrix:
    """The full contact wrench in contact axes → the object wrench at the object origin:
    ``(6, 6)`` in space (``point (3,)``, ``axes (3, 3)``), ``(3, 3)`` in the plane
    (``point (2,)``, ``axes (2, 2)``; the moment about z)."""
    p, R = np.asarray(point, dtype=float), np.asarray(axes, dtype=float)
    if p.size == 2:
        out = np.zeros((3, 3))
        out[:2, :2] = R
        out[2, :2] = p[0] * R[1] - p[1] * R[0]  # (p × R f)_z
        out[2, 2] = 1.0
        return out
    px = np.array([[0.0, -p[2], p[1]], [p[2], 0.0, -p[0]], [-p[1], p[0], 0.0]])
    return np.block([[R, np.zeros((3, 3))], [px @ R, R]])


def grasp_map(
    layouts: list[ContactLayout] | tuple[ContactLayout, ...],
    points: list[Vector] | Matrix,
    axes: list[Matrix] | np.ndarray,
) -> Matrix:
    """G ``(l, L)`` of contacts at ``points`` (m) with transmission ``axes``."""
    cols = []
    for c, p, R in zip(layouts, points, axes, strict=True):
        table = _PLANAR_ROWS if len(p) == 2 else _SPATIAL_ROWS
        cols.append(contact_wrench_map(p, R)[:, table[c.kind]])
    return np.hstack(cols)


def normal_axes(normal: Vector) -> Matrix:
    """Transmission axes with the inward unit ``normal`` as the last translational axis
    (``(2, 2)`` in the plane: x = normal rotated by -90°; ``(3, 3)`` in space)."""
    n = np.asarray(normal, dtype=float) / np.linalg.norm(normal)
    if n.size == 2:
        return np.column_stack([[n[1], -n[0]], n])
    h = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(h, n)
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(n, x), n])
