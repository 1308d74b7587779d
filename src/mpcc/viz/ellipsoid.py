r"""Translational compliance ellipsoids: the displacements a force of given size can cause.

A point's compliance block ``(6, 6)`` maps a wrench in its frame to its displacement in
that frame (the scenario contract). Its translational block :math:`C_t` (the upper-left
``(3, 3)``) maps a pure force :math:`f` to the point's displacement :math:`d = C_t f`; the
displacements under every force of size :math:`F` form the ellipsoid

.. math:: \{\, F\, C_t u : \lVert u \rVert = 1 \,\}

whose semi-axes are :math:`F` times the eigenvalues of :math:`C_t` (m), along its
eigenvectors. Drawn magnified :math:`k` times in the world: :math:`x = p + k F R C_t u`,
with :math:`(R, p)` the point's frame. A flat or needle-shaped ellipsoid says the point
gives way in few directions; a zero eigenvalue (a rigid direction) flattens it.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from mpcc.types import Matrix, Vector


def translational_block(C: Matrix) -> Matrix:
    """The symmetric part of the upper-left ``(3, 3)`` block of a ``(6, 6)`` compliance, m/N."""
    Ct = np.asarray(C, dtype=float)[:3, :3]
    return 0.5 * (Ct + Ct.T)


def semi_axes(Ct: Matrix, force: float) -> Vector:
    """The ellipsoid's semi-axes ``(3,)``, m, largest first: F times the eigenvalues of
    ``Ct`` (a negative eigenvalue, an unstable direction, gives a negative length)."""
    return np.sort(float(force) * np.linalg.eigvalsh(Ct))[::-1]


def ellipsoid_surface(
    Ct: Matrix, force: float, magnify: float, frame: pin.SE3, unit: Matrix
) -> Matrix:
    """The world points ``(k, 3)`` (m) of the magnified ellipsoid over the unit vectors
    ``unit`` ``(k, 3)`` (a sphere's vertices or its grid lines; NaN rows stay NaN)."""
    d = float(magnify) * float(force) * (np.asarray(unit, dtype=float) @ np.asarray(Ct).T)
    return d @ np.asarray(frame.rotation).T + np.asarray(frame.translation)


def principal_circles(Ct: Matrix, n: int = 65) -> Matrix:
    """Unit vectors ``(k, 3)`` on the three circles spanned by pairs of ``Ct``'s eigenvectors,
    each followed by a NaN row: :func:`ellipsoid_surface` maps them to the ellipsoid's
    three principal ellipses (through the ends of its semi-axes: with ``n`` = 4j + 1 points
    a circle passes through them exactly)."""
    _, vecs = np.linalg.eigh(np.asarray(Ct, dtype=float))
    t = np.linspace(0.0, 2 * np.pi, n)[:, None]
    rows = []
    for i, j in ((0, 1), (1, 2), (0, 2)):
        rows += [np.cos(t) * vecs[:, i] + np.sin(t) * vecs[:, j], np.full((1, 3), np.nan)]
    return np.vstack(rows)


def nice_factor(x: float) -> float:
    """The largest of 1, 2, 5 times a power of ten that is at most ``x`` (> 0)."""
    if not (x > 0 and math.isfinite(x)):
        raise ValueError(f"needs a positive finite number, got {x}")
    exp = math.floor(math.log10(x))
    for m in (5.0, 2.0, 1.0):
        if m * 10.0**exp <= x * (1 + 1e-12):
            return m * 10.0**exp
    return 10.0 ** (exp - 1) * 5.0  # not reached: 1·10^exp ≤ x


def magnification(largest: float, target: float) -> float:
    """A round factor k (1, 2, 5 × 10^n) that draws a displacement of ``largest`` m at most
    ``target`` m long; 1 when there is nothing to magnify."""
    if not (largest > 0 and math.isfinite(largest)):
        return 1.0
    return nice_factor(target / largest)
