"""Spatial scenes in three orthographic views: top (x–y), side (x–z) and the wall (y–z).

The arms are drawn as their kinematic chains (joint origins to the tip frame, metres,
world axes) from the same Pinocchio model the analysis uses; the box as its twelve
edges; a wall (:class:`mpcc.simulation.spatial.wall.Wall`) as its slab with the holes.
The wall view zooms on each hole and shows where the arm's centre line crosses the
wall's mid-plane, with the displacement from t = 0 magnified (the factor is in the
panel's title), so millimetre motions inside a 0.07 m hole stay visible.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
import pinocchio as pin
from matplotlib.axes import Axes
from matplotlib.patches import Circle
from matplotlib.ticker import MaxNLocator

from mpcc.models.robot import Robot
from mpcc.simulation.spatial.wall import Wall
from mpcc.types import Matrix, Vector

VIEWS = {"top": (0, 1), "side": (0, 2), "wall": (1, 2)}
"""View name → the world axes (x = 0, y = 1, z = 2) on its horizontal and vertical axes."""
AXIS = "xyz"


def wall_crossing(points: Matrix, wall: Wall) -> Vector | None:
    """Where a polyline ``(k, 3)`` first crosses the wall's mid-plane, m (None: it does not)."""
    s = (points - wall.point) @ wall.normal
    for i in range(len(s) - 1):
        if s[i] == 0.0:
            return np.asarray(points[i], dtype=float)
        if s[i] * s[i + 1] < 0:
            t = s[i] / (s[i] - s[i + 1])
            return np.asarray(points[i] + t * (points[i + 1] - points[i]), dtype=float)
    return None


def crossing_shift(robot: Robot, q0: Vector, q: Vector, wall: Wall, arm: int) -> float:
    """How far (m) arm ``arm``'s crossing of the wall's mid-plane moves from ``q0`` to ``q``
    (0 when it does not cross)."""
    a = wall_crossing(robot.chain_points(q0)[arm], wall)
    b = wall_crossing(robot.chain_points(q)[arm], wall)
    return 0.0 if a is None or b is None else float(np.linalg.norm(b - a))


def box_edges(pose: pin.SE3, size: Vector) -> list[Matrix]:
    """The twelve edges ``(2, 3)`` of a box of full ``size`` (m) at ``pose``."""
    h = 0.5 * np.asarray(size, dtype=float)
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * h
    world = corners @ np.asarray(pose.rotation).T + np.asarray(pose.translation)
    edges = []
    for i in range(8):
        for j in range(i + 1, 8):
            if np.count_nonzero(corners[i] != corners[j]) == 1:
                edges.append(world[[i, j]])
    return edges


@dataclass(frozen=True)
class Posture:
    """One drawn state.

    Attributes:
        q: Joint values ``(m,)``, rad.
        box_displacement: The box's displacement ``(6,)`` from its pose at t = 0, in its
            frame at t = 0 ([m; rad], as the simulation records it).
        label: Legend text. color, linestyle: matplotlib style.
    """

    q: Vector
    box_displacement: Vector
    label: str
    color: str
    linestyle: str = "-"


def _draw_wall(ax: Axes, wall: Wall, view: str) -> None:
    if view == "wall":
        ext = wall.extent
        y0, y1 = ext.get("y", (-1.0, 1.0))
        z0, z1 = ext.get("z", (-1.0, 1.0))
        ax.fill([y0, y1, y1, y0], [z0, z0, z1, z1], color="0.85", zorder=0)
        for h in wall.holes:
            ax.add_patch(Circle((h.center[1], h.center[2]), h.radius, color="white", zorder=1))
        return
    # top/side: the slab's section through the holes' centres, gaps at the holes
    b = VIEWS[view][1]
    lo, hi = wall.point[0] - wall.thickness / 2, wall.point[0] + wall.thickness / 2
    span = wall.extent.get(AXIS[b], (-1.0, 1.0))
    cuts = sorted((h.center[b] - h.radius, h.center[b] + h.radius) for h in wall.holes)
    start = span[0]
    for c0, c1 in [*cuts, (span[1], span[1])]:
        if c0 > start:
            ax.fill([lo, hi, hi, lo], [start, start, c0, c0], color="0.7", zorder=0, lw=0)
        start = max(start, c1)


def plot_scene(
    path: str | Path,
    robot: Robot,
    q0: Vector,
    box_pose0: pin.SE3,
    postures: list[Posture],
    box_size: Vector | None,
    walls: list[Wall],
    *,
    vo_frames: dict[str, str] | None = None,
    magnify: float = 1.0,
    magnify_wall: dict[str, float] | None = None,
    title: str = "",
) -> Path:
    """Top, side and per-hole wall views of ``postures``; writes a PNG and returns its path.

    Every posture is drawn with its displacement from t = 0 magnified ``magnify`` times
    (joint angles θ0 + M(θ − θ0), the box moved by M times its displacement) in the top
    and side views, and ``magnify_wall`` times in the wall views: a linear magnification
    of small motions, stated in the titles.

    Args:
        path: Output file (PNG).
        robot: The spatial robot (world axes, m).
        q0: θ at t = 0 ``(m,)``, rad (drawn in grey). box_pose0: the box at t = 0.
        postures: The states to draw over it.
        box_size: Full box dimensions (m) or None.
        walls: Walls to draw.
        vo_frames: Virtual-object name → frame name, marked at t = 0.
        magnify: Magnification of the displacements in the top and side views.
        magnify_wall: Per arm, the same in the view of its hole (default: ``magnify``).
        title: Figure title.
    """
    q0 = np.asarray(q0, dtype=float)
    scene = _Scene(
        robot, q0, box_pose0, [Posture(q0, np.zeros(6), "t = 0", "0.45", ":"), *postures]
    )
    holes = [(w, h) for w in walls for h in w.holes]
    ncols = 2 + len(holes)  # a wall view per hole; none without walls
    fig, axes = plt.subplots(1, ncols, figsize=(4.2 * ncols, 4.6), constrained_layout=True)
    mag = f", displacements ×{magnify:g}" if magnify != 1 else ""
    for ax, view in zip(axes[:2], ("top", "side"), strict=True):
        _projection_view(ax, scene, view, walls, box_size, vo_frames or {}, magnify)
        ax.set_title(
            f"{view} view ({AXIS[VIEWS[view][0]]}–{AXIS[VIEWS[view][1]]}){mag}", fontsize=9
        )
    axes[0].legend(loc="best", fontsize=7)
    for ax, (w, h) in zip(axes[2:], holes, strict=False):
        _hole_view(ax, scene, w, h, (magnify_wall or {}).get(h.arm, magnify))
    if title:
        fig.suptitle(title)
    out = Path(path)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


