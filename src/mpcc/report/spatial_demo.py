"""The spatial demo's plots, summary table and ``report.md`` (``mpcc demo baxter-wall``)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from rich import box
from rich.table import Table

from mpcc.models.virtual_object import virtual_object_frame
from mpcc.report.spatial_demo_text import spatial_markdown
from mpcc.scenario.spatial import SpatialScenario
from mpcc.simulation.result import SimulationResult
from mpcc.simulation.spatial.wall import parse_walls
from mpcc.solve import prepare
from mpcc.viz.scene3d import Posture, crossing_shift, plot_scene
from mpcc.viz.spatial_histories import Run, plot_arm_clearances, plot_spatial_displacements

COLORS = {
    "paper": "tab:red",
    "exact": "tab:blue",
    "load-aware": "tab:green",
    "diagonal": "tab:purple",
}
DRIFT = 0.05
"""A run whose box or wrist moves more than this (m) is drawn without setting axis limits."""


def _mm(x: float | None) -> str:
    return "–" if x is None else f"{1e3 * x:.3g}"


def _name(run: dict[str, Any]) -> str:
    return f"{run['method']}, {'object only' if run['object_only'] else 'MPCC'}"


def summary_table(data: dict[str, Any], vos: list[str], arms: list[str]) -> Table:
    """One row per run: box translation, each virtual object's motion across its axis,
    clearances (mm)."""
    t = Table(
        title="Spatial demo at the end of each run (mm; box: its frame = world axes; "
        + ("virtual objects: across their axis = √(dx²+dy²) in their frame; " if vos else "")
        + "clearance: smallest over the run)",
        title_justify="left",
        box=box.SIMPLE_HEAD,
        show_edge=False,
        pad_edge=False,
    )
    cols = ["run", "box dx", "box dy", "box dz"]
    cols += [f"{vo} across" for vo in vos]
    cols += [f"clear {a}" for a in arms] + ["state"]
    for c in cols:
        t.add_column(c, justify="left" if c in ("run", "state") else "right", no_wrap=c == "run")
    target = data["box_target_C_star_F"]
    t.add_row("C*·F (target)", *[_mm(x) for x in target[:3]], *([""] * (len(cols) - 4)))
    for run in data["runs"]:
        m = data["measures"][_name(run)]
        row = [_name(run)]
        tr = m.get("box_translation_m")
        row += ["–"] * 3 if tr is None else [_mm(x) for x in tr]
        row += [_mm((m.get("virtual_objects") or {}).get(vo, {}).get("across_m")) for vo in vos]
        row += [_mm((m.get("clearance_min_m") or {}).get(a)) for a in arms]
        row.append("DIVERGED" if run["diverged"] else ("steady" if run["steady"] else "moving"))
        t.add_row(*row)
    return t


def _runs(results: dict[tuple[str, bool], SimulationResult], vos: list[str]) -> list[Run]:
    out = []
    for k, ((method, oo), r) in enumerate(results.items()):
        if r.diverged:
            continue
        reach = float(np.abs(r.history.array("object")[:, :3]).max())
        for vo in vos:
            reach = max(reach, float(np.abs(r.history.vo(vo)[:, :3]).max()))
        label = f"{method}, {'object only' if oo else 'MPCC'}"
        color = COLORS.get(method, f"C{k}")
        out.append(Run(label, r, color, oo, sets_limits=reach <= DRIFT))
    return out


def _magnification(displacement: float, shown: float = 0.03) -> float:
    """A 1-2-5 factor that shows ``displacement`` (m) as about ``shown`` (m)."""
    if displacement <= 0:
        return 1.0
    raw = shown / displacement
    exp = np.floor(np.log10(raw))
    for f in (5.0, 2.0, 1.0):
        if f * 10**exp <= raw:
            return float(f * 10**exp)
    return float(10**exp)


def write_spatial_report(
    outdir: Path,
    sc: SpatialScenario,
    results: dict[tuple[str, bool], SimulationResult],
    data: dict[str, Any],
    vos: list[str],
    arms: list[str],
) -> Path:
    """Write the three plots and ``report.md`` into ``outdir``; returns the report's path."""
    system, closure, _ = prepare(sc)
    walls, _ = parse_walls(list(sc.obstacles))
    runs = _runs(results, vos)
    load = data["load"]["object"]
    figs = {
        "displacements": plot_spatial_displacements(
            runs,
            vos,
            np.asarray(data["box_target_C_star_F"]),
            outdir / "displacements.png",
            f"{sc.name}: box and {', '.join(vos)} under gravity + {load} (N, N·m, world axes)",
        ),
    }
    if arms:  # arms that pass a wall's hole (a scenario without a wall has none)
        figs["clearance"] = plot_arm_clearances(
            runs, arms, outdir / "clearance.png", f"{sc.name}: clearance to the wall's holes"
        )
    best = next((m for m in ("load-aware", "exact") if (m, False) in results), None)
    if best is not None and (best, True) in results:
        figs["scene"] = _scene(outdir, sc, (system, closure.q), results, best, walls)
    report = outdir / "report.md"
    report.write_text(spatial_markdown(sc, data, figs, vos, arms))
    return report


def _wall_factors(robot: Any, q0: Any, walls: list[Any], q_end: list[Any]) -> dict[str, float]:
    """Per arm through a hole, the magnification that makes its largest crossing shift
    (from ``q0`` to the end postures ``q_end``) 30 % of the hole's radius in the wall
    view."""
    factors = {}
    for w in walls:
        for h in w.holes:
            i = next((k for k, a in enumerate(robot.arms) if a.name == h.arm), None)
            if i is not None:
                shift = max(
                    (crossing_shift(robot, q0, q, w, i) for q in q_end),
                    default=0.0,
                )
                factors[h.arm] = _magnification(shift, 0.3 * h.radius)
    return factors


def _scene(
    outdir: Path,
    sc: SpatialScenario,
    chain: tuple[Any, Any],
    results: dict[tuple[str, bool], SimulationResult],
    best: str,
    walls: list[Any],
) -> Path:
    """The 3-D scene with ``best``'s end postures, MPCC and object-only, magnified
    (``chain``: the prepared system and its closed posture θ(0))."""
    system, q0 = chain
    pair = [
        r
        for r in (results[(best, False)], results[(best, True)])
        if not r.diverged and r.object_displacement is not None
    ]
    box_reach = max(
        (float(np.linalg.norm(np.asarray(r.object_displacement)[:3])) for r in pair),
        default=0.0,
    )
    q_end = [np.asarray(r.info["q0"]) + r.history.array("joints")[-1] for r in pair]
    postures = [
        Posture(
            q,
            np.asarray(r.object_displacement),
            f"{best}, {'object only' if r.object_only else 'MPCC'} (end)",
            "tab:green" if not r.object_only else "tab:orange",
            "-" if not r.object_only else "--",
        )
        for q, r in zip(q_end, pair, strict=True)
    ]
    shape = sc.object.shape or {}
    return plot_scene(
        outdir / "scene.png",
        system.robot,
        q0,
        system.object_pose,
        postures,
        np.asarray(shape["box"]) if "box" in shape else None,
        walls,
        vo_frames={v.name: virtual_object_frame(v.name) for v in sc.virtual_objects},
        magnify=_magnification(box_reach, 0.05),
        magnify_wall=_wall_factors(system.robot, q0, walls, q_end),
        title=f"{sc.name}: {best} with MPCC and with object-only control at the end of the run",
    )
