"""The 3-D view: one self-contained HTML page (plotly, its JavaScript inlined: no network)
that a person turns, zooms and filters (click a legend entry to hide it).

It draws a :class:`~mpcc.viz.view3d_scene.Scene3D`: both arms (their URDF meshes, or
capsules between the joint origins for an arm with none), the chains through the joint
origins, the object, the wall, each grasp with its inward contact normal, the object's
and each virtual object's frame (x red, y green, z blue), and each controlled point's
translational compliance ellipsoid (:mod:`mpcc.viz.ellipsoid`) for C* (desired, orange
surface) and for the true compliance of the method's K_j (realised, its three principal
ellipses in purple), as the
point's displacement under a force of stated size in every direction, magnified by a
stated factor. World axes, m.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import plotly.graph_objects as go

from mpcc.simulation.spatial.wall import wall_boxes
from mpcc.types import Matrix
from mpcc.viz.ellipsoid import ellipsoid_surface, magnification, principal_circles, semi_axes
from mpcc.viz.primitives import box, capsule, uv_sphere
from mpcc.viz.scene3d import box_edges
from mpcc.viz.view3d_scene import Scene3D

ARM_COLORS = ("#4477aa", "#228833", "#66ccee", "#117733")
BODY, OBJECT, WALL = "#bbbbbb", "#ccbb44", "#999999"
DESIRED, REALISED, CONTACT = "#ee7733", "#aa3377", "#cc3311"
AXIS_COLORS = ("#e41a1c", "#4daf4a", "#377eb8")
MESH_OPACITY = 0.6
"""The links' opacity: the ellipsoids of points inside a link (a wrist) stay visible."""
CAPSULE_RADIUS = 0.04
"""m: the radius of the capsules drawn for an arm without meshes."""


def _mesh(parts: list[tuple[Matrix, np.ndarray]], name: str, color: str, **kw: Any) -> go.Mesh3d:
    """One Mesh3d trace of several ``(vertices, faces)`` parts (m, world)."""
    V, F, n = [], [], 0
    for v, f in parts:
        V.append(np.asarray(v, dtype=float))
        F.append(np.asarray(f, dtype=np.int64) + n)
        n += len(v)
    Vs, Fs = np.round(np.vstack(V), 5), np.vstack(F)
    return go.Mesh3d(
        x=Vs[:, 0],
        y=Vs[:, 1],
        z=Vs[:, 2],
        i=Fs[:, 0],
        j=Fs[:, 1],
        k=Fs[:, 2],
        name=name,
        color=color,
        showlegend=True,
        flatshading=False,
        hoverinfo="name",
        lighting={"ambient": 0.55, "diffuse": 0.8, "specular": 0.1},
        **kw,
    )


def _lines(
    points: Matrix, name: str, color: str | list[str], width: float = 4, **kw: Any
) -> go.Scatter3d:
    P = np.asarray(points, dtype=float)
    return go.Scatter3d(
        x=P[:, 0],
        y=P[:, 1],
        z=P[:, 2],
        mode="lines",
        name=name,
        line={"color": color, "width": width},
        hoverinfo="name",
        **kw,
    )


def robot_traces(scene: Scene3D) -> list[Any]:
    """Meshes per arm and the fixed body, capsules for arms without meshes, the chains."""
    out: list[Any] = []
    colors = {a: ARM_COLORS[i % len(ARM_COLORS)] for i, a in enumerate(scene.arms)}
    for owner in [*scene.arms, "body"]:
        parts = [(m.vertices, m.faces) for m in scene.meshes if m.owner == owner]
        if parts:
            label = f"arm {owner} (URDF meshes)" if owner != "body" else "robot body (URDF meshes)"
            out.append(_mesh(parts, label, colors.get(owner, BODY), opacity=MESH_OPACITY))
    for i, arm in enumerate(scene.arms):
        pts = scene.chains[i]
        segments = scene.capsules.get(arm, [])
        if segments:
            caps = [capsule(pts[k], pts[k + 1], CAPSULE_RADIUS) for k, _ in segments]
            label = f"arm {arm} (capsules: no mesh loaded)"
            out.append(_mesh(caps, label, colors[arm], opacity=MESH_OPACITY))
        out.append(
            go.Scatter3d(
                x=pts[:, 0],
                y=pts[:, 1],
                z=pts[:, 2],
                mode="lines+markers",
                name=f"arm {arm} joint origins",
                line={"color": "black", "width": 3},
                marker={"size": 3, "color": "black"},
                visible="legendonly",
            )
        )
    return out


