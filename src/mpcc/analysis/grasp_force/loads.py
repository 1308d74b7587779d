"""The load a grasp must hold: one wrench, or a box of wrenches (the robust option).

For a fixed internal force the contact forces are affine in the load, and each contact's
cone is convex, so the set of loads a given internal force holds is convex: holding the
:math:`2^p` vertices of a box (p its non-zero half-widths) holds every load inside it.
"""

from __future__ import annotations

import itertools
from typing import NamedTuple

import numpy as np

from mpcc.errors import ModelError
from mpcc.types import Matrix, Vector


class WrenchBox(NamedTuple):
    """The loads :math:`w` with :math:`|w_i - c_i| \\le h_i` for every component.

    Attributes:
        center: The nominal load c ``(l,)``, N and N m.
        half_width: h ``(l,)``, ≥ 0, same units.
    """

    center: Vector
    half_width: Vector


def load_vertices(load: Vector | WrenchBox) -> tuple[Vector, Matrix]:
    """The nominal load ``(l,)`` and the loads to hold ``(n_v, l)``: the box's vertices
    (duplicates removed where a half-width is zero), or the single wrench.

    Raises:
        ModelError: a negative or non-finite half-width.
    """
    if isinstance(load, WrenchBox):
        c = np.asarray(load.center, dtype=float)
        h = np.asarray(load.half_width, dtype=float)
        if h.shape != c.shape or not (np.isfinite(h).all() and (h >= 0).all()):
            raise ModelError(
                f"must be {c.shape} finite, non-negative half-widths, got {h}", field="load"
            )
        free = np.flatnonzero(h > 0)
        verts = np.repeat(c[None, :], 2**free.size, axis=0)
        for j, signs in enumerate(itertools.product((-1.0, 1.0), repeat=free.size)):
            verts[j, free] += np.asarray(signs) * h[free]
        return c, verts
    w = np.asarray(load, dtype=float)
    return w, w[None, :].copy()
