"""Clearance between the arms' links and the scenario's obstacles (planar, metres).

A link is the segment from its joint to the next joint (or the tip), thickened by the
link radius (0: the centre line). An obstacle ``{name, circle: {center: [x, y], radius}}``
is a disc. The clearance of a link and a disc is the distance between them: positive when
apart, negative (minus the penetration depth) when they overlap. Obstacles of other
shapes are reported as unsupported and ignored.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from mpcc.types import Matrix


@dataclass(frozen=True)
class Disc:
    """A circular obstacle: centre (m), radius (m)."""

    name: str
    center: np.ndarray
    radius: float


def parse_obstacles(obstacles: list[dict[str, Any]]) -> tuple[list[Disc], list[str]]:
    """The discs among ``obstacles``, and a warning per obstacle that was ignored."""
    discs, warnings = [], []
    for i, ob in enumerate(obstacles):
        name = str(ob.get("name", f"obstacle{i}"))
        circle = ob.get("circle")
        try:
            center = np.array(circle["center"], dtype=np.float64)  # type: ignore[index]
            radius = float(circle["radius"])  # type: ignore[index]
            if center.shape != (2,) or not np.all(np.isfinite(center)) or not radius > 0:
                raise ValueError
        except (TypeError, KeyError, ValueError):
            warnings.append(
                f"obstacles[{i}] ({name}): only {{circle: {{center: [x, y], radius}}}} is "
                "supported for clearance; ignored"
            )
            continue
        discs.append(Disc(name, center, radius))
    return discs, warnings


class Clearance:
    """Link-to-disc clearances of many samples of one chain, vectorised (a few µs each).

    Args:
        arm_points: Number of points (joints and tip) of each arm, in order.
        discs: The obstacles (at least one).
        link_radius: Half-thickness of the links, m.
    """

    def __init__(self, arm_points: list[int], discs: list[Disc], link_radius: float) -> None:
        starts = np.cumsum([0, *arm_points[:-1]])
        self._a = np.concatenate(
            [s + np.arange(n - 1) for s, n in zip(starts, arm_points, strict=True)]
        )
        self._c = np.array([d.center for d in discs], dtype=float)
        self._r = np.array([d.radius for d in discs], dtype=float) + link_radius

    def __call__(self, points: Matrix) -> np.ndarray:
        """Clearances ``(..., total links)``, m, of the arms' points
        ``(..., sum arm_points, 2)`` (one sample, or many stacked along leading axes)."""
        a = points[..., self._a, :]
        ab = points[..., self._a + 1, :] - a
        rel = self._c - a[..., None, :]  # (..., links, discs, 2)
        denom = (ab * ab).sum(axis=-1)
        t = (rel * ab[..., None, :]).sum(axis=-1) / np.where(denom > 0, denom, 1.0)[..., None]
        np.clip(t, 0.0, 1.0, out=t)
        off = rel - t[..., None] * ab[..., None, :]
        dist = np.sqrt((off * off).sum(axis=-1))
        return np.asarray((dist - self._r).min(axis=-1), dtype=float)


def link_clearances(joints: list[Matrix], discs: list[Disc], link_radius: float) -> np.ndarray:
    """Clearance of every link to the nearest disc, m.

    Args:
        joints: Per arm, the positions of its joints and tip, ``(n_links + 1, 2)``.
        discs: The obstacles.
        link_radius: Half-thickness of the links, m.

    Returns:
        ``(total links,)`` in arm order, base to tip; +inf when there are no discs.
    """
    if not discs:
        return np.full(sum(len(p) - 1 for p in joints), np.inf)
    return Clearance([len(p) for p in joints], discs, link_radius)(np.vstack(joints))