def object_traces(scene: Scene3D) -> list[Any]:
    """The object (its shape, when declared) and the walls (square cut-outs at the holes)."""
    out: list[Any] = []
    T, shape = scene.object_pose, scene.object_shape or {}
    R, p = np.asarray(T.rotation), np.asarray(T.translation)
    if "box" in shape:
        size = np.asarray(shape["box"], dtype=float)
        V, F = box(size / 2)
        label = f"object (box {' × '.join(f'{s:g}' for s in size)} m)"
        out.append(_mesh([(V @ R.T + p, F)], label, OBJECT, opacity=0.2, legendgroup=label))
        edges = [np.vstack([e, np.full((1, 3), np.nan)]) for e in box_edges(T, size)]
        out.append(
            _lines(np.vstack(edges), label, "#998822", 3, legendgroup=label, showlegend=False)
        )
    elif "sphere" in shape:
        V, F = uv_sphere()
        r = float(shape["sphere"])
        out.append(_mesh([(r * V + p, F)], f"object (sphere r = {r:g} m)", OBJECT, opacity=0.45))
    for w in scene.walls:
        parts = []
        for c, h in wall_boxes(w):
            V, F = box(h)
            parts.append((V + c, F))
        if parts:
            out.append(_mesh(parts, f"wall {w.name}", WALL, opacity=0.25))
        t = np.linspace(0.0, 2 * np.pi, 49)
        u = np.cross(w.normal, [0.0, 0.0, 1.0] if abs(w.normal[2]) < 0.9 else [1.0, 0.0, 0.0])
        u /= np.linalg.norm(u)
        v = np.cross(w.normal, u)
        rims = []
        for hole in w.holes:
            rims += [hole.center + hole.radius * (np.outer(np.cos(t), u) + np.outer(np.sin(t), v))]
            rims += [np.full((1, 3), np.nan)]
        if rims:
            out.append(_lines(np.vstack(rims), f"wall {w.name}: holes", WALL, legendgroup=w.name))
    return out


def frame_trace(name: str, T: Any, length: float) -> go.Scatter3d:
    """A frame's axes (x red, y green, z blue), ``length`` m, labelled at the origin."""
    R, p = np.asarray(T.rotation), np.asarray(T.translation)
    rows, colors = [], []
    for k in range(3):
        rows += [p, p + length * R[:, k], np.full(3, np.nan)]
        colors += [AXIS_COLORS[k]] * 3
    P = np.vstack(rows)
    return go.Scatter3d(
        x=P[:, 0],
        y=P[:, 1],
        z=P[:, 2],
        mode="lines+text",
        name=f"frame {name}",
        line={"color": colors, "width": 6},
        text=[name] + [""] * (len(P) - 1),
        textposition="top center",
        hoverinfo="name",
    )


def contact_traces(scene: Scene3D, length: float) -> list[Any]:
    """Per grasp: the contact point and an arrow along the inward normal ending there."""
    out: list[Any] = []
    for c in scene.contacts:
        label = f"contact {c.arm} ({c.contact})"
        start = c.point - length * c.normal
        out.append(_lines(np.vstack([start, c.point]), label, CONTACT, 6, legendgroup=label))
        out.append(
            go.Cone(
                x=[c.point[0]],
                y=[c.point[1]],
                z=[c.point[2]],
                u=[c.normal[0]],
                v=[c.normal[1]],
                w=[c.normal[2]],
                anchor="tip",
                sizemode="absolute",
                sizeref=0.3 * length,
                showscale=False,
                colorscale=[[0, CONTACT], [1, CONTACT]],
                name=label,
                legendgroup=label,
                showlegend=False,
                hoverinfo="name",
            )
        )
    return out


