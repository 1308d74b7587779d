"""A URDF's visuals read without Pinocchio's mesh loader: the fallback of
:func:`mpcc.viz.meshes.load_visuals` when Pinocchio cannot read the visual model as a whole
(one missing mesh file fails it all; a build without a mesh loader fails every mesh).

Each ``<visual>`` is read from the file itself: its ``<origin>`` (xyz, m; rpy, rad) in the
link frame and its geometry: ``box``, ``cylinder`` and ``sphere`` are tessellated, a mesh
is read when it is an STL file (binary or ASCII, scaled by ``scale``), and anything else
(a DAE or OBJ mesh, a missing file) is listed as not drawn, with the reason. Mesh paths:
``package://PKG/rest`` is looked up as ``PKG/rest`` under each folder holding the URDF,
``file://`` and plain paths relative to the URDF's folder.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin

from mpcc.types import Matrix
from mpcc.viz.primitives import box, cylinder, uv_sphere


def read_stl(path: Path) -> tuple[Matrix, np.ndarray]:
    """Vertices ``(3n, 3)`` and faces ``(n, 3)`` of an STL file (binary or ASCII), its units.

    Raises:
        ValueError: the file is neither.
    """
    data = path.read_bytes()
    if len(data) >= 84:
        n = int(np.frombuffer(data, dtype="<u4", count=1, offset=80)[0])
        if len(data) == 84 + 50 * n:
            rec = np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")])
            V = np.frombuffer(data, dtype=rec, count=n, offset=84)["v"].reshape(-1, 3)
            return V.astype(float), np.arange(3 * n).reshape(-1, 3)
    text = data.decode("ascii", errors="replace")
    rows = [ln.split()[1:4] for ln in text.splitlines() if ln.strip().startswith("vertex")]
    if not text.lstrip().startswith("solid") or not rows or len(rows) % 3:
        raise ValueError("not an STL file")
    return np.array(rows, dtype=float), np.arange(len(rows)).reshape(-1, 3)


def resolve_mesh(filename: str, urdf: Path) -> Path | None:
    """The file a URDF mesh ``filename`` names, or None when it is not found."""
    if filename.startswith("package://"):
        rest = filename.removeprefix("package://")
        hits = [d / rest for d in urdf.parents if (d / rest).is_file()]
        return hits[0] if hits else None
    p = Path(filename.removeprefix("file://"))
    p = p if p.is_absolute() else urdf.parent / p
    return p if p.is_file() else None


def _origin(el: ET.Element | None) -> pin.SE3:
    if el is None:
        return pin.SE3.Identity()
    xyz = np.array([float(x) for x in el.get("xyz", "0 0 0").split()])
    rpy = [float(x) for x in el.get("rpy", "0 0 0").split()]
    return pin.SE3(np.asarray(pin.rpy.rpyToMatrix(*rpy)), xyz)


def _geometry(geom: ET.Element, urdf: Path) -> tuple[Matrix, np.ndarray, str]:
    """Vertices, faces (geometry frame) and source of a ``<geometry>``; ValueError: why not."""
    child = next(iter(geom), None)
    kind = child.tag if child is not None else "(empty)"
    if child is None or kind not in ("box", "cylinder", "sphere", "mesh"):
        raise ValueError(f"geometry {kind} not drawn")
    if kind == "box":
        V, F = box(0.5 * np.array([float(x) for x in child.get("size", "0 0 0").split()]))
    elif kind == "cylinder":
        V, F = cylinder(float(child.get("radius", 0)), 0.5 * float(child.get("length", 0)))
    elif kind == "sphere":
        V, F = uv_sphere()
        V = float(child.get("radius", 0)) * V
    else:
        name = child.get("filename", "")
        path = resolve_mesh(name, urdf)
        if path is None:
            raise ValueError(f"mesh {name} not found")
        if path.suffix.lower() != ".stl":
            raise ValueError(f"mesh {path.name}: only STL is read without Pinocchio's loader")
        V, F = read_stl(path)
        V = V * np.array([float(x) for x in child.get("scale", "1 1 1").split()])
        return V, F, str(path)
    return V, F, kind.capitalize()


def urdf_visuals(urdf: Path) -> tuple[list[tuple[str, str, Matrix, np.ndarray, str]], list[str]]:
    """Per drawable visual ``(link, name, vertices in the link frame (k, 3), faces, source)``,
    and the visuals not drawn, each ``"name (reason)"``."""
    root = ET.parse(urdf).getroot()
    out, skipped = [], []
    for link in root.iter("link"):
        for i, vis in enumerate(link.findall("visual")):
            name = f"{link.get('name')}_{i}"
            geom = vis.find("geometry")
            try:
                if geom is None:
                    raise ValueError("no geometry")
                V, F, source = _geometry(geom, urdf)
            except (ValueError, OSError) as exc:
                skipped.append(f"{name} ({exc})")
                continue
            T = _origin(vis.find("origin"))
            V = V @ np.asarray(T.rotation).T + np.asarray(T.translation)
            out.append((str(link.get("name")), name, V, F, source))
    return out, skipped
