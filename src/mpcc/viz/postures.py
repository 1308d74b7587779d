"""Initial and final postures with obstacles and compliance ellipses (the paper's Fig. 6a/7a)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.artist import Artist
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Circle, Polygon
from matplotlib.patches import Ellipse as EllipsePatch

from mpcc.simulation.clearance import Disc
from mpcc.simulation.result import SimulationResult
from mpcc.types import Matrix, Vector


@dataclass(frozen=True)
class Ellipse:
    """A translational compliance ellipse to draw.

    Attributes:
        center: World position of the point, m, ``(2,)``.
        C: 2×2 translational compliance block in **world axes**, m/N.
        label: Legend text (e.g. ``"C* object"``).
        style: ``"desired"`` (dashed) or ``"realised"`` (solid).
    """

    center: Vector
    C: Matrix
    label: str
    style: str = "realised"


@dataclass(frozen=True)
class Scene:
    """What a posture plot shows besides the run.

    Attributes:
        discs: Obstacles.
        object_size: Box [width, height] of the object, m, or None.
        object_pose0: Initial object pose [x, y, angle] (m, m, rad).
        ellipses: Compliance ellipses at t = 0.
        ellipse_scale: Drawn semi-axes = compliance eigenvalue (m/N) × this (N).
        zoom: ``(x, y, half-width)`` of an inset view, m, or None.
        vo_points: Virtual-object world positions at t = 0, m.
    """

    discs: list[Disc]
    object_size: tuple[float, float] | None
    object_pose0: Vector
    ellipses: list[Ellipse] = field(default_factory=list)
    ellipse_scale: float = 1.0
    zoom: tuple[float, float, float] | None = None
    vo_points: dict[str, Vector] = field(default_factory=dict)


def _box(pose: Vector, size: tuple[float, float]) -> np.ndarray:
    w, h = size
    c, s = np.cos(pose[2]), np.sin(pose[2])
    corners = np.array([[-w, -h], [w, -h], [w, h], [-w, h]]) / 2
    return corners @ np.array([[c, s], [-s, c]]) + pose[:2]


def _draw(ax: Axes, r: SimulationResult, scene: Scene) -> None:
    for d in scene.discs:
        ax.add_patch(Circle(tuple(d.center), d.radius, color="tab:red", alpha=0.35, lw=0))
    ax.plot([], [], "o", color="tab:red", alpha=0.35, label="obstacle")
    first, last = r.history.positions[0], r.history.positions[-1]
    final_pose = scene.object_pose0 + r.history.object[-1]
    for k, (p0, p1) in enumerate(zip(first, last, strict=True)):
        ax.plot(
            *p0.T, "o--", color="0.55", ms=3, lw=1.2, label="initial posture" if k == 0 else None
        )
        ax.plot(
            *p1.T, "o-", color="tab:blue", ms=3, lw=1.8, label="final posture" if k == 0 else None
        )
    if scene.object_size:
        ax.add_patch(
            Polygon(_box(scene.object_pose0, scene.object_size), fill=False, ec="0.55", ls="--")
        )
        ax.add_patch(Polygon(_box(final_pose, scene.object_size), fill=False, ec="tab:blue"))
    for name, p in scene.vo_points.items():
        ax.plot(*p, "*", color="tab:green", ms=9, label=f"virtual object {name} (t = 0)")
        if name in r.history.virtual_objects and r.history.positions:
            a0 = r.info.get("frame_angles_t0", {}).get(name)
            d = r.history.vo(name)[-1]
            if a0 is not None:
                c, s_ = np.cos(a0), np.sin(a0)
                end = p + np.array([c * d[0] - s_ * d[1], s_ * d[0] + c * d[1]])
                ax.plot(*end, "*", mfc="none", mec="tab:green", ms=9, label=f"{name} (end)")
    for i, e in enumerate(scene.ellipses):
        w, V = np.linalg.eigh(e.C)
        w = np.clip(w, 0.0, None) * scene.ellipse_scale
        angle = np.degrees(np.arctan2(V[1, 1], V[0, 1]))
        dashed = e.style == "desired"
        ax.add_patch(
            EllipsePatch(
                tuple(e.center),
                2 * w[1],
                2 * w[0],
                angle=angle,
                fill=False,
                ec=f"C{2 + i // 2}",
                ls="--" if dashed else "-",
                lw=1.4,
                label=e.label,
            )
        )
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(True, alpha=0.3)


def _extent(r: SimulationResult, scene: Scene) -> np.ndarray:
    """[xmin, xmax, ymin, ymax] of everything a posture panel shows, m."""
    pts = [p for frame in (r.history.positions[0], r.history.positions[-1]) for p in frame]
    xy = np.vstack(pts)
    if scene.object_size:
        final = scene.object_pose0 + r.history.object[-1]
        xy = np.vstack(
            [xy, _box(scene.object_pose0, scene.object_size), _box(final, scene.object_size)]
        )
    for d in scene.discs:
        xy = np.vstack([xy, d.center - d.radius, d.center + d.radius])
    return np.array([xy[:, 0].min(), xy[:, 0].max(), xy[:, 1].min(), xy[:, 1].max()])


def plot_postures(
    runs: list[tuple[str, SimulationResult, Scene]], path: str | Path, title: str
) -> Path:
    """One column per run: the whole robot (top) and a zoom on the obstacles (bottom).

    Args:
        runs: ``(panel title, result, scene)`` triples.
        path: Output PNG path.
        title: Figure title.
    """
    zoom = runs[0][2].zoom
    rows = 2 if zoom else 1
    fig, axes = plt.subplots(rows, len(runs), figsize=(5.4 * len(runs), 5.0 * rows), squeeze=False)
    box = np.array([np.inf, -np.inf, np.inf, -np.inf])
    for j, (name, r, scene) in enumerate(runs):
        _draw(axes[0, j], r, scene)
        axes[0, j].set_title(name, fontsize=10)
        e = _extent(r, scene)
        box = np.array([min(box[0], e[0]), max(box[1], e[1]), min(box[2], e[2]), max(box[3], e[3])])
        if scene.zoom:
            _zoom(axes[1, j], r, scene)
    pad = 0.05 * max(box[1] - box[0], box[3] - box[2])
    for ax in axes[0]:
        ax.set_xlim(box[0] - pad, box[1] + pad)
        ax.set_ylim(box[2] - pad, box[3] + pad)
    _shared_legend(fig, axes[0])
    scale = runs[0][2].ellipse_scale
    fig.suptitle(
        f"{title}\ncompliance ellipses at t = 0: translation per {scale:g} N "
        "(dashed: desired C*, solid: realised)",
        fontsize=11,
    )
    fig.tight_layout(rect=(0, 0.07 if rows == 2 else 0.12, 1, 1))
    out = Path(path)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def _zoom(ax: Axes, r: SimulationResult, scene: Scene) -> None:
    """A zoom on the obstacles, with the posture of least clearance (orange)."""
    _draw(ax, r, scene)
    c = np.array(r.history.clearance)
    if c.size:
        k = int(np.argmin(c.min(axis=1)))
        lines = [
            ax.plot(*p.T, "o:", color="tab:orange", ms=3, lw=1.6)[0] for p in r.history.positions[k]
        ]
        ax.legend(
            lines[:1],
            [f"posture at t = {r.history.t[k]:.3g} s (least clearance)"],
            fontsize=7,
            loc="lower left",
            framealpha=0.9,
        )
    assert scene.zoom is not None
    x, y, h = scene.zoom
    ax.set_xlim(x - h, x + h)
    ax.set_ylim(y - h, y + h)
    clearance = r.info.get("link_clearances") or {}
    worst = min(clearance.items(), key=lambda kv: kv[1], default=None)
    note = "" if worst is None else f": min clearance {worst[1]:.3g} m ({worst[0]})"
    ax.set_title(f"zoom on the obstacles{note}", fontsize=9)


def _shared_legend(fig: Figure, axes: Any) -> None:
    """One legend under the figure for every label of the top row."""
    legend: dict[str, Artist] = {}
    for ax in axes:
        for h, lab in zip(*ax.get_legend_handles_labels(), strict=True):
            legend.setdefault(lab, h)
    fig.legend(
        list(legend.values()),
        list(legend),
        loc="lower center",
        ncol=4,
        fontsize=8,
        framealpha=0.9,
    )