def ellipsoid_traces(scene: Scene3D, force: float, magnify: float) -> list[Any]:
    """C* (surface) and C_true (its three principal ellipses) of every controlled point."""
    out: list[Any] = []
    V, F = uv_sphere(16, 28)
    for pt in scene.points:
        S = ellipsoid_surface(pt.desired, force, magnify, pt.frame, V)
        out.append(_mesh([(S, F)], f"C* {pt.name} (desired)", DESIRED, opacity=0.35))
        if pt.realised is not None:
            wire = principal_circles(pt.realised)
            W = ellipsoid_surface(pt.realised, force, magnify, pt.frame, wire)
            out.append(_lines(W, f"C_true {pt.name} (realised)", REALISED, 3))
    return out


def scene_size(scene: Scene3D) -> float:
    """The diagonal of the box around both chains and the object, m."""
    P = np.vstack([*scene.chains, np.asarray(scene.object_pose.translation)[None]])
    return float(np.linalg.norm(P.max(axis=0) - P.min(axis=0)))


def auto_magnification(scene: Scene3D, force: float) -> float:
    """The round factor that draws every ellipsoid (C* and C_true) with its longest
    semi-axis at most a quarter of the scene's size and its mean radius (the geometric mean
    of its semi-axes) at most 6 % of it: needles long enough to see, balls not hiding the
    scene."""
    blocks = [p.desired for p in scene.points] + [
        p.realised for p in scene.points if p.realised is not None
    ]
    axes = [np.abs(semi_axes(C, force)) for C in blocks]
    size = scene_size(scene)
    by_length = magnification(max(float(a.max()) for a in axes), 0.25 * size)
    radius = max(float(np.prod(a) ** (1 / 3)) for a in axes)  # 0: all flat, no limit
    return min(by_length, magnification(radius, 0.06 * size)) if radius > 0 else by_length


def workspace(scene: Scene3D, pad: float = 0.15) -> tuple[np.ndarray, np.ndarray]:
    """The drawn region ``(lo (3,), hi (3,))``, m: the box around both chains, the object
    and the contacts, ``pad`` m wider on every side (links beyond it, e.g. a pedestal, are
    cut off until the view is zoomed out)."""
    P = np.vstack(
        [*scene.chains, np.asarray(scene.object_pose.translation)[None]]
        + [c.point[None] for c in scene.contacts]
    )
    return P.min(axis=0) - pad, P.max(axis=0) + pad


def figure(scene: Scene3D, force: float, magnify: float) -> go.Figure:
    """The plotly figure of ``scene`` (world axes, m; equal scales)."""
    size = scene_size(scene)
    lo, hi = workspace(scene)
    ratio = (hi - lo) / float(np.max(hi - lo))
    traces = [*robot_traces(scene), *object_traces(scene)]
    traces.append(frame_trace("object", scene.object_pose, 0.06 * size))
    traces += [
        frame_trace(p.name, p.frame, 0.05 * size) for p in scene.points if p.name != "object"
    ]
    traces += contact_traces(scene, 0.06 * size)
    traces += ellipsoid_traces(scene, force, magnify)
    fig = go.Figure(traces)
    axis = {"showbackground": True, "backgroundcolor": "#f4f4f4"}
    fig.update_layout(
        scene={
            "aspectmode": "manual",
            "aspectratio": dict(zip("xyz", map(float, ratio), strict=True)),
            **{
                f"{a}axis": {**axis, "title": {"text": f"{a} (m)"}, "range": [lo[k], hi[k]]}
                for k, a in enumerate("xyz")
            },
            "camera": {"eye": {"x": 1.1, "y": 0.75, "z": 0.6}, "up": {"x": 0, "y": 0, "z": 1}},
        },
        legend={"itemsizing": "constant", "font": {"size": 11}, "y": 0.94},
        margin={"l": 0, "r": 0, "t": 0, "b": 0},
        paper_bgcolor="white",
    )
    return fig
