"""Link meshes of a URDF robot for drawing: Pinocchio's visual model, thinned to a size a
browser draws at once.

The visual model (:func:`pinocchio.buildGeomFromUrdf`, ``VISUAL``) gives, per ``<visual>``
element, its link, its placement in the link frame and its shape: a triangle mesh read by
Pinocchio's mesh loader (any format it reads: STL, DAE, OBJ, ...) or a primitive (box,
cylinder, sphere, capsule), which is tessellated here. Meshes are thinned by vertex
clustering (vertices merged on a grid of ``cell`` metres; triangles that collapse are
dropped), which keeps each link's shape to within about a cell.

What does not load is reported, never dropped silently: when Pinocchio cannot read the
file's visuals at all (a missing mesh file, no mesh loader), :class:`Visuals` holds no
meshes and says why; a visual of a kind not drawn here (e.g. an octree) is listed in
``skipped``. The caller draws capsules for the links left without a mesh.
"""

from __future__ import annotations

import warnings
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from mpcc.types import Matrix
from mpcc.viz.primitives import box, cylinder, uv_sphere
from mpcc.viz.urdf_visuals import urdf_visuals

CELL = 0.012
"""Default clustering cell of :func:`thin_mesh`, m."""


@dataclass(frozen=True)
class LinkMesh:
    """One visual of a link, in the link's frame.

    Attributes:
        link: The URDF link (the Pinocchio body frame) it is attached to.
        name: Pinocchio's name for the visual.
        vertices: ``(k, 3)`` m, link frame.
        faces: ``(n, 3)`` vertex indices of the triangles.
        source: The mesh file, or the primitive's kind.
        moved: True when a joint of its URDF moves the link (False: fixed to the root).
    """

    link: str
    name: str
    vertices: Matrix
    faces: np.ndarray
    source: str
    moved: bool = True


@dataclass(frozen=True)
class Visuals:
    """The meshes of one URDF and what did not load.

    Attributes:
        meshes: One per loaded visual.
        skipped: Visuals not drawn, each ``"name (reason)"``.
        error: Why Pinocchio could not read the visual model (None when it did); the
            meshes are then those read from the URDF directly
            (:func:`mpcc.viz.urdf_visuals.urdf_visuals`: STL meshes and primitives).
    """

    meshes: list[LinkMesh]
    skipped: list[str] = field(default_factory=list)
    error: str | None = None


def thin_mesh(vertices: Matrix, faces: np.ndarray, cell: float) -> tuple[Matrix, np.ndarray]:
    """Vertex clustering: merge the vertices in each ``cell``-sized grid cube (m) into their
    mean, drop the triangles that collapse and the duplicates.

    Returns:
        ``(vertices (k', 3), faces (n', 3))`` with every vertex used.
    """
    V = np.asarray(vertices, dtype=float)
    F = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    if len(V) == 0 or len(F) == 0:
        return np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64)
    grid = np.floor(V / cell).astype(np.int64)
    grid -= grid.min(axis=0)
    span = grid.max(axis=0) + 1
    _, cluster = np.unique(
        (grid[:, 0] * span[1] + grid[:, 1]) * span[2] + grid[:, 2], return_inverse=True
    )
    cluster = cluster.reshape(-1)
    n = int(cluster.max()) + 1
    counts = np.bincount(cluster, minlength=n)[:, None]
    merged = np.stack([np.bincount(cluster, V[:, k], minlength=n) for k in range(3)], 1) / counts
    T = cluster[F]
    T = T[(T[:, 0] != T[:, 1]) & (T[:, 1] != T[:, 2]) & (T[:, 0] != T[:, 2])]
    if len(T) == 0:
        return np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64)
    _, first = np.unique(np.sort(T, axis=1), axis=0, return_index=True)
    T = T[np.sort(first)]
    used, inverse = np.unique(T, return_inverse=True)
    return merged[used], inverse.reshape(-1, 3)


def _shape(geometry: Any, cell: float) -> tuple[Matrix, np.ndarray] | None:
    """Vertices and faces of a Pinocchio (coal) geometry, None for a kind not drawn."""
    kind = type(geometry).__name__
    if hasattr(geometry, "num_tris") and hasattr(geometry, "vertices"):
        V = np.asarray(geometry.vertices(), dtype=float)
        tris = [geometry.tri_indices(i) for i in range(int(geometry.num_tris))]
        F = np.array([(t[0], t[1], t[2]) for t in tris], dtype=np.int64).reshape(-1, 3)
        return thin_mesh(V, F, cell)
    if kind == "Box":
        return box(np.asarray(geometry.halfSide))
    if kind == "Sphere":
        V, F = uv_sphere()
        return float(geometry.radius) * V, F
    if kind == "Cylinder":
        return cylinder(float(geometry.radius), float(geometry.halfLength))
    if kind == "Capsule":
        V, F = uv_sphere()
        r, h = float(geometry.radius), float(geometry.halfLength)
        return r * V + np.c_[0 * V[:, :2], h * np.sign(V[:, 2])], F
    return None


def load_visuals(urdf: str | Path, cell: float = CELL) -> Visuals:
    """The visuals of a URDF, each in its link's frame (mesh paths resolved through the
    folders holding the file, as ``package://`` URIs of installed robot packages are)."""
    path = Path(urdf).resolve()
    model: pin.Model | None = None
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            model = pin.buildModelFromUrdf(str(path))
            geom = pin.buildGeomFromUrdf(
                model,
                str(path),
                pin.GeometryType.VISUAL,
                package_dirs=[str(d) for d in path.parents],
            )
    except (RuntimeError, ValueError, OSError) as exc:
        first = (str(exc).strip().splitlines() or ["cannot read"])[0]
        return _without_pinocchio(path, cell, f"{path.name}: {first}", model)
    meshes, skipped = [], []
    for g in geom.geometryObjects:
        frame = model.frames[int(g.parentFrame)]
        shape = _shape(g.geometry, cell)
        if shape is None or len(shape[1]) == 0:
            skipped.append(f"{g.name} ({type(g.geometry).__name__} not drawn)")
            continue
        local = frame.placement.inverse() * g.placement  # visual in the link frame
        # a mesh is scaled by meshScale when Pinocchio loads it
        V = shape[0] @ np.asarray(local.rotation).T + np.asarray(local.translation)
        mesh = hasattr(g.geometry, "num_tris")
        source = str(g.meshPath) if mesh else type(g.geometry).__name__
        moved = int(frame.parentJoint) != 0
        meshes.append(LinkMesh(str(frame.name), str(g.name), V, shape[1], source, moved))
    return Visuals(meshes, skipped)


def _without_pinocchio(path: Path, cell: float, error: str, model: pin.Model | None) -> Visuals:
    """The visuals read from the URDF itself (STL meshes thinned, primitives as they are)."""
    try:
        found, skipped = urdf_visuals(path)
    except (ET.ParseError, OSError, ValueError) as exc:
        return Visuals([], [f"all ({exc})"], error)
    meshes = []
    for link, name, V, F, source in found:
        if source.lower().endswith(".stl"):
            V, F = thin_mesh(V, F, cell)
        moved = (
            model is None
            or not model.existFrame(link)
            or int(model.frames[model.getFrameId(link)].parentJoint) != 0
        )
        meshes.append(LinkMesh(link, name, V, F, source, moved))
    return Visuals(meshes, skipped, error)
