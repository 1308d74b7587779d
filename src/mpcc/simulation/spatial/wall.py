r"""A wall with holes: the obstacle of a spatial scenario, its clearance and its drawing.

An obstacle ``{type: wall, plane: {point, normal}, thickness, holes: [{center, radius,
arm}], extent: {y: [lo, hi], z: [lo, hi]}}`` (m, world axes) is the slab
:math:`|n^T(x - x_w)| \le t/2` with round holes whose axes run along the normal n. The
wall is geometry only: the simulation does not enforce it, it measures how close each arm
comes to the rim of its hole.

**Clearance of an arm** (m): the arm's centre line is the polyline through its joint
origins and its tip. Of each segment, the part inside the slab (thickened by the link
radius ρ on both faces) is kept; its largest distance from the hole's axis is reached at
an end (the distance to a line is convex along a segment). The clearance is

.. math:: c = r - \max_{x \in \text{links} \cap \text{slab}}
          \lVert (I - n n^T)(x - x_h) \rVert - \rho,

positive while the links stay inside the hole, negative when they cut into the wall, and
+inf when no segment reaches the slab.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import Any

import numpy as np

from mpcc.types import Matrix, Vector


@dataclass(frozen=True)
class Hole:
    """A round hole: centre on the mid-plane (m), radius (m), the arm it lets through."""

    center: Vector
    radius: float
    arm: str


@dataclass(frozen=True)
class Wall:
    """A wall slab with holes.

    Attributes:
        name: For messages and geom names.
        point: A point of the mid-plane ``(3,)``, m.
        normal: Unit normal ``(3,)``.
        thickness: m.
        holes: Its holes.
        extent: Axis letter → [lo, hi] (m) of the drawn wall along that world axis.
    """

    name: str
    point: Vector
    normal: Vector
    thickness: float
    holes: list[Hole]
    extent: dict[str, tuple[float, float]]

    def hole_of(self, arm: str) -> Hole | None:
        """The hole arm ``arm`` passes through, or None."""
        return next((h for h in self.holes if h.arm == arm), None)


def _vec3(v: Any) -> Vector:
    a = np.asarray(v, dtype=float)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise ValueError
    return a


def parse_walls(obstacles: list[dict[str, Any]]) -> tuple[list[Wall], list[str]]:
    """The walls among a spatial scenario's ``obstacles``, and a warning per ignored entry."""
    walls, warnings = [], []
    for i, ob in enumerate(obstacles):
        name = str(ob.get("name", f"obstacle{i}")) if isinstance(ob, dict) else f"obstacle{i}"
        try:
            if ob.get("type") != "wall":
                raise ValueError
            plane = ob["plane"]
            n = _vec3(plane["normal"])
            if np.linalg.norm(n) < 1e-12:
                raise ValueError
            thickness = float(ob.get("thickness", 0.0))
            holes = [
                Hole(_vec3(h["center"]), float(h["radius"]), str(h["arm"]))
                for h in ob.get("holes", [])
            ]
            if thickness < 0 or any(not h.radius > 0 for h in holes):
                raise ValueError
            extent = {
                str(k): (float(v[0]), float(v[1])) for k, v in (ob.get("extent") or {}).items()
            }
        except (AttributeError, TypeError, KeyError, ValueError, IndexError):
            warnings.append(
                f"obstacles[{i}] ({name}): only {{type: wall, plane: {{point, normal}}, "
                "thickness, holes: [{center, radius, arm}]}} is supported for spatial "
                "scenarios; ignored"
            )
            continue
        walls.append(
            Wall(name, _vec3(plane["point"]), n / np.linalg.norm(n), thickness, holes, extent)
        )
    return walls, warnings


def arm_clearance(points: Matrix, wall: Wall, hole: Hole, link_radius: float = 0.0) -> float:
    """Clearance (m) of an arm's centre line ``points`` ``(k, 3)`` to the rim of ``hole``."""
    n = wall.normal
    s = (points - wall.point) @ n
    half = 0.5 * wall.thickness + link_radius
    worst = -np.inf
    for a, b, sa, sb in zip(points[:-1], points[1:], s[:-1], s[1:], strict=True):
        ds = sb - sa
        if abs(ds) < 1e-15:
            if abs(sa) > half:
                continue
            t0, t1 = 0.0, 1.0
        else:
            lo, hi = sorted(((-half - sa) / ds, (half - sa) / ds))
            t0, t1 = max(lo, 0.0), min(hi, 1.0)
            if t0 > t1:
                continue
        for t in (t0, t1):
            r = a + t * (b - a) - hole.center
            worst = max(worst, float(np.linalg.norm(r - n * (r @ n))))
    if worst == -np.inf:
        return float("inf")
    return float(hole.radius - worst - link_radius)


def wall_boxes(wall: Wall) -> list[tuple[Vector, Vector]]:
    """Boxes (centre ``(3,)``, half sizes ``(3,)``, m, world axes) drawing the wall around
    square cut-outs of its holes; none when its normal is not a world axis."""
    k = int(np.argmax(np.abs(wall.normal)))
    if abs(wall.normal[k]) < 1 - 1e-9:
        return []
    u, v = (i for i in range(3) if i != k)
    letters = "xyz"

    def span(axis: int) -> tuple[float, float]:
        c = float(wall.point[axis])
        lo, hi = wall.extent.get(letters[axis], (c - 1.0, c + 1.0))
        return float(lo), float(hi)

    (u0, u1), (v0, v1) = span(u), span(v)
    squares = [
        (h.center[u] - h.radius, h.center[u] + h.radius, h.center[v], h.radius) for h in wall.holes
    ]
    cuts = sorted({u0, u1, *(c for sq in squares for c in sq[:2] if u0 < c < u1)})
    boxes = []
    for a, b in itertools.pairwise(cuts):
        mid = 0.5 * (a + b)
        gaps = sorted((cv - r, cv + r) for lo, hi, cv, r in squares if lo < mid < hi)
        edges, start = [], v0
        for g0, g1 in gaps:
            if g0 > start:
                edges.append((start, g0))
            start = max(start, g1)
        if start < v1:
            edges.append((start, v1))
        for e0, e1 in edges:
            c, half = np.zeros(3), np.zeros(3)
            c[k], half[k] = wall.point[k], max(0.5 * wall.thickness, 1e-4)
            c[u], half[u] = mid, 0.5 * (b - a)
            c[v], half[v] = 0.5 * (e0 + e1), 0.5 * (e1 - e0)
            boxes.append((c, half))
    return boxes
