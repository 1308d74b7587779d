"""Tessellated primitives (m): a sphere, a cylinder, a box and a capsule, as
``(vertices (k, 3), faces (n, 3))`` triangle meshes for drawing."""

from __future__ import annotations

import numpy as np

from mpcc.types import Matrix


def uv_sphere(n_lat: int = 12, n_lon: int = 20) -> tuple[Matrix, np.ndarray]:
    """A unit sphere ``(vertices (k, 3), faces (n, 3))``, poles included."""
    lat = np.linspace(0.0, np.pi, n_lat + 1)[1:-1]
    lon = np.linspace(0.0, 2 * np.pi, n_lon, endpoint=False)
    ring = np.array(
        [[np.sin(a) * np.cos(b), np.sin(a) * np.sin(b), np.cos(a)] for a in lat for b in lon]
    )
    V = np.vstack([[0.0, 0.0, 1.0], ring, [0.0, 0.0, -1.0]])
    faces = []
    south = len(V) - 1
    for j in range(n_lon):
        jn = (j + 1) % n_lon
        faces.append((0, 1 + j, 1 + jn))
        last = 1 + (n_lat - 2) * n_lon
        faces.append((south, last + jn, last + j))
        for i in range(n_lat - 2):
            a, b = 1 + i * n_lon + j, 1 + i * n_lon + jn
            faces += [(a, a + n_lon, b), (b, a + n_lon, b + n_lon)]
    return V, np.asarray(faces, dtype=np.int64)


def cylinder(radius: float, half_length: float, n: int = 20) -> tuple[Matrix, np.ndarray]:
    """A closed cylinder along z, centred at the origin (m)."""
    ang = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    ring = np.c_[radius * np.cos(ang), radius * np.sin(ang)]
    V = np.vstack([np.c_[ring, np.full(n, -half_length)], np.c_[ring, np.full(n, half_length)]])
    V = np.vstack([V, [0, 0, -half_length], [0, 0, half_length]])
    faces = []
    for j in range(n):
        k = (j + 1) % n
        faces += [(j, k, n + j), (k, n + k, n + j), (2 * n, k, j), (2 * n + 1, n + j, n + k)]
    return V, np.asarray(faces, dtype=np.int64)


def box(half_sides: Matrix) -> tuple[Matrix, np.ndarray]:
    """A box of half sides ``(3,)`` (m), centred at the origin."""
    h = np.asarray(half_sides, dtype=float)
    V = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float) * h
    faces = [(0, 1, 3), (0, 3, 2), (4, 6, 7), (4, 7, 5), (0, 4, 5), (0, 5, 1)]
    faces += [(2, 3, 7), (2, 7, 6), (0, 2, 6), (0, 6, 4), (1, 5, 7), (1, 7, 3)]
    return V, np.asarray(faces, dtype=np.int64)


def capsule(a: Matrix, b: Matrix, radius: float) -> tuple[Matrix, np.ndarray]:
    """A capsule of ``radius`` (m) from point ``a`` to point ``b`` ``(3,)`` (m, world axes):
    a sphere cut at its equator, the halves moved to the two ends."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    V, F = uv_sphere(10, 16)
    axis = b - a
    length = float(np.linalg.norm(axis))
    z = axis / length if length > 1e-12 else np.array([0.0, 0.0, 1.0])
    helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    R = np.column_stack([x, np.cross(z, x), z])
    ends = np.where(V[:, 2:3] >= 0, b, a)
    return radius * V @ R.T + ends, F