@dataclass
class _Scene:
    """What every view draws: the robot, θ at t = 0, the box at t = 0 and the postures
    (the first one t = 0 itself)."""

    robot: Robot
    q0: Vector
    box_pose0: pin.SE3
    drawn: list[Posture]

    def shown(self, p: Posture, factor: float) -> tuple[Vector, pin.SE3]:
        """Posture ``p`` with its displacement from t = 0 magnified ``factor`` times."""
        R0, p0 = np.asarray(self.box_pose0.rotation), np.asarray(self.box_pose0.translation)
        d = factor * np.asarray(p.box_displacement, dtype=float)
        box = pin.SE3(R0 @ np.asarray(pin.exp3(d[3:])), p0 + R0 @ d[:3])
        return self.q0 + factor * (np.asarray(p.q, dtype=float) - self.q0), box

    def states(self, factor: float) -> list[tuple[Vector, pin.SE3]]:
        """Joint angles and box pose of every drawn posture, t = 0 unmagnified."""
        return [(self.q0, self.box_pose0), *(self.shown(p, factor) for p in self.drawn[1:])]


def _projection_view(
    ax: Axes,
    scene: _Scene,
    view: str,
    walls: list[Wall],
    box_size: Vector | None,
    vo_frames: dict[str, str],
    factor: float,
) -> None:
    """The top or side view: walls, every posture's arms and box, the virtual objects."""
    a, b = VIEWS[view]
    robot = scene.robot
    for w in walls:
        _draw_wall(ax, w, view)
    for p, (q, box) in zip(scene.drawn, scene.states(factor), strict=True):
        for k, arm in enumerate(robot.chain_points(q)):
            ax.plot(
                arm[:, a],
                arm[:, b],
                "o" + p.linestyle,
                color=p.color,
                ms=3,
                lw=1.6,
                label=p.label if k == 0 else None,
            )
        if box_size is not None:
            for e in box_edges(box, box_size):
                ax.plot(e[:, a], e[:, b], p.linestyle, color=p.color, lw=0.8)
    for name, frame in vo_frames.items():
        x = np.asarray(robot.placement(scene.q0, frame).translation)
        ax.plot(x[a], x[b], "*", color="crimson", ms=11, zorder=5)
        ax.annotate(name, (x[a], x[b]), xytext=(4, 4), textcoords="offset points", fontsize=8)
    ax.set_xlabel(f"{AXIS[a]} (m)")
    ax.set_ylabel(f"{AXIS[b]} (m)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)


def _hole_view(ax: Axes, scene: _Scene, w: Wall, h: Any, factor: float) -> None:
    """The wall view of one hole: where its arm crosses the wall in every posture (the
    reference crossing at t = 0 as a black +), displacements magnified ``factor``."""
    robot = scene.robot
    _draw_wall(ax, w, "wall")
    arm_index = next((i for i, a in enumerate(robot.arms) if a.name == h.arm), None)
    for p, (q, _) in zip(scene.drawn, scene.states(factor), strict=True):
        for i, arm in enumerate(robot.chain_points(q)):
            if arm_index is not None and i != arm_index:
                continue
            c = wall_crossing(arm, w)
            if c is not None:
                ax.plot(c[1], c[2], "o", color=p.color, ms=7, label=p.label, zorder=3)
    ref_pts = robot.chain_points(scene.q0)
    c0 = wall_crossing(ref_pts[arm_index], w) if arm_index is not None else None
    if c0 is not None:
        ax.plot(c0[1], c0[2], "+", color="k", ms=10, zorder=4)
    ax.set_xlim(h.center[1] - 1.4 * h.radius, h.center[1] + 1.4 * h.radius)
    ax.set_ylim(h.center[2] - 1.4 * h.radius, h.center[2] + 1.4 * h.radius)
    ax.set_aspect("equal")
    ax.xaxis.set_major_locator(MaxNLocator(5))
    ax.yaxis.set_major_locator(MaxNLocator(5))
    ax.set_xlabel("y (m)")
    ax.set_ylabel("z (m)")
    mag_w = f", displacements ×{factor:g}" if factor != 1 else ""
    ax.set_title(f"arm {h.arm} in its hole (wall view{mag_w})", fontsize=9)
    ax.legend(loc="lower left", fontsize=7)
    ax.grid(alpha=0.3)
