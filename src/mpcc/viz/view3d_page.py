"""The page of ``mpcc view``: the 3-D figure (:mod:`mpcc.viz.view3d`) in one HTML file with
plotly's JavaScript inlined (it opens offline), and above and below it what the picture
shows: the ellipsoids' force and magnification, the method, each point's error, where the
arms' shapes come from and what did not load, and the solution's warnings."""

from __future__ import annotations

import html
from dataclasses import dataclass
from pathlib import Path

from mpcc.errors import MpccError
from mpcc.scenario.spatial import AnyScenario
from mpcc.types import Matrix
from mpcc.viz.ellipsoid import semi_axes
from mpcc.viz.meshes import CELL
from mpcc.viz.view3d import CAPSULE_RADIUS, auto_magnification, figure
from mpcc.viz.view3d_scene import Scene3D, build_scene

STYLE = (
    "body{font-family:sans-serif;margin:8px 14px;color:#222}"
    "h1{font-size:17px;margin:2px 0}p,li{font-size:13px;margin:2px 0}"
)


@dataclass(frozen=True)
class ViewPage:
    """A written view: the file, its scene, the force (N) and magnification used."""

    path: Path
    scene: Scene3D
    force: float
    magnify: float


def _axes_mm(C: Matrix, force: float) -> str:
    return ", ".join(f"{1e3 * a:.3g}" for a in semi_axes(C, force))


def _notes(scene: Scene3D, force: float) -> list[str]:
    notes = []
    for i, arm in enumerate(scene.arms):
        n, caps = len(scene.chains[i]) - 1, scene.capsules.get(arm, [])
        if not caps:
            notes.append(f"Arm {arm}: link meshes of the URDF's visual model.")
        else:
            which = (
                "every link"
                if len(caps) == n
                else "the links moved by " + ", ".join(name for _, name in caps)
            )
            notes.append(
                f"Arm {arm}: {which} without a loaded mesh, drawn as capsules (radius "
                f"{CAPSULE_RADIUS:g} m) between the joint origins."
            )
    notes += [f"Meshes: {n}." for n in scene.mesh_notes]
    if not scene.object_shape:
        notes.append("The object has no shape (object.shape): only its frame is drawn.")
    for p in scene.points:
        axes = f"{p.name}: semi-axes under {force:g} N (mm): C* {_axes_mm(p.desired, force)}"
        if p.realised is not None:
            axes += f"; C_true {_axes_mm(p.realised, force)}"
        notes.append(axes + ".")
        if p.realised is None:
            notes.append(f"{p.name}: the true compliance is unbounded (no C_true ellipsoid).")
        elif p.relative_error is not None:
            notes.append(
                f"{p.name}: relative error of C_true against C* {100 * p.relative_error:.3g} % "
                "(whole 6×6 block)."
            )
    notes += [f"Warning: {w}" for w in scene.warnings]
    return notes


def page_html(scene: Scene3D, force: float, magnify: float) -> str:
    """The whole page as text (plotly.js inlined, no external script or style)."""
    fig = figure(scene, force, magnify)
    plot = fig.to_html(
        full_html=False,
        include_plotlyjs=True,
        div_id="plot",
        default_height="720px",
        config={"displaylogo": False, "responsive": True},
    )
    title = f"mpcc view: {scene.scenario} (method {scene.method})"
    head = (
        f"Ellipsoids: each point's displacement under a {force:g} N force in every direction "
        f"(translational 3×3 block of its compliance, its own frame), magnified ×{magnify:g}; "
        "orange surface = desired C*, purple ellipses = the principal sections of the realised "
        "C_true of the method's K_j. "
        "World axes, m. Drag to turn, scroll to zoom, click the legend to hide a part."
    )
    items = "".join(f"<li>{html.escape(n)}</li>" for n in _notes(scene, force))
    return (
        '<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
        f"<title>{html.escape(title)}</title><style>{STYLE}</style></head><body>"
        f"<h1>{html.escape(title)}</h1><p>{html.escape(head)}</p>{plot}"
        f"<ul>{items}</ul></body></html>\n"
    )


def write_view(
    scenario: AnyScenario | str | Path,
    out: str | Path,
    *,
    method: str = "exact",
    force: float = 10.0,
    magnify: float | None = None,
    cell: float = CELL,
) -> ViewPage:
    """Solve ``scenario`` with ``method`` and write its 3-D view to ``out`` (HTML).

    Args:
        force: The force of the ellipsoids, N (> 0).
        magnify: Their magnification (> 0); default:
            :func:`mpcc.viz.view3d.auto_magnification`.
        cell: Mesh thinning cell, m (:func:`mpcc.viz.meshes.thin_mesh`).

    Raises:
        MpccError: a bad force or magnification, a planar scenario, or what solving raises.
            Nothing is written then.
    """
    for name, value in (("--force", force), ("--magnify", magnify), ("--mesh-cell", cell)):
        if value is not None and not (0 < value < 1e6):
            raise MpccError(f"must be a positive number below 1e6, got {value}", field=name)
    scene = build_scene(scenario, method, cell)
    k = float(magnify) if magnify is not None else auto_magnification(scene, force)
    text = page_html(scene, force, k)
    path = Path(out)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8")
    except OSError as exc:
        raise MpccError(
            f"cannot write {str(path)!r}: {exc.strerror or exc}", field="--out"
        ) from None
    return ViewPage(path, scene, float(force), k)
